/* c_probe: a hand-written FMI 2.0 co-simulation FMU that probes how a master treats other
 * exporters' FMUs. tests/c_fmus.py compiles it (one variant per macro below) and packs it
 * with c_probe.xml; tests/test_c_probe.py checks it through fmpy alone.
 *
 * Variables (value references; all Real):
 *   0 gain     parameter  fixed, exact, start 1
 *   1 bias     parameter  fixed, exact, start 0
 *   2 period   parameter  fixed, exact, start 0.1 [s]: the period of an internal sample clock
 *   3 u        input      start 0
 *   4 y        output     gain * u + bias
 *   5 t_seen   output     currentCommunicationPoint of the last fmi2DoStep (0 before any)
 *   6 h_seen   output     communicationStepSize of the last fmi2DoStep (0 before any)
 *   7 samples  output     how many times the sample clock fired so far
 *   8 held     output     u at the last firing (sample and hold), 0 before any
 *
 * Before fmi2ExitInitializationMode, y is computed from the current u, gain and bias each
 * time it is read (so a master that exchanges values in initialisation mode sees it follow
 * its input); at fmi2ExitInitializationMode and at the end of each fmi2DoStep it is
 * computed from the inputs set before.
 *
 * The sample clock is written as generated code typically is, with an exact floating
 * compare and no tolerance: a counter k starts at 1 and fmi2DoStep(t, h) runs
 *     while (k * period <= t + h) { samples += 1; held = u; k += 1; }
 * so its outputs depend on the exact bits of t and h the master passes (the point of it).
 *
 * Variants (compile-time macros):
 *   (none)          "c_probe"
 *   RESET_IN_SETUP  "c_probe_reset_setup": fmi2SetupExperiment resets gain, bias and period
 *                   to their start values (as the 20-sim exporter does), so parameters set
 *                   right after fmi2Instantiate are lost.
 *   RESET_IN_EXIT   "c_probe_reset_exit": fmi2ExitInitializationMode resets gain to its
 *                   start value (a parameter that does not stick through initialisation).
 *   RESET_IN_STEP   "c_probe_reset_step": the first step that ends at or after t = 0.5 s
 *                   resets gain to its start value (a parameter changed during the run).
 *   BANNER          "c_probe_banner": fmi2Instantiate prints a banner on standard output
 *                   with printf (as some exporters' runtimes do), not through the logger.
 *   FAULT_SEGV, FAULT_EXIT, FAULT_ABORT, FAULT_HANG, FAULT_NAN, FAULT_ERROR
 *                   "c_probe_segv", ...: the first step that ends at or after t = 0.5 s
 *                   dereferences NULL, calls exit(3), calls abort(), never returns, outputs
 *                   y = NaN, or fails with fmi2Error and a logged reason (the faults a
 *                   master must survive and report).
 *
 * Every refused call is logged at fmi2Error with its reason. A non-finite u (at a step or
 * at the end of initialisation) or a period not > 0 puts the instance in the error state.
 */
#include <math.h>
#include <stdio.h>

#if defined(RESET_IN_SETUP) && defined(RESET_IN_EXIT)
#error "c_probe: define at most one of RESET_IN_SETUP and RESET_IN_EXIT"
#define MODEL_ID "c_probe"
#elif defined(RESET_IN_SETUP)
#define MODEL_ID "c_probe_reset_setup"
#elif defined(RESET_IN_EXIT)
#define MODEL_ID "c_probe_reset_exit"
#elif defined(BANNER)
#define MODEL_ID "c_probe_banner"
#elif defined(RESET_IN_STEP)
#define MODEL_ID "c_probe_reset_step"
#elif defined(FAULT_SEGV)
#define MODEL_ID "c_probe_segv"
#elif defined(FAULT_EXIT)
#define MODEL_ID "c_probe_exit"
#elif defined(FAULT_ABORT)
#define MODEL_ID "c_probe_abort"
#elif defined(FAULT_HANG)
#define MODEL_ID "c_probe_hang"
#elif defined(FAULT_NAN)
#define MODEL_ID "c_probe_nan"
#elif defined(FAULT_ERROR)
#define MODEL_ID "c_probe_error"
#else
#define MODEL_ID "c_probe"
#endif

/* one guid for all variants (only the modelIdentifier differs) */
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"

enum { VR_GAIN = 0, VR_BIAS, VR_PERIOD, VR_U, VR_Y, VR_T_SEEN, VR_H_SEEN, VR_SAMPLES, VR_HELD,
       N_VARS };

#define GAIN_START 1.0
#define BIAS_START 0.0
#define PERIOD_START 0.1

/* the FMI functions; what is particular to the probe are the model hooks below */
#include "fmu_common.h"

static const char *const NAMES[N_VARS] = {"gain", "bias", "period", "u", "y", "t_seen",
                                          "h_seen", "samples", "held"};

