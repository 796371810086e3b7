/* c_probe: a hand-written FMI 2.0 co-simulation FMU that probes how a master treats other
 * exporters' FMUs. tests/c_probe.py compiles it (one variant per macro below) and packs it
 * with c_probe.xml; tests/test_c_probe.py checks it through fmpy alone.
 *
 * Variables (value references; all Real):
 *   0 gain     parameter  fixed, exact, start 1
 *   1 bias     parameter  fixed, exact, start 0
 *   2 period   parameter  fixed, exact, start 0.1 [s]: the period of an internal sample clock
 *   3 u        input      start 0
 *   4 y        output     gain * u + bias
 *   5 t_seen   output     currentCommunicationPoint of the last fmi2DoStep (0 before any)
 *   6 h_seen   output     communicationStepSize of the last fmi2DoStep (0 before any)
 *   7 samples  output     how many times the sample clock fired so far
 *   8 held     output     u at the last firing (sample and hold), 0 before any
 *
 * Before fmi2ExitInitializationMode, y is computed from the current u, gain and bias each
 * time it is read (so a master that exchanges values in initialisation mode sees it follow
 * its input); at fmi2ExitInitializationMode and at the end of each fmi2DoStep it is
 * computed from the inputs set before.
 *
 * The sample clock is written as generated code typically is, with an exact floating
 * compare and no tolerance: a counter k starts at 1 and fmi2DoStep(t, h) runs
 *     while (k * period <= t + h) { samples += 1; held = u; k += 1; }
 * so its outputs depend on the exact bits of t and h the master passes (the point of it).
 *
 * Variants (compile-time macros):
 *   (none)          "c_probe"
 *   RESET_IN_SETUP  "c_probe_reset_setup": fmi2SetupExperiment resets gain, bias and period
 *                   to their start values (as the 20-sim exporter does), so parameters set
 *                   right after fmi2Instantiate are lost.
 *   RESET_IN_EXIT   "c_probe_reset_exit": fmi2ExitInitializationMode resets gain to its
 *                   start value (a parameter that does not stick through initialisation).
 *   RESET_IN_STEP   "c_probe_reset_step": the first step that ends at or after t = 0.5 s
 *                   resets gain to its start value (a parameter changed during the run).
 *   BANNER          "c_probe_banner": fmi2Instantiate prints a banner on standard output
 *                   with printf (as some exporters' runtimes do), not through the logger.
 *
 * Every refused call is logged at fmi2Error with its reason. A non-finite u (at a step or
 * at the end of initialisation) or a period not > 0 puts the instance in the error state.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#if defined(RESET_IN_SETUP) && defined(RESET_IN_EXIT)
#error "c_probe: define at most one of RESET_IN_SETUP and RESET_IN_EXIT"
#define MODEL_ID "c_probe"
#elif defined(RESET_IN_SETUP)
#define MODEL_ID "c_probe_reset_setup"
#elif defined(RESET_IN_EXIT)
#define MODEL_ID "c_probe_reset_exit"
#elif defined(BANNER)
#define MODEL_ID "c_probe_banner"
#elif defined(RESET_IN_STEP)
#define MODEL_ID "c_probe_reset_step"
#else
#define MODEL_ID "c_probe"
#endif

/* one guid for all variants (only the modelIdentifier differs) */
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"

enum { VR_GAIN = 0, VR_BIAS, VR_PERIOD, VR_U, VR_Y, VR_T_SEEN, VR_H_SEEN, VR_SAMPLES, VR_HELD,
       N_VARS };

static const char *const NAMES[N_VARS] = {"gain", "bias", "period", "u", "y", "t_seen",
                                          "h_seen", "samples", "held"};

#define GAIN_START 1.0
#define BIAS_START 0.0
#define PERIOD_START 0.1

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
    long k;                     /* the sample clock's next tick: it fires at k * period */
    double start_time;
    double time;                /* the end of the last step */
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

/* an error that leaves the instance as it was (a bad call, not a failed computation) */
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

