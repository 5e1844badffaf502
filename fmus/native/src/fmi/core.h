/* core.h -- the FMI-version-independent instance of the eecosim native FMUs: life cycle, checked get/set by value
 * reference, checked step, FMU state as a byte copy. Used by fmi2.c and fmi3.c only. */
#ifndef EECOSIM_FMI_CORE_H
#define EECOSIM_FMI_CORE_H

#include <stddef.h>
#include "model.h"

/* The life-cycle states of both FMI versions (co-simulation). */
typedef enum {
    EE_INSTANTIATED = 1 << 0,
    EE_INITIALIZATION = 1 << 1,
    EE_STEP = 1 << 2,           /* FMI 2.0 stepComplete, FMI 3.0 Step Mode */
    EE_TERMINATED = 1 << 3,
    EE_ERROR_STATE = 1 << 4,    /* an earlier call returned Error: only get, FMU state, reset, free */
    EE_EVENT = 1 << 5           /* FMI 3.0 Event Mode (instances created with eventModeUsed) */
} ee_state;

#define EE_ANY_STATE (EE_INSTANTIATED | EE_INITIALIZATION | EE_STEP | EE_TERMINATED | EE_ERROR_STATE | EE_EVENT)

/* What an FMU state holds: the life-cycle data and the model struct (after it, model->size bytes). */
typedef struct {
    int state;
    double start_time;
    double stop_time;
    int stop_defined;
    double t_next;              /* the communication point the next step must start at */
    double last_successful_time;
    char error[240];            /* the first error since instantiation / reset (latched; "" if none) */
} ee_life;

typedef void (*ee_log_fn)(ee_instance *inst, ee_status status, const char *category, const char *message);

struct ee_instance {
    const ee_model *model;
    int fmi;                    /* 2 or 3 */
    char *name;
    int logging_on;
    ee_log_fn log;              /* the version's forwarding function */
    void *env;                  /* componentEnvironment / instanceEnvironment */
    void *logger;               /* fmi2CallbackLogger / fmi3LogMessageCallback (cast by the version file) */
    int early_return_allowed;   /* FMI 3.0 */
    int event_mode_used;        /* FMI 3.0: fmi3ExitInitializationMode enters Event Mode */
    unsigned int time_vr;       /* FMI 3.0: value reference of the independent variable time (last one + 1) */
    ee_life life;
    const char *where;          /* the FMI function a model hook runs in (prefixes the hook's log messages) */
    unsigned char *m;           /* the model struct, model->size bytes, aligned by malloc */
};

const char *ee_state_name(int fmi, int state);

/* Allocate an instance with the start values written; NULL on out of memory. */
ee_instance *ee_new(const ee_model *model, int fmi, const char *name, ee_log_fn log, void *logger, void *env,
                    int logging_on);
void ee_free(ee_instance *inst);
void ee_reset(ee_instance *inst);

/* EE_OK if inst->life.state is in `allowed`; otherwise log "<fn>: not allowed in <state> ..." and EE_ERROR. */
ee_status ee_check_state(ee_instance *inst, const char *fn, int allowed);
/* Log at EE_ERROR, enter the error state, return EE_ERROR. */
ee_status ee_fail(ee_instance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

ee_status ee_setup(ee_instance *inst, const char *fn, double start, int stop_defined, double stop);
ee_status ee_enter_init(ee_instance *inst, const char *fn);
ee_status ee_exit_init(ee_instance *inst, const char *fn);
ee_status ee_terminate(ee_instance *inst, const char *fn);

/* Get / set: `fn` names the FMI function in messages; values in the type of the variable (double, int32_t, int
 * for Boolean). All value references are checked before any value is written. */
ee_status ee_get(ee_instance *inst, const char *fn, ee_type type, const unsigned int vr[], size_t n, void *values);
ee_status ee_set(ee_instance *inst, const char *fn, ee_type type, const unsigned int vr[], size_t n,
                 const void *values);

/* One checked step; *t_reached = where it stopped (t + h unless an early return). */
ee_status ee_step(ee_instance *inst, const char *fn, double t, double h, int early_allowed, double *t_reached);

/* FMU state: a malloc'ed blob (header, life, model struct), self-describing for serialization. */
size_t ee_state_size(const ee_instance *inst);
ee_status ee_get_state(ee_instance *inst, const char *fn, void **state);
ee_status ee_set_state(ee_instance *inst, const char *fn, const void *state);
ee_status ee_free_state(ee_instance *inst, const char *fn, void **state);
ee_status ee_serialize(ee_instance *inst, const char *fn, const void *state, unsigned char *out, size_t size);
ee_status ee_deserialize(ee_instance *inst, const char *fn, const unsigned char *in, size_t size, void **state);

#endif
