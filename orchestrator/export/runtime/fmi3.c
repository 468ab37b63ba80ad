/* FMI 3.0 Co-Simulation binding of the model core (model_core.h): Float64, Int32 and
 * Boolean variables, no event mode, no early return, no intermediate update. Every
 * FMI 3.0 function is present; the ones this FMU does not support return fmi3Error and
 * say why through the logger (category logStatusError). */
#include <stdlib.h>

#include "fmi3Functions.h"
#include "model_core.h"

#define STATUS(result) ((result) == MODEL_OK ? fmi3OK : fmi3Error)

typedef struct {
    Model model; /* first: an Instance is its Model */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Instance;

static void log_error(Model *m, const char *text) {
    Instance *inst = (Instance *)m;
    if (inst->log_message) inst->log_message(inst->environment, fmi3Error, "logStatusError", text);
}

static fmi3Status fail(fmi3Instance instance, const char *message) {
    return STATUS(model_fail((Model *)instance, "%s", message));
}

static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *why) {
    return STATUS(model_fail((Model *)instance, "%s is not supported: %s", function, why));
}

/* all variables are scalars: one value per value reference */
static ModelStatus check_count(fmi3Instance instance, const char *function, size_t nvr, size_t nValues) {
    if (nValues == nvr) return MODEL_OK;
    return model_fail((Model *)instance, "%s: %zu values for %zu scalar variables", function, nValues, nvr);
}

static fmi3Status get(fmi3Instance instance, const char *function, const fmi3ValueReference vr[], size_t nvr,
                      VariableType type, void *values, size_t nValues, ValueLayout layout) {
    if (check_count(instance, function, nvr, nValues) != MODEL_OK) return fmi3Error;
    return STATUS(model_get((Model *)instance, function, vr, nvr, type, values, layout));
}

static fmi3Status set(fmi3Instance instance, const char *function, const fmi3ValueReference vr[], size_t nvr,
                      VariableType type, const void *values, size_t nValues, ValueLayout layout) {
    if (check_count(instance, function, nvr, nValues) != MODEL_OK) return fmi3Error;
    return STATUS(model_set((Model *)instance, function, vr, nvr, type, values, layout));
}

/* a function this FMU does not provide: an error that names it and says why */
#define UNSUPPORTED(function, why, parameters) \
    fmi3Status function parameters { return unsupported(instance, #function, why); }

/* ---- common functions -------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return fmi3OK; /* only errors are logged, and always */
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    inst->model.log_error = log_error;
    if (eventModeUsed) {
        model_fail(&inst->model, "%s has no event mode (hasEventMode = false): instantiate with "
                   "eventModeUsed = false", MODEL_IDENTIFIER_STRING);
    } else if (nRequiredIntermediateVariables > 0) {
        model_fail(&inst->model, "%s provides no intermediate updates", MODEL_IDENTIFIER_STRING);
    } else if (model_check_token(&inst->model, "instantiationToken", instantiationToken) == MODEL_OK &&
               model_init(&inst->model, log_error) == MODEL_OK) {
        return inst;
    }
    fmi3FreeInstance(inst);
    return NULL;
}

static fmi3Instance not_co_simulation(fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage) {
    if (logMessage)
        logMessage(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER_STRING " supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    return not_co_simulation(instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    return not_co_simulation(instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (!instance) return;
    model_release((Model *)instance);
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Model *m = (Model *)instance;
    m->s.time = startTime;
    m->s.phase = PHASE_INITIALIZATION;
    return fmi3OK;
}

/* without event mode, a co-simulation FMU goes from here straight to step mode */
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return STATUS(model_exit_initialization((Model *)instance));
}

UNSUPPORTED(fmi3EnterEventMode, "the FMU has no event mode", (fmi3Instance instance))

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ((Model *)instance)->s.phase = PHASE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    model_reset((Model *)instance);
    return fmi3OK;
}

/* ---- getting and setting values ------------------------------------------------------ */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    return get(instance, "fmi3GetFloat64", vr, nvr, TYPE_REAL, values, nValues, VALUES_DOUBLE);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues) {
    return get(instance, "fmi3GetInt32", vr, nvr, TYPE_INTEGER, values, nValues, VALUES_INT);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
    return get(instance, "fmi3GetBoolean", vr, nvr, TYPE_BOOLEAN, values, nValues, VALUES_BOOL);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    return set(instance, "fmi3SetFloat64", vr, nvr, TYPE_REAL, values, nValues, VALUES_DOUBLE);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
    return set(instance, "fmi3SetInt32", vr, nvr, TYPE_INTEGER, values, nValues, VALUES_INT);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    return set(instance, "fmi3SetBoolean", vr, nvr, TYPE_BOOLEAN, values, nValues, VALUES_BOOL);
}

/* the types the model has no variables of: fine for zero variables, an error otherwise */
#define NO_VARIABLES(function, values, label)                                                                   \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, values, size_t nValues) { \
        return nvr == 0 ? fmi3OK : fail(instance, #function ": the model has no " label " variables");           \
    }

