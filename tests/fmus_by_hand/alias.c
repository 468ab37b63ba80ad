/* An input aliased with locals and an output, as OpenModelica 1.25 writes them: value
   reference 0 is the input u, the locals resistor.n.v and capacitor.p.v and the output uOut;
   y = R * u, read from the local's storage; R (reference 2) has the alias resistor.R. */
#define N_VALUES 3
#define N_STRINGS 0
static const char *const STRING_START[1] = {""};
#include "instance.h"

enum { U, Y, R_ };

static void model_start(double *v) { v[U] = 1; v[R_] = 2; }
static void model_calculate(Instance *m) { m->v[Y] = m->v[R_] * m->v[U]; }
static const char *model_step(Instance *m, double time, double h) { return NULL; }
