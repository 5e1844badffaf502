/* fmi2.c -- the FMI 2.0 co-simulation API of the eecosim native FMUs, on the model-agnostic core (core.c).
 *
 * Model exchange is not provided (the FMUs declare CoSimulation only). Capability flags, as in the
 * modelDescription.xml written by fmus/native/build.py: canHandleVariableCommunicationStepSize,
 * canGetAndSetFMUstate, canSerializeFMUstate; no input interpolation, no output derivatives, no asynchronous
 * steps. Every function checks the component pointer first (NULL: fmi2Error, nothing can be logged). */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "core.h"

#define INST ((ee_instance *)c)
#define GUARD(fn)                                                                                              \
    if (!c) return fmi2Error;                                                                                  \
    (void)fn

/* The FMI 2.0 logger takes a printf format. Importers that format it (C hosts) and importers that print it as it
 * is (fmpy and most Python ones) both show the message right if it is the format itself with every '%' doubled
 * (our messages hardly ever contain one). */
static void forward(ee_instance *inst, ee_status status, const char *category, const char *message) {
    fmi2CallbackLogger logger = (fmi2CallbackLogger)inst->logger;
    char buf[2100];
    size_t i, j = 0;
    if (!logger) return;
    for (i = 0; message[i] && j + 2 < sizeof buf; i++) {
        if (message[i] == '%') buf[j++] = '%';
        buf[j++] = message[i];
    }
    buf[j] = '\0';
    logger((fmi2ComponentEnvironment)inst->env, inst->name, (fmi2Status)status, category, buf);
}

