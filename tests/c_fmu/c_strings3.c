/* c_strings3: the String part of c_strings (c_strings.c) as an FMI 3.0 co-simulation FMU:
 * label = "<prefix>:<text_in>@<k>" after k steps, code = checksum(text_in) (32-bit FNV-1a,
 * low 31 bits), so that fmpy, which records no String, shows what the FMU was given.
 *
 * Variables: 0 time (independent), 1 prefix (String parameter, fixed, start "p3"), 2 text_in
 * (String input, start "none"), 3 label (String output), 4 code (Int32 output), 5 steps
 * (Int32 output). Before fmi3ExitInitializationMode the outputs follow the values now; then
 * they are computed at its end and at the end of each step. A NULL String, one longer than
 * MAX_TEXT bytes, setting an output or the fixed prefix after initialisation is refused.
 *
 * Only the functions a master needs to run it are implemented here; c_fmus.py generates
 * the others, each returning fmi3Error.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0035}"
#define MAX_TEXT 255

enum { VR_TIME = 0, VR_PREFIX, VR_TEXT_IN, VR_LABEL, VR_CODE, VR_STEPS };

typedef struct {
    double time;
    long k;
    int initialised;            /* fmi3ExitInitializationMode done */
    char prefix[MAX_TEXT + 1];
    char text_in[MAX_TEXT + 1];
    char label[2 * MAX_TEXT + 32];
    fmi3Int32 code;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Instance;

static fmi3Status refuse(Instance *m, const char *message) {
    if (m->log) m->log(m->env, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static fmi3Int32 checksum(const char *s) {
    uint32_t h = 2166136261u;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 16777619u;
    return (fmi3Int32)(h & 0x7fffffffu);
}

static void update(Instance *m) {
    snprintf(m->label, sizeof m->label, "%s:%s@%ld", m->prefix, m->text_in, m->k);
    m->code = checksum(m->text_in);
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
    (void)instanceName; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed || !instantiationToken || strcmp(instantiationToken, TOKEN) != 0)
        return NULL;
    Instance *m = calloc(1, sizeof (Instance));
    if (!m) return NULL;
    m->env = instanceEnvironment;
    m->log = logMessage;
    strcpy(m->prefix, "p3");
    strcpy(m->text_in, "none");
    update(m);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)instance)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *m = instance;
    update(m);
    m->initialised = 1;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { (void)instance; return fmi3Error; }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3GetFloat64: nValues differs from nvr");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_TIME) return refuse(m, "fmi3GetFloat64: no such value reference");
        values[i] = m->time;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3GetInt32: nValues differs from nvr");
    if (!m->initialised) update(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_CODE && vr[i] != VR_STEPS)
            return refuse(m, "fmi3GetInt32: no such value reference");
        values[i] = vr[i] == VR_CODE ? m->code : (fmi3Int32)m->k;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3GetString: nValues differs from nvr");
    if (!m->initialised) update(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] < VR_PREFIX || vr[i] > VR_LABEL)
            return refuse(m, "fmi3GetString: no such value reference");
        values[i] = vr[i] == VR_PREFIX ? m->prefix : vr[i] == VR_TEXT_IN ? m->text_in
                                                                           : m->label;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    Instance *m = instance;
    if (nValues != nvr) return refuse(m, "fmi3SetString: nValues differs from nvr");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_PREFIX && vr[i] != VR_TEXT_IN)
            return refuse(m, "fmi3SetString: not a String parameter or input");
        if (vr[i] == VR_PREFIX && m->initialised)
            return refuse(m, "fmi3SetString: prefix is fixed after initialisation");
        if (!values[i] || strlen(values[i]) > MAX_TEXT)
            return refuse(m, "fmi3SetString: NULL, or longer than 255 bytes");
    }
    for (size_t i = 0; i < nvr; i++)
        strcpy(vr[i] == VR_PREFIX ? m->prefix : m->text_in, values[i]);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *m = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = fmi3False;
    m->k += 1;
    m->time = currentCommunicationPoint + communicationStepSize;
    update(m);
    *lastSuccessfulTime = m->time;
    return fmi3OK;
}
