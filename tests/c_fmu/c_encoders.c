/* c_encoders: an FMI 2.0 co-simulation FMU written in plain C, the twin of the Python
 * `Encoders` component (fmus/orthoglide/components.py). tests/test_foreign_fmu.py compiles
 * it with the system C compiler and swaps it for our encoders in a scenario.
 *
 * Variables (value references; names, units and descriptions as in modelDescription.xml):
 *   0..2  q1, q2, q3           input      true joint positions [m]
 *   3..5  q1_m, q2_m, q3_m     output     measured joint positions [m]
 *   6     resolution           parameter  encoder resolution [m], fixed, start 10e-6
 *
 * Semantics, as the Python component:
 *   q_m = round(q / resolution) * resolution
 * computed from the current inputs at fmi2ExitInitializationMode, and in fmi2DoStep from
 * the inputs the master set just before the step (sampled at the end of the step).
 * C's round() rounds halfway cases away from zero, Python's round() to even: the two
 * differ only when q / resolution is exactly k + 0.5, which real signals never are.
 * Python's round() returns an int, so a reading of zero is +0.0 there; adding +0.0 below
 * turns C's -0.0 (round(-0.3) * r) into +0.0 as well, so the outputs are bit-identical.
 *
 * Errors (logged at fmi2Error with the reason, then fmi2Error returned): resolution not
 * > 0 at fmi2ExitInitializationMode, a non-finite input (Python's round() raises on NaN
 * and infinity), a call in a state that does not allow it, an unknown value reference,
 * a variable of a type this FMU does not have.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0002}"

enum { VR_Q1 = 0, VR_Q2, VR_Q3, VR_Q1_M, VR_Q2_M, VR_Q3_M, VR_RESOLUTION, N_VARS };

static const char *const NAMES[N_VARS] = {"q1", "q2", "q3", "q1_m", "q2_m", "q3_m",
                                          "resolution"};

typedef enum {
    S_INSTANTIATED,     /* after fmi2Instantiate or fmi2Reset */
    S_INITIALIZATION,   /* between fmi2EnterInitializationMode and ...Exit... */
    S_STEP_COMPLETE,    /* initialised, stepping */
    S_TERMINATED,       /* after fmi2Terminate */
    S_ERROR             /* a call failed: only getters, fmi2Reset and fmi2FreeInstance */
} State;

static const char *const STATE_NAMES[] = {"instantiated", "initialization mode",
                                          "step complete", "terminated", "error"};

typedef struct {
    fmi2CallbackFunctions cb;   /* a copy: the caller's struct need not outlive the call */
    char *name;
    fmi2Boolean log_lifecycle;  /* category logAll (errors are always reported) */
    State state;
    double r[N_VARS];
    double start_time;
    double time;                /* the current communication point */
} Instance;

/* -- logging ------------------------------------------------------------------------------ */
static void vlog(Instance *m, fmi2Status status, const char *category, const char *fmt,
                 va_list ap) {
    char buf[512];
    if (!m->cb.logger) return;
    vsnprintf(buf, sizeof buf, fmt, ap);
    /* the message is a format string for the logger: pass ours through "%s" */
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, "%s", buf);
}

