/* c_dahlquist: an FMI 2.0 co-simulation FMU in plain C that behaves as the Modelica
 * Reference FMU Dahlquist (der(x) = -k x, forward Euler over each communication step), with
 * an input u added (der(x) = -k x + u) so that systems of it have connections. Its step
 * costs nothing: a loop of these measures the master's own cost per tick (bench) and checks
 * the compiled tick loop against the Python one (tests/test_compiled_loop.py).
 *
 * Variables: 0 x (output, start 1), 1 k (parameter, start 1), 2 u (input, start 0).
 */
#define MODEL_ID "c_dahlquist"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0004}"
#define COSIM_ONLY_DETAIL " (no model exchange)"
#define GET_REAL_STATES (IN(S_INITIALIZATION) | IN(S_STEP_COMPLETE) | IN(S_TERMINATED) \
                         | IN(S_ERROR))

enum { VR_X = 0, VR_K, VR_U, N_VARS };

#include "fmu_common.h"

typedef struct {
    FmuBase base;
    double r[N_VARS];
} Instance;

static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }
static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_X] = 1.0;
    m->r[VR_K] = 1.0;
}
static void model_setup(FmuBase *b) { (void)b; }
static fmi2Status model_exit_initialization(FmuBase *b) { (void)b; return fmi2OK; }
static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }
static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    return ((Instance *)b)->r[v];
}

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v == VR_X) return refuse(b, "fmi2SetReal: x is an output, it cannot be set");
    return fmi2OK;
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    m->r[VR_X] += h * (-m->r[VR_K] * m->r[VR_X] + m->r[VR_U]);
    b->time = t + h;
    return fmi2OK;
}