/* fmi2OK if the instance is in one of the states of mask (bit i = State i), else refused */
static fmi2Status allowed(Instance *m, const char *fn, unsigned mask) {
    if (mask & (1u << m->state)) return fmi2OK;
    return refuse(m, "%s: not allowed in state '%s'", fn, STATE_NAMES[m->state]);
}

#define IN(s) (1u << (s))
#define BEFORE_EXIT (IN(S_INSTANTIATED) | IN(S_INITIALIZATION))

/* -- the model ---------------------------------------------------------------------------- */
static void start_parameters(Instance *m) {
    m->r[VR_GAIN] = GAIN_START;
    m->r[VR_BIAS] = BIAS_START;
    m->r[VR_PERIOD] = PERIOD_START;
}

static void set_defaults(Instance *m) {
    int i;
    for (i = 0; i < N_VARS; i++) m->r[i] = 0.0;
    start_parameters(m);
    m->k = 1;
    m->start_time = m->time = 0.0;
}

static double output_y(const Instance *m) { return m->r[VR_GAIN] * m->r[VR_U] + m->r[VR_BIAS]; }

static fmi2Status check_input(Instance *m, const char *fn, double t) {
    if (isfinite(m->r[VR_U])) return fmi2OK;
    return error(m, "%s at t = %g s: u = %g, expected a finite input", fn, t, m->r[VR_U]);
}

/* -- common functions ------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nCategories; i++)
        if (!categories[i] || (strcmp(categories[i], "logAll") != 0
                               && strcmp(categories[i], "logStatusError") != 0))
            return refuse(m, "fmi2SetDebugLogging: unknown log category '%s'",
                          categories[i] ? categories[i] : "(null)");
    if (nCategories == 0) m->log_lifecycle = loggingOn;
    for (i = 0; i < nCategories; i++)
        if (strcmp(categories[i], "logAll") == 0) m->log_lifecycle = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    const fmi2CallbackFunctions *f = functions;
    Instance *m;
    (void)fmuResourceLocation;
    (void)visible;
    if (!f || !f->logger) return NULL;
    if (!instanceName || !*instanceName) {
        f->logger(f->componentEnvironment, MODEL_ID, fmi2Error, "logStatusError",
                  "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: " MODEL_ID " is a co-simulation FMU only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: wrong GUID %s (expected %s)",
                  fmuGUID ? fmuGUID : "(null)", GUID);
        return NULL;
    }
    m = f->allocateMemory ? (Instance *)f->allocateMemory(1, sizeof *m)
                          : (Instance *)calloc(1, sizeof *m);
    if (!m) return NULL;
    memset(m, 0, sizeof *m);
    m->cb = *f;
    m->name = f->allocateMemory ? (char *)f->allocateMemory(strlen(instanceName) + 1, 1)
                                : (char *)calloc(strlen(instanceName) + 1, 1);
    if (!m->name) {
        if (f->freeMemory) f->freeMemory(m); else free(m);
        return NULL;
    }
    strcpy(m->name, instanceName);
#ifdef BANNER
    printf("c_probe runtime 1.0 (banner variant): instance %s\n", instanceName);
#endif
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
#ifdef RESET_IN_SETUP
    start_parameters(m);   /* what the 20-sim exporter does: parameters set before are lost */
#endif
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
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2ExitInitializationMode", IN(S_INITIALIZATION)) != fmi2OK)
        return fmi2Error;
#ifdef RESET_IN_EXIT
    m->r[VR_GAIN] = GAIN_START;   /* a parameter that does not stick through initialisation */
