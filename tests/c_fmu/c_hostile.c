/* c_hostile: a hand-written FMI 2.0 co-simulation FMU that misbehaves in its step, in the
 * way and at the time its parameters say: the faults an isolated FMU's process can commit
 * against its master (tests/test_hangs.py). tests/c_fmus.py compiles it and packs it with
 * c_hostile.xml.
 *
 * Variables (value references; all Real):
 *   0 fault   parameter  fixed, exact, start 0: what the first step that ends at or after
 *                        `at` does (FAULT_* below)
 *   1 at      parameter  fixed, exact, start 0.5 [s]
 *   2 fd_max  parameter  fixed, exact, start 64: the highest file descriptor junk goes to
 *   3 u       input      start 0
 *   4 y       output     u (from the inputs set before each step)
 *
 * A spin ignores SIGTERM first (only SIGKILL ends it); junk is a line of text written to
 * every descriptor from 3 to fd_max (whatever the process has open there: the channel to
 * its master among them). Before its fault, the step creates the file the environment
 * variable C_HOSTILE_MARK names, if it is set (so that a test knows the fault has begun).
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#define MODEL_ID "c_hostile"
#define GUID "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0005}"

enum { VR_FAULT = 0, VR_AT, VR_FD_MAX, VR_U, VR_Y, N_VARS };

enum { FAULT_NONE = 0,
       FAULT_SPIN = 1,        /* never return, busy, SIGTERM ignored */
       FAULT_JUNK_SPIN = 2,   /* junk on the descriptors, then spin */
       FAULT_JUNK = 3 };      /* junk on the descriptors, then return as usual */

#include "fmu_common.h"

typedef struct {
    FmuBase base;
    double r[N_VARS];
} Instance;

static size_t model_size(void) { return sizeof (Instance); }
static void model_instantiated(FmuBase *b) { (void)b; }
static void model_setup(FmuBase *b) { (void)b; }

static void model_defaults(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_AT] = 0.5;
    m->r[VR_FD_MAX] = 64.0;
}

static fmi2Status model_exit_initialization(FmuBase *b) {
    Instance *m = (Instance *)b;
    m->r[VR_Y] = m->r[VR_U];
    return fmi2OK;
}

static double *model_reals(FmuBase *b) { return ((Instance *)b)->r; }
static double model_get_real(FmuBase *b, fmi2ValueReference v) { return ((Instance *)b)->r[v]; }

static fmi2Status model_check_set(FmuBase *b, fmi2ValueReference v) {
    if (v == VR_Y) return refuse(b, "fmi2SetReal: y is an output, it cannot be set");
    if (v < VR_U && b->state == S_STEP_COMPLETE)
        return refuse(b, "fmi2SetReal: a fixed parameter cannot be set after initialisation");
    return fmi2OK;
}

static void junk(int fd_max) {
    static const char line[] = "JUNK: c_hostile writes this on every descriptor\n";
    int fd;
    for (fd = 3; fd <= fd_max; fd++)
        if (write(fd, line, sizeof line - 1) < 0) { /* not open, or not for writing */ }
}

static void mark(void) {
    const char *path = getenv("C_HOSTILE_MARK");
    FILE *f = path ? fopen(path, "w") : NULL;
    if (f) fclose(f);
}

static void spin(void) {
    volatile int forever = 1;
    signal(SIGTERM, SIG_IGN);
    while (forever) { }
}

static fmi2Status model_do_step(FmuBase *b, double t, double h) {
    Instance *m = (Instance *)b;
    int fault = (int)m->r[VR_FAULT];
    if (t + h >= m->r[VR_AT] && fault != FAULT_NONE) {
        mark();
        if (fault == FAULT_JUNK || fault == FAULT_JUNK_SPIN) junk((int)m->r[VR_FD_MAX]);
        if (fault == FAULT_SPIN || fault == FAULT_JUNK_SPIN) spin();
    }
    m->r[VR_Y] = m->r[VR_U];
    b->time = t + h;
    return fmi2OK;
}
