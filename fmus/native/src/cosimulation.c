/* cosimulation.c: the instance of one of our models, shared by the FMI 2.0 and FMI 3.0
 * layers: its life cycle, its values, initialisation and steps over the compiled step of
 * model.h, and the messages of its failures.
 *
 * Initialisation: in initialisation mode the outputs are computed from the parameters and
 * inputs set so far whenever one is read after a value was set (a master that exchanges
 * values there, as libcosim and ecos do, reads outputs before initialisation ends); a
 * failure there is not reported, as an upstream value may still be at its start value.
 * Leaving initialisation mode computes them once more, and a failure then is the error.
 *
 * Values: a parameter (variability fixed) may be set before initialisation ends, an input
 * at any time before the instance terminates, an output never. Every refused call and
 * every failure of the model is logged at error level with its reason, and the instance
 * goes to the error state, where only getters, reset and free are allowed.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

static const char *const STATE_NAMES[] = {"instantiated", "initialization mode",
                                          "step mode", "terminated", "error"};

void log_message(Instance *inst, Status status, const char *format, ...) {
    char buf[2048];
    va_list args;
    if (!inst || !inst->log) return;
    if (status < STATUS_WARNING && !inst->logging_on) return;
    va_start(args, format);
    vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    inst->log(inst, status, buf);
}

int allowed(Instance *inst, unsigned states, const char *function) {
    if (!inst) return 0;
    if (IN(inst->state) & states) return 1;
    log_message(inst, STATUS_ERROR, "%s: not allowed in %s", function,
                STATE_NAMES[inst->state]);
    return 0;
}

static void start_values(Instance *inst) {
    size_t k;
    for (k = 0; k < N_VARIABLES; k++) {
        const Variable *v = &model_variables[k];
        double *arr = v->causality == CAUSALITY_PARAMETER ? inst->p
                    : v->causality == CAUSALITY_INPUT ? inst->u : inst->y;
        arr[v->index] = v->start;
    }
    memset(inst->x, 0, sizeof(double) * (N_X > 0 ? N_X : 1));
}

Instance *instance_new(const char *name, LogFunction log, void *env, void *env2,
                       int logging_on) {
    Instance *inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->x = calloc(N_X > 0 ? N_X : 1, sizeof(double));
    inst->name = malloc(strlen(name ? name : "") + 1);
    if (!inst->x || !inst->name) {
        free(inst->x);
        free(inst->name);
        free(inst);
        return NULL;
    }
    strcpy(inst->name, name ? name : "");
    inst->log = log;
    inst->env = env;
    inst->env2 = env2;
    inst->logging_on = logging_on;
    instance_reset(inst);
    return inst;
}

void instance_free(Instance *inst) {
    if (!inst) return;
    free(inst->x);
    free(inst->name);
    free(inst);
}

void instance_reset(Instance *inst) {
    start_values(inst);
    inst->state = STATE_INSTANTIATED;
    inst->time = 0.0;
    inst->dirty = 1;
    inst->initialised = 0;
}

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
/* the failure the model reported in its state (x[0]: its code) */
static void report(Instance *inst, int code, const char *during) {
    const double *r = inst->x;
    char text[1024];
    if (code > 0 && code < model_n_messages && model_messages[code]) {
        snprintf(text, sizeof text, model_messages[code], r[1], r[2], r[3], r[4], r[5],
                 r[6], r[7], r[8], r[9]);
    } else {
        snprintf(text, sizeof text, "%s: failure %d", MODEL_NAME, code);
    }
    log_message(inst, STATUS_ERROR, "%s%s", during, text);
}
#pragma GCC diagnostic pop

/* one call of the compiled step: 0, the model's failure code, or -1 if it raised */
static int call(Instance *inst, long long op, double t, double h) {
    int code = model_step(op, inst->p, inst->x, inst->u, inst->y, t, h);
    if (model_raised) {
        model_raised = 0;
        return -1;
    }
    return code;
}

static void raised(Instance *inst, const char *function) {
    log_message(inst, STATUS_ERROR, "%s: the compiled step of %s raised an error instead of "
                "returning a status (a bug of the model: please report it)", function,
                MODEL_NAME);
}

/* in initialisation mode: the outputs of the values set so far (a failure is not one yet) */
static void refresh(Instance *inst) {
    if (inst->state == STATE_INITIALIZATION && inst->dirty) {
        inst->dirty = 0;
        inst->initialised = call(inst, MODEL_INIT, inst->time, 0.0) == 0;
    }
}

