/* A bouncing ball: a minimal FMI 2.0 Model Exchange FMU with the three kinds of event.
 *
 * States x = [h, v]: height above the ground (m) and vertical velocity (m/s, up positive),
 *   der(h) = v,  der(v) = -g + push,
 * where g (m/s^2) is a discrete state and push (m/s^2) an input.
 *
 * - State event: the event indicator z = h crosses 0 downwards; at the event
 *   v := -e * v, h := 0 and `bounces` counts the impact. If the rebound speed is
 *   below v_rest (m/s) the ball comes to rest instead (h = v = 0, derivatives 0,
 *   z = 1 from then on): no Zeno cascade of ever shorter bounces.
 * - Time event: at t = t_switch (s) g switches from g1 to g2 (announced through
 *   nextEventTime in fmi2NewDiscreteStates until it has happened).
 * - Step event: fmi2CompletedIntegratorStep asks for event mode when v went from
 *   > 0 to <= 0 since the previous call (an apex has been passed); at that event
 *   `apexes` counts it.
 *
 * Test hooks (parameters): max_bounces > 0 makes fmi2NewDiscreteStates ask to terminate
 * once that many impacts have happened; nan_time >= 0 makes der(v) NaN from that time
 * on; error_time >= 0 makes fmi2GetDerivatives return fmi2Error from that time on.
 *
 * The GUID is given at compile time (-DBB_GUID="{...}"), from the same string as
 * modelDescription.xml (tests/fmus/bouncing_ball.py). The value references are
 * the VR_* below, which that file repeats.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef BB_GUID
#error "compile with -DBB_GUID=\"{...}\""
#endif

/* Real value references */
enum { VR_H = 0, VR_DER_H = 1, VR_V = 2, VR_DER_V = 3, VR_PUSH = 4, VR_H0 = 5, VR_V0 = 6, VR_E = 7, VR_G1 = 8,
       VR_G2 = 9, VR_T_SWITCH = 10, VR_V_REST = 11, VR_NAN_TIME = 12, VR_ERROR_TIME = 13, VR_G = 14, N_REAL = 15 };
/* Integer value references */
enum { VR_BOUNCES = 0, VR_APEXES = 1, VR_MAX_BOUNCES = 2, N_INTEGER = 3 };

typedef enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS, TERMINATED, ERROR } Mode;

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    fmi2Boolean logging;
    Mode mode;
    double time;                  /* s */
    double h, v;                  /* continuous states: m, m/s */
    double push;                  /* input, m/s^2 */
    double h0, v0, e, g1, g2, t_switch, v_rest, nan_time, error_time;   /* parameters */
    double g;                     /* discrete state: current gravity, m/s^2 */
    int switched, resting, apex_pending;
    double v_last;                /* v at the previous fmi2CompletedIntegratorStep or event, m/s */
    int bounces, apexes, max_bounces;
} Ball;

/* The message is formatted here and handed over with every '%' doubled and no arguments: a valid
 * printf format for importers that format it, and the plain text for those that do not. */
