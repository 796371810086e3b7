/* c_dahlquist3: c_dahlquist as an FMI 3.0 co-simulation FMU in plain C (der(x) = -k x + u,
 * forward Euler over each communication step), the Modelica Reference FMU Dahlquist with an
 * input. A system of it checks the compiled tick loop against the Python one on FMI 3.0
 * (tests/test_compiled_loop.py).
 *
 * Variables (Float64 but the last): 0 x (output, start 1), 1 k (parameter, start 1), 2 u (input,
 * start 0), 3 t_end (parameter, start 1e300: a step that would end past it asks the master
 * to terminate, terminateSimulation = true, as an FMU whose model has ended does), 4 time
 * (the independent variable), 5 steps (Int32 output: the steps taken; a system that
 * exchanges it is one the compiled loop leaves to the Python loop).
 *
 * Only the functions a master needs to run it are implemented, here and in fmu3_common.h (the
 * glue it shares with the other FMI 3.0 test FMUs); c_fmus.py generates the others (fmpy
 * binds every FMI 3.0 function when it loads an FMU), each returning fmi3Error.
 */
#define MODEL_ID "c_dahlquist3"
#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0005}"
#define ERROR_CATEGORY "error"
#define FLOAT64_SCALARS
#define VR_STEPS 5

enum { VR_X = 0, VR_K, VR_U, VR_T_END, VR_TIME, N_VARS };

#include "fmu3_common.h"

struct Instance {
    Fmu3Base base;
    double r[N_VARS];
    fmi3Int32 steps;
};

static size_t model_size(void) { return sizeof (Instance); }
static double *model_reals(Instance *m) { return m->r; }

static void model_defaults(Instance *m) {
    m->r[VR_X] = 1.0;
    m->r[VR_K] = 1.0;
    m->r[VR_T_END] = 1e300;
}

static fmi3Status model_check_set(Instance *m, fmi3ValueReference vr) {
    if (vr == VR_X) return refuse(m, "fmi3SetFloat64: x is an output, it cannot be set");
    if (vr == VR_TIME) return refuse(m, "fmi3SetFloat64: time cannot be set");
    return fmi3OK;
}

static fmi3Status model_exit_initialization(Instance *m) { (void)m; return fmi3OK; }

ONE_SCALAR_GETTER(fmi3GetInt32, fmi3Int32, VR_STEPS, m->steps)

static fmi3Status model_do_step(Instance *m, double t, double h, fmi3Boolean *terminate,
                                fmi3Float64 *last) {
    if (t + h > m->r[VR_T_END]) {
        *terminate = fmi3True;
        *last = t;
        info(m, "t_end reached: terminate");
        return fmi3OK;
    }
    m->r[VR_X] += h * (-m->r[VR_K] * m->r[VR_X] + m->r[VR_U]);
    m->base.time = t + h;
    m->steps++;
    *last = m->base.time;
    return fmi3OK;
}
