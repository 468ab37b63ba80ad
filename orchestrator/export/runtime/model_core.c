/* The model core: integrator, checks, output update and messages (see model_core.h). */
#include "model_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define P(m) ((m)->s.v)
#define U(m) ((m)->s.v + INPUT_OFFSET)
#define Y(m) ((m)->s.v + OUTPUT_OFFSET)

typedef int (*CasadiFunction)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

ModelStatus model_fail(Model *m, const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (m->log_error) m->log_error(m, message);
    return MODEL_ERROR;
}

static void start_values(Model *m) {
    int i;
    for (i = 0; i < N_VARIABLES; i++) m->s.v[i] = VARIABLES[i].start;
    m->s.phase = PHASE_INSTANTIATED;
}

ModelStatus model_init(Model *m, ErrorLogger log_error) {
    casadi_int n_arg = 0, n_res = 0, n_iw = 0, n_w = 0, a, r, iw, w;
    int i, (*work[3])(casadi_int *, casadi_int *, casadi_int *, casadi_int *) = {
        model_derivatives_work, model_outputs_work, model_initial_states_work};
    m->log_error = log_error;
    for (i = 0; i < 3; i++) {
        work[i](&a, &r, &iw, &w);
        if (a > n_arg) n_arg = a;
        if (r > n_res) n_res = r;
        if (iw > n_iw) n_iw = iw;
        if (w > n_w) n_w = w;
    }
    m->arg = calloc(n_arg + 1, sizeof(casadi_real *));
    m->res = calloc(n_res + 1, sizeof(casadi_real *));
    m->iw = calloc(n_iw + 1, sizeof(casadi_int));
    m->w = calloc(n_w + 1, sizeof(casadi_real));
    if (!m->arg || !m->res || !m->iw || !m->w) return model_fail(m, "%s: out of memory", MODEL_IDENTIFIER_STRING);
    start_values(m);
    return MODEL_OK;
}

void model_release(Model *m) {
    free(m->arg);
    free(m->res);
    free(m->iw);
    free(m->w);
}

void model_reset(Model *m) {
    memset(&m->s, 0, sizeof m->s);
    start_values(m);
}

ModelStatus model_check_token(Model *m, const char *what, const char *token) {
    if (token && strcmp(token, INSTANTIATION_TOKEN) == 0) return MODEL_OK;
    return model_fail(m, "%s %s does not match this binary (%s): the FMU is inconsistent", what,
                      token ? token : "(null)", INSTANTIATION_TOKEN);
}

static int call(Model *m, CasadiFunction f, const double *x, double *out) {
    m->arg[0] = P(m);
    m->arg[1] = U(m);
    m->arg[2] = x;
    m->res[0] = out;
    return f(m->arg, m->res, m->iw, m->w, 0);
}

static ModelStatus update_outputs(Model *m) {
    int i;
    if (m->s.outputs_valid) return MODEL_OK;
    call(m, model_outputs, m->s.x, Y(m));
    call(m, model_derivatives, m->s.x, m->s.v + DERIVATIVE_OFFSET);
    for (i = 0; i < N_STATES; i++) m->s.v[STATE_VR[i]] = m->s.x[i];
    for (i = OUTPUT_OFFSET; i < N_VARIABLES; i++) {
        if (!isfinite(m->s.v[i]))
            return model_fail(m, "%s is not finite (%g) at t = %g s: check the inputs and parameters",
                              VARIABLES[i].name, m->s.v[i], m->s.time);
    }
    m->s.outputs_valid = 1;
    return MODEL_OK;
}

