/* c_encoders: an FMI 2.0 co-simulation FMU written in plain C, the twin of the Python
 * `Encoders` component (fmus/orthoglide/components.py). tests/test_foreign_fmu.py compiles
 * it with the system C compiler and swaps it for our encoders in a scenario.
 *
 * Variables (value references; names, units and descriptions as in modelDescription.xml):
 *   0..2  q1, q2, q3           input      true joint positions [m]
 *   3..5  q1_m, q2_m, q3_m     output     measured joint positions [m]
 *   6     resolution           parameter  encoder resolution [m], fixed, start 10e-6
 *
 * Semantics, as the Python component:
 *   q_m = round(q / resolution) * resolution
 * computed from the current inputs at fmi2ExitInitializationMode, and in fmi2DoStep from
 * the inputs the master set just before the step (sampled at the end of the step).
 * C's round() rounds halfway cases away from zero, Python's round() to even: the two
 * differ only when q / resolution is exactly k + 0.5, which real signals never are.
 * Python's round() returns an int, so a reading of zero is +0.0 there; adding +0.0 below
 * turns C's -0.0 (round(-0.3) * r) into +0.0 as well, so the outputs are bit-identical.
 *
 * Errors (logged at fmi2Error with the reason, then fmi2Error returned): resolution not
 * > 0 at fmi2ExitInitializationMode, a non-finite input (Python's round() raises on NaN
 * and infinity), a call in a state that does not allow it, an unknown value reference,
 * a variable of a type this FMU does not have.
 */
#include <math.h>

#define MODEL_ID "c_encoders"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0002}"
#define COSIM_ONLY_DETAIL " (no model exchange)"
#define GET_REAL_STATES (IN(S_INITIALIZATION) | IN(S_STEP_COMPLETE) | IN(S_TERMINATED) \
                         | IN(S_ERROR))

enum { VR_Q1 = 0, VR_Q2, VR_Q3, VR_Q1_M, VR_Q2_M, VR_Q3_M, VR_RESOLUTION, N_VARS };

/* the FMI functions; what is particular to the encoders are the model hooks below */
#include "fmu_common.h"

static const char *const NAMES[N_VARS] = {"q1", "q2", "q3", "q1_m", "q2_m", "q3_m",
                                          "resolution"};

typedef struct {
    FmuBase base;   /* the callbacks, name, logging, state and time */
    double r[N_VARS];
} Instance;

/* -- the model ---------------------------------------------------------------------------- */
/* the count nearest the position times the resolution (see the top of the file) */
static double reading(double q, double r) { return round(q / r) * r + 0.0; }

/* outputs from the current inputs; fmi2Error (logged) if an input is not finite */
static fmi2Status quantise(Instance *m, const char *fn) {
    int i;
    for (i = 0; i < 3; i++) {
        if (!isfinite(m->r[VR_Q1 + i]))
            return error(&m->base, "%s at t = %g s: %s = %g, expected a finite joint "
                         "position", fn, m->base.time, NAMES[VR_Q1 + i], m->r[VR_Q1 + i]);
    }
    for (i = 0; i < 3; i++) m->r[VR_Q1_M + i] = reading(m->r[VR_Q1 + i], m->r[VR_RESOLUTION]);
    return fmi2OK;
}

/* -- the model hooks of fmu_common.h ------------------------------------------------------ */
static size_t model_size(void) { return sizeof (Instance); }

static void model_instantiated(FmuBase *b) { (void)b; }

static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_RESOLUTION] = 10e-6;
}

static void model_setup(FmuBase *b) { (void)b; }

static fmi2Status model_exit_initialization(FmuBase *b) {
    Instance *m = (Instance *)b;
    const double r = m->r[VR_RESOLUTION];
    if (!(r > 0.0))
        return error(b, "resolution = %g: expected a value > 0 m", r);
    return quantise(m, "fmi2ExitInitializationMode");
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }

static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    Instance *m = (Instance *)b;
    if (b->state == S_INITIALIZATION && v >= VR_Q1_M && v <= VR_Q3_M) {
        /* an initial unknown: from the input and the resolution set so far (the
           values are checked, and kept, at fmi2ExitInitializationMode) */
        return reading(m->r[v - VR_Q1_M + VR_Q1], m->r[VR_RESOLUTION]);
    }
    return m->r[v];
}

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v >= VR_Q1_M && v <= VR_Q3_M)
        return refuse(b, "fmi2SetReal: %s is an output, it cannot be set", NAMES[v]);
    if (v == VR_RESOLUTION && b->state == S_STEP_COMPLETE)
        return refuse(b, "fmi2SetReal: resolution is a fixed parameter, it cannot be "
                      "set after initialisation");
    return fmi2OK;
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    double tol;
    if (!(h > 0.0))
        return refuse(b, "fmi2DoStep: communication step size %g s, expected > 0", h);
    /* the step must start where the last one ended (no state to roll back to) */
    tol = 1e-9 * fmax(1.0, fmax(fabs(b->time), h));
    if (fabs(t - b->time) > tol)
        return refuse(b, "fmi2DoStep: step from t = %.17g s, but the last one ended at "
                      "t = %.17g s", t, b->time);
    b->time = t + h;
    return quantise((Instance *)b, "fmi2DoStep");
}
