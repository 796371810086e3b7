/* c_ender: an FMI 2.0 co-simulation FMU in plain C that ends the run itself, as other
 * exporters' FMUs whose model has finished do: the step that reaches the parameter t_end
 * is computed, then fmi2DoStep returns fmi2Discard, fmi2GetBooleanStatus(fmi2Terminated)
 * gives true and fmi2GetRealStatus(fmi2LastSuccessfulTime) the end of that step. Built with
 * DISCARD_ONLY (c_ender_discard) it discards the step that would reach t_end instead
 * (fmi2Discard, not computed, fmi2Terminated false): a failure, not an end
 * (tests/test_terminate.py). Built with END_EARLY (c_ender_early) it asks to end the
 * simulation in that step without computing it: fmi2LastSuccessfulTime stays at the step's
 * start.
 *
 * Variables: 0 x (output: the integral of 1 + u, forward Euler), 1 steps (output: the steps
 * taken), 2 t_end (parameter, start 1e300), 3 u (input, start 0).
 */
#define MODEL_ID "c_ender"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0006}"
#define COSIM_ONLY_DETAIL " (no model exchange)"
#define MODEL_TERMINATES

enum { VR_X = 0, VR_STEPS, VR_T_END, VR_U, N_VARS };

#include "fmu_common.h"

typedef struct {
    FmuBase base;
    double r[N_VARS];
    fmi2Boolean ended;          /* the model asked to end the simulation */
} Instance;

static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }
static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_T_END] = 1e300;
    m->ended = fmi2False;
}
static void model_setup(FmuBase *b) { (void)b; }
static fmi2Status model_exit_initialization(FmuBase *b) { (void)b; return fmi2OK; }
static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }
static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    return ((Instance *)b)->r[v];
}
static fmi2Boolean model_terminated(FmuBase *b) { return ((Instance *)b)->ended; }

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v == VR_X || v == VR_STEPS)
        return refuse(b, "fmi2SetReal: %s is an output, it cannot be set",
                      v == VR_X ? "x" : "steps");
    return fmi2OK;
}

static void say(FmuBase *b, fmi2Status status, const char *category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(b, status, category, fmt, ap);
    va_end(ap);
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    /* a step ends at t_end if it ends within a millionth of a step of it */
    int reaches = t + h >= m->r[VR_T_END] - 1e-6 * h;
    if (m->ended) return refuse(b, "fmi2DoStep: the simulation has ended (t_end reached)");
#ifdef DISCARD_ONLY
    if (reaches) {
        say(b, fmi2Discard, "logStatusDiscard", "c_ender_discard: the step from t = %g "
             "would reach t_end: discarded", t);
        return fmi2Discard;
    }
#endif
#ifdef END_EARLY
    if (reaches) {
        m->ended = fmi2True;
        say(b, fmi2OK, "logStatusInfo", "c_ender_early: the step from t = %g would reach "
            "t_end: the model asks to end the simulation at t = %g", t, b->time);
        return fmi2Discard;
    }
#endif
    m->r[VR_X] += h * (1.0 + m->r[VR_U]);
    m->r[VR_STEPS] += 1.0;
    b->time = t + h;
#if !defined(DISCARD_ONLY) && !defined(END_EARLY)
    if (reaches) {
        m->ended = fmi2True;
        say(b, fmi2OK, "logStatusInfo", "c_ender: t_end reached at t = %g: the model asks "
             "to end the simulation", b->time);
        return fmi2Discard;
    }
#endif
    return fmi2OK;
}
