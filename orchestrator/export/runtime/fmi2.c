/* FMI 2.0 Co-Simulation runtime shared by every exported model.
 *
 * The model itself comes from two generated files: model.h (variable table, sizes,
 * instantiation token) and model_functions.c (CasADi C code of x' = f(p, u, x),
 * y = g(p, u, x) and x0 = h(p)). This file integrates x' = f with fixed-step RK4
 * sub-steps of at most `internalStepSize` seconds inside each communication step.
 *
 * Every variable lives in one double array v[], indexed by value reference:
 * [parameters | internalStepSize | inputs | outputs | local states | derivatives].
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"
#include "model_functions.h"

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEPPING, PHASE_TERMINATED, PHASE_ERROR } Phase;

typedef struct {
    double time;
    double v[N_VARIABLES];
    double x[N_STATES + 1];
    int outputs_valid;
    Phase phase;
} State;

typedef struct {
    State s;
    char *instance_name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    /* CasADi work memory, sized for the largest of the three functions */
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    double k[4][N_STATES + 1];
    double x_stage[N_STATES + 1];
} Instance;

#define P(inst) ((inst)->s.v)
#define U(inst) ((inst)->s.v + INPUT_OFFSET)
#define Y(inst) ((inst)->s.v + OUTPUT_OFFSET)

/* The message goes out as the format string, with '%' escaped, so that loggers that
 * cannot expand varargs (e.g. a plain Python ctypes callback) still see the whole text. */
static void log_text(Instance *inst, fmi2Status status, const char *category, const char *text) {
    char escaped[2048];
    size_t i, j = 0;
    if (!inst->callbacks.logger) return;
    if (status == fmi2OK && !inst->logging_on) return;
    for (i = 0; text[i] && j < sizeof escaped - 2; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->instance_name, status, category, escaped);
}

