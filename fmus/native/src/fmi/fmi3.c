/* fmi3.c -- the FMI 3.0 co-simulation API of the eecosim native FMUs, on the model-agnostic core (core.c).
 *
 * Co-simulation only, without clocks or intermediate updates. Event Mode is there for importers that use it
 * (eventModeUsed): the model has no discrete states for the importer to update there, so fmi3UpdateDiscreteStates
 * reports nothing to do; fmi3DoStep sets eventHandlingNeeded only with an early return at an event. A model that declares
 * might_return_early (the end-effectors: contact onset, sensor trip; the robot: its motion law's breakpoints)
 * returns early from fmi3DoStep when the instance was created with earlyReturnAllowed: *earlyReturn = true and *lastSuccessfulTime = the event time,
 * which is where the next fmi3DoStep must start. Everything else not provided is in fmi3_unsupported.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "core.h"

#define INST ((ee_instance *)instance)
#define GUARD()                                                                                                \
    if (!instance) return fmi3Error

static void forward(ee_instance *inst, ee_status status, const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)inst->logger;
    if (logger) logger((fmi3InstanceEnvironment)inst->env, (fmi3Status)status, category, message);
}

static fmi3Status unsupported(fmi3Instance instance, const char *name) {
    GUARD();
    return (fmi3Status)ee_fail(INST, "%s: not provided by this FMU (co-simulation without event mode, clocks, "
                                     "derivatives or configuration mode; Float64, Int32 and Boolean variables "
                                     "only)", name);
}

#include "fmi3_unsupported.h"

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    size_t i;
    GUARD();
    if (nCategories > 0 && !categories)
        return (fmi3Status)ee_fail(INST, "fmi3SetDebugLogging: categories is NULL for %lu categories",
                                   (unsigned long)nCategories);
    for (i = 0; i < nCategories; i++) {
        const char *k = categories[i];
        if (!k || (strcmp(k, "logAll") && strcmp(k, "logStatusWarning") && strcmp(k, "logStatusDiscard") &&
                   strcmp(k, "logStatusError") && strcmp(k, "logStatusFatal")))
            return (fmi3Status)ee_fail(INST, "fmi3SetDebugLogging: unknown log category %s (expected logAll, "
                                             "logStatusWarning, logStatusDiscard, logStatusError or "
                                             "logStatusFatal)", k ? k : "(NULL)");
    }
    INST->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    ee_instance *inst;
    (void)resourcePath; (void)visible; (void)intermediateUpdate;
    (void)requiredIntermediateVariables;
    if (!instanceName || !instanceName[0]) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "fmi3InstantiateCoSimulation: expected a non-empty instanceName");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, EE_MODEL.token) != 0) {
        if (logMessage) {
            char msg[512];
            snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation: expected instantiationToken %s but was %s "
                                      "(modelDescription.xml and binary of different builds?)", EE_MODEL.token,
                     instantiationToken ? instantiationToken : "(NULL)");
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", msg);
        }
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "fmi3InstantiateCoSimulation: this FMU provides no intermediate variables "
                                   "(providesIntermediateUpdate = false)");
        return NULL;
    }
    inst = ee_new(&EE_MODEL, 3, instanceName, forward, (void *)logMessage, instanceEnvironment, loggingOn);
    if (!inst) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    inst->early_return_allowed = earlyReturnAllowed;
    inst->event_mode_used = eventModeUsed;
    return (fmi3Instance)inst;
}

void fmi3FreeInstance(fmi3Instance instance) { ee_free(INST); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GUARD();
    (void)toleranceDefined; (void)tolerance;
    if (ee_setup(INST, "fmi3EnterInitializationMode", startTime, stopTimeDefined, stopTime)) return fmi3Error;
    return (fmi3Status)ee_enter_init(INST, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GUARD();
    return (fmi3Status)ee_exit_init(INST, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GUARD();
    return (fmi3Status)ee_terminate(INST, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GUARD();
    ee_reset(INST);
    return fmi3OK;
}

static fmi3Status count(fmi3Instance instance, const char *fn, size_t nvr, size_t nValues) {
    if (nvr != nValues)
        return (fmi3Status)ee_fail(INST, "%s: expected nValues = nValueReferences = %lu (scalar variables only) "
                                         "but was %lu", fn, (unsigned long)nvr,
                                   (unsigned long)nValues);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    GUARD();
    if (count(instance, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)ee_get(INST, "fmi3GetFloat64", EE_FLOAT64, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    GUARD();
    if (count(instance, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)ee_set(INST, "fmi3SetFloat64", EE_FLOAT64, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    GUARD();
    if (count(instance, "fmi3GetInt32", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)ee_get(INST, "fmi3GetInt32", EE_INT32, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    GUARD();
    if (count(instance, "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)ee_set(INST, "fmi3SetInt32", EE_INT32, valueReferences, nValueReferences, values);
}

/* fmi3Boolean is bool, the core stores int: convert through a temporary array */
fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    int *tmp;
    size_t i;
    ee_status st;
    GUARD();
    if (count(instance, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (nValueReferences == 0) return (fmi3Status)ee_get(INST, "fmi3GetBoolean", EE_BOOLEAN, NULL, 0, NULL);
    if (!values) return (fmi3Status)ee_fail(INST, "fmi3GetBoolean: values is NULL");
    tmp = (int *)malloc(nValueReferences * sizeof *tmp);
    if (!tmp) return (fmi3Status)ee_fail(INST, "fmi3GetBoolean: out of memory");
    st = ee_get(INST, "fmi3GetBoolean", EE_BOOLEAN, valueReferences, nValueReferences, tmp);
    if (st < EE_ERROR)
        for (i = 0; i < nValueReferences; i++) values[i] = tmp[i] != 0;
    free(tmp);
    return (fmi3Status)st;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    int *tmp;
    size_t i;
    ee_status st;
    GUARD();
    if (count(instance, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (nValueReferences == 0) return (fmi3Status)ee_set(INST, "fmi3SetBoolean", EE_BOOLEAN, NULL, 0, NULL);
    if (!values) return (fmi3Status)ee_fail(INST, "fmi3SetBoolean: values is NULL");
    tmp = (int *)malloc(nValueReferences * sizeof *tmp);
    if (!tmp) return (fmi3Status)ee_fail(INST, "fmi3SetBoolean: out of memory");
    for (i = 0; i < nValueReferences; i++) tmp[i] = values[i] ? 1 : 0;
    st = ee_set(INST, "fmi3SetBoolean", EE_BOOLEAN, valueReferences, nValueReferences, tmp);
    free(tmp);
    return (fmi3Status)st;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD();
    return (fmi3Status)ee_get_state(INST, "fmi3GetFMUState", (void **)FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    GUARD();
    return (fmi3Status)ee_set_state(INST, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GUARD();
    return (fmi3Status)ee_free_state(INST, "fmi3FreeFMUState", (void **)FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    GUARD();
    if (!FMUState || !size) return (fmi3Status)ee_fail(INST, "fmi3SerializedFMUStateSize: FMUState or size is NULL");
    *size = ee_state_size(INST);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    GUARD();
    return (fmi3Status)ee_serialize(INST, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    GUARD();
    return (fmi3Status)ee_deserialize(INST, "fmi3DeserializeFMUState", serializedState, size, (void **)FMUState);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    double reached;
    ee_status st;
    GUARD();
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)ee_fail(INST, "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn and "
                                         "lastSuccessfulTime must not be NULL");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    st = ee_step(INST, "fmi3DoStep", currentCommunicationPoint, communicationStepSize, INST->early_return_allowed,
                 &reached);
    *lastSuccessfulTime = st >= EE_ERROR ? INST->life.last_successful_time : reached;
    *earlyReturn = st < EE_ERROR && reached < currentCommunicationPoint + communicationStepSize;
    /* the step stopped at a state event (contact onset, sensor trip): an importer that uses Event Mode is asked to
     * enter it there (there is nothing to update, but the discrete outputs changed at that instant) */
    *eventHandlingNeeded = *earlyReturn && INST->event_mode_used;
    return (fmi3Status)st;
}

/* ------------------------------------------------------------------ Event Mode (eventModeUsed = true) */
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD();
    if (!INST->event_mode_used)
        return (fmi3Status)ee_fail(INST, "fmi3EnterEventMode: the instance was created with eventModeUsed = false");
    if (ee_check_state(INST, "fmi3EnterEventMode", EE_STEP)) return fmi3Error;
    INST->life.state = EE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    GUARD();
    if (ee_check_state(INST, "fmi3EnterStepMode", EE_EVENT)) return fmi3Error;
    INST->life.state = EE_STEP;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    GUARD();
    if (ee_check_state(INST, "fmi3UpdateDiscreteStates", EE_EVENT)) return fmi3Error;
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return (fmi3Status)ee_fail(INST, "fmi3UpdateDiscreteStates: an output argument is NULL");
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}
