/* Enumeration, string and integer ports of every width, as Simulink writes bus and state inputs.
   y = 10 * mode + x + 100 * (level - 1) + 1000 * boost, level an enumeration parameter, boost
   a Boolean input; modeOut = mode; labelLength and noteLength count the characters of the
   string parameter and the string input; total adds the FMI 3 integer inputs of each width and
   the Float32 one; message (a string output) says the mode. */
#include <stdio.h>
#define N_VALUES 18
#define N_STRINGS 3
static const char *const STRING_START[N_STRINGS] = {"plain", "none", ""};
#include "instance.h"

enum { MODE, X, MODE_OUT, Y, LABEL_LENGTH, NOTE_LENGTH, A, B, C, D, E, F, G, H, R, TOTAL, LEVEL, BOOST };
enum { LABEL, NOTE, MESSAGE };

static void model_start(double *v) {
    v[MODE] = 2; v[X] = 1; v[LEVEL] = 1;
    v[A] = -100; v[B] = 200; v[C] = -30000; v[D] = 60000; v[E] = -2000000000; v[F] = 4000000000.0;
    v[G] = -4000000000000000.0; v[H] = 9000000000000000.0; v[R] = 0.5;
}

static void model_calculate(Instance *m) {
    double *v = m->v;
    char message[32];
    int i;
    v[MODE_OUT] = v[MODE];
    v[Y] = 10 * v[MODE] + v[X] + 100 * (v[LEVEL] - 1) + 1000 * v[BOOST];
    v[LABEL_LENGTH] = (double) strlen(m->s[LABEL]);
    v[NOTE_LENGTH] = (double) strlen(m->s[NOTE]);
    v[TOTAL] = 0;
    for (i = A; i <= R; i++) v[TOTAL] += v[i];
    snprintf(message, sizeof message, "mode %d", (int) v[MODE]);
    set_string(m, MESSAGE, message);
}

static const char *model_step(Instance *m, double time, double h) { return NULL; }