Status instance_enter_initialization(Instance *inst, double start_time) {
    inst->time = start_time;
    inst->state = STATE_INITIALIZATION;
    inst->dirty = 1;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *inst) {
    int code = call(inst, MODEL_INIT, inst->time, 0.0);
    inst->dirty = 0;
    if (code != 0) {
        if (code < 0) raised(inst, "exiting initialisation mode");
        else report(inst, code, "");
        inst->state = STATE_ERROR;
        return STATUS_ERROR;
    }
    inst->initialised = 1;
    inst->state = STATE_STEP;
    return STATUS_OK;
}

Status instance_step(Instance *inst, double t, double h, const char *function) {
    int code;
    if (!(h > 0.0)) {
        log_message(inst, STATUS_ERROR, "%s: the communication step size is %.17g s: "
                    "expected a value > 0", function, h);
        inst->state = STATE_ERROR;
        return STATUS_ERROR;
    }
    if (fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t))) {
        log_message(inst, STATUS_ERROR, "%s: the communication point is %.17g s but the "
                    "instance is at %.17g s (it cannot go back or skip time)", function, t,
                    inst->time);
        inst->state = STATE_ERROR;
        return STATUS_ERROR;
    }
    code = call(inst, MODEL_STEP, t, h);
    if (code != 0) {
        if (code < 0) raised(inst, function);
        else report(inst, code, "");
        inst->state = STATE_ERROR;
        return STATUS_ERROR;
    }
    inst->time = t + h;
    return STATUS_OK;
}

Status instance_terminate(Instance *inst) {
    inst->state = STATE_TERMINATED;
    return STATUS_OK;
}

/* -- values --------------------------------------------------------------------------- */
static const unsigned GET_STATES = IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) |
                                   IN(STATE_STEP) | IN(STATE_TERMINATED) | IN(STATE_ERROR);

static const char *const TYPE_NAMES[] = {"Real", "Integer", "String"};

static const Variable *variable(Instance *inst, size_t k, VariableType type,
                                const char *function) {
    const Variable *v;
    if (k >= N_VARIABLES) {
        log_message(inst, STATUS_ERROR, "%s: no variable has the value reference given "
                    "(%zu variables)", function, (size_t)N_VARIABLES);
        return NULL;
    }
    v = &model_variables[k];
    if (v->type != type) {
        log_message(inst, STATUS_ERROR, "%s: %s is a %s variable, not a %s one", function,
                    v->name, TYPE_NAMES[v->type], TYPE_NAMES[type]);
        return NULL;
    }
    return v;
}

static double *slot(Instance *inst, const Variable *v) {
    return v->causality == CAUSALITY_PARAMETER ? &inst->p[v->index]
         : v->causality == CAUSALITY_INPUT ? &inst->u[v->index] : &inst->y[v->index];
}

static const Variable *for_get(Instance *inst, size_t k, VariableType type,
                               const char *function) {
    const Variable *v = variable(inst, k, type, function);
    if (!v) return NULL;
    if (v->causality == CAUSALITY_OUTPUT) {
        if (inst->state == STATE_INSTANTIATED) {
            log_message(inst, STATUS_ERROR, "%s: the output %s is not computed before "
                        "initialisation mode", function, v->name);
            return NULL;
        }
        refresh(inst);
    }
    return v;
}

static const Variable *for_set(Instance *inst, size_t k, VariableType type,
                               const char *function) {
    const Variable *v = variable(inst, k, type, function);
    if (!v) return NULL;
    if (v->causality == CAUSALITY_OUTPUT) {
        log_message(inst, STATUS_ERROR, "%s: %s is an output: it cannot be set", function,
                    v->name);
        return NULL;
    }
    if (v->causality == CAUSALITY_PARAMETER && inst->state != STATE_INSTANTIATED &&
            inst->state != STATE_INITIALIZATION) {
        log_message(inst, STATUS_ERROR, "%s: %s is a fixed parameter: it can be set only "
                    "before initialisation ends (now in %s)", function, v->name,
                    STATE_NAMES[inst->state]);
        return NULL;
    }
    if (inst->state == STATE_TERMINATED || inst->state == STATE_ERROR) {
        log_message(inst, STATUS_ERROR, "%s: %s cannot be set in %s", function, v->name,
                    STATE_NAMES[inst->state]);
        return NULL;
    }
    inst->dirty = 1;
    return v;
}

