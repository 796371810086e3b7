/* c_ender3: c_ender (an FMU that ends the run itself) as an FMI 3.0 co-simulation FMU in
 * plain C: the step that reaches the parameter t_end is computed, then fmi3DoStep returns
 * fmi3OK with terminateSimulation = fmi3True and lastSuccessfulTime the end of that step,
 * as other exporters' FMUs whose model has finished do (tests/test_terminate.py).
 *
 * Variables (Float64): 0 x (output: the integral of 1 + u, forward Euler), 1 steps (output:
 * the steps taken), 2 t_end (parameter, start 1e300), 3 u (input, start 0), 4 time (the
 * independent variable).
 *
 * Only the functions a master needs to run it are implemented here; c_fmus.py generates
 * the others, each returning fmi3Error.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}"

enum { VR_X = 0, VR_STEPS, VR_T_END, VR_U, VR_TIME, N_VARS };

typedef struct {
    double r[N_VARS];
    double time;
    fmi3Boolean ended;          /* the model asked to end the simulation */
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Instance;

static fmi3Status refuse(Instance *m, const char *message) {
    if (m->log) m->log(m->env, fmi3Error, "error", message);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed || !instantiationToken || strcmp(instantiationToken, TOKEN) != 0)
        return NULL;
    Instance *m = calloc(1, sizeof (Instance));
    if (!m) return NULL;
    m->name = strdup(instanceName ? instanceName : "c_ender3");
    m->env = instanceEnvironment;
    m->log = logMessage;
    m->r[VR_T_END] = 1e300;
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *m = instance;
    if (!m) return;
    free(m->name);
    free(m);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)instance)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { (void)instance; return fmi3Error; }

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3SetFloat64: nValues differs from nvr");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS) return refuse(m, "fmi3SetFloat64: no such value reference");
        if (vr[i] == VR_X || vr[i] == VR_STEPS)
            return refuse(m, "fmi3SetFloat64: an output cannot be set");
        if (vr[i] == VR_TIME) return refuse(m, "fmi3SetFloat64: time cannot be set");
        m->r[vr[i]] = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3GetFloat64: nValues differs from nvr");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS) return refuse(m, "fmi3GetFloat64: no such value reference");
        values[i] = vr[i] == VR_TIME ? m->time : m->r[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *m = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    double t = currentCommunicationPoint, h = communicationStepSize;
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = fmi3False;
    if (m->ended) return refuse(m, "fmi3DoStep: the simulation has ended (t_end reached)");
    m->r[VR_X] += h * (1.0 + m->r[VR_U]);
    m->r[VR_STEPS] += 1.0;
    m->time = t + h;
    *lastSuccessfulTime = m->time;
    /* a step ends at t_end if it ends within a millionth of a step of it */
    if (m->time >= m->r[VR_T_END] - 1e-6 * h) {
        m->ended = fmi3True;
        *terminateSimulation = fmi3True;
        if (m->log) m->log(m->env, fmi3OK, "logStatusInfo",
                           "c_ender3: t_end reached: the model asks to end the simulation");
    }
    return fmi3OK;
}
