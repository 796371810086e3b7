/* fmi2Functions.c: the FMI 2.0 co-simulation interface of one of our models, over the
 * instance of cosimulation.c. Model exchange is not offered (its functions fail, as do
 * the co-simulation functions the model description does not announce: input and output
 * derivatives, asynchronous steps, directional derivatives). The FMU state is the
 * instance's arrays: it can be got, set and serialised.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

typedef struct {
    fmi2CallbackFunctions cb;       /* a copy: the caller's need not outlive the call */
} Env2;

static const char *const CATEGORIES[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                         "logStatusError", "logStatusFatal"};

static void fmi2_log(Instance *inst, Status status, const char *message) {
    Env2 *e = (Env2 *)inst->env;
    if (e && e->cb.logger)
        e->cb.logger(e->cb.componentEnvironment, inst->name, (fmi2Status)status,
                     CATEGORIES[status], "%s", message);
}

#define I ((Instance *)c)
#define CHECK(states, name) if (!allowed(I, (states), (name))) return fmi2Error;
#define ANY (IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP) | \
             IN(STATE_TERMINATED) | IN(STATE_ERROR))

static fmi2Status fail(fmi2Component c, const char *function, const char *what) {
    if (c) log_message(I, STATUS_ERROR, "%s: %s", function, what);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    I->logging_on = loggingOn != 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Env2 *env;
    Instance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    env = calloc(1, sizeof(Env2));
    if (!env) return NULL;
    env->cb = *functions;
    inst = instance_new(instanceName, fmi2_log, env, NULL, loggingOn != 0);
    if (!inst) {
        free(env);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_message(inst, STATUS_ERROR, "fmi2Instantiate: %s is a co-simulation FMU only",
                    MODEL_IDENTIFIER);
    } else if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_message(inst, STATUS_ERROR, "fmi2Instantiate: the GUID %s does not match this "
                    "binary's %s", fmuGUID ? fmuGUID : "(null)", INSTANTIATION_TOKEN);
    } else {
        return inst;
    }
    instance_free(inst);
    free(env);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    free(I->env);
    instance_free(I);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK(IN(STATE_INSTANTIATED), "fmi2SetupExperiment")
    I->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK(IN(STATE_INSTANTIATED), "fmi2EnterInitializationMode")
    return (fmi2Status)instance_enter_initialization(I, I->time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK(IN(STATE_INITIALIZATION), "fmi2ExitInitializationMode")
    return (fmi2Status)instance_exit_initialization(I);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK(IN(STATE_STEP), "fmi2Terminate")
    return (fmi2Status)instance_terminate(I);
}

fmi2Status fmi2Reset(fmi2Component c) {
    CHECK(ANY, "fmi2Reset")
    instance_reset(I);
    return fmi2OK;
}

/* -- values --------------------------------------------------------------------------- */
#define VALUES(name, body) \
    size_t i; \
    if (!c) return fmi2Error; \
    if (nvr > 0 && (!vr || !value)) return fail(c, name, "a NULL array"); \
    for (i = 0; i < nvr; i++) \
        if (body != STATUS_OK) return fmi2Error; \
    return fmi2OK;

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    VALUES("fmi2GetReal", get_real(I, vr[i], &value[i], "fmi2GetReal"))
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    VALUES("fmi2SetReal", set_real(I, vr[i], value[i], "fmi2SetReal"))
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    VALUES("fmi2GetInteger", get_integer(I, vr[i], &value[i], "fmi2GetInteger"))
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    VALUES("fmi2SetInteger", set_integer(I, vr[i], value[i], "fmi2SetInteger"))
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    VALUES("fmi2GetString", get_string(I, vr[i], &value[i], "fmi2GetString"))
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    VALUES("fmi2SetString", set_string(I, vr[i], value[i], "fmi2SetString"))
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    if (!c) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail(c, "fmi2GetBoolean", MODEL_NAME " has no Boolean variable");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    if (!c) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail(c, "fmi2SetBoolean", MODEL_NAME " has no Boolean variable");
}

/* -- the FMU state (cosimulation.c) ------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    void *s;
    CHECK(ANY, "fmi2GetFMUstate")
    if (!FMUstate) return fail(c, "fmi2GetFMUstate", "a NULL pointer");
    s = instance_save(I, *FMUstate);
    if (!s) return fail(c, "fmi2GetFMUstate", "out of memory");
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CHECK(ANY, "fmi2SetFMUstate")
    if (!FMUstate) return fail(c, "fmi2SetFMUstate", "a NULL state");
    instance_restore(I, FMUstate);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK(ANY, "fmi2FreeFMUstate")
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    CHECK(ANY, "fmi2SerializedFMUstateSize")
    if (!size) return fail(c, "fmi2SerializedFMUstateSize", "a NULL pointer");
    *size = instance_state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    CHECK(ANY, "fmi2SerializeFMUstate")
    if (!FMUstate || !serializedState || size != instance_state_size())
        return fail(c, "fmi2SerializeFMUstate", "expected a state and a buffer of "
                    "fmi2SerializedFMUstateSize bytes");
    instance_state_copy(serializedState, FMUstate);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    void *s;
    CHECK(ANY, "fmi2DeSerializeFMUstate")
    if (!serializedState || !FMUstate || size != instance_state_size())
        return fail(c, "fmi2DeSerializeFMUstate", "expected a serialised state of this FMU");
    s = instance_state_copy(*FMUstate, serializedState);
    if (!s) return fail(c, "fmi2DeSerializeFMUstate", "out of memory");
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return fail(c, "fmi2GetDirectionalDerivative", "not provided");
}

/* -- co-simulation -------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2SetRealInputDerivatives", "inputs are not interpolated");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2GetRealOutputDerivatives", "no output derivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(IN(STATE_STEP), "fmi2DoStep")
    return (fmi2Status)instance_step(I, currentCommunicationPoint, communicationStepSize,
                                     "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return fail(c, "fmi2CancelStep", "steps are not asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (!c || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = I->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;          /* the model never ends a run of its own */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

/* -- model exchange: not offered ------------------------------------------------------ */
#define NO_ME(name) return fail(c, name, MODEL_IDENTIFIER " is a co-simulation FMU only");

fmi2Status fmi2EnterEventMode(fmi2Component c) { NO_ME("fmi2EnterEventMode") }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    (void)fmi2eventInfo;
    NO_ME("fmi2NewDiscreteStates")
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { NO_ME("fmi2EnterContinuousTimeMode") }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    NO_ME("fmi2CompletedIntegratorStep")
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    NO_ME("fmi2SetTime")
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NO_ME("fmi2SetContinuousStates")
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    NO_ME("fmi2GetDerivatives")
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    NO_ME("fmi2GetEventIndicators")
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NO_ME("fmi2GetContinuousStates")
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    NO_ME("fmi2GetNominalsOfContinuousStates")
}
