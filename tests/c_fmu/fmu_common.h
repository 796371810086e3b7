/* fmu_common.h: the FMI 2.0 co-simulation interface shared by the hand-written test FMUs
 * c_encoders.c and c_probe.c, whose variables are all Real. Each of them includes it once
 * (it defines the fmi2 functions) and keeps only its model.
 *
 * The including file defines, before this header:
 *   MODEL_ID            the model identifier, as it appears in messages
 *   GUID                the guid fmi2Instantiate expects
 *   N_VARS              how many Real variables (value references 0 .. N_VARS - 1)
 *   COSIM_ONLY_DETAIL   (optional) text after "... is a co-simulation FMU only"
 *   GET_REAL_STATES     (optional) the states in which fmi2GetReal is allowed, a mask of
 *                       IN(S_...); without it fmi2GetReal is allowed in every state
 *   MODEL_INTEGERS      (optional) the model defines fmi2GetInteger and fmi2SetInteger
 *                       itself (its Integer and Enumeration variables; c_enum.c)
 *   OWN_OTHER_TYPES     (optional) the including file defines fmi2Get/SetInteger, Boolean
 *                       and String itself (a model with variables of those types, c_strings.c);
 *                       without it they refuse every variable
 *   MODEL_TERMINATES    (optional) the model defines model_terminated, which
 *                       fmi2GetBooleanStatus(fmi2Terminated) returns
 * and, after it, its Instance, a struct with an FmuBase as its first member, and the model
 * hooks declared below. Every refused call is logged at fmi2Error with its reason.
 */
#ifndef FMU_COMMON_H
#define FMU_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef COSIM_ONLY_DETAIL
#define COSIM_ONLY_DETAIL ""
#endif

typedef enum {
    S_INSTANTIATED,     /* after fmi2Instantiate or fmi2Reset */
    S_INITIALIZATION,   /* between fmi2EnterInitializationMode and ...Exit... */
    S_STEP_COMPLETE,    /* initialised, stepping */
    S_TERMINATED,       /* after fmi2Terminate */
    S_ERROR             /* a call failed: only getters, fmi2Reset and fmi2FreeInstance */
} State;

static const char *const STATE_NAMES[] = {"instantiated", "initialization mode",
                                          "step complete", "terminated", "error"};

#define IN(s) (1u << (s))

/* what every instance starts with (the first member of each FMU's Instance) */
typedef struct {
    fmi2CallbackFunctions cb;   /* a copy: the caller's struct need not outlive the call */
    char *name;
    fmi2Boolean log_lifecycle;  /* category logAll (errors are always reported) */
    State state;
    double start_time;
    double time;                /* the current communication point: the end of the last step */
} FmuBase;

/* -- the model hooks: static functions of the including file ------------------------------ */
static size_t model_size(void);                 /* sizeof (Instance) */
static void model_instantiated(FmuBase *m);     /* once, when fmi2Instantiate has named it */
static void model_defaults(FmuBase *m);         /* the start values that are not 0 (and the
                                                   model's own state): fmi2Instantiate, Reset */
static void model_setup(FmuBase *m);            /* fmi2SetupExperiment, once accepted */
/* fmi2ExitInitializationMode, in initialisation mode: checks and first outputs */
static fmi2Status model_exit_initialization(FmuBase *m);
static double *model_reals(FmuBase *m);         /* the N_VARS values */
static double model_get_real(FmuBase *m, fmi2ValueReference v);   /* v < N_VARS */
/* fmi2OK if variable v < N_VARS may be set now, else refused (with the reason) */
static fmi2Status model_check_set(FmuBase *m, fmi2ValueReference v);
/* fmi2DoStep from t by h, in step-complete state */
static fmi2Status model_do_step(FmuBase *m, double t, double h);
#ifdef MODEL_TERMINATES
/* fmi2GetBooleanStatus(fmi2Terminated): whether the model asks to end the simulation */
static fmi2Boolean model_terminated(FmuBase *m);
#endif

/* -- logging ------------------------------------------------------------------------------ */
static void vlog(FmuBase *m, fmi2Status status, const char *category, const char *fmt,
                 va_list ap) {
    char buf[512];
    if (!m->cb.logger) return;
    vsnprintf(buf, sizeof buf, fmt, ap);
    /* the message is a format string for the logger: pass ours through "%s" */
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, "%s", buf);
}

