/* model.h: what the shared FMI layer needs of one of our models, and the instance it keeps.
 *
 * The layout is the Modelica Reference FMUs': one model's code (its generated config.h and
 * model.c, and the object code of its compiled step) beside one FMI layer shared by every
 * model (cosimulation.c, and fmi2Functions.c or fmi3Functions.c for the FMI version the
 * binary is built for).
 *
 * A model is its compiled step (orthoglide.steps): one function over four arrays of
 * doubles, the parameters p, the state x, the inputs u and the outputs y,
 *
 *     int model_step(long long op, double *p, double *x, double *u, double *y,
 *                    double t, double h);
 *
 * op = MODEL_INIT sets the state from p and u and computes the outputs at the start time
 * (it may be called again: it starts over), op = MODEL_STEP advances over [t, t + h]. It
 * returns 0, or the code of a failure whose message is model_messages[code], a printf
 * format of the first values of x[1..9]. Every variable is one entry of p, u or y:
 * model_variables[], in the order of the FMI 2.0 value references (FMI 3.0 numbers them
 * from 1; its value reference 0 is the time).
 *
 * config.h (generated) defines MODEL_IDENTIFIER, INSTANTIATION_TOKEN, MODEL_NAME, N_P,
 * N_X, N_U, N_Y and N_VARIABLES.
 */
#ifndef ORTHOGLIDE_MODEL_H
#define ORTHOGLIDE_MODEL_H

#include <stdarg.h>
#include <stddef.h>

#include "config.h"

#define MODEL_INIT 0
#define MODEL_STEP 1
#define MODEL_REPORT 10          /* x[0]: the failure's code, x[1..9]: its values */

#define HIDDEN __attribute__((visibility("hidden")))

typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_STRING } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT } Causality;

typedef struct {
    const char *name;
    VariableType type;
    Causality causality;
    int index;                      /* its place in p, u or y (by causality) */
    double start;                   /* a String's: the index of its start among choices */
    const char *const *choices;     /* a String's allowed values, NULL-terminated */
} Variable;

HIDDEN extern const Variable model_variables[N_VARIABLES];
HIDDEN extern const char *const model_messages[];   /* by code; NULL where none */
HIDDEN extern const int model_n_messages;
HIDDEN int model_step(long long op, double *p, double *x, double *u, double *y, double t,
                      double h);

/* set by the runtime functions the compiled step's error path calls (numba_runtime.c): the
   step raised instead of returning a status (a bug: steps are written not to) */
HIDDEN extern __thread int model_raised;

/* -- the instance the FMI layers share (cosimulation.c) ----------------------------------- */
typedef enum {
    STATE_INSTANTIATED,     /* after instantiation or reset */
    STATE_INITIALIZATION,   /* between entering and exiting initialisation mode */
    STATE_STEP,             /* initialised: stepping */
    STATE_TERMINATED,
    STATE_ERROR             /* a call failed: only getters, reset and free */
} State;

typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

struct Instance;
/* the FMI version's logger: status and message (the category is derived from the status) */
typedef void (*LogFunction)(struct Instance *inst, Status status, const char *message);

typedef struct Instance {
    char *name;
    LogFunction log;
    void *env;                      /* the FMI layer's callbacks and environment */
    void *env2;
    int logging_on;
    State state;
    double time;                    /* the current communication point */
    int dirty;                      /* a value was set in initialisation mode */
    int initialised;                /* the outputs in y are those of the values set */
    double p[N_P > 0 ? N_P : 1];
    double u[N_U > 0 ? N_U : 1];
    double y[N_Y > 0 ? N_Y : 1];
    double *x;                      /* N_X values */
} Instance;

HIDDEN Instance *instance_new(const char *name, LogFunction log, void *env, void *env2,
                              int logging_on);
HIDDEN void instance_free(Instance *inst);
HIDDEN void instance_reset(Instance *inst);
HIDDEN void log_message(Instance *inst, Status status, const char *format, ...)
    __attribute__((format(printf, 3, 4)));
HIDDEN Status instance_enter_initialization(Instance *inst, double start_time);
HIDDEN Status instance_exit_initialization(Instance *inst);
HIDDEN Status instance_step(Instance *inst, double t, double h, const char *function);
HIDDEN Status instance_terminate(Instance *inst);
HIDDEN int allowed(Instance *inst, unsigned states, const char *function);

/* the FMU state (FMI 2.0 and 3.0 alike): a copy of the instance's values, of
   instance_state_size() bytes, which is also its serialised form */
HIDDEN size_t instance_state_size(void);
/* the instance's values copied into `into`, or into a new state if it is NULL (returns
   it; NULL: out of memory) */
HIDDEN void *instance_save(const Instance *inst, void *into);
HIDDEN void instance_restore(Instance *inst, const void *saved);
/* the state of `bytes` (instance_state_size() of them) copied into `into`, or into a new
   state if it is NULL (returns it; NULL: out of memory) */
HIDDEN void *instance_state_copy(void *into, const void *bytes);

/* value access by index into model_variables (the FMI layer maps its value references) */
HIDDEN Status get_real(Instance *inst, size_t k, double *value, const char *function);
HIDDEN Status set_real(Instance *inst, size_t k, double value, const char *function);
HIDDEN Status get_integer(Instance *inst, size_t k, int *value, const char *function);
HIDDEN Status set_integer(Instance *inst, size_t k, int value, const char *function);
HIDDEN Status get_string(Instance *inst, size_t k, const char **value, const char *function);
HIDDEN Status set_string(Instance *inst, size_t k, const char *value, const char *function);

#define IN(s) (1u << (s))

#endif
