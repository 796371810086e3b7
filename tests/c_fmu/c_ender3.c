/* c_ender3: c_ender (an FMU that ends the run itself) as an FMI 3.0 co-simulation FMU in
 * plain C: the step that reaches the parameter t_end is computed, then fmi3DoStep returns
 * fmi3OK with terminateSimulation = fmi3True and lastSuccessfulTime the end of that step,
 * as other exporters' FMUs whose model has finished do (tests/test_terminate.py).
 *
 * Variables (Float64): 0 x (output: the integral of 1 + u, forward Euler), 1 steps (output:
 * the steps taken), 2 t_end (parameter, start 1e300), 3 u (input, start 0), 4 time (the
 * independent variable).
 *
 * Only the functions a master needs to run it are implemented, here and in fmu3_common.h;
 * c_fmus.py generates the others, each returning fmi3Error.
 */
#define MODEL_ID "c_ender3"
#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}"
#define ERROR_CATEGORY "error"
#define FLOAT64_SCALARS

enum { VR_X = 0, VR_STEPS, VR_T_END, VR_U, VR_TIME, N_VARS };

#include "fmu3_common.h"

struct Instance {
    Fmu3Base base;
    double r[N_VARS];
    fmi3Boolean ended;          /* the model asked to end the simulation */
};

static size_t model_size(void) { return sizeof (Instance); }
static double *model_reals(Instance *m) { return m->r; }
static void model_defaults(Instance *m) { m->r[VR_T_END] = 1e300; }

static fmi3Status model_check_set(Instance *m, fmi3ValueReference vr) {
    if (vr == VR_X || vr == VR_STEPS)
        return refuse(m, "fmi3SetFloat64: an output cannot be set");
    if (vr == VR_TIME) return refuse(m, "fmi3SetFloat64: time cannot be set");
    return fmi3OK;
}

static fmi3Status model_exit_initialization(Instance *m) { (void)m; return fmi3OK; }

static fmi3Status model_do_step(Instance *m, double t, double h, fmi3Boolean *terminate,
                                fmi3Float64 *last) {
    if (m->ended) return refuse(m, "fmi3DoStep: the simulation has ended (t_end reached)");
    m->r[VR_X] += h * (1.0 + m->r[VR_U]);
    m->r[VR_STEPS] += 1.0;
    m->base.time = t + h;
    *last = m->base.time;
    /* a step ends at t_end if it ends within a millionth of a step of it */
    if (m->base.time >= m->r[VR_T_END] - 1e-6 * h) {
        m->ended = fmi3True;
        *terminate = fmi3True;
        info(m, "c_ender3: t_end reached: the model asks to end the simulation");
    }
    return fmi3OK;
}
