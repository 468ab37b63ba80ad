/* A fixed-step block, as Simulink and Hopsan export them: counts its steps, outputs the time
   and the time since the start, and the tolerance the importer gave, and refuses any
   communication step but 0.1 s. */
#include <math.h>
#define N_VALUES 4
#define N_STRINGS 0
static const char *const STRING_START[1] = {""};
#include "instance.h"

enum { STEPS, TIME, ELAPSED, TOLERANCE };

static void model_start(double *v) { }

static void model_calculate(Instance *m) {
    m->v[TIME] = m->time;
    m->v[ELAPSED] = m->time - m->start;
    m->v[TOLERANCE] = m->tolerance;
}

static const char *model_step(Instance *m, double time, double h) {
    if (fabs(h - 0.1) > 1e-9) return "the communication step must be 0.1 s";
    m->v[STEPS] += 1;
    return NULL;
}