#endif
    if (!(m->r[VR_PERIOD] > 0.0) || !isfinite(m->r[VR_PERIOD]))
        return error(m, "period = %g: expected a finite value > 0 s", m->r[VR_PERIOD]);
    if (check_input(m, "fmi2ExitInitializationMode", m->time) != fmi2OK) return fmi2Error;
    m->r[VR_Y] = output_y(m);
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
    if (!vr || !value) return refuse(m, "fmi2GetReal: null array");
    for (i = 0; i < nvr; i++)
        if (vr[i] >= N_VARS) return refuse(m, "fmi2GetReal: unknown value reference %u", vr[i]);
    for (i = 0; i < nvr; i++)   /* y before the end of initialisation: from the values now */
        value[i] = (vr[i] == VR_Y && (BEFORE_EXIT & IN(m->state))) ? output_y(m) : m->r[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(m, "fmi2SetReal", BEFORE_EXIT | IN(S_STEP_COMPLETE)) != fmi2OK)
        return fmi2Error;
    if (!vr || !value) return refuse(m, "fmi2SetReal: null array");
    for (i = 0; i < nvr; i++) {   /* check all first: a refused call changes nothing */
        if (vr[i] >= N_VARS)
            return refuse(m, "fmi2SetReal: unknown value reference %u", vr[i]);
        if (vr[i] >= VR_Y)
            return refuse(m, "fmi2SetReal: %s is an output, it cannot be set", NAMES[vr[i]]);
        if (vr[i] <= VR_PERIOD && m->state == S_STEP_COMPLETE)
            return refuse(m, "fmi2SetReal: %s is a fixed parameter, it cannot be set after "
                          "initialisation", NAMES[vr[i]]);
    }
    for (i = 0; i < nvr; i++) m->r[vr[i]] = value[i];
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char *fn, size_t nvr) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return refuse(m, "%s: " MODEL_ID " has no variable of this type", fn);
}

#define NO_SUCH_TYPE(fn, T)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        (void)vr; (void)value;                                                       \
        return no_such_type(c, #fn, nvr);                                            \
    }
NO_SUCH_TYPE(fmi2GetInteger, fmi2Integer)
NO_SUCH_TYPE(fmi2GetBoolean, fmi2Boolean)
NO_SUCH_TYPE(fmi2GetString, fmi2String)
NO_SUCH_TYPE(fmi2SetInteger, const fmi2Integer)
NO_SUCH_TYPE(fmi2SetBoolean, const fmi2Boolean)
NO_SUCH_TYPE(fmi2SetString, const fmi2String)

/* -- FMU state and derivatives: not supported (canGetAndSetFMUstate="false",
 *    providesDirectionalDerivative="false", maxOutputDerivativeOrder="0") ------------- */
static fmi2Status unsupported(fmi2Component c, const char *fn) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    return refuse(m, "%s: not supported by " MODEL_ID, fn);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s; return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s; (void)size; return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b; (void)n; (void)s; return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vU[],
                                        size_t nU, const fmi2ValueReference vK[], size_t nK,
                                        const fmi2Real dvK[], fmi2Real dvU[]) {
    (void)vU; (void)nU; (void)vK; (void)nK; (void)dvK; (void)dvU;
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
    const double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2DoStep", IN(S_STEP_COMPLETE)) != fmi2OK) return fmi2Error;
    if (!isfinite(t) || !(h > 0.0) || !isfinite(h))
        return refuse(m, "fmi2DoStep: from t = %g s by h = %g s, expected a finite t and a "
                      "finite h > 0", t, h);
    /* no check that t is where the last step ended: t_seen shows what the master passed */
    if (check_input(m, "fmi2DoStep", t) != fmi2OK) return fmi2Error;
    m->r[VR_T_SEEN] = t;
    m->r[VR_H_SEEN] = h;
    while (m->k * m->r[VR_PERIOD] <= t + h) {   /* exact compare, as generated code does */
        m->r[VR_SAMPLES] += 1.0;
        m->r[VR_HELD] = m->r[VR_U];
        m->k += 1;
    }
#ifdef RESET_IN_STEP
    if (t + h >= 0.5) m->r[VR_GAIN] = GAIN_START;   /* a parameter reset during the run */
#endif
    m->r[VR_Y] = output_y(m);
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    return refuse(m, "fmi2CancelStep: no step is pending (fmi2DoStep never returns "
                  "fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;   /* only fmi2DoStepStatus, only after fmi2Pending */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;   /* the probe never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}