Status get_real(Instance *inst, size_t k, double *value, const char *function) {
    const Variable *v;
    if (!allowed(inst, GET_STATES, function)) return STATUS_ERROR;
    v = for_get(inst, k, TYPE_REAL, function);
    if (!v) return STATUS_ERROR;
    *value = *slot(inst, v);
    return STATUS_OK;
}

Status set_real(Instance *inst, size_t k, double value, const char *function) {
    const Variable *v = for_set(inst, k, TYPE_REAL, function);
    if (!v) return STATUS_ERROR;
    *slot(inst, v) = value;
    return STATUS_OK;
}

Status get_integer(Instance *inst, size_t k, int *value, const char *function) {
    const Variable *v;
    if (!allowed(inst, GET_STATES, function)) return STATUS_ERROR;
    v = for_get(inst, k, TYPE_INTEGER, function);
    if (!v) return STATUS_ERROR;
    *value = (int)*slot(inst, v);
    return STATUS_OK;
}

Status set_integer(Instance *inst, size_t k, int value, const char *function) {
    const Variable *v = for_set(inst, k, TYPE_INTEGER, function);
    if (!v) return STATUS_ERROR;
    *slot(inst, v) = (double)value;
    return STATUS_OK;
}

Status get_string(Instance *inst, size_t k, const char **value, const char *function) {
    const Variable *v;
    int i;
    if (!allowed(inst, GET_STATES, function)) return STATUS_ERROR;
    v = for_get(inst, k, TYPE_STRING, function);
    if (!v) return STATUS_ERROR;
    i = (int)*slot(inst, v);
    *value = v->choices[i];
    return STATUS_OK;
}

Status set_string(Instance *inst, size_t k, const char *value, const char *function) {
    const Variable *v = for_set(inst, k, TYPE_STRING, function);
    char choices[512];
    size_t used = 0;
    int i;
    if (!v) return STATUS_ERROR;
    for (i = 0; v->choices[i]; i++) {
        if (value && strcmp(value, v->choices[i]) == 0) {
            *slot(inst, v) = (double)i;
            return STATUS_OK;
        }
        used += (size_t)snprintf(choices + used, used < sizeof choices ? sizeof choices - used
                                 : 0, "%s%s", i ? ", " : "", v->choices[i]);
        if (used >= sizeof choices) used = sizeof choices - 1;
    }
    log_message(inst, STATUS_ERROR, "%s: %s: expected one of %s instead of '%s'", function,
                v->name, choices, value ? value : "(null)");
    return STATUS_ERROR;
}


/* -- the FMU state: a copy of the instance's values --------------------------------------- */
typedef struct {
    State state;
    double time;
    int dirty, initialised;
    double p[N_P > 0 ? N_P : 1], u[N_U > 0 ? N_U : 1], y[N_Y > 0 ? N_Y : 1];
    double x[N_X > 0 ? N_X : 1];
} Saved;

size_t instance_state_size(void) { return sizeof(Saved); }

void *instance_save(const Instance *inst, void *into) {
    Saved *s = into ? (Saved *)into : malloc(sizeof(Saved));
    if (!s) return NULL;
    s->state = inst->state;
    s->time = inst->time;
    s->dirty = inst->dirty;
    s->initialised = inst->initialised;
    memcpy(s->p, inst->p, sizeof s->p);
    memcpy(s->u, inst->u, sizeof s->u);
    memcpy(s->y, inst->y, sizeof s->y);
    memcpy(s->x, inst->x, sizeof s->x);
    return s;
}

void instance_restore(Instance *inst, const void *saved) {
    const Saved *s = (const Saved *)saved;
    inst->state = s->state;
    inst->time = s->time;
    inst->dirty = s->dirty;
    inst->initialised = s->initialised;
    memcpy(inst->p, s->p, sizeof s->p);
    memcpy(inst->u, s->u, sizeof s->u);
    memcpy(inst->y, s->y, sizeof s->y);
    memcpy(inst->x, s->x, sizeof s->x);
}

void *instance_state_copy(void *into, const void *bytes) {
    void *s = into ? into : malloc(sizeof(Saved));
    if (s) memcpy(s, bytes, sizeof(Saved));
    return s;
}
