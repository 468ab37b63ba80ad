/* FMI 2.0 Co-Simulation binding of the model core (model_core.h): FMI 2 types and calls
 * in, core calls out. Messages go to the FMI 2 logger, category logStatusError. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_core.h"

#define STATUS(result) ((result) == MODEL_OK ? fmi2OK : fmi2Error)

typedef struct {
    Model model; /* first: an Instance is its Model */
    char *instance_name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
} Instance;

/* The message goes out as the format string, with '%' escaped, so that loggers that
 * cannot expand varargs (e.g. a plain Python ctypes callback) still see the whole text. */
static void log_error(Model *m, const char *text) {
    Instance *inst = (Instance *)m;
    char escaped[2048];
    size_t i, j = 0;
    if (!inst->callbacks.logger) return;
    for (i = 0; text[i] && j < sizeof escaped - 2; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->instance_name, fmi2Error, "logStatusError",
                           escaped);
}

static fmi2Status fail(fmi2Component c, const char *function, const char *why) {
    return STATUS(model_fail((Model *)c, "%s %s", function, why));
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *inst;
    if (!functions || !functions->allocateMemory) return NULL;
    inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->callbacks = *functions;
    inst->logging_on = loggingOn;
    inst->instance_name = malloc(strlen(instanceName ? instanceName : "") + 1);
    strcpy(inst->instance_name, instanceName ? instanceName : "");
    inst->model.log_error = log_error;
    if (fmuType != fmi2CoSimulation) {
        model_fail(&inst->model, "%s supports co-simulation only", MODEL_IDENTIFIER_STRING);
    } else if (model_check_token(&inst->model, "GUID", fmuGUID) == MODEL_OK &&
               model_init(&inst->model, log_error) == MODEL_OK) {
        return inst;
    }
    fmi2FreeInstance(inst);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    model_release(&inst->model);
    free(inst->instance_name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ((Model *)c)->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ((Model *)c)->s.phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return STATUS(model_exit_initialization((Model *)c)); }

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Model *)c)->s.phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    model_reset((Model *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return STATUS(model_get((Model *)c, "fmi2GetReal", vr, nvr, TYPE_REAL, value, VALUES_DOUBLE));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return STATUS(model_get((Model *)c, "fmi2GetInteger", vr, nvr, TYPE_INTEGER, value, VALUES_INT));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return STATUS(model_get((Model *)c, "fmi2GetBoolean", vr, nvr, TYPE_BOOLEAN, value, VALUES_INT));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return nvr == 0 ? fmi2OK : fail(c, "fmi2GetString:", "the model has no String variables");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return STATUS(model_set((Model *)c, "fmi2SetReal", vr, nvr, TYPE_REAL, value, VALUES_DOUBLE));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return STATUS(model_set((Model *)c, "fmi2SetInteger", vr, nvr, TYPE_INTEGER, value, VALUES_INT));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return STATUS(model_set((Model *)c, "fmi2SetBoolean", vr, nvr, TYPE_BOOLEAN, value, VALUES_INT));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return nvr == 0 ? fmi2OK : fail(c, "fmi2SetString:", "the model has no String variables");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return STATUS(model_save_state((Model *)c, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return STATUS(model_restore_state((Model *)c, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    model_free_state(FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    *size = model_state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    return STATUS(model_serialize_state((Model *)c, "fmi2SerializeFMUstate", FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    return STATUS(model_deserialize_state((Model *)c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    return fail(c, "fmi2GetDirectionalDerivative", "is not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    return nvr == 0 ? fmi2OK : fail(c, "fmi2SetRealInputDerivatives:", "inputs are held constant over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    return nvr == 0 ? fmi2OK : fail(c, "fmi2GetRealOutputDerivatives", "is not provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    return STATUS(model_do_step((Model *)c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, "fmi2CancelStep:", "steps never run asynchronously"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Model *)c)->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) { return fmi2Discard; }

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) { return fmi2Discard; }
