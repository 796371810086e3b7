/* c_ishigami: an FMI 2.0 co-simulation FMU in plain C whose output is the Ishigami function
 * of its three parameters, y = sin(x1) + a sin^2(x2) + b x3^4 sin(x1) (a = 7, b = 0.1), the
 * test function of global sensitivity analysis with known Sobol' indices.
 * tests/test_sensitivity.py runs a sensitivity study through it.
 *
 * Variables: 0..2 x1, x2, x3 (parameters, fixed, start 0), 3 y (output).
 */
#include <math.h>

#define MODEL_ID "c_ishigami"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"
#define COSIM_ONLY_DETAIL " (no model exchange)"
#define GET_REAL_STATES (IN(S_INITIALIZATION) | IN(S_STEP_COMPLETE) | IN(S_TERMINATED) \
                         | IN(S_ERROR))

enum { VR_X1 = 0, VR_X2, VR_X3, VR_Y, N_VARS };

#include "fmu_common.h"

typedef struct {
    FmuBase base;
    double r[N_VARS];
} Instance;

static double ishigami(const double *r) {
    double s = sin(r[VR_X1]);
    return s + 7.0 * sin(r[VR_X2]) * sin(r[VR_X2]) + 0.1 * pow(r[VR_X3], 4) * s;
}

static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }
static void model_defaults(FmuBase *b) { (void)b; }
static void model_setup(FmuBase *b) { (void)b; }

static fmi2Status model_exit_initialization(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_Y] = ishigami(m->r);
    return fmi2OK;
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }

static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    Instance *m = (Instance *)b;
    if (v == VR_Y) return ishigami(m->r);
    return m->r[v];
}

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v == VR_Y) return refuse(b, "fmi2SetReal: y is an output, it cannot be set");
    return fmi2OK;
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    b->time = t + h;
    return fmi2OK;
}