typedef struct {
    FmuBase base;   /* the callbacks, name, logging, state and time (the end of the last step) */
    double r[N_VARS];
    long k;         /* the sample clock's next tick: it fires at k * period */
} Instance;

#define BEFORE_EXIT (IN(S_INSTANTIATED) | IN(S_INITIALIZATION))

/* -- the model ---------------------------------------------------------------------------- */
static void start_parameters(Instance *m) {
    m->r[VR_GAIN] = GAIN_START;
    m->r[VR_BIAS] = BIAS_START;
    m->r[VR_PERIOD] = PERIOD_START;
}

static double output_y(const Instance *m) { return m->r[VR_GAIN] * m->r[VR_U] + m->r[VR_BIAS]; }

static fmi2Status check_input(Instance *m, const char *fn, double t) {
    if (isfinite(m->r[VR_U])) return fmi2OK;
    return error(&m->base, "%s at t = %g s: u = %g, expected a finite input", fn, t,
                 m->r[VR_U]);
}

/* -- the model hooks of fmu_common.h ------------------------------------------------------ */
static size_t model_size(void) { return sizeof (Instance); }

static void model_instantiated(FmuBase *b) {
#ifdef BANNER
    printf("c_probe runtime 1.0 (banner variant): instance %s\n", b->name);
#else
    (void)b;
#endif
}

static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    start_parameters(m);
    m->k = 1;
}

static void model_setup(FmuBase *b) {
#ifdef RESET_IN_SETUP
    start_parameters((Instance *)b);   /* what the 20-sim exporter does: parameters set before
                                          are lost */
#else
    (void)b;
#endif
}

static fmi2Status model_exit_initialization(FmuBase *b) {
    Instance *m = (Instance *)b;
#ifdef RESET_IN_EXIT
    m->r[VR_GAIN] = GAIN_START;   /* a parameter that does not stick through initialisation */
#endif
    if (!(m->r[VR_PERIOD] > 0.0) || !isfinite(m->r[VR_PERIOD]))
        return error(b, "period = %g: expected a finite value > 0 s", m->r[VR_PERIOD]);
    if (check_input(m, "fmi2ExitInitializationMode", b->time) != fmi2OK) return fmi2Error;
    m->r[VR_Y] = output_y(m);
    return fmi2OK;
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }

/* y before the end of initialisation: from the values now */
static double model_get_real(FmuBase *b, fmi2ValueReference v) {
    const Instance *m = (const Instance *)b;
    return (v == VR_Y && (BEFORE_EXIT & IN(b->state))) ? output_y(m) : m->r[v];
}

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v >= VR_Y)
        return refuse(b, "fmi2SetReal: %s is an output, it cannot be set", NAMES[v]);
    if (v <= VR_PERIOD && b->state == S_STEP_COMPLETE)
        return refuse(b, "fmi2SetReal: %s is a fixed parameter, it cannot be set after "
                      "initialisation", NAMES[v]);
    return fmi2OK;
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    if (!isfinite(t) || !(h > 0.0) || !isfinite(h))
        return refuse(b, "fmi2DoStep: from t = %g s by h = %g s, expected a finite t and a "
                      "finite h > 0", t, h);
    /* no check that t is where the last step ended: t_seen shows what the master passed */
    if (check_input(m, "fmi2DoStep", t) != fmi2OK) return fmi2Error;
    m->r[VR_T_SEEN] = t;
    m->r[VR_H_SEEN] = h;
    while (m->k * m->r[VR_PERIOD] <= t + h) {   /* exact compare, as generated code does */
        m->r[VR_SAMPLES] += 1.0;
        m->r[VR_HELD] = m->r[VR_U];
        m->k += 1;
    }
#ifdef RESET_IN_STEP
    if (t + h >= 0.5) m->r[VR_GAIN] = GAIN_START;   /* a parameter reset during the run */
#endif
#ifdef FAULT_SEGV
    if (t + h >= 0.5) *(volatile double *)0 = 1.0;
#endif
#ifdef FAULT_EXIT
    if (t + h >= 0.5) exit(3);
#endif
#ifdef FAULT_ABORT
    if (t + h >= 0.5) abort();
#endif
#ifdef FAULT_ERROR
    if (t + h >= 0.5) return error(b, "fmi2DoStep at t = %g s: the probe's model failed", t);
#endif
#ifdef FAULT_HANG
    if (t + h >= 0.5) {
        volatile int spin = 1;                      /* a step that never returns */
        while (spin) { }
    }
#endif
    m->r[VR_Y] = output_y(m);
#ifdef FAULT_NAN
    if (t + h >= 0.5) m->r[VR_Y] = NAN;
#endif
    b->time = t + h;
    return fmi2OK;
}