static void emit(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status, const char *category,
                 const char *text) {
    char escaped[1024];
    size_t j = 0;
    if (!cb->logger) return;
    for (size_t i = 0; text[i] && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    cb->logger(cb->componentEnvironment, name, status, category, escaped);
}

static void logf_(Ball *b, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[512];
    va_list ap;
    if (status == fmi2OK && !b->logging) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    emit(&b->cb, b->name, status, category, text);
}

/* fmi2Error with a message; the instance is then in the error state (FMI 2.0, 2.1.3). */
static fmi2Status fail(Ball *b, const char *fmt, ...) {
    char text[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    b->mode = ERROR;
    logf_(b, fmi2Error, "logStatusError", "%s", text);
    return fmi2Error;
}

static int allowed(Ball *b, const char *fn, int modes) {
    if (modes & (1 << b->mode)) return 1;
    fail(b, "%s is not allowed in this state (mode %d)", fn, (int)b->mode);
    return 0;
}
#define M(x) (1 << (x))
#define ANY_LIVE (M(INSTANTIATED) | M(INITIALIZATION) | M(EVENT) | M(CONTINUOUS) | M(TERMINATED))

static double accel(const Ball *b) { return b->resting ? 0.0 : -b->g + b->push; }

/* ---- common functions ---- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    const char *name = instanceName ? instanceName : "";
    if (fmuType != fmi2ModelExchange) {
        emit(functions, name, fmi2Error, "logStatusError", "BouncingBall has only the Model Exchange interface");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, BB_GUID) != 0) {
        char text[256];
        snprintf(text, sizeof text, "wrong GUID %s, expected %s", fmuGUID ? fmuGUID : "(null)", BB_GUID);
        emit(functions, name, fmi2Error, "logStatusError", text);
        return NULL;
    }
    Ball *b = functions->allocateMemory(1, sizeof(Ball));
    if (!b) return NULL;
    b->cb = *functions;
    snprintf(b->name, sizeof b->name, "%s", name);
    b->logging = loggingOn;
    b->mode = INSTANTIATED;
    b->h0 = 1.0; b->v0 = 0.0; b->e = 0.7; b->g1 = 9.81; b->g2 = 3.0; b->t_switch = 0.3; b->v_rest = 0.1;
    b->nan_time = -1.0; b->error_time = -1.0;
    b->h = b->h0; b->v = b->v0; b->g = b->g1;
    return b;
}

void fmi2FreeInstance(fmi2Component c) {
    Ball *b = c;
    if (b) b->cb.freeMemory(b);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Ball *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Ball *b = c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!allowed(b, "fmi2SetupExperiment", M(INSTANTIATED))) return fmi2Error;
    b->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Ball *b = c;
    if (!allowed(b, "fmi2EnterInitializationMode", M(INSTANTIATED))) return fmi2Error;
    b->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Ball *b = c;
    if (!allowed(b, "fmi2ExitInitializationMode", M(INITIALIZATION))) return fmi2Error;
    if (!(b->h0 >= 0)) return fail(b, "h0 = %g m must be >= 0", b->h0);
    if (!isfinite(b->v0)) return fail(b, "v0 = %g m/s must be finite", b->v0);
    if (!(b->e >= 0 && b->e <= 1)) return fail(b, "e = %g must be in [0, 1]", b->e);
    if (!(b->g1 > 0 && isfinite(b->g1))) return fail(b, "g1 = %g m/s^2 must be > 0", b->g1);
    if (!(b->g2 > 0 && isfinite(b->g2))) return fail(b, "g2 = %g m/s^2 must be > 0", b->g2);
    if (!(b->v_rest > 0)) return fail(b, "v_rest = %g m/s must be > 0", b->v_rest);
    if (isnan(b->t_switch)) return fail(b, "t_switch must be a number");
    b->h = b->h0;
    b->v = b->v0;
    b->g = b->g1;
    b->switched = b->resting = b->apex_pending = 0;
    b->v_last = b->v;
    b->bounces = b->apexes = 0;
    b->mode = EVENT;   /* FMI 2.0 ME: the initial event iteration follows */
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Ball *b = c;
    if (!allowed(b, "fmi2Terminate", M(EVENT) | M(CONTINUOUS))) return fmi2Error;
    b->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) { return fail(c, "fmi2Reset is not supported"); }

/* ---- variables ---- */
static double *parameter(Ball *b, fmi2ValueReference vr) {
    switch (vr) {
    case VR_H0: return &b->h0;
    case VR_V0: return &b->v0;
    case VR_E: return &b->e;
    case VR_G1: return &b->g1;
    case VR_G2: return &b->g2;
    case VR_T_SWITCH: return &b->t_switch;
    case VR_V_REST: return &b->v_rest;
    case VR_NAN_TIME: return &b->nan_time;
    case VR_ERROR_TIME: return &b->error_time;
    default: return NULL;
    }
}

static double der_v(const Ball *b) {
    if (b->nan_time >= 0 && b->time >= b->nan_time) return NAN;
    return accel(b);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetReal", ANY_LIVE | M(ERROR))) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        double *p = parameter(b, vr[i]);
        switch (vr[i]) {
        case VR_H: value[i] = b->h; break;
        case VR_DER_H: value[i] = b->resting ? 0.0 : b->v; break;
        case VR_V: value[i] = b->v; break;
        case VR_DER_V: value[i] = der_v(b); break;
        case VR_PUSH: value[i] = b->push; break;
        case VR_G: value[i] = b->g; break;
        default:
            if (!p) return fail(b, "fmi2GetReal: no Real variable with value reference %u", vr[i]);
            value[i] = *p;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Ball *b = c;
    if (!allowed(b, "fmi2SetReal", M(INSTANTIATED) | M(INITIALIZATION) | M(EVENT) | M(CONTINUOUS))) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        double *p = parameter(b, vr[i]);
        if (vr[i] == VR_PUSH) {
            b->push = value[i];
        } else if (p) {
            if (b->mode != INSTANTIATED && b->mode != INITIALIZATION)
                return fail(b, "fmi2SetReal: parameter (value reference %u) is fixed after initialization", vr[i]);
            *p = value[i];
            if (vr[i] == VR_H0) b->h = value[i];      /* the outputs h, v follow h0, v0 until initialised */
            if (vr[i] == VR_V0) b->v = value[i];
        } else {
            return fail(b, "fmi2SetReal: value reference %u is not an input or parameter", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetInteger", ANY_LIVE | M(ERROR))) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_BOUNCES: value[i] = b->bounces; break;
        case VR_APEXES: value[i] = b->apexes; break;
        case VR_MAX_BOUNCES: value[i] = b->max_bounces; break;
        default: return fail(b, "fmi2GetInteger: no Integer variable with value reference %u", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Ball *b = c;
    if (!allowed(b, "fmi2SetInteger", M(INSTANTIATED) | M(INITIALIZATION))) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_MAX_BOUNCES)
            return fail(b, "fmi2SetInteger: value reference %u is not a parameter", vr[i]);
        b->max_bounces = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return nvr ? fail(c, "fmi2GetBoolean: no Boolean variable (value reference %u)", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return nvr ? fail(c, "fmi2SetBoolean: no Boolean variable (value reference %u)", vr[0]) : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    return nvr ? fail(c, "fmi2GetString: no String variable (value reference %u)", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    return nvr ? fail(c, "fmi2SetString: no String variable (value reference %u)", vr[0]) : fmi2OK;
}

/* ---- not supported: canGetAndSetFMUstate, providesDirectionalDerivative are false ---- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail(c, "fmi2GetFMUstate is not supported"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return fail(c, "fmi2SetFMUstate is not supported"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail(c, "fmi2FreeFMUstate is not supported"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n; return fail(c, "fmi2SerializedFMUstateSize is not supported");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t n) {
    (void)s; (void)out; (void)n; return fail(c, "fmi2SerializeFMUstate is not supported");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t n, fmi2FMUstate *s) {
    (void)in; (void)n; (void)s; return fail(c, "fmi2DeSerializeFMUstate is not supported");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fail(c, "fmi2GetDirectionalDerivative is not supported");
}

/* ---- Model Exchange ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Ball *b = c;
    if (!allowed(b, "fmi2EnterEventMode", M(CONTINUOUS))) return fmi2Error;
    b->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Ball *b = c;
    if (!allowed(b, "fmi2NewDiscreteStates", M(EVENT))) return fmi2Error;
    memset(info, 0, sizeof *info);
    /* time event: FMI 2.0 has the importer set the time to nextEventTime itself, so no tolerance here */
    if (!b->switched && b->time >= b->t_switch) {
        b->switched = 1;
        b->g = b->g2;
        logf_(b, fmi2OK, "logEvents", "t = %.17g s: time event, g = %g m/s^2", b->time, b->g);
    }
    /* state event: the ball reached the ground moving down */
    if (!b->resting && b->h <= 0 && b->v < 0) {
        double rebound = -b->e * b->v;
        b->bounces++;
        info->valuesOfContinuousStatesChanged = fmi2True;
        if (rebound < b->v_rest) {
            b->resting = 1;
            b->h = 0.0;
            b->v = 0.0;
            logf_(b, fmi2OK, "logEvents", "t = %.17g s: impact %d, at rest", b->time, b->bounces);
        } else {
            b->h = 0.0;
            b->v = rebound;
            logf_(b, fmi2OK, "logEvents", "t = %.17g s: impact %d, v = %g m/s", b->time, b->bounces, b->v);
        }
    } else if (!b->resting && b->h <= 0 && b->v == 0) {   /* dropped from h0 = 0: it stays there */
        b->resting = 1;
        b->h = 0.0;
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    /* step event */
    if (b->apex_pending) {
        b->apex_pending = 0;
        b->apexes++;
        logf_(b, fmi2OK, "logEvents", "t = %.17g s: apex %d passed", b->time, b->apexes);
    }
    b->v_last = b->v;
    info->newDiscreteStatesNeeded = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = b->switched ? fmi2False : fmi2True;
    info->nextEventTime = b->switched ? 0.0 : b->t_switch;
    if (b->max_bounces > 0 && b->bounces >= b->max_bounces) {
        info->terminateSimulation = fmi2True;
        logf_(b, fmi2OK, "logEvents", "t = %.17g s: %d bounces, the simulation should end", b->time, b->bounces);
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Ball *b = c;
    if (!allowed(b, "fmi2EnterContinuousTimeMode", M(EVENT))) return fmi2Error;
    b->mode = CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    Ball *b = c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(b, "fmi2CompletedIntegratorStep", M(CONTINUOUS))) return fmi2Error;
    *terminateSimulation = fmi2False;
    *enterEventMode = fmi2False;
    if (!b->resting && b->v_last > 0 && b->v <= 0) {
        b->apex_pending = 1;
        *enterEventMode = fmi2True;
    }
    b->v_last = b->v;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Ball *b = c;
    if (!allowed(b, "fmi2SetTime", M(EVENT) | M(CONTINUOUS))) return fmi2Error;
    b->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Ball *b = c;
    if (!allowed(b, "fmi2SetContinuousStates", M(CONTINUOUS))) return fmi2Error;
    if (nx != 2) return fail(b, "fmi2SetContinuousStates: nx = %zu, the FMU has 2 states", nx);
    if (!b->resting) {   /* at rest the ground holds the ball where it is */
        b->h = x[0];
        b->v = x[1];
    }
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetDerivatives", M(INITIALIZATION) | M(EVENT) | M(CONTINUOUS) | M(TERMINATED)))
        return fmi2Error;
    if (nx != 2) return fail(b, "fmi2GetDerivatives: nx = %zu, the FMU has 2 states", nx);
    if (b->error_time >= 0 && b->time >= b->error_time)
        return fail(b, "fmi2GetDerivatives: failing as asked (error_time = %g s) at t = %.17g s", b->error_time,
                    b->time);
    dx[0] = b->resting ? 0.0 : b->v;
    dx[1] = der_v(b);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetEventIndicators", M(INITIALIZATION) | M(EVENT) | M(CONTINUOUS) | M(TERMINATED)))
        return fmi2Error;
    if (nz != 1) return fail(b, "fmi2GetEventIndicators: nz = %zu, the FMU has 1 event indicator", nz);
    z[0] = b->resting ? 1.0 : b->h;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetContinuousStates", M(INITIALIZATION) | M(EVENT) | M(CONTINUOUS) | M(TERMINATED)))
        return fmi2Error;
    if (nx != 2) return fail(b, "fmi2GetContinuousStates: nx = %zu, the FMU has 2 states", nx);
    x[0] = b->h;
    x[1] = b->v;
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    Ball *b = c;
    if (!allowed(b, "fmi2GetNominalsOfContinuousStates", ANY_LIVE)) return fmi2Error;
    if (nx != 2) return fail(b, "fmi2GetNominalsOfContinuousStates: nx = %zu, the FMU has 2 states", nx);
    x_nominal[0] = 1.0;
    x_nominal[1] = 1.0;
    return fmi2OK;
}

/* ---- Co-Simulation: not offered ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2SetRealInputDerivatives: no Co-Simulation interface");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2GetRealOutputDerivatives: no Co-Simulation interface");
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)t; (void)h; (void)noSet;
    return fail(c, "fmi2DoStep: no Co-Simulation interface");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, "fmi2CancelStep: no Co-Simulation interface"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s; (void)v; return fail(c, "fmi2GetStatus: no Co-Simulation interface");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)s; (void)v; return fail(c, "fmi2GetRealStatus: no Co-Simulation interface");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s; (void)v; return fail(c, "fmi2GetIntegerStatus: no Co-Simulation interface");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)s; (void)v; return fail(c, "fmi2GetBooleanStatus: no Co-Simulation interface");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s; (void)v; return fail(c, "fmi2GetStringStatus: no Co-Simulation interface");
}
