/* What both FMI frameworks share: one instance holding every number of the model as a double
   (indexed by value reference) and its strings (value references from STRING_VR on).
   A model file defines N_VALUES, N_STRINGS and STRING_START, includes this file, and then
   defines the three functions declared below. */
#include <stdlib.h>
#include <string.h>

#define STRING_VR 100

typedef struct {
    double v[N_VALUES];
    char *s[N_STRINGS];
    double time, start, tolerance;  /* tolerance: 0 when the importer defines none */
    const char *error;  /* the model's message for the last failed step */
} Instance;

static void model_start(double *v);                                  /* numeric start values */
static void model_calculate(Instance *m);                            /* outputs from inputs and states */
static const char *model_step(Instance *m, double time, double h);   /* NULL, or why the step fails */

static void set_string(Instance *m, int i, const char *text) {
    char *copy = malloc(strlen(text) + 1);
    strcpy(copy, text);
    free(m->s[i]);
    m->s[i] = copy;
}

static void start_instance(Instance *m) {
    int i;
    model_start(m->v);
    for (i = 0; i < N_STRINGS; i++) set_string(m, i, STRING_START[i]);
}

static void free_strings(Instance *m) {
    int i;
    for (i = 0; i < N_STRINGS; i++) free(m->s[i]);
}

static int valid_number(unsigned vr) { return vr < N_VALUES; }
static int valid_string(unsigned vr) { return vr >= STRING_VR && vr < STRING_VR + N_STRINGS; }
