/* DeltaPlantNative3: FMI 3.0 Co-Simulation around delta_plant_instance.
 *
 * The same variables as the FMI 2.0 build, all scalars (no FMI 3 arrays), plus
 * the independent variable `time`. Every function of fmi3Functions.h is
 * exported (importers such as fmpy resolve them all); those of other
 * interfaces or of unused features return fmi3Error with a log message.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "delta_plant_instance.h"

typedef struct {
    dp_instance *dp;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Plant;

#define DP(i) (((Plant *)(i))->dp)

/* FMI 3.0: the message is plain text (not a printf format), so it is passed as it is. */
static void logger(void *context, dp_status status, const char *category, const char *message) {
    Plant *p = context;
    if (p->log_message) p->log_message(p->environment, (fmi3Status)status, category, message);
}

static fmi3Status unsupported(fmi3Instance instance, const char *function) {
    dp_log(DP(instance), DP_ERROR, "%s '%s': %s is not supported by this Co-Simulation FMU",
           DP(instance)->model_name, DP(instance)->instance_name, function);
    return fmi3Error;
}

/* ---- Inquire version numbers, logging ---- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    DP(instance)->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

/* ---- Creation and destruction ---- */

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   DP_MODEL_NAME " is a Co-Simulation FMU: it has no Model Exchange interface");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)eventModeUsed; /* hasEventMode = false: there are no events to handle */
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, DP_TOKEN) != 0) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       DP_MODEL_NAME ": wrong instantiationToken; this binary has " DP_TOKEN);
        return NULL;
    }
    Plant *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->environment = instanceEnvironment;
    p->log_message = logMessage;
    p->dp = dp_new(DP_MODEL_NAME, instanceName, loggingOn ? 1 : 0, logger, p);
    if (!p->dp) {
        free(p);
        return NULL;
    }
    return p;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   DP_MODEL_NAME " is a Co-Simulation FMU: it has no Scheduled Execution interface");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (!instance) return;
    dp_free(DP(instance));
    free(instance);
}

/* ---- Initialization, termination, reset ---- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return (fmi3Status)dp_enter_initialization(DP(instance), startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return (fmi3Status)dp_exit_initialization(DP(instance)); /* then Step Mode: hasEventMode = false */
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterEventMode"); }

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)dp_terminate(DP(instance)); }

fmi3Status fmi3Reset(fmi3Instance instance) {
    dp_reset(DP(instance));
    return fmi3OK;
}

/* ---- Getting and setting variables ---- */

static fmi3Status check_counts(fmi3Instance instance, size_t nvr, size_t nValues, const char *function) {
    if (nvr == nValues) return fmi3OK;
    dp_log(DP(instance), DP_ERROR, "%s '%s': %s with %zu value references and %zu values; all variables are scalars",
           DP(instance)->model_name, DP(instance)->instance_name, function, nvr, nValues);
    return fmi3Error;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3GetFloat64") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        const dp_status st = dp_get_real(DP(instance), valueReferences[i], &values[i]);
        if (st != DP_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3SetFloat64") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        const dp_status st = dp_set_real(DP(instance), valueReferences[i], values[i]);
        if (st != DP_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3GetInt32") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        int v = 0;
        const dp_status st = dp_get_integer(DP(instance), valueReferences[i], &v);
        if (st != DP_OK) return (fmi3Status)st;
        values[i] = v;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3SetInt32") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        const dp_status st = dp_set_integer(DP(instance), valueReferences[i], values[i]);
        if (st != DP_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3String values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3GetString") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        const dp_status st = dp_get_string(DP(instance), valueReferences[i], &values[i]);
        if (st != DP_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3String values[], size_t nValues) {
    if (check_counts(instance, nValueReferences, nValues, "fmi3SetString") != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) {
        const dp_status st = dp_set_string(DP(instance), valueReferences[i], values[i]);
        if (st != DP_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

/* The types this FMU has no variables of: only the empty request succeeds. */
#define NO_VARIABLES_GET(name, type, label)                                                                     \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    type values[], size_t nValues) {                                                            \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), label, valueReferences[0])      \
                                : fmi3OK;                                                                       \
    }
#define NO_VARIABLES_SET(name, type, label)                                                                     \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    const type values[], size_t nValues) {                                                      \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), label, valueReferences[0])      \
                                : fmi3OK;                                                                       \
    }

NO_VARIABLES_GET(fmi3GetFloat32, fmi3Float32, "Float32")
NO_VARIABLES_GET(fmi3GetInt8, fmi3Int8, "Int8")
NO_VARIABLES_GET(fmi3GetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES_GET(fmi3GetInt16, fmi3Int16, "Int16")
NO_VARIABLES_GET(fmi3GetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES_GET(fmi3GetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES_GET(fmi3GetInt64, fmi3Int64, "Int64")
NO_VARIABLES_GET(fmi3GetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES_GET(fmi3GetBoolean, fmi3Boolean, "Boolean")
NO_VARIABLES_SET(fmi3SetFloat32, fmi3Float32, "Float32")
NO_VARIABLES_SET(fmi3SetInt8, fmi3Int8, "Int8")
NO_VARIABLES_SET(fmi3SetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES_SET(fmi3SetInt16, fmi3Int16, "Int16")
NO_VARIABLES_SET(fmi3SetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES_SET(fmi3SetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES_SET(fmi3SetInt64, fmi3Int64, "Int64")
NO_VARIABLES_SET(fmi3SetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES_SET(fmi3SetBoolean, fmi3Boolean, "Boolean")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), "Binary", valueReferences[0]) : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), "Binary", valueReferences[0]) : fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)values;
    return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), "Clock", valueReferences[0]) : fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)values;
    return nValueReferences ? (fmi3Status)dp_no_such_variable(DP(instance), "Clock", valueReferences[0]) : fmi3OK;
}

/* ---- Variable dependencies (providesPerElementDependencies = false) ---- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}

/* ---- FMU state: the whole instance state (time, states, inputs, parameters, phase) ---- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)dp_state_get(DP(instance), FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return (fmi3Status)dp_state_restore(DP(instance), FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)instance;
    dp_state_free(FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)instance;
    (void)FMUState;
    *size = dp_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return (fmi3Status)dp_serialize(DP(instance), FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return (fmi3Status)dp_state_deserialize(DP(instance), serializedState, size, FMUState);
}

/* ---- Partial derivatives (not provided) ---- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

/* ---- Configuration mode and clocks (none) ---- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates (hasEventMode = false)");
}

/* ---- Model Exchange functions (not this interface) ---- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates");
}

/* ---- Co-Simulation ---- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode (hasEventMode = false: the FMU is in Step Mode after "
                                 "initialization)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    const dp_status st = dp_do_step(DP(instance), currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = DP(instance)->s.time; /* a failed step leaves the state at its start */
    return (fmi3Status)st;
}

/* ---- Scheduled Execution (not this interface) ---- */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition");
}
