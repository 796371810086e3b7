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
 * Only the functions a master needs to run it are implemented, here and in fmu3_common.h;
 * c_fmus.py generates the others, each returning fmi3Error.
 */
#include <stdint.h>

#define MODEL_ID "c_strings3"
#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0035}"
#define MAX_TEXT 255

enum { VR_TIME = 0, VR_PREFIX, VR_TEXT_IN, VR_LABEL, VR_CODE, VR_STEPS };

#include "fmu3_common.h"

struct Instance {
    Fmu3Base base;
    long k;
    char prefix[MAX_TEXT + 1];
    char text_in[MAX_TEXT + 1];
    char label[2 * MAX_TEXT + 32];
    fmi3Int32 code;
};

static size_t model_size(void) { return sizeof (Instance); }

static fmi3Int32 checksum(const char *s) {
    uint32_t h = 2166136261u;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 16777619u;
    return (fmi3Int32)(h & 0x7fffffffu);
}

static void update(Instance *m) {
    snprintf(m->label, sizeof m->label, "%s:%s@%ld", m->prefix, m->text_in, m->k);
    m->code = checksum(m->text_in);
}

static void model_defaults(Instance *m) {
    strcpy(m->prefix, "p3");
    strcpy(m->text_in, "none");
    update(m);
}

static fmi3Status model_exit_initialization(Instance *m) {
    update(m);
    return fmi3OK;
}

ONE_SCALAR_GETTER(fmi3GetFloat64, fmi3Float64, VR_TIME, m->base.time)

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Instance *m = instance;
    if (scalars(m, "fmi3GetInt32", nvr, nValues) != fmi3OK) return fmi3Error;
    if (!m->base.initialised) update(m);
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
    if (scalars(m, "fmi3GetString", nvr, nValues) != fmi3OK) return fmi3Error;
    if (!m->base.initialised) update(m);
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
    if (scalars(m, "fmi3SetString", nvr, nValues) != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_PREFIX && vr[i] != VR_TEXT_IN)
            return refuse(m, "fmi3SetString: not a String parameter or input");
        if (vr[i] == VR_PREFIX && m->base.initialised)
            return refuse(m, "fmi3SetString: prefix is fixed after initialisation");
        if (!values[i] || strlen(values[i]) > MAX_TEXT)
            return refuse(m, "fmi3SetString: NULL, or longer than 255 bytes");
    }
    for (size_t i = 0; i < nvr; i++)
        strcpy(vr[i] == VR_PREFIX ? m->prefix : m->text_in, values[i]);
    return fmi3OK;
}

static fmi3Status model_do_step(Instance *m, double t, double h, fmi3Boolean *terminate,
                                fmi3Float64 *last) {
    (void)terminate;
    m->k += 1;
    m->base.time = t + h;
    update(m);
    *last = m->base.time;
    return fmi3OK;
}