static ModelStatus check_parameters(Model *m) {
    int g, i;
    for (i = 0; i < INPUT_OFFSET; i++) {
        const Variable *var = &VARIABLES[i];
        double value = m->s.v[i];
        if (!isfinite(value)) return model_fail(m, "parameter %s = %g is not finite", var->name, value);
        if (value < var->min || value > var->max)
            return model_fail(m, "parameter %s = %g is outside its range [%g, %g]", var->name, value, var->min,
                              var->max);
    }
    if (!(m->s.v[VR_INTERNAL_STEP_SIZE] > 0))
        return model_fail(m, "parameter internalStepSize = %g must be positive", m->s.v[VR_INTERNAL_STEP_SIZE]);
    for (g = 0; g < N_BREAKPOINT_GROUPS; g++) {
        int first = BREAKPOINT_GROUPS[g][0], count = BREAKPOINT_GROUPS[g][1];
        for (i = first + 1; i < first + count; i++) {
            if (!(m->s.v[i] > m->s.v[i - 1]))
                return model_fail(m, "breakpoints %s must be strictly increasing: %s = %g follows %g",
                                  VARIABLES[first].name, VARIABLES[i].name, m->s.v[i], m->s.v[i - 1]);
        }
    }
    return MODEL_OK;
}

ModelStatus model_exit_initialization(Model *m) {
    if (check_parameters(m) != MODEL_OK) return MODEL_ERROR;
    call(m, model_initial_states, NULL, m->s.x);
    m->s.outputs_valid = 0;
    if (update_outputs(m) != MODEL_OK) return MODEL_ERROR;
    m->s.phase = PHASE_STEPPING;
    return MODEL_OK;
}

static ModelStatus check_vr(Model *m, const char *function, unsigned vr, VariableType type) {
    if (vr >= N_VARIABLES) return model_fail(m, "%s: unknown value reference %u", function, vr);
    if (VARIABLES[vr].type != type) return model_fail(m, "%s: %s has another type", function, VARIABLES[vr].name);
    return MODEL_OK;
}

/* Real values are computed on demand: the initial states during initialization, the
 * outputs and derivatives once after each change of inputs or states. */
static ModelStatus refresh(Model *m) {
    if (m->s.phase == PHASE_INITIALIZATION && !m->s.outputs_valid) call(m, model_initial_states, NULL, m->s.x);
    return m->s.phase == PHASE_INSTANTIATED ? MODEL_OK : update_outputs(m);
}

ModelStatus model_get(Model *m, const char *function, const unsigned vr[], size_t n, VariableType type,
                      void *values, ValueLayout layout) {
    size_t i;
    if (type == TYPE_REAL && refresh(m) != MODEL_OK) return MODEL_ERROR;
    for (i = 0; i < n; i++) {
        double value;
        if (vr[i] == VR_TIME && type == TYPE_REAL) {
            value = m->s.time;
        } else {
            if (check_vr(m, function, vr[i], type) != MODEL_OK) return MODEL_ERROR;
            value = m->s.v[vr[i]];
        }
        switch (layout) {
        case VALUES_DOUBLE: ((double *)values)[i] = value; break;
        case VALUES_INT: ((int *)values)[i] = type == TYPE_BOOLEAN ? value != 0.0 : (int)value; break;
        case VALUES_BOOL: ((unsigned char *)values)[i] = value != 0.0; break;
        }
    }
    return MODEL_OK;
}

static ModelStatus check_settable(Model *m, const char *function, unsigned vr, double value) {
    if (vr >= OUTPUT_OFFSET)
        return model_fail(m, "%s: %s is not an input or parameter", function, VARIABLES[vr].name);
    if (vr < INPUT_OFFSET && m->s.phase == PHASE_STEPPING)
        return model_fail(m, "%s: parameter %s can only be set before initialization ends", function,
                          VARIABLES[vr].name);
    if (isnan(value)) return model_fail(m, "%s: %s set to NaN at t = %g s", function, VARIABLES[vr].name, m->s.time);
    return MODEL_OK;
}