NO_VARIABLES(fmi3GetFloat32, fmi3Float32 v[], "Float32")
NO_VARIABLES(fmi3GetInt8, fmi3Int8 v[], "Int8")
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8 v[], "UInt8")
NO_VARIABLES(fmi3GetInt16, fmi3Int16 v[], "Int16")
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16 v[], "UInt16")
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32 v[], "UInt32")
NO_VARIABLES(fmi3GetInt64, fmi3Int64 v[], "Int64")
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64 v[], "UInt64")
NO_VARIABLES(fmi3GetString, fmi3String v[], "String")
NO_VARIABLES(fmi3SetFloat32, const fmi3Float32 v[], "Float32")
NO_VARIABLES(fmi3SetInt8, const fmi3Int8 v[], "Int8")
NO_VARIABLES(fmi3SetUInt8, const fmi3UInt8 v[], "UInt8")
NO_VARIABLES(fmi3SetInt16, const fmi3Int16 v[], "Int16")
NO_VARIABLES(fmi3SetUInt16, const fmi3UInt16 v[], "UInt16")
NO_VARIABLES(fmi3SetUInt32, const fmi3UInt32 v[], "UInt32")
NO_VARIABLES(fmi3SetInt64, const fmi3Int64 v[], "Int64")
NO_VARIABLES(fmi3SetUInt64, const fmi3UInt64 v[], "UInt64")
NO_VARIABLES(fmi3SetString, const fmi3String v[], "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    return nvr == 0 ? fmi3OK : fail(instance, "fmi3GetBinary: the model has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    return nvr == 0 ? fmi3OK : fail(instance, "fmi3SetBinary: the model has no Binary variables");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    return nvr == 0 ? fmi3OK : fail(instance, "fmi3GetClock: the model has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    return nvr == 0 ? fmi3OK : fail(instance, "fmi3SetClock: the model has no clocks");
}

UNSUPPORTED(fmi3GetNumberOfVariableDependencies, "see ModelStructure in modelDescription.xml",
            (fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies))

UNSUPPORTED(fmi3GetVariableDependencies, "see ModelStructure in modelDescription.xml",
            (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
             fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
             fmi3DependencyKind dependencyKinds[], size_t nDependencies))

/* ---- FMU state ----------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return STATUS(model_save_state((Model *)instance, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return STATUS(model_restore_state((Model *)instance, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    model_free_state(FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    *size = model_state_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return STATUS(model_serialize_state((Model *)instance, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return STATUS(model_deserialize_state((Model *)instance, "fmi3DeserializeFMUState", serializedState, size,
                                          FMUState));
}

/* ---- not provided: derivatives, configuration, clocks, discrete states ----------------- */

UNSUPPORTED(fmi3GetDirectionalDerivative, "no partial derivatives are provided",
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity))

UNSUPPORTED(fmi3GetAdjointDerivative, "no partial derivatives are provided",
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity))

UNSUPPORTED(fmi3EnterConfigurationMode, "the model has no structural parameters", (fmi3Instance instance))

UNSUPPORTED(fmi3ExitConfigurationMode, "the model has no structural parameters", (fmi3Instance instance))

UNSUPPORTED(fmi3GetIntervalDecimal, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
             fmi3IntervalQualifier qualifiers[]))

UNSUPPORTED(fmi3GetIntervalFraction, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]))

UNSUPPORTED(fmi3GetShiftDecimal, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]))

UNSUPPORTED(fmi3GetShiftFraction, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[]))

UNSUPPORTED(fmi3SetIntervalDecimal, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 intervals[]))

UNSUPPORTED(fmi3SetIntervalFraction, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]))

UNSUPPORTED(fmi3SetShiftDecimal, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]))

UNSUPPORTED(fmi3SetShiftFraction, "the model has no clocks",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]))

UNSUPPORTED(fmi3EvaluateDiscreteStates, "the model has no discrete states", (fmi3Instance instance))

UNSUPPORTED(fmi3UpdateDiscreteStates, "the FMU has no event mode",
            (fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
             fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
             fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime))

/* ---- model exchange and scheduled execution: not this FMU ------------------------------- */

#define MODEL_EXCHANGE_ONLY "a co-simulation FMU has no model-exchange functions"

UNSUPPORTED(fmi3EnterContinuousTimeMode, MODEL_EXCHANGE_ONLY, (fmi3Instance instance))

UNSUPPORTED(fmi3CompletedIntegratorStep, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
             fmi3Boolean *terminateSimulation))

UNSUPPORTED(fmi3SetTime, MODEL_EXCHANGE_ONLY, (fmi3Instance instance, fmi3Float64 time))

UNSUPPORTED(fmi3SetContinuousStates, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates))

UNSUPPORTED(fmi3GetContinuousStateDerivatives, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates))

UNSUPPORTED(fmi3GetEventIndicators, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators))

UNSUPPORTED(fmi3GetContinuousStates, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates))

UNSUPPORTED(fmi3GetNominalsOfContinuousStates, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates))

UNSUPPORTED(fmi3GetNumberOfEventIndicators, MODEL_EXCHANGE_ONLY, (fmi3Instance instance, size_t *nEventIndicators))

UNSUPPORTED(fmi3GetNumberOfContinuousStates, MODEL_EXCHANGE_ONLY,
            (fmi3Instance instance, size_t *nContinuousStates))

UNSUPPORTED(fmi3ActivateModelPartition, "a co-simulation FMU has no model partitions",
            (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime))

/* ---- co-simulation ------------------------------------------------------------------- */

UNSUPPORTED(fmi3EnterStepMode, "without event mode the FMU is in step mode after initialization",
            (fmi3Instance instance))

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    return nvr == 0 ? fmi3OK : unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Model *m = (Model *)instance;
    ModelStatus status = model_do_step(m, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = m->s.time;
    return STATUS(status);
}
