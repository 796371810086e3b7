/* fmi3Functions.c: the FMI 3.0 co-simulation interface of one of our models, over the
 * instance of cosimulation.c. Value reference 0 is the independent variable, the time;
 * model variable k has value reference k + 1. Real variables are Float64, Integer ones
 * Int32, String ones String. Model exchange, scheduled execution, event mode, clocks and
 * the other types are not offered: their functions (fmi3Unsupported.c, generated from the
 * FMI 3.0 headers) fail. The FMU state is the instance's arrays.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

static const char *const CATEGORIES[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                         "logStatusError", "logStatusFatal"};

static void fmi3_log(Instance *inst, Status status, const char *message) {
    fmi3LogMessageCallback cb = (fmi3LogMessageCallback)inst->env2;
    if (cb) cb(inst->env, (fmi3Status)status, CATEGORIES[status], message);
}

#define I ((Instance *)instance)
#define CHECK(states, name) if (!allowed(I, (states), (name))) return fmi3Error;
#define ANY (IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP) | \
             IN(STATE_TERMINATED) | IN(STATE_ERROR))

/* called by the generated stubs of fmi3Unsupported.c */
HIDDEN fmi3Status fmi3_unsupported(fmi3Instance instance, const char *function) {
    if (instance) log_message(I, STATUS_ERROR, "%s: not offered by %s (a co-simulation FMU "
                              "of Float64, Int32 and String variables)", function,
                              MODEL_IDENTIFIER);
    return fmi3Error;
}

static fmi3Status fail(fmi3Instance instance, const char *function, const char *what) {
    if (instance) log_message(I, STATUS_ERROR, "%s: %s", function, what);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    if (!instance) return fmi3Error;
    I->logging_on = loggingOn != 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *inst;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    inst = instance_new(instanceName, fmi3_log, instanceEnvironment, (void *)logMessage,
                        loggingOn != 0);
    if (!inst) return NULL;
    if (eventModeUsed) {
        log_message(inst, STATUS_ERROR, "fmi3InstantiateCoSimulation: %s has no event mode",
                    MODEL_IDENTIFIER);
    } else if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        log_message(inst, STATUS_ERROR, "fmi3InstantiateCoSimulation: the instantiation token "
                    "%s does not match this binary's %s",
                    instantiationToken ? instantiationToken : "(null)", INSTANTIATION_TOKEN);
    } else {
        return inst;
    }
    instance_free(inst);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance) instance_free(I);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK(IN(STATE_INSTANTIATED), "fmi3EnterInitializationMode")
    return (fmi3Status)instance_enter_initialization(I, startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK(IN(STATE_INITIALIZATION), "fmi3ExitInitializationMode")
    return (fmi3Status)instance_exit_initialization(I);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return fail(instance, "fmi3EnterStepMode", "the instance is in step mode once "
                "initialised (no event mode)");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK(IN(STATE_STEP), "fmi3Terminate")
    return (fmi3Status)instance_terminate(I);
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK(ANY, "fmi3Reset")
    instance_reset(I);
    return fmi3OK;
}

/* -- values: value reference 0 is the time, k + 1 model variable k ---------------------- */
#define VALUES(name, body) \
    size_t i; \
    if (!instance) return fmi3Error; \
    if (nValueReferences > 0 && (!valueReferences || !values)) \
        return fail(instance, name, "a NULL array"); \
    if (nValues != nValueReferences) \
        return fail(instance, name, "expected one value per value reference (the variables " \
                    "are scalars)"); \
    for (i = 0; i < nValueReferences; i++) { \
        fmi3ValueReference vr = valueReferences[i]; \
        body \
    } \
    return fmi3OK;

#define NOT_TIME(name) \
    if (vr == 0) return fail(instance, name, "value reference 0 is the time, a Float64"); \
    if (vr - 1 >= N_VARIABLES) \
        return fail(instance, name, "no variable has the value reference given");

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    VALUES("fmi3GetFloat64",
        if (vr == 0) { values[i] = I->time; continue; }
        if (get_real(I, vr - 1, &values[i], "fmi3GetFloat64") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[],
                          size_t nValues) {
    VALUES("fmi3SetFloat64",
        if (vr == 0) return fail(instance, "fmi3SetFloat64", "the time cannot be set");
        if (set_real(I, vr - 1, values[i], "fmi3SetFloat64") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    VALUES("fmi3GetInt32",
        NOT_TIME("fmi3GetInt32")
        if (get_integer(I, vr - 1, &values[i], "fmi3GetInt32") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    VALUES("fmi3SetInt32",
        NOT_TIME("fmi3SetInt32")
        if (set_integer(I, vr - 1, values[i], "fmi3SetInt32") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3String values[], size_t nValues) {
    VALUES("fmi3GetString",
        NOT_TIME("fmi3GetString")
        if (get_string(I, vr - 1, &values[i], "fmi3GetString") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3String values[], size_t nValues) {
    VALUES("fmi3SetString",
        NOT_TIME("fmi3SetString")
        if (set_string(I, vr - 1, values[i], "fmi3SetString") != STATUS_OK) return fmi3Error;)
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    (void)valueReferences; (void)values; (void)nValues;
    if (!instance) return fmi3Error;
    return nValueReferences == 0 ? fmi3OK
         : fail(instance, "fmi3GetBoolean", MODEL_NAME " has no Boolean variable");
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[],
                          size_t nValues) {
    (void)valueReferences; (void)values; (void)nValues;
    if (!instance) return fmi3Error;
    return nValueReferences == 0 ? fmi3OK
         : fail(instance, "fmi3SetBoolean", MODEL_NAME " has no Boolean variable");
}

/* -- the FMU state (cosimulation.c) ------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    void *s;
    CHECK(ANY, "fmi3GetFMUState")
    if (!FMUState) return fail(instance, "fmi3GetFMUState", "a NULL pointer");
    s = instance_save(I, *FMUState);
    if (!s) return fail(instance, "fmi3GetFMUState", "out of memory");
    *FMUState = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK(ANY, "fmi3SetFMUState")
    if (!FMUState) return fail(instance, "fmi3SetFMUState", "a NULL state");
    instance_restore(I, FMUState);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK(ANY, "fmi3FreeFMUState")
    if (FMUState) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    (void)FMUState;
    CHECK(ANY, "fmi3SerializedFMUStateSize")
    if (!size) return fail(instance, "fmi3SerializedFMUStateSize", "a NULL pointer");
    *size = instance_state_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    CHECK(ANY, "fmi3SerializeFMUState")
    if (!FMUState || !serializedState || size != instance_state_size())
        return fail(instance, "fmi3SerializeFMUState", "expected a state and a buffer of "
                    "fmi3SerializedFMUStateSize bytes");
    instance_state_copy(serializedState, FMUState);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    void *s;
    CHECK(ANY, "fmi3DeserializeFMUState")
    if (!serializedState || !FMUState || size != instance_state_size())
        return fail(instance, "fmi3DeserializeFMUState", "expected a serialised state of "
                    "this FMU");
    s = instance_state_copy(*FMUState, serializedState);
    if (!s) return fail(instance, "fmi3DeserializeFMUState", "out of memory");
    *FMUState = s;
    return fmi3OK;
}

/* -- co-simulation -------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(IN(STATE_STEP), "fmi3DoStep")
    status = (fmi3Status)instance_step(I, currentCommunicationPoint, communicationStepSize,
                                       "fmi3DoStep");
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = I->time;
    return status;
}