ModelStatus model_set(Model *m, const char *function, const unsigned vr[], size_t n, VariableType type,
                      const void *values, ValueLayout layout) {
    size_t i;
    for (i = 0; i < n; i++) {
        double value = 0.0;
        switch (layout) {
        case VALUES_DOUBLE: value = ((const double *)values)[i]; break;
        case VALUES_INT: value = ((const int *)values)[i]; break;
        case VALUES_BOOL: value = ((const unsigned char *)values)[i]; break;
        }
        if (type == TYPE_BOOLEAN) value = value != 0.0;
        if (check_vr(m, function, vr[i], type) != MODEL_OK) return MODEL_ERROR;
        if (check_settable(m, function, vr[i], value) != MODEL_OK) return MODEL_ERROR;
        m->s.v[vr[i]] = value;
        m->s.outputs_valid = 0;
    }
    return MODEL_OK;
}

static void rk4_substep(Model *m, double h) {
    int i, stage;
    static const double weight[4] = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
    static const double fraction[4] = {0.0, 0.5, 0.5, 1.0};
    call(m, model_derivatives, m->s.x, m->k[0]);
    for (stage = 1; stage < 4; stage++) {
        for (i = 0; i < N_STATES; i++) m->x_stage[i] = m->s.x[i] + fraction[stage] * h * m->k[stage - 1][i];
        call(m, model_derivatives, m->x_stage, m->k[stage]);
    }
    for (i = 0; i < N_STATES; i++)
        for (stage = 0; stage < 4; stage++) m->s.x[i] += h * weight[stage] * m->k[stage][i];
}

ModelStatus model_do_step(Model *m, const char *function, double t, double h) {
    double max_step = m->s.v[VR_INTERNAL_STEP_SIZE];
    long n, k;
    int i;
    if (m->s.phase != PHASE_STEPPING) return model_fail(m, "%s called outside step mode", function);
    if (h <= 0) return model_fail(m, "%s: step size %g must be positive", function, h);
    if (fabs(t - m->s.time) > 1e-9 * (1.0 + fabs(m->s.time)))
        return model_fail(m, "%s: communication point %.17g differs from the FMU time %.17g", function, t, m->s.time);
    n = N_STATES > 0 ? (long)ceil(h / max_step - 1e-9) : 0; /* static: nothing to integrate */
    if (N_STATES > 0 && n < 1) n = 1;
    for (k = 0; k < n; k++) rk4_substep(m, h / n);
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(m->s.x[i])) {
            m->s.phase = PHASE_ERROR;
            return model_fail(m, "state %s is not finite after the step to t = %g s", STATE_NAMES[i], t + h);
        }
    }
    m->s.time = t + h;
    m->s.outputs_valid = 0;
    return N_STATES > 0 ? MODEL_OK : update_outputs(m);
}

/* ---- FMU state: a copy of State ---------------------------------------------------- */

ModelStatus model_save_state(Model *m, const char *function, void **state) {
    if (!*state) *state = malloc(sizeof(State));
    if (!*state) return model_fail(m, "%s: out of memory", function);
    memcpy(*state, &m->s, sizeof(State));
    return MODEL_OK;
}

ModelStatus model_restore_state(Model *m, const char *function, const void *state) {
    if (!state) return model_fail(m, "%s: no state given", function);
    memcpy(&m->s, state, sizeof(State));
    return MODEL_OK;
}

void model_free_state(void **state) {
    free(*state);
    *state = NULL;
}

size_t model_state_size(void) { return sizeof(State); }

ModelStatus model_serialize_state(Model *m, const char *function, const void *state, void *bytes, size_t size) {
    if (size < sizeof(State)) return model_fail(m, "%s: buffer too small", function);
    memcpy(bytes, state, sizeof(State));
    return MODEL_OK;
}

ModelStatus model_deserialize_state(Model *m, const char *function, const void *bytes, size_t size, void **state) {
    if (size != sizeof(State)) return model_fail(m, "%s: state of another model", function);
    if (!*state) *state = malloc(sizeof(State));
    if (!*state) return model_fail(m, "%s: out of memory", function);
    memcpy(*state, bytes, sizeof(State));
    return MODEL_OK;
}
