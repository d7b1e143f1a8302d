/* DeltaPlantNative: FMI 2.0 Model Exchange and Co-Simulation around delta_plant_instance.
 *
 * Model Exchange: continuous states theta[1..3] (rad), omega[1..3] (rad/s), no
 * event indicators, no time events; outputs x, y, z (m) are FK of the states.
 * Co-Simulation: RK4 with tau held over the communication step (substeps RK4
 * steps per step), as components.plant.ScalarModel.rk4_step.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "delta_plant_instance.h"

typedef struct {
    dp_instance *dp;
    fmi2CallbackFunctions cb;
    fmi2Type type;
} Plant;

#define PLANT(c) ((Plant *)(c))
#define DP(c) (PLANT(c)->dp)

/* Every text for the environment's logger goes through here. Its message is a printf format, so the
 * text is passed with each '%' doubled and no arguments: some hosts (fmpy's Python logger) cannot read
 * variadic arguments. */
static void log_text(const fmi2CallbackFunctions *cb, fmi2String instance_name, fmi2Status status,
                     fmi2String category, const char *text) {
    if (!cb->logger) return;
    char escaped[2048];
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    cb->logger(cb->componentEnvironment, instance_name, status, category, escaped);
}

static void logger(void *context, dp_status status, const char *category, const char *message) {
    Plant *p = context;
    log_text(&p->cb, p->dp->instance_name, (fmi2Status)status, category, message);
}

static int is_me(fmi2Component c) { return PLANT(c)->type == fmi2ModelExchange; }

static fmi2Status wrong_interface(fmi2Component c, const char *function) {
    dp_log(DP(c), DP_ERROR, "%s '%s': %s is not a function of %s", DP(c)->model_name, DP(c)->instance_name,
           function, is_me(c) ? "Model Exchange" : "Co-Simulation");
    return fmi2Error;
}

/* Model Exchange sub-modes of the running phase (FMI 2.0 section 3.2.3). */
enum { EVENT_MODE = 1, CONTINUOUS_TIME_MODE = 2 };

static fmi2Status me_require(fmi2Component c, int modes, const char *function) {
    if (!is_me(c)) return wrong_interface(c, function);
    if (dp_require(DP(c), DP_IN(DP_RUNNING), function) != DP_OK) return fmi2Error;
    const int mode = DP(c)->s.continuous_time_mode ? CONTINUOUS_TIME_MODE : EVENT_MODE;
    if (modes & mode) return fmi2OK;
    dp_log(DP(c), DP_ERROR, "%s '%s': %s must not be called in %s Mode", DP(c)->model_name, DP(c)->instance_name,
           function, mode == CONTINUOUS_TIME_MODE ? "Continuous-Time" : "Event");
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    dp_log(DP(c), DP_ERROR, "%s '%s': %s is not supported (see the capability flags in modelDescription.xml)",
           DP(c)->model_name, DP(c)->instance_name, function);
    return fmi2Error;
}

/* ---- Inquire version numbers, logging ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    DP(c)->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

/* ---- Creation and destruction ---- */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    const char *name = instanceName ? instanceName : "";
    if (!functions || (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, DP_TOKEN) != 0) {
        char text[512];
        snprintf(text, sizeof text, "%s '%s': wrong GUID %s; this binary has %s", DP_MODEL_NAME, name,
                 fmuGUID ? fmuGUID : "(null)", DP_TOKEN);
        log_text(functions, name, fmi2Error, "logStatusError", text);
        return NULL;
    }
    Plant *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->cb = *functions;
    p->type = fmuType;
    p->dp = dp_new(DP_MODEL_NAME, name, loggingOn ? 1 : 0, logger, p);
    if (!p->dp) {
        free(p);
        return NULL;
    }
    return p;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    dp_free(DP(c));
    free(c);
}

/* ---- Initialization, termination, reset ---- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (dp_require(DP(c), DP_IN(DP_INSTANTIATED), "fmi2SetupExperiment") != DP_OK) return fmi2Error;
    DP(c)->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)dp_enter_initialization(DP(c), DP(c)->s.time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return (fmi2Status)dp_exit_initialization(DP(c)); }

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)dp_terminate(DP(c)); }

fmi2Status fmi2Reset(fmi2Component c) {
    dp_reset(DP(c));
    return fmi2OK;
}

/* ---- Getting and setting variables ---- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_get_real(DP(c), vr[i], &value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_get_integer(DP(c), vr[i], &value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return nvr ? (fmi2Status)dp_no_such_variable(DP(c), "Boolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_get_string(DP(c), vr[i], &value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_set_real(DP(c), vr[i], value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_set_integer(DP(c), vr[i], value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return nvr ? (fmi2Status)dp_no_such_variable(DP(c), "Boolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const dp_status st = dp_set_string(DP(c), vr[i], value[i]);
        if (st != DP_OK) return (fmi2Status)st;
    }
    return fmi2OK;
}

/* ---- FMU state: the whole instance state (time, states, inputs, parameters, phase) ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)dp_state_get(DP(c), FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return (fmi2Status)dp_state_restore(DP(c), FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    dp_state_free(FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)c;
    (void)FMUstate;
    *size = dp_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    return (fmi2Status)dp_serialize(DP(c), FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return (fmi2Status)dp_state_deserialize(DP(c), (const unsigned char *)serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- Model Exchange ---- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    if (me_require(c, EVENT_MODE | CONTINUOUS_TIME_MODE, "fmi2EnterEventMode") != fmi2OK) return fmi2Error;
    DP(c)->s.continuous_time_mode = 0;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    if (me_require(c, EVENT_MODE, "fmi2NewDiscreteStates") != fmi2OK) return fmi2Error;
    /* no discrete states, no events: the iteration has converged at once */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    if (me_require(c, EVENT_MODE, "fmi2EnterContinuousTimeMode") != fmi2OK) return fmi2Error;
    DP(c)->s.continuous_time_mode = 1;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (me_require(c, CONTINUOUS_TIME_MODE, "fmi2CompletedIntegratorStep") != fmi2OK) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    if (me_require(c, EVENT_MODE | CONTINUOUS_TIME_MODE, "fmi2SetTime") != fmi2OK) return fmi2Error;
    return (fmi2Status)dp_set_time(DP(c), time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (me_require(c, CONTINUOUS_TIME_MODE, "fmi2SetContinuousStates") != fmi2OK) return fmi2Error;
    return (fmi2Status)dp_set_states(DP(c), x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    if (!is_me(c)) return wrong_interface(c, "fmi2GetDerivatives");
    return (fmi2Status)dp_get_derivatives(DP(c), derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    if (!is_me(c)) return wrong_interface(c, "fmi2GetEventIndicators");
    if (ni != 0) {
        dp_log(DP(c), DP_ERROR, "%s '%s': fmi2GetEventIndicators with %zu indicators; the model has none",
               DP(c)->model_name, DP(c)->instance_name, ni);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (!is_me(c)) return wrong_interface(c, "fmi2GetContinuousStates");
    return (fmi2Status)dp_get_states(DP(c), x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    if (!is_me(c)) return wrong_interface(c, "fmi2GetNominalsOfContinuousStates");
    return (fmi2Status)dp_get_nominals(DP(c), x_nominal, nx);
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (is_me(c)) return wrong_interface(c, "fmi2DoStep");
    return (fmi2Status)dp_do_step(DP(c), currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus of this kind");
    *value = DP(c)->s.time; /* a failed step leaves the state at its start */
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated) return unsupported(c, "fmi2GetBooleanStatus of this kind");
    *value = fmi2False; /* the slave never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