static fmi2Status fail(Instance *inst, const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    log_text(inst, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

static int call(Instance *inst, int (*f)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int),
                const double *p, const double *u, const double *x, double *out) {
    inst->arg[0] = p;
    inst->arg[1] = u;
    inst->arg[2] = x;
    inst->res[0] = out;
    return f(inst->arg, inst->res, inst->iw, inst->w, 0);
}

static void derivatives(Instance *inst, const double *x, double *xdot) {
    call(inst, model_derivatives, P(inst), U(inst), x, xdot);
}

static fmi2Status update_outputs(Instance *inst) {
    int i;
    if (inst->s.outputs_valid) return fmi2OK;
    call(inst, model_outputs, P(inst), U(inst), inst->s.x, Y(inst));
    derivatives(inst, inst->s.x, inst->s.v + DERIVATIVE_OFFSET);
    for (i = 0; i < N_STATES; i++) inst->s.v[STATE_VR[i]] = inst->s.x[i];
    for (i = OUTPUT_OFFSET; i < N_VARIABLES; i++) {
        if (!isfinite(inst->s.v[i]))
            return fail(inst, "%s is not finite (%g) at t = %g s: check the inputs and parameters",
                        VARIABLES[i].name, inst->s.v[i], inst->s.time);
    }
    inst->s.outputs_valid = 1;
    return fmi2OK;
}

static fmi2Status check_parameters(Instance *inst) {
    int g, i;
    for (i = 0; i < INPUT_OFFSET; i++) {
        const Variable *var = &VARIABLES[i];
        double value = inst->s.v[i];
        if (!isfinite(value)) return fail(inst, "parameter %s = %g is not finite", var->name, value);
        if (value < var->min || value > var->max)
            return fail(inst, "parameter %s = %g is outside its range [%g, %g]", var->name, value, var->min, var->max);
    }
    if (!(inst->s.v[VR_INTERNAL_STEP_SIZE] > 0))
        return fail(inst, "parameter internalStepSize = %g must be positive", inst->s.v[VR_INTERNAL_STEP_SIZE]);
    for (g = 0; g < N_BREAKPOINT_GROUPS; g++) {
        int first = BREAKPOINT_GROUPS[g][0], count = BREAKPOINT_GROUPS[g][1];
        for (i = first + 1; i < first + count; i++) {
            if (!(inst->s.v[i] > inst->s.v[i - 1]))
                return fail(inst, "breakpoints %s must be strictly increasing: %s = %g follows %g",
                            VARIABLES[first].name, VARIABLES[i].name, inst->s.v[i], inst->s.v[i - 1]);
        }
    }
    return fmi2OK;
}

static fmi2Status check_vr(Instance *inst, const char *function, fmi2ValueReference vr, VariableType type) {
    if (vr >= N_VARIABLES) return fail(inst, "%s: unknown value reference %u", function, vr);
    if (VARIABLES[vr].type != type)
        return fail(inst, "%s: %s has another type", function, VARIABLES[vr].name);
    return fmi2OK;
}

static fmi2Status check_settable(Instance *inst, const char *function, fmi2ValueReference vr, double value) {
    if (vr >= OUTPUT_OFFSET)
        return fail(inst, "%s: %s is not an input or parameter", function, VARIABLES[vr].name);
    if (vr < INPUT_OFFSET && inst->s.phase == PHASE_STEPPING)
        return fail(inst, "%s: parameter %s can only be set before initialization ends", function, VARIABLES[vr].name);
    if (isnan(value)) return fail(inst, "%s: %s set to NaN at t = %g s", function, VARIABLES[vr].name, inst->s.time);
    return fmi2OK;
}

/* ---- FMI 2.0 API ---------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *inst;
    casadi_int n_arg = 0, n_res = 0, n_iw = 0, n_w = 0, a, r, iw, w;
    int i, (*work[3])(casadi_int *, casadi_int *, casadi_int *, casadi_int *) = {
        model_derivatives_work, model_outputs_work, model_initial_states_work};
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory) return NULL;
    inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->callbacks = *functions;
    inst->logging_on = loggingOn;
    inst->instance_name = malloc(strlen(instanceName ? instanceName : "") + 1);
    strcpy(inst->instance_name, instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        fail(inst, "%s supports co-simulation only", MODEL_IDENTIFIER_STRING);
        fmi2FreeInstance(inst);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        fail(inst, "GUID %s does not match this binary (%s): the FMU is inconsistent", fmuGUID ? fmuGUID : "(null)",
             INSTANTIATION_TOKEN);
        fmi2FreeInstance(inst);
        return NULL;
    }
    for (i = 0; i < 3; i++) {
        work[i](&a, &r, &iw, &w);
        if (a > n_arg) n_arg = a;
        if (r > n_res) n_res = r;
        if (iw > n_iw) n_iw = iw;
        if (w > n_w) n_w = w;
    }
    inst->arg = calloc(n_arg + 1, sizeof(casadi_real *));
    inst->res = calloc(n_res + 1, sizeof(casadi_real *));
    inst->iw = calloc(n_iw + 1, sizeof(casadi_int));
    inst->w = calloc(n_w + 1, sizeof(casadi_real));
    for (i = 0; i < N_VARIABLES; i++) inst->s.v[i] = VARIABLES[i].start;
    inst->s.phase = PHASE_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    free(inst->arg);
    free(inst->res);
    free(inst->iw);
    free(inst->w);
    free(inst->instance_name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Instance *)c)->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ((Instance *)c)->s.phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    fmi2Status status = check_parameters(inst);
    if (status != fmi2OK) return status;
    call(inst, model_initial_states, P(inst), U(inst), NULL, inst->s.x);
    inst->s.outputs_valid = 0;
    status = update_outputs(inst);
    if (status != fmi2OK) return status;
    inst->s.phase = PHASE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Instance *)c)->s.phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    int i;
    memset(&inst->s, 0, sizeof inst->s);
    for (i = 0; i < N_VARIABLES; i++) inst->s.v[i] = VARIABLES[i].start;
    inst->s.phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t i;
    if (inst->s.phase == PHASE_INITIALIZATION && !inst->s.outputs_valid)
        call(inst, model_initial_states, P(inst), U(inst), NULL, inst->s.x);
    if (inst->s.phase != PHASE_INSTANTIATED && update_outputs(inst) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, "fmi2GetReal", vr[i], TYPE_REAL) != fmi2OK) return fmi2Error;
        value[i] = inst->s.v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, "fmi2GetInteger", vr[i], TYPE_INTEGER) != fmi2OK) return fmi2Error;
        value[i] = (fmi2Integer)inst->s.v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *inst = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, "fmi2GetBoolean", vr[i], TYPE_BOOLEAN) != fmi2OK) return fmi2Error;
        value[i] = inst->s.v[vr[i]] != 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((Instance *)c, "fmi2GetString: the model has no String variables");
}

static fmi2Status set_values(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             const double values[], VariableType type) {
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, function, vr[i], type) != fmi2OK) return fmi2Error;
        if (check_settable(inst, function, vr[i], values[i]) != fmi2OK) return fmi2Error;
        inst->s.v[vr[i]] = values[i];
    }
    inst->s.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_values((Instance *)c, "fmi2SetReal", vr, nvr, value, TYPE_REAL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    double values[64];
    size_t done = 0;
    while (done < nvr) {
        size_t i, n = nvr - done < 64 ? nvr - done : 64;
        for (i = 0; i < n; i++) values[i] = value[done + i];
        if (set_values((Instance *)c, "fmi2SetInteger", vr + done, n, values, TYPE_INTEGER) != fmi2OK) return fmi2Error;
        done += n;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    double values[64];
    size_t done = 0;
    while (done < nvr) {
        size_t i, n = nvr - done < 64 ? nvr - done : 64;
        for (i = 0; i < n; i++) values[i] = value[done + i] ? 1.0 : 0.0;
        if (set_values((Instance *)c, "fmi2SetBoolean", vr + done, n, values, TYPE_BOOLEAN) != fmi2OK) return fmi2Error;
        done += n;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((Instance *)c, "fmi2SetString: the model has no String variables");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!*FMUstate) *FMUstate = malloc(sizeof(State));
    if (!*FMUstate) return fail(inst, "fmi2GetFMUstate: out of memory");
    memcpy(*FMUstate, &inst->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    if (!FMUstate) return fail((Instance *)c, "fmi2SetFMUstate: no state given");
    memcpy(&((Instance *)c)->s, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)c;
    (void)FMUstate;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    if (size < sizeof(State)) return fail((Instance *)c, "fmi2SerializeFMUstate: buffer too small");
    memcpy(serializedState, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    if (size != sizeof(State)) return fail((Instance *)c, "fmi2DeSerializeFMUstate: state of another model");
    if (!*FMUstate) *FMUstate = malloc(sizeof(State));
    if (!*FMUstate) return fail((Instance *)c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(*FMUstate, serializedState, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail((Instance *)c, "fmi2GetDirectionalDerivative is not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((Instance *)c, "fmi2SetRealInputDerivatives: inputs are held constant over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((Instance *)c, "fmi2GetRealOutputDerivatives is not provided");
}

static void rk4_substep(Instance *inst, double h) {
    int i, stage;
    static const double weight[4] = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
    static const double fraction[4] = {0.0, 0.5, 0.5, 1.0};
    derivatives(inst, inst->s.x, inst->k[0]);
    for (stage = 1; stage < 4; stage++) {
        for (i = 0; i < N_STATES; i++) inst->x_stage[i] = inst->s.x[i] + fraction[stage] * h * inst->k[stage - 1][i];
        derivatives(inst, inst->x_stage, inst->k[stage]);
    }
    for (i = 0; i < N_STATES; i++)
        for (stage = 0; stage < 4; stage++) inst->s.x[i] += h * weight[stage] * inst->k[stage][i];
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    Instance *inst = (Instance *)c;
    double max_step = inst->s.v[VR_INTERNAL_STEP_SIZE];
    long n, k;
    int i;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (inst->s.phase != PHASE_STEPPING) return fail(inst, "fmi2DoStep called outside step mode");
    if (communicationStepSize <= 0) return fail(inst, "fmi2DoStep: step size %g must be positive", communicationStepSize);
    if (fabs(currentCommunicationPoint - inst->s.time) > 1e-9 * (1.0 + fabs(inst->s.time)))
        return fail(inst, "fmi2DoStep: communication point %.17g differs from the FMU time %.17g", currentCommunicationPoint,
                    inst->s.time);
    n = N_STATES > 0 ? (long)ceil(communicationStepSize / max_step - 1e-9) : 0; /* static: nothing to integrate */
    if (N_STATES > 0 && n < 1) n = 1;
    for (k = 0; k < n; k++) rk4_substep(inst, communicationStepSize / n);
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(inst->s.x[i])) {
            inst->s.phase = PHASE_ERROR;
            return fail(inst, "state %s is not finite after the step to t = %g s", STATE_NAMES[i],
                        currentCommunicationPoint + communicationStepSize);
        }
    }
    inst->s.time = currentCommunicationPoint + communicationStepSize;
    inst->s.outputs_valid = 0;
    return N_STATES > 0 ? fmi2OK : update_outputs(inst);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail((Instance *)c, "fmi2CancelStep: steps never run asynchronously"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)c;
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Instance *)c)->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c;
    (void)value;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}