__attribute__((unused)) static fmi2Status error(FmuBase *m, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(m, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    m->state = S_ERROR;
    return fmi2Error;
}

/* an error that leaves the instance as it was (a bad call, not a failed computation) */
static fmi2Status refuse(FmuBase *m, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(m, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    return fmi2Error;
}

static void trace(FmuBase *m, const char *fmt, ...) {
    va_list ap;
    if (!m->log_lifecycle) return;
    va_start(ap, fmt);
    vlog(m, fmi2OK, "logAll", fmt, ap);
    va_end(ap);
}

/* fmi2OK if the instance is in one of the states of mask (bit i = State i), else refused */
static fmi2Status allowed(FmuBase *m, const char *fn, unsigned mask) {
    if (mask & (1u << m->state)) return fmi2OK;
    return refuse(m, "%s: not allowed in state '%s'", fn, STATE_NAMES[m->state]);
}

/* all variables 0, then the model's start values */
static void set_defaults(FmuBase *m) {
    int i;
    for (i = 0; i < N_VARS; i++) model_reals(m)[i] = 0.0;
    m->start_time = m->time = 0.0;
    model_defaults(m);
}

/* -- common functions ------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    FmuBase *m = (FmuBase *)c;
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
    FmuBase *m;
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
                  "fmi2Instantiate: " MODEL_ID " is a co-simulation FMU only"
                  COSIM_ONLY_DETAIL);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: wrong GUID %s (expected %s)",
                  fmuGUID ? fmuGUID : "(null)", GUID);
        return NULL;
    }
    m = f->allocateMemory ? (FmuBase *)f->allocateMemory(1, model_size())
                          : (FmuBase *)calloc(1, model_size());
    if (!m) return NULL;
    memset(m, 0, model_size());
    m->cb = *f;
    m->name = f->allocateMemory ? (char *)f->allocateMemory(strlen(instanceName) + 1, 1)
                                : (char *)calloc(strlen(instanceName) + 1, 1);
    if (!m->name) {
        if (f->freeMemory) f->freeMemory(m); else free(m);
        return NULL;
    }
    strcpy(m->name, instanceName);
    model_instantiated(m);
    m->log_lifecycle = loggingOn;
    m->state = S_INSTANTIATED;
    set_defaults(m);
    trace(m, "fmi2Instantiate: %s", instanceName);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    FmuBase *m = (FmuBase *)c;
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
    FmuBase *m = (FmuBase *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2SetupExperiment", IN(S_INSTANTIATED)) != fmi2OK) return fmi2Error;
    if (stopTimeDefined && stopTime < startTime)
        return refuse(m, "fmi2SetupExperiment: stop time %g s is before the start time %g s",
                      stopTime, startTime);
    model_setup(m);
    m->start_time = m->time = startTime;
    return fmi2OK;
}

/* a call allowed in state from only, that moves the instance to state to (traced) once act,
   if any, has succeeded */
static fmi2Status transition(fmi2Component c, const char *fn, State from, State to,
                             fmi2Status (*act)(FmuBase *m)) {
    FmuBase *m = (FmuBase *)c;
    if (!m) return fmi2Error;
    if (allowed(m, fn, IN(from)) != fmi2OK) return fmi2Error;
    if (act && act(m) != fmi2OK) return fmi2Error;
    m->state = to;
    trace(m, "%s", fn);
    return fmi2OK;
}

static fmi2Status enter_initialization(FmuBase *m) {
    m->time = m->start_time;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return transition(c, "fmi2EnterInitializationMode", S_INSTANTIATED, S_INITIALIZATION,
                      enter_initialization);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return transition(c, "fmi2ExitInitializationMode", S_INITIALIZATION, S_STEP_COMPLETE,
                      model_exit_initialization);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    return transition(c, "fmi2Terminate", S_STEP_COMPLETE, S_TERMINATED, NULL);
}

fmi2Status fmi2Reset(fmi2Component c) {
    FmuBase *m = (FmuBase *)c;
    if (!m) return fmi2Error;
    set_defaults(m);
    m->state = S_INSTANTIATED;
    trace(m, "fmi2Reset");
    return fmi2OK;
}

/* -- getters and setters ---------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    FmuBase *m = (FmuBase *)c;
    size_t i;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
#ifdef GET_REAL_STATES
    if (allowed(m, "fmi2GetReal", GET_REAL_STATES) != fmi2OK) return fmi2Error;
#endif
    if (!vr || !value) return refuse(m, "fmi2GetReal: null array");
    for (i = 0; i < nvr; i++)
        if (vr[i] >= N_VARS) return refuse(m, "fmi2GetReal: unknown value reference %u", vr[i]);
    for (i = 0; i < nvr; i++) value[i] = model_get_real(m, vr[i]);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    FmuBase *m = (FmuBase *)c;
    size_t i;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(m, "fmi2SetReal", IN(S_INSTANTIATED) | IN(S_INITIALIZATION)
                | IN(S_STEP_COMPLETE)) != fmi2OK)
        return fmi2Error;
    if (!vr || !value) return refuse(m, "fmi2SetReal: null array");
    for (i = 0; i < nvr; i++) {   /* check all first: a refused call changes nothing */
        if (vr[i] >= N_VARS)
            return refuse(m, "fmi2SetReal: unknown value reference %u", vr[i]);
        if (model_check_set(m, vr[i]) != fmi2OK) return fmi2Error;
    }
    for (i = 0; i < nvr; i++) model_reals(m)[vr[i]] = value[i];
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char *fn, size_t nvr) {
    FmuBase *m = (FmuBase *)c;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return refuse(m, "%s: " MODEL_ID " has no variable of this type", fn);
}

