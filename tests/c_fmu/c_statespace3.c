/* c_statespace3: an FMI 3.0 co-simulation FMU with array variables and Binary variables, in
 * plain C, after the Modelica Reference FMU StateSpace: der(x) = A x + B u + w e1 and
 * y = C x + D u, integrated by forward Euler over each communication step (so a master that
 * passes the same steps gets the same bits as fmpy). Arrays are passed in row-major order,
 * as the FMI 3.0 standard serialises them; a call's nValues must be the sum of the sizes of
 * the variables it names.
 *
 * Variables: 0 time; 1 n (UInt64 structural parameter, start 2: the number of states, which
 * the sizes of A [n,n], B [n,2], C [3,n] and x0 [n] refer to; it can be set only in
 * configuration mode, which a co-simulation master that never enters it leaves alone);
 * 2 A, 3 B, 4 C, 5 D [3,2], 6 x0 (Float64 parameters, fixed); 7 u [2] and 10 w (Float64
 * inputs); 8 y [3], 13 x [n], 14 xu [n,2] = x u^T and 9 energy = x . x (Float64
 * outputs); 11 blob_out (Binary output, two
 * bytes, that no master needs) and 12 blob_in (Binary input, kept as given).
 *
 * Only the functions a master needs to run it are implemented, here and in fmu3_common.h;
 * c_fmus.py generates the others, each returning fmi3Error.
 */
#define MODEL_ID "c_statespace3"
#define TOKEN "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0033}"
#define N 2          /* n: the model description's start, fixed without configuration mode */
#define M 2          /* inputs */
#define R 3          /* outputs */
#define BLOB_MAX 64

enum { VR_TIME = 0, VR_N, VR_A, VR_B, VR_C, VR_D, VR_X0, VR_U, VR_Y, VR_ENERGY, VR_W,
       VR_BLOB_OUT, VR_BLOB_IN, VR_X, VR_XU };

#include "fmu3_common.h"

struct Instance {
    Fmu3Base base;           /* base.initialised: x holds the state */
    double A[N][N], B[N][M], C[R][N], D[R][M], x0[N], u[M], x[N], w;
    unsigned char blob_in[BLOB_MAX];
    size_t blob_in_size;
};

static const unsigned char BLOB_OUT[2] = {0xCA, 0xFE};

static size_t model_size(void) { return sizeof (Instance); }

/* the values of a Float64 variable, in row-major order, and how many there are (0: none) */
static double *values_of(Instance *m, fmi3ValueReference vr, size_t *size) {
    switch (vr) {
    case VR_A: *size = N * N; return &m->A[0][0];
    case VR_B: *size = N * M; return &m->B[0][0];
    case VR_C: *size = R * N; return &m->C[0][0];
    case VR_D: *size = R * M; return &m->D[0][0];
    case VR_X0: *size = N; return m->x0;
    case VR_U: *size = M; return m->u;
    case VR_W: *size = 1; return &m->w;
    default: *size = 0; return NULL;
    }
}

static const double *state(Instance *m) { return m->base.initialised ? m->x : m->x0; }

static void outputs(Instance *m, double y[R], double *energy) {
    const double *x = state(m);
    for (int i = 0; i < R; i++) {
        y[i] = 0.0;
        for (int j = 0; j < N; j++) y[i] += m->C[i][j] * x[j];
        for (int j = 0; j < M; j++) y[i] += m->D[i][j] * m->u[j];
    }
    *energy = 0.0;
    for (int j = 0; j < N; j++) *energy += x[j] * x[j];
}

static void model_defaults(Instance *m) {
    static const double A[N][N] = {{-1.0, 0.5}, {-0.25, -2.0}};
    static const double C[R][N] = {{1.0, 0.0}, {0.0, 1.0}, {1.0, 1.0}};
    static const double D[R][M] = {{0.0, 0.0}, {0.0, 0.0}, {0.5, -0.5}};
    memcpy(m->A, A, sizeof A);
    m->B[0][0] = m->B[1][1] = 1.0;
    memcpy(m->C, C, sizeof C);
    memcpy(m->D, D, sizeof D);
    m->x0[0] = 1.0;
    m->x0[1] = -1.0;
    m->blob_in_size = 1;
}

