/* A minimal FMI 3.0 co-simulation framework around one model file (-DMODEL="model.c"). */
#include "fmi3Functions.h"
#include MODEL

typedef struct { Instance m; fmi3LogMessageCallback log; fmi3InstanceEnvironment env; } Fmu3;

static fmi3Status fail(Fmu3 *f, const char *message) {
    if (f->log) f->log(f->env, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
        fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean earlyReturn,
        const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
        fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    Fmu3 *f = calloc(1, sizeof(Fmu3));
    start_instance(&f->m);
    f->log = log;
    f->env = env;
    return f;
}

void fmi3FreeInstance(fmi3Instance c) {
    Fmu3 *f = c;
    free_strings(&f->m);
    free(f);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined, fmi3Float64 stop) {
    Fmu3 *f = c;
    f->m.time = f->m.start = start;
    f->m.tolerance = tolDefined ? tol : 0;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return fmi3Error; }

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventNeeded, fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Fmu3 *f = c;
    const char *error = model_step(&f->m, t, h);
    *eventNeeded = fmi3False; *terminate = fmi3False; *early = fmi3False; *last = t;
    if (error) return fail(f, error);
    f->m.time = *last = t + h;
    return fmi3OK;
}

#define NUMBERS(NAME, TYPE)                                                                     \
fmi3Status fmi3Get##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, TYPE value[], size_t nv) { \
    Fmu3 *f = c; size_t i;                                                                      \
    model_calculate(&f->m);                                                                     \
    for (i = 0; i < n; i++) {                                                                   \
        if (!valid_number(vr[i])) return fail(f, "unknown value reference");                    \
        value[i] = (TYPE) f->m.v[vr[i]];                                                        \
    }                                                                                           \
    return fmi3OK;                                                                              \
}                                                                                               \
fmi3Status fmi3Set##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const TYPE value[], size_t nv) { \
    Fmu3 *f = c; size_t i;                                                                      \
    for (i = 0; i < n; i++) {                                                                   \
        if (!valid_number(vr[i])) return fail(f, "unknown value reference");                    \
        f->m.v[vr[i]] = (double) value[i];                                                      \
    }                                                                                           \
    return fmi3OK;                                                                              \
}
NUMBERS(Float32, fmi3Float32)
NUMBERS(Float64, fmi3Float64)
NUMBERS(Int8, fmi3Int8)
NUMBERS(UInt8, fmi3UInt8)
NUMBERS(Int16, fmi3Int16)
NUMBERS(UInt16, fmi3UInt16)
NUMBERS(Int32, fmi3Int32)
NUMBERS(UInt32, fmi3UInt32)
NUMBERS(Int64, fmi3Int64)
NUMBERS(UInt64, fmi3UInt64)
NUMBERS(Boolean, fmi3Boolean)

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String value[], size_t nv) {
    Fmu3 *f = c; size_t i;
    model_calculate(&f->m);
    for (i = 0; i < n; i++) {
        if (!valid_string(vr[i])) return fail(f, "unknown string value reference");
        value[i] = f->m.s[vr[i] - STRING_VR];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String value[], size_t nv) {
    Fmu3 *f = c; size_t i;
    for (i = 0; i < n; i++) {
        if (!valid_string(vr[i])) return fail(f, "unknown string value reference");
        set_string(&f->m, vr[i] - STRING_VR, value[i]);
    }
    return fmi3OK;
}