#ifndef OWN_OTHER_TYPES
#define NO_SUCH_TYPE(fn, T)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        (void)vr; (void)value;                                                       \
        return no_such_type(c, #fn, nvr);                                            \
    }
#ifndef MODEL_INTEGERS   /* defined by a model that has Integer (or Enumeration) variables */
NO_SUCH_TYPE(fmi2GetInteger, fmi2Integer)
#endif
NO_SUCH_TYPE(fmi2GetBoolean, fmi2Boolean)
NO_SUCH_TYPE(fmi2GetString, fmi2String)
#ifndef MODEL_INTEGERS
NO_SUCH_TYPE(fmi2SetInteger, const fmi2Integer)
#endif
NO_SUCH_TYPE(fmi2SetBoolean, const fmi2Boolean)
NO_SUCH_TYPE(fmi2SetString, const fmi2String)
#endif

/* -- FMU state and derivatives: not supported (canGetAndSetFMUstate="false",
 *    providesDirectionalDerivative="false", maxOutputDerivativeOrder="0") ------------- */
static fmi2Status unsupported(fmi2Component c, const char *fn) {
    FmuBase *m = (FmuBase *)c;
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
#define NO_DERIVATIVES(fn, T)                                                            \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,            \
                  const fmi2Integer order[], T value[]) {                                \
        (void)vr; (void)nvr; (void)order; (void)value;                                   \
        return unsupported(c, #fn);                                                      \
    }
NO_DERIVATIVES(fmi2SetRealInputDerivatives, const fmi2Real)
NO_DERIVATIVES(fmi2GetRealOutputDerivatives, fmi2Real)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    FmuBase *m = (FmuBase *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi2Error;
    if (allowed(m, "fmi2DoStep", IN(S_STEP_COMPLETE)) != fmi2OK) return fmi2Error;
    return model_do_step(m, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    FmuBase *m = (FmuBase *)c;
    if (!m) return fmi2Error;
    return refuse(m, "fmi2CancelStep: no step is pending (fmi2DoStep never returns "
                  "fmi2Pending)");
}

/* only fmi2DoStepStatus exists for this type, and only after fmi2Pending */
#define NO_STATUS(fn, T)                                                 \
    fmi2Status fn(fmi2Component c, const fmi2StatusKind s, T *value) {   \
        (void)s; (void)value;                                            \
        return c ? fmi2Discard : fmi2Error;                              \
    }
NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    FmuBase *m = (FmuBase *)c;
    if (!m || !value) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
#ifdef MODEL_TERMINATES
    *value = model_terminated((FmuBase *)c);   /* the model may ask to end the simulation */
#else
    *value = fmi2False;   /* the model never asks to end the simulation */
#endif
    return fmi2OK;
}

#endif /* FMU_COMMON_H */
