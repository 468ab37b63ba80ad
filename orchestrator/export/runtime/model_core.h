/* The model core shared by the FMI 2.0 and FMI 3.0 co-simulation runtimes.
 *
 * The model itself comes from two generated files: model.h (variable table, sizes,
 * instantiation token) and model_functions.c (CasADi C code of x' = f(p, u, x),
 * y = g(p, u, x) and x0 = h(p)). The core integrates x' = f with fixed-step RK4
 * sub-steps of at most `internalStepSize` seconds inside each communication step,
 * checks parameters, inputs and results, and reports failures through the logger of
 * its binding (fmi2.c, fmi3.c), which only translate FMI types and calls.
 *
 * Every variable lives in one double array v[], indexed by value reference:
 * [parameters | internalStepSize | inputs | outputs | local states | derivatives];
 * the value reference after them, VR_TIME, is the independent variable time.
 */
#ifndef MODEL_CORE_H
#define MODEL_CORE_H
#include <stddef.h>

#include "model.h"
#include "model_functions.h"

#define VR_TIME N_VARIABLES

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEPPING, PHASE_TERMINATED, PHASE_ERROR } Phase;
typedef enum { MODEL_OK, MODEL_ERROR } ModelStatus;
/* element type of a caller's value array: double, a 32-bit int, or a one-byte bool */
typedef enum { VALUES_DOUBLE, VALUES_INT, VALUES_BOOL } ValueLayout;

/* what get/set FMU state saves and restores */
typedef struct {
    double time;
    double v[N_VARIABLES];
    double x[N_STATES + 1];
    int outputs_valid;
    Phase phase;
} State;

typedef struct Model Model;
typedef void (*ErrorLogger)(Model *model, const char *message);

/* The first member of each binding's instance, so that the binding can cast back. */
struct Model {
    State s;
    ErrorLogger log_error;
    /* CasADi work memory, sized for the largest of the three functions */
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    double k[4][N_STATES + 1];
    double x_stage[N_STATES + 1];
};

ModelStatus model_init(Model *m, ErrorLogger log_error);
void model_release(Model *m);
void model_reset(Model *m);
ModelStatus model_fail(Model *m, const char *format, ...);
ModelStatus model_check_token(Model *m, const char *what, const char *token);
ModelStatus model_exit_initialization(Model *m);
ModelStatus model_get(Model *m, const char *function, const unsigned vr[], size_t n, VariableType type,
                      void *values, ValueLayout layout);
ModelStatus model_set(Model *m, const char *function, const unsigned vr[], size_t n, VariableType type,
                      const void *values, ValueLayout layout);
ModelStatus model_do_step(Model *m, const char *function, double t, double h);

ModelStatus model_save_state(Model *m, const char *function, void **state);
ModelStatus model_restore_state(Model *m, const char *function, const void *state);
void model_free_state(void **state);
size_t model_state_size(void);
ModelStatus model_serialize_state(Model *m, const char *function, const void *state, void *bytes, size_t size);
ModelStatus model_deserialize_state(Model *m, const char *function, const void *bytes, size_t size, void **state);
#endif
