/* c_steps: a hand-written FMI 2.0 co-simulation FMU that shows which input value a master
 * applied at each step: its Real, Integer and Boolean inputs are copied to outputs and
 * summed over the steps. tests/test_csv_inputs.py drives it with CSV series (step changes
 * written as repeated time rows, files that end before the stop time) through this master
 * and through fmpy.simulate_fmu(input=...), and compares every output row.
 *
 * Variables (value references by type):
 *   Real     0 u      input, continuous      2 y_u    output: u
 *            1 ud     input, discrete        3 y_ud   output: ud
 *                                            4 int_u  output: the sum of u * h over steps
 *                                            5 int_ud output: the sum of ud * h
 *   Integer  0 k      input, discrete        1 y_k    output: k
 *                                            2 sum_k  output: the sum of k over steps
 *                                            3 n_b    output: the steps taken with b true
 *   Boolean  0 b      input, discrete        1 y_b    output: b
 *
 * The copies follow the inputs until fmi2ExitInitializationMode (so the value a master
 * sets in initialisation mode is visible in the first row whenever it reads it); after
 * that they are the inputs that were set before the last fmi2DoStep. The sums start at 0.
 * canHandleVariableCommunicationStepSize is false: fmpy then steps on its regular grid
 * only (it would otherwise insert a step at every input event).
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}"

enum { R_U = 0, R_UD, R_Y_U, R_Y_UD, R_INT_U, R_INT_UD, N_R };
enum { I_K = 0, I_Y_K, I_SUM_K, I_N_B, N_I };
enum { B_B = 0, B_Y_B, N_B };

typedef struct {
    fmi2CallbackFunctions cb;
    int initialised;        /* after fmi2ExitInitializationMode */
    double r[N_R];
    int i[N_I];
    int b[N_B];
} Instance;

static void copies(Instance *m) {
    m->r[R_Y_U] = m->r[R_U];
    m->r[R_Y_UD] = m->r[R_UD];
    m->i[I_Y_K] = m->i[I_K];
    m->b[B_Y_B] = m->b[B_B];
}

static fmi2Status refuse(Instance *m, const char *what) {
    if (m && m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, "c_steps", fmi2Error, "logStatusError",
                     "%s", what);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *f,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Instance *m;
    (void)name; (void)resources; (void)visible; (void)logging;
    if (!f || type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *f;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    (void)c; (void)td; (void)tol; (void)t0; (void)sd; (void)t1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    copies(m);
    m->initialised = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return refuse(c, "fmi2Reset: not supported"); }

/* getters: the copies follow the inputs before the end of initialisation */
#define GETTER(fn, T, arr, n)                                                            \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T v[]) { \
        Instance *m = c;                                                                 \
        size_t k;                                                                        \
        if (!m->initialised) copies(m);                                                  \
        for (k = 0; k < nvr; k++) {                                                      \
            if (vr[k] >= n) return refuse(m, #fn ": no such value reference");          \
            v[k] = m->arr[vr[k]];                                                        \
        }                                                                                \
        return fmi2OK;                                                                   \
    }
GETTER(fmi2GetReal, fmi2Real, r, N_R)
GETTER(fmi2GetInteger, fmi2Integer, i, N_I)
GETTER(fmi2GetBoolean, fmi2Boolean, b, N_B)

/* setters: inputs only (the first value references of each type) */
#define SETTER(fn, T, arr, n_in)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const T v[]) { \
        Instance *m = c;                                                                  \
        size_t k;                                                                         \
        for (k = 0; k < nvr; k++)                                                         \
            if (vr[k] >= n_in) return refuse(m, #fn ": only inputs can be set");         \
        for (k = 0; k < nvr; k++) m->arr[vr[k]] = v[k];                                   \
        return fmi2OK;                                                                    \
    }
SETTER(fmi2SetReal, fmi2Real, r, 2)
SETTER(fmi2SetInteger, fmi2Integer, i, 1)
SETTER(fmi2SetBoolean, fmi2Boolean, b, 1)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse(c, "fmi2GetString: no String variable") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse(c, "fmi2SetString: no String variable") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Instance *m = c;
    (void)t; (void)noSet;
    m->r[R_INT_U] += m->r[R_U] * h;
    m->r[R_INT_UD] += m->r[R_UD] * h;
    m->i[I_SUM_K] += m->i[I_K];
    m->i[I_N_B] += m->b[B_B] ? 1 : 0;
    copies(m);
    return fmi2OK;
}

/* -- not supported ------------------------------------------------------------------------ */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return refuse(c, "not supported");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s; return refuse(c, "not supported");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return refuse(c, "not supported");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n; return refuse(c, "not supported");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return refuse(c, "not supported");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b; (void)n; (void)s; return refuse(c, "not supported");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[],
                                        size_t na, const fmi2ValueReference b[], size_t nb,
                                        const fmi2Real da[], fmi2Real db[]) {
    (void)a; (void)na; (void)b; (void)nb; (void)da; (void)db;
    return refuse(c, "not supported");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return refuse(c, "not supported");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return refuse(c, "not supported");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return refuse(c, "not supported"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
