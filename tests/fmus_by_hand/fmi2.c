/* A minimal FMI 2.0 co-simulation framework around one model file (-DMODEL="model.c"). */
#include "fmi2Functions.h"
#include MODEL

typedef struct { Instance m; fmi2CallbackFunctions cb; fmi2String name; } Fmu2;

static fmi2Status fail(Fmu2 *f, const char *message) {
    if (f->cb.logger) f->cb.logger(f->cb.componentEnvironment, f->name, fmi2Error, "logStatusError", "%s", message);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    Fmu2 *f = calloc(1, sizeof(Fmu2));
    start_instance(&f->m);
    f->cb = *functions;
    f->name = name;
    return f;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmu2 *f = c;
    free_strings(&f->m);
    free(f);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Fmu2 *f = c;
    f->m.time = f->m.start = start;
    f->m.tolerance = tolDefined ? tol : 0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Fmu2 *f = c;
    const char *error = model_step(&f->m, t, h);
    if (error) return fail(f, error);
    f->m.time = t + h;
    return fmi2OK;
}

#define NUMBERS(NAME, TYPE)                                                                     \
fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, TYPE value[]) { \
    Fmu2 *f = c; size_t i;                                                                      \
    model_calculate(&f->m);                                                                     \
    for (i = 0; i < n; i++) {                                                                   \
        if (!valid_number(vr[i])) return fail(f, "unknown value reference");                    \
        value[i] = (TYPE) f->m.v[vr[i]];                                                        \
    }                                                                                           \
    return fmi2OK;                                                                              \
}                                                                                               \
fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const TYPE value[]) { \
    Fmu2 *f = c; size_t i;                                                                      \
    for (i = 0; i < n; i++) {                                                                   \
        if (!valid_number(vr[i])) return fail(f, "unknown value reference");                    \
        f->m.v[vr[i]] = (double) value[i];                                                      \
    }                                                                                           \
    return fmi2OK;                                                                              \
}
NUMBERS(Real, fmi2Real)
NUMBERS(Integer, fmi2Integer)
NUMBERS(Boolean, fmi2Boolean)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    Fmu2 *f = c; size_t i;
    model_calculate(&f->m);
    for (i = 0; i < n; i++) {
        if (!valid_string(vr[i])) return fail(f, "unknown string value reference");
        value[i] = f->m.s[vr[i] - STRING_VR];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    Fmu2 *f = c; size_t i;
    for (i = 0; i < n; i++) {
        if (!valid_string(vr[i])) return fail(f, "unknown string value reference");
        set_string(&f->m, vr[i] - STRING_VR, value[i]);
    }
    return fmi2OK;
}
