/* c_enum: a hand-written FMI 2.0 co-simulation FMU with Enumeration variables, as other
 * exporters write them: a TypeDefinitions SimpleType "Mode" (items Idle = 1, Run = 2,
 * Fault = 7: not 0-based, not contiguous, so a master or an SSP tool that maps items by
 * position, or writes an Enumeration as something else, gives other numbers), beside an
 * Integer and a Real for contrast (tests/test_ssp_enumeration.py). tests/c_fmus.py compiles
 * it and packs it with c_enum.xml.
 *
 * Real variables:    0 u (input), 1 y (output)
 * Integer variables: 0 n_in (Integer input), 1 n_out (Integer output),
 *                    2 mode_in (Mode input), 3 mode_out (Mode output),
 *                    4 start_mode (Mode parameter, fixed, start Idle)
 * With idx(Idle, Run, Fault) = 0, 1, 2 and k the number of steps done, every output is
 * computed from the inputs set before the step (in initialisation: before its exit):
 *   mode_out = Mode[(idx(start_mode) + idx(mode_in) + k) mod 3]
 *   n_out    = 2 n_in + mode_in              (the item's value, not its index)
 *   y        = u + 0.5 mode_out + 0.25 n_in
 * A Mode variable that is no item of Mode is refused (fmi2Error) whenever it is set, in
 * initialisation mode too, and at fmi2ExitInitializationMode: a master that sets an input
 * to a value it made up (a 0 for an output it has not read yet) fails here.
 */
#define MODEL_ID "c_enum"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0006}"
#define MODEL_INTEGERS

enum { VR_U = 0, VR_Y, N_VARS };
enum { VI_N_IN = 0, VI_N_OUT, VI_MODE_IN, VI_MODE_OUT, VI_START_MODE, N_INTS };

#include "fmu_common.h"

static const int MODE[3] = {1, 2, 7};
static const char *const INT_NAMES[N_INTS] = {"n_in", "n_out", "mode_in", "mode_out",
                                              "start_mode"};

typedef struct {
    FmuBase base;
    double r[N_VARS];
    int i[N_INTS];
    long steps;
} Instance;

static int mode_index(int value) {
    int k;
    for (k = 0; k < 3; k++)
        if (MODE[k] == value) return k;
    return -1;
}

static void outputs(Instance *m) {
    int a = mode_index(m->i[VI_START_MODE]), b = mode_index(m->i[VI_MODE_IN]);
    m->i[VI_MODE_OUT] = a < 0 || b < 0 ? 0 : MODE[(a + b + m->steps) % 3];
    m->i[VI_N_OUT] = 2 * m->i[VI_N_IN] + m->i[VI_MODE_IN];
    m->r[VR_Y] = m->r[VR_U] + 0.5 * m->i[VI_MODE_OUT] + 0.25 * m->i[VI_N_IN];
}

static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }
static void model_setup(FmuBase *b) { (void)b; }

static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    int k;
    for (k = 0; k < N_INTS; k++) m->i[k] = 0;
    m->i[VI_MODE_IN] = m->i[VI_START_MODE] = MODE[0];
    m->steps = 0;
    outputs(m);
}

static fmi2Status model_exit_initialization(FmuBase *b) {
    Instance *m = (Instance *)b;
    int k;
    for (k = VI_MODE_IN; k <= VI_START_MODE; k += VI_START_MODE - VI_MODE_IN)
        if (mode_index(m->i[k]) < 0)
            return refuse(b, "fmi2ExitInitializationMode: %s = %d is no item of Mode (Idle = "
                          "1, Run = 2, Fault = 7)", INT_NAMES[k], m->i[k]);
    outputs(m);
    return fmi2OK;
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }
static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    return ((Instance *)b)->r[v];
}

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v == VR_Y) return refuse(b, "fmi2SetReal: y is an output, it cannot be set");
    return fmi2OK;
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    m->steps++;
    outputs(m);
    b->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    size_t k;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return refuse(&m->base, "fmi2GetInteger: null array");
    for (k = 0; k < nvr; k++)
        if (vr[k] >= N_INTS)
            return refuse(&m->base, "fmi2GetInteger: unknown value reference %u", vr[k]);
    for (k = 0; k < nvr; k++) value[k] = m->i[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    size_t k;
    if (!m) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (allowed(&m->base, "fmi2SetInteger", IN(S_INSTANTIATED) | IN(S_INITIALIZATION)
                | IN(S_STEP_COMPLETE)) != fmi2OK)
        return fmi2Error;
    if (!vr || !value) return refuse(&m->base, "fmi2SetInteger: null array");
    for (k = 0; k < nvr; k++) {   /* check all first: a refused call changes nothing */
        if (vr[k] >= N_INTS)
            return refuse(&m->base, "fmi2SetInteger: unknown value reference %u", vr[k]);
        if (vr[k] == VI_N_OUT || vr[k] == VI_MODE_OUT)
            return refuse(&m->base, "fmi2SetInteger: %s is an output, it cannot be set",
                          INT_NAMES[vr[k]]);
        if (vr[k] == VI_START_MODE && m->base.state != S_INSTANTIATED
            && m->base.state != S_INITIALIZATION)
            return refuse(&m->base, "fmi2SetInteger: start_mode is fixed after "
                          "initialisation");
        if ((vr[k] == VI_MODE_IN || vr[k] == VI_START_MODE) && mode_index(value[k]) < 0)
            return refuse(&m->base, "fmi2SetInteger: %s = %d is no item of Mode (Idle = 1, "
                          "Run = 2, Fault = 7)", INT_NAMES[vr[k]], value[k]);
    }
    for (k = 0; k < nvr; k++) m->i[vr[k]] = value[k];
    return fmi2OK;
}