static fmi3Status model_exit_initialization(Instance *m) {
    memcpy(m->x, m->x0, sizeof m->x);
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    size_t k = 0, size;
    for (size_t i = 0; i < nvr; i++) {             /* check all first: a refused call sets none */
        double *at = values_of(m, vr[i], &size);
        if (!at) return refuse(m, "fmi3SetFloat64: no Float64 variable to set by this value "
                               "reference (y, energy and time cannot be set)");
        if (m->base.initialised && vr[i] != VR_U && vr[i] != VR_W)
            return refuse(m, "fmi3SetFloat64: a fixed parameter cannot be set after "
                          "initialisation");
        k += size;
    }
    if (k != nValues) return refuse(m, "fmi3SetFloat64: nValues is not the sum of the sizes "
                                    "of the variables");
    k = 0;
    for (size_t i = 0; i < nvr; i++) {
        double *at = values_of(m, vr[i], &size);
        memcpy(at, values + k, size * sizeof (double));
        k += size;
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    double y[R], energy, xu[N][M];
    size_t k = 0, size;
    outputs(m, y, &energy);
    for (int i = 0; i < N; i++)
        for (int j = 0; j < M; j++) xu[i][j] = state(m)[i] * m->u[j];
    for (size_t i = 0; i < nvr; i++) {
        const double *at;
        if (vr[i] == VR_Y) { at = y; size = R; }
        else if (vr[i] == VR_ENERGY) { at = &energy; size = 1; }
        else if (vr[i] == VR_TIME) { at = &m->base.time; size = 1; }
        else if (vr[i] == VR_X) { at = state(m); size = N; }
        else if (vr[i] == VR_XU) { at = &xu[0][0]; size = N * M; }
        else at = values_of(m, vr[i], &size);
        if (!at) return refuse(m, "fmi3GetFloat64: no Float64 variable by this value reference");
        if (k + size > nValues) return refuse(m, "fmi3GetFloat64: nValues is less than the sum "
                                              "of the sizes of the variables");
        memcpy(values + k, at, size * sizeof (double));
        k += size;
    }
    if (k != nValues) return refuse(m, "fmi3GetFloat64: nValues is not the sum of the sizes "
                                    "of the variables");
    return fmi3OK;
}

ONE_SCALAR_GETTER(fmi3GetUInt64, fmi3UInt64, VR_N, N)

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3UInt64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)values; (void)nValues;
    return refuse(instance, "fmi3SetUInt64: n is a structural parameter, set only in "
                  "configuration mode");
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    Instance *m = instance;
    if (scalars(m, "fmi3GetBinary", nvr, nValues) != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_BLOB_OUT) { values[i] = BLOB_OUT; valueSizes[i] = sizeof BLOB_OUT; }
        else if (vr[i] == VR_BLOB_IN) { values[i] = m->blob_in; valueSizes[i] = m->blob_in_size; }
        else return refuse(m, "fmi3GetBinary: no such value reference");
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    Instance *m = instance;
    if (scalars(m, "fmi3SetBinary", nvr, nValues) != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_BLOB_IN) return refuse(m, "fmi3SetBinary: only blob_in can be set");
        if (valueSizes[i] > BLOB_MAX) return refuse(m, "fmi3SetBinary: blob_in too long");
        memcpy(m->blob_in, values[i], valueSizes[i]);
        m->blob_in_size = valueSizes[i];
    }
    return fmi3OK;
}

static fmi3Status model_do_step(Instance *m, double t, double h, fmi3Boolean *terminate,
                                fmi3Float64 *last) {
    double dx[N];
    (void)terminate;
    for (int i = 0; i < N; i++) {
        dx[i] = i == 0 ? m->w : 0.0;
        for (int j = 0; j < N; j++) dx[i] += m->A[i][j] * m->x[j];
        for (int j = 0; j < M; j++) dx[i] += m->B[i][j] * m->u[j];
    }
    for (int i = 0; i < N; i++) m->x[i] += h * dx[i];
    m->base.time = t + h;
    *last = m->base.time;
    return fmi3OK;
}