/* a message from fmi2Instantiate, before there is an instance: formatted here, '%' doubled as in forward() */
static void log_direct(const fmi2CallbackFunctions *f, const char *name, const char *fmt, ...) {
    char msg[1024], buf[2100];
    size_t i, j = 0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (i = 0; msg[i] && j + 2 < sizeof buf; i++) {
        if (msg[i] == '%') buf[j++] = '%';
        buf[j++] = msg[i];
    }
    buf[j] = '\0';
    f->logger(f->componentEnvironment, name, fmi2Error, "logStatusError", buf);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    size_t i;
    GUARD("fmi2SetDebugLogging");
    if (nCategories > 0 && !categories)
        return (fmi2Status)ee_fail(INST, "fmi2SetDebugLogging: categories is NULL for %lu categories",
                                   (unsigned long)nCategories);
    for (i = 0; i < nCategories; i++) {
        const char *k = categories[i];
        if (!k || (strcmp(k, "logAll") && strcmp(k, "logStatusWarning") && strcmp(k, "logStatusDiscard") &&
                   strcmp(k, "logStatusError") && strcmp(k, "logStatusFatal")))
            return (fmi2Status)ee_fail(INST, "fmi2SetDebugLogging: unknown log category %s (expected logAll, "
                                             "logStatusWarning, logStatusDiscard, logStatusError or "
                                             "logStatusFatal)", k ? k : "(NULL)");
    }
    INST->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    ee_instance *inst;
    const char *name = instanceName ? instanceName : "";
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;   /* the standard requires a logger */
    if (!instanceName || !instanceName[0]) {
        log_direct(functions, name, "fmi2Instantiate: expected a non-empty instanceName");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_direct(functions, name, "fmi2Instantiate: %s provides co-simulation only (fmuType = "
                   "fmi2CoSimulation), not model exchange", EE_MODEL.model_name);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, EE_MODEL.token) != 0) {
        log_direct(functions, name, "fmi2Instantiate: expected GUID %s but was %s (modelDescription.xml and "
                   "binary of different builds?)", EE_MODEL.token, fmuGUID ? fmuGUID : "(NULL)");
        return NULL;
    }
    inst = ee_new(&EE_MODEL, 2, name, forward, (void *)functions->logger, functions->componentEnvironment,
                  loggingOn != fmi2False);
    if (!inst)
        log_direct(functions, name, "fmi2Instantiate: out of memory");
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c) { ee_free(INST); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    GUARD("fmi2SetupExperiment");
    (void)toleranceDefined;
    (void)tolerance;
    return (fmi2Status)ee_setup(INST, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GUARD("fmi2EnterInitializationMode");
    return (fmi2Status)ee_enter_init(INST, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GUARD("fmi2ExitInitializationMode");
    return (fmi2Status)ee_exit_init(INST, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    GUARD("fmi2Terminate");
    return (fmi2Status)ee_terminate(INST, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    GUARD("fmi2Reset");
    ee_reset(INST);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    GUARD("fmi2GetReal");
    return (fmi2Status)ee_get(INST, "fmi2GetReal", EE_FLOAT64, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD("fmi2GetInteger");
    return (fmi2Status)ee_get(INST, "fmi2GetInteger", EE_INT32, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    GUARD("fmi2GetBoolean");
    return (fmi2Status)ee_get(INST, "fmi2GetBoolean", EE_BOOLEAN, vr, nvr, value);   /* fmi2Boolean is int */
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD("fmi2GetString");
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)ee_fail(INST, "fmi2GetString: there is no variable with value reference %u (this FMU has "
                                     "no String variables)", vr ? vr[0] : 0u);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    GUARD("fmi2SetReal");
    return (fmi2Status)ee_set(INST, "fmi2SetReal", EE_FLOAT64, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    GUARD("fmi2SetInteger");
    return (fmi2Status)ee_set(INST, "fmi2SetInteger", EE_INT32, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    GUARD("fmi2SetBoolean");
    return (fmi2Status)ee_set(INST, "fmi2SetBoolean", EE_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    GUARD("fmi2SetString");
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)ee_fail(INST, "fmi2SetString: there is no variable with value reference %u (this FMU has "
                                     "no String variables)", vr ? vr[0] : 0u);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GUARD("fmi2GetFMUstate");
    return (fmi2Status)ee_get_state(INST, "fmi2GetFMUstate", (void **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    GUARD("fmi2SetFMUstate");
    return (fmi2Status)ee_set_state(INST, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GUARD("fmi2FreeFMUstate");
    return (fmi2Status)ee_free_state(INST, "fmi2FreeFMUstate", (void **)FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    GUARD("fmi2SerializedFMUstateSize");
    if (!FMUstate || !size) return (fmi2Status)ee_fail(INST, "fmi2SerializedFMUstateSize: FMUstate or size is NULL");
    *size = ee_state_size(INST);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    GUARD("fmi2SerializeFMUstate");
    return (fmi2Status)ee_serialize(INST, "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    GUARD("fmi2DeSerializeFMUstate");
    return (fmi2Status)ee_deserialize(INST, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size,
                                      (void **)FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    GUARD("fmi2GetDirectionalDerivative");
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)ee_fail(INST, "fmi2GetDirectionalDerivative: not provided "
                                     "(providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GUARD("fmi2SetRealInputDerivatives");
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)ee_fail(INST, "fmi2SetRealInputDerivatives: not provided (canInterpolateInputs = false; "
                                     "set the input a_r instead)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    GUARD("fmi2GetRealOutputDerivatives");
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)ee_fail(INST, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    double reached;
    GUARD("fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)ee_step(INST, "fmi2DoStep", currentCommunicationPoint, communicationStepSize, 0, &reached);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD("fmi2CancelStep");
    return (fmi2Status)ee_fail(INST, "fmi2CancelStep: no step is pending (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    GUARD("fmi2GetStatus");
    (void)s; (void)value;
    ee_log(INST, EE_DISCARD, "fmi2GetStatus: status kind %d is not available (no asynchronous steps)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    GUARD("fmi2GetRealStatus");
    if (!value) return (fmi2Status)ee_fail(INST, "fmi2GetRealStatus: value is NULL");
    if (s != fmi2LastSuccessfulTime) {
        ee_log(INST, EE_DISCARD, "fmi2GetRealStatus: status kind %d is not available (only "
                                 "fmi2LastSuccessfulTime)", (int)s);
        return fmi2Discard;
    }
    if (ee_check_state(INST, "fmi2GetRealStatus", EE_STEP | EE_TERMINATED | EE_ERROR_STATE)) return fmi2Error;
    *value = INST->life.last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    GUARD("fmi2GetIntegerStatus");
    (void)value;
    ee_log(INST, EE_DISCARD, "fmi2GetIntegerStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    GUARD("fmi2GetBooleanStatus");
    if (!value) return (fmi2Status)ee_fail(INST, "fmi2GetBooleanStatus: value is NULL");
    if (s != fmi2Terminated) {
        ee_log(INST, EE_DISCARD, "fmi2GetBooleanStatus: status kind %d is not available (only fmi2Terminated)",
               (int)s);
        return fmi2Discard;
    }
    if (ee_check_state(INST, "fmi2GetBooleanStatus", EE_STEP | EE_TERMINATED | EE_ERROR_STATE)) return fmi2Error;
    *value = fmi2False;   /* the model never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    GUARD("fmi2GetStringStatus");
    (void)value;
    ee_log(INST, EE_DISCARD, "fmi2GetStringStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}
