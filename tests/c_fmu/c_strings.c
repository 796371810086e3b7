/* c_strings: a hand-written FMI 2.0 co-simulation FMU with String and Enumeration variables,
 * as other exporters' FMUs have them (a label, a mode name, a state as an enumeration), to
 * check that a master exchanges them through fmi2GetString/fmi2SetString and
 * fmi2GetInteger, never as another type. tests/test_strings.py compiles it
 * (tests/c_fmus.compile_c_fmu) with c_strings.xml.
 *
 * Variables (value references per type):
 *   Real    0 x           output   the time at the end of the last step (0 before any)
 *   Integer 0 steps       output   the steps done so far (k)
 *   Integer 1 code        output   checksum(text_in)
 *   Integer 2 label_code  output   checksum(label)
 *   Integer 3 phase       output   Enumeration Phase: 1 + k % 3 (a, b, c)
 *   String  0 prefix      parameter fixed, exact, start "p"
 *   String  1 text_in     input    start "none"
 *   String  2 label       output   "<prefix>:<text_in>@<k>"
 * checksum(s) is 32-bit FNV-1a of the bytes of s, its low 31 bits (an fmi2Integer >= 0),
 * so that a master that records only numbers (fmpy) still shows what the strings were.
 *
 * Before fmi2ExitInitializationMode the outputs are computed from the values now each time
 * they are read (a master exchanging in initialisation mode sees them follow the inputs);
 * at fmi2ExitInitializationMode and at the end of each fmi2DoStep from the inputs set
 * before. A String longer than MAX_TEXT bytes, a NULL String, setting an output or the
 * fixed prefix after initialisation, is refused with its reason (fmi2Error).
 */
#include <stdint.h>
#include <stdio.h>

#define MODEL_ID "c_strings"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0025}"
#define OWN_OTHER_TYPES
enum { VR_X = 0, N_VARS };
enum { VI_STEPS = 0, VI_CODE, VI_LABEL_CODE, VI_PHASE, N_INTS };
enum { VS_PREFIX = 0, VS_TEXT_IN, VS_LABEL, N_STRINGS };

#include "fmu_common.h"

#define MAX_TEXT 255
#define BEFORE_EXIT (IN(S_INSTANTIATED) | IN(S_INITIALIZATION))

static const char *const STRING_NAMES[N_STRINGS] = {"prefix", "text_in", "label"};

typedef struct {
    FmuBase base;
    double r[N_VARS];
    fmi2Integer i[N_INTS];
    char prefix[MAX_TEXT + 1];
    char text_in[MAX_TEXT + 1];
    char label[2 * MAX_TEXT + 32];
    long k;
} Instance;

static fmi2Integer checksum(const char *s) {
    uint32_t h = 2166136261u;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 16777619u;
    return (fmi2Integer)(h & 0x7fffffffu);
}

/* the outputs from the values now */
static void update(Instance *m) {
    snprintf(m->label, sizeof m->label, "%s:%s@%ld", m->prefix, m->text_in, m->k);
    m->i[VI_STEPS] = (fmi2Integer)m->k;
    m->i[VI_CODE] = checksum(m->text_in);
    m->i[VI_LABEL_CODE] = checksum(m->label);
    m->i[VI_PHASE] = (fmi2Integer)(1 + m->k % 3);
}

/* -- the model hooks of fmu_common.h ------------------------------------------------------ */
static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }

static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    strcpy(m->prefix, "p");
    strcpy(m->text_in, "none");
    m->k = 0;
    update(m);
}

static void model_setup(FmuBase *b) { (void)b; }

static fmi2Status model_exit_initialization(FmuBase *b) {
    update((Instance *)b);
    return fmi2OK;
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }
static double model_get_real(FmuBase *b, fmi2ValueReference v) { return ((Instance *)b)->r[v]; }

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    (void)v;
    return refuse(b, "fmi2SetReal: x is an output, it cannot be set");
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    if (!(h > 0.0)) return refuse(b, "fmi2DoStep: h = %g s, expected h > 0", h);
    m->k += 1;
    m->r[VR_X] = t + h;
    update(m);
    b->time = t + h;
    return fmi2OK;
}

/* -- Integer (and Enumeration), Boolean and String access --------------------------------- */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    size_t j;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return refuse(&m->base, "fmi2GetInteger: null array");
    for (j = 0; j < nvr; j++)
        if (vr[j] >= N_INTS)
            return refuse(&m->base, "fmi2GetInteger: unknown value reference %u", vr[j]);
    if (BEFORE_EXIT & IN(m->base.state)) update(m);
    for (j = 0; j < nvr; j++) value[j] = m->i[vr[j]];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    (void)value;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return refuse(&m->base, "fmi2SetInteger: value reference %u is an output, it cannot be "
                  "set", vr ? vr[0] : 0u);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    Instance *m = (Instance *)c;
    size_t j;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return refuse(&m->base, "fmi2GetString: null array");
    for (j = 0; j < nvr; j++)
        if (vr[j] >= N_STRINGS)
            return refuse(&m->base, "fmi2GetString: unknown value reference %u", vr[j]);
    if (BEFORE_EXIT & IN(m->base.state)) update(m);
    for (j = 0; j < nvr; j++)
        value[j] = vr[j] == VS_PREFIX ? m->prefix : vr[j] == VS_TEXT_IN ? m->text_in
                                                                         : m->label;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    Instance *m = (Instance *)c;
    size_t j;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(&m->base, "fmi2SetString", BEFORE_EXIT | IN(S_STEP_COMPLETE)) != fmi2OK)
        return fmi2Error;
    if (!vr || !value) return refuse(&m->base, "fmi2SetString: null array");
    for (j = 0; j < nvr; j++) {   /* check all first: a refused call changes nothing */
        if (vr[j] >= N_STRINGS)
            return refuse(&m->base, "fmi2SetString: unknown value reference %u", vr[j]);
        if (vr[j] == VS_LABEL)
            return refuse(&m->base, "fmi2SetString: label is an output, it cannot be set");
        if (vr[j] == VS_PREFIX && m->base.state == S_STEP_COMPLETE)
            return refuse(&m->base, "fmi2SetString: prefix is a fixed parameter, it cannot "
                          "be set after initialisation");
        if (!value[j])
            return refuse(&m->base, "fmi2SetString: %s: NULL string", STRING_NAMES[vr[j]]);
        if (strlen(value[j]) > MAX_TEXT)
            return refuse(&m->base, "fmi2SetString: %s: longer than %d bytes",
                          STRING_NAMES[vr[j]], MAX_TEXT);
    }
    for (j = 0; j < nvr; j++)
        strcpy(vr[j] == VS_PREFIX ? m->prefix : m->text_in, value[j]);
    return fmi2OK;
}