static fmi2Status error(Instance *m, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(m, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    m->state = S_ERROR;
    return fmi2Error;
}

/* an error that leaves the instance as it was (a bad argument, not a failed computation) */
static fmi2Status refuse(Instance *m, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(m, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    return fmi2Error;
}

static void trace(Instance *m, const char *fmt, ...) {
    va_list ap;
    if (!m->log_lifecycle) return;
    va_start(ap, fmt);
    vlog(m, fmi2OK, "logAll", fmt, ap);
    va_end(ap);
}

/* fmi2OK if the instance is in one of the states of mask (bit i = State i), else an error */
static fmi2Status allowed(Instance *m, const char *fn, unsigned mask) {
    if (mask & (1u << m->state)) return fmi2OK;
    return refuse(m, "%s: not allowed in state '%s'", fn, STATE_NAMES[m->state]);
}

#define IN(s) (1u << (s))
#define ANY_GET (IN(S_INITIALIZATION) | IN(S_STEP_COMPLETE) | IN(S_TERMINATED) | IN(S_ERROR))

/* -- the model ---------------------------------------------------------------------------- */
static void set_defaults(Instance *m) {
    int i;
    for (i = 0; i < N_VARS; i++) m->r[i] = 0.0;
    m->r[VR_RESOLUTION] = 10e-6;
    m->start_time = 0.0;
    m->time = 0.0;
}

/* the count nearest the position times the resolution (see the top of the file) */
static double reading(double q, double r) { return round(q / r) * r + 0.0; }

/* outputs from the current inputs; fmi2Error (logged) if an input is not finite */
static fmi2Status quantise(Instance *m, const char *fn) {
    int i;
    for (i = 0; i < 3; i++) {
        if (!isfinite(m->r[VR_Q1 + i]))
            return error(m, "%s at t = %g s: %s = %g, expected a finite joint position", fn,
                         m->time, NAMES[VR_Q1 + i], m->r[VR_Q1 + i]);
    }
    for (i = 0; i < 3; i++) m->r[VR_Q1_M + i] = reading(m->r[VR_Q1 + i], m->r[VR_RESOLUTION]);
    return fmi2OK;
}

/* -- common functions ------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nCategories; i++) {
        if (!categories[i] || (strcmp(categories[i], "logAll") != 0
                               && strcmp(categories[i], "logStatusError") != 0))
            return refuse(m, "fmi2SetDebugLogging: unknown log category '%s'",
                          categories[i] ? categories[i] : "(null)");
    }
    if (nCategories == 0) {
        m->log_lifecycle = loggingOn;
    } else {
        for (i = 0; i < nCategories; i++)
            if (strcmp(categories[i], "logAll") == 0) m->log_lifecycle = loggingOn;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *m;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (!instanceName || !*instanceName) {
        functions->logger(functions->componentEnvironment, "c_encoders", fmi2Error,
                          "logStatusError", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: c_encoders is a co-simulation "
                          "FMU only (no model exchange)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: wrong GUID %s (expected %s)",
                          fmuGUID ? fmuGUID : "(null)", GUID);
        return NULL;
    }
    m = functions->allocateMemory ? (Instance *)functions->allocateMemory(1, sizeof *m)
                                  : (Instance *)calloc(1, sizeof *m);
    if (!m) return NULL;
    memset(m, 0, sizeof *m);
    m->cb = *functions;
    m->name = m->cb.allocateMemory ? (char *)m->cb.allocateMemory(strlen(instanceName) + 1, 1)
                                   : (char *)calloc(strlen(instanceName) + 1, 1);
    if (!m->name) {
        if (m->cb.freeMemory) m->cb.freeMemory(m); else free(m);
        return NULL;
    }
    strcpy(m->name, instanceName);
    m->log_lifecycle = loggingOn;
    m->state = S_INSTANTIATED;
    set_defaults(m);
    trace(m, "fmi2Instantiate: %s", instanceName);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    void (*release)(void *);
    if (!m) return;
    trace(m, "fmi2FreeInstance");
    release = m->cb.freeMemory ? m->cb.freeMemory : free;
    release(m->name);
    release(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *m = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2SetupExperiment", IN(S_INSTANTIATED)) != fmi2OK) return fmi2Error;
    if (stopTimeDefined && stopTime < startTime)
        return refuse(m, "fmi2SetupExperiment: stop time %g s is before the start time %g s",
                      stopTime, startTime);
    m->start_time = m->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2EnterInitializationMode", IN(S_INSTANTIATED)) != fmi2OK)
        return fmi2Error;
    m->time = m->start_time;
    m->state = S_INITIALIZATION;
    trace(m, "fmi2EnterInitializationMode");
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    const double r = m ? m->r[VR_RESOLUTION] : 0.0;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2ExitInitializationMode", IN(S_INITIALIZATION)) != fmi2OK)
        return fmi2Error;
    if (!(r > 0.0))
        return error(m, "resolution = %g: expected a value > 0 m", r);
    if (quantise(m, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
    m->state = S_STEP_COMPLETE;
    trace(m, "fmi2ExitInitializationMode");
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2Terminate", IN(S_STEP_COMPLETE)) != fmi2OK) return fmi2Error;
    m->state = S_TERMINATED;
    trace(m, "fmi2Terminate");
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    set_defaults(m);
    m->state = S_INSTANTIATED;
    trace(m, "fmi2Reset");
    return fmi2OK;
}

/* -- getters and setters ---------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(m, "fmi2GetReal", ANY_GET) != fmi2OK) return fmi2Error;
    if (!vr || !value) return refuse(m, "fmi2GetReal: null array");
    for (i = 0; i < nvr; i++)
        if (vr[i] >= N_VARS) return refuse(m, "fmi2GetReal: unknown value reference %u", vr[i]);
    for (i = 0; i < nvr; i++) {
        const fmi2ValueReference v = vr[i];
        if (m->state == S_INITIALIZATION && v >= VR_Q1_M && v <= VR_Q3_M) {
            /* an initial unknown: from the input and the resolution set so far (the
               values are checked, and kept, at fmi2ExitInitializationMode) */
            value[i] = reading(m->r[v - VR_Q1_M + VR_Q1], m->r[VR_RESOLUTION]);
        } else {
            value[i] = m->r[v];
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(m, "fmi2SetReal", IN(S_INSTANTIATED) | IN(S_INITIALIZATION)
                | IN(S_STEP_COMPLETE)) != fmi2OK)
        return fmi2Error;
    if (!vr || !value) return refuse(m, "fmi2SetReal: null array");
    /* check all first: a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS)
            return refuse(m, "fmi2SetReal: unknown value reference %u", vr[i]);
        if (vr[i] >= VR_Q1_M && vr[i] <= VR_Q3_M)
            return refuse(m, "fmi2SetReal: %s is an output, it cannot be set", NAMES[vr[i]]);
        if (vr[i] == VR_RESOLUTION && m->state == S_STEP_COMPLETE)
            return refuse(m, "fmi2SetReal: resolution is a fixed parameter, it cannot be "
                          "set after initialisation");
    }
    for (i = 0; i < nvr; i++) m->r[vr[i]] = value[i];
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char *fn, size_t nvr) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return refuse(m, "%s: c_encoders has no variable of this type", fn);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetString", nvr);
}

/* -- FMU state and derivatives: not supported (canGetAndSetFMUstate="false",
 *    providesDirectionalDerivative="false", maxOutputDerivativeOrder="0") ------------- */
static fmi2Status unsupported(fmi2Component c, const char *fn) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    return refuse(m, "%s: not supported by c_encoders", fn);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate; (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    (void)FMUstate; (void)serializedState; (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState; (void)size; (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* -- co-simulation ------------------------------------------------------------------------ */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *m = (Instance *)c;
    double tol;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2DoStep", IN(S_STEP_COMPLETE)) != fmi2OK) return fmi2Error;
    if (!(communicationStepSize > 0.0))
        return refuse(m, "fmi2DoStep: communication step size %g s, expected > 0",
                      communicationStepSize);
    /* the step must start where the last one ended (no state to roll back to) */
    tol = 1e-9 * fmax(1.0, fmax(fabs(m->time), communicationStepSize));
    if (fabs(currentCommunicationPoint - m->time) > tol)
        return refuse(m, "fmi2DoStep: step from t = %.17g s, but the last one ended at "
                      "t = %.17g s", currentCommunicationPoint, m->time);
    m->time = currentCommunicationPoint + communicationStepSize;
    return quantise(m, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    return refuse(m, "fmi2CancelStep: no step is pending (fmi2DoStep never returns "
                  "fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *m = (Instance *)c;
    (void)s; (void)value;
    if (!m) return fmi2Error;
    /* only fmi2DoStepStatus exists for this type, and only after fmi2Pending */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = m->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *m = (Instance *)c;
    (void)s; (void)value;
    if (!m) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;   /* the encoders never ask to end the simulation */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *m = (Instance *)c;
    (void)s; (void)value;
    if (!m) return fmi2Error;
    return fmi2Discard;
}
