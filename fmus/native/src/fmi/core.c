/* core.c -- the FMI-version-independent part of the eecosim native FMUs (see core.h, model.h).
 *
 * Every entry point checks the life-cycle state first, then its arguments; a refused call logs a message that
 * names the function, the variable (name and value reference) or the value, and what was expected, enters the
 * error state and returns EE_ERROR. From the error state only getters, FMU state functions, reset and free are
 * allowed; fmi?SetFMUState restores a state saved before and leaves the error state. */
#include "core.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EE_MSG 1024

const char *ee_repr(double v, char buf[32]) {
    int prec;
    if (isnan(v)) { strcpy(buf, "nan"); return buf; }
    if (isinf(v)) { strcpy(buf, v > 0 ? "inf" : "-inf"); return buf; }
    for (prec = 15; prec <= 17; prec++) {
        snprintf(buf, 32, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) break;
    }
    if (!strpbrk(buf, ".eni")) strcat(buf, ".0");
    return buf;
}

const char *ee_state_name(int fmi, int state) {
    switch (state) {
    case EE_INSTANTIATED: return "Instantiated";
    case EE_INITIALIZATION: return "Initialization Mode";
    case EE_STEP: return fmi == 2 ? "Step Mode (stepComplete)" : "Step Mode";
    case EE_TERMINATED: return "Terminated";
    case EE_ERROR_STATE: return "Error";
    case EE_EVENT: return "Event Mode";
    default: return "unknown";
    }
}

static void ee_log_raw(ee_instance *inst, ee_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void vlog(ee_instance *inst, ee_status status, const char *fmt, va_list ap) {
    char msg[EE_MSG];
    const char *cat;
    if (!inst) return;
    if (status == EE_OK && !inst->logging_on) return;
    vsnprintf(msg, sizeof msg, fmt, ap);
    if (status >= EE_ERROR && !inst->life.error[0]) {     /* latch the first error */
        strncpy(inst->life.error, msg, sizeof inst->life.error - 1);
        inst->life.error[sizeof inst->life.error - 1] = '\0';
    }
    if (!inst->log) return;
    switch (status) {
    case EE_OK: cat = "logAll"; break;
    case EE_WARNING: cat = "logStatusWarning"; break;
    case EE_DISCARD: cat = "logStatusDiscard"; break;
    case EE_ERROR: cat = "logStatusError"; break;
    default: cat = "logStatusFatal"; break;
    }
    inst->log(inst, status, cat, msg);
}

/* for the model hooks: their messages are prefixed with the FMI function they run in */
void ee_log(ee_instance *inst, ee_status status, const char *fmt, ...) {
    char msg[EE_MSG];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (inst && inst->where) ee_log_raw(inst, status, "%s: %s", inst->where, msg);
    else ee_log_raw(inst, status, "%s", msg);
}

static void ee_log_raw(ee_instance *inst, ee_status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(inst, status, fmt, ap);
    va_end(ap);
}

ee_status ee_fail(ee_instance *inst, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(inst, EE_ERROR, fmt, ap);
    va_end(ap);
    inst->life.state = EE_ERROR_STATE;
    return EE_ERROR;
}

static const char *allowed_names(int fmi, int allowed, char *buf, size_t n) {
    static const int order[] = {EE_INSTANTIATED, EE_INITIALIZATION, EE_EVENT, EE_STEP, EE_TERMINATED, EE_ERROR_STATE};
    size_t k;
    buf[0] = '\0';
    for (k = 0; k < sizeof order / sizeof order[0]; k++) {
        int s = order[k];
        if (!(allowed & s)) continue;
        if (fmi == 2 && s == EE_EVENT) continue;
        if (buf[0]) strncat(buf, " or ", n - strlen(buf) - 1);
        strncat(buf, ee_state_name(fmi, s), n - strlen(buf) - 1);
    }
    return buf;
}

ee_status ee_check_state(ee_instance *inst, const char *fn, int allowed) {
    char names[200];
    if (inst->life.state & allowed) return EE_OK;
    if (inst->life.state == EE_ERROR_STATE)
        return ee_fail(inst, "%s: expected %s but was Error (after: %s; reset the instance or restore an FMU state)",
                       fn, allowed_names(inst->fmi, allowed, names, sizeof names), inst->life.error);
    return ee_fail(inst, "%s: expected %s but was %s", fn, allowed_names(inst->fmi, allowed, names, sizeof names),
                   ee_state_name(inst->fmi, inst->life.state));
}

static void write_starts(ee_instance *inst) {
    const ee_model *mo = inst->model;
    size_t i;
    memset(inst->m, 0, mo->size);
    for (i = 0; i < mo->n_variables; i++) {
        const ee_variable *v = &mo->variables[i];
        unsigned char *p = inst->m + v->offset;
        if (v->type == EE_FLOAT64) *(double *)p = v->start;
        else if (v->type == EE_INT32) *(int32_t *)p = (int32_t)v->start;
        else *(int *)p = v->start != 0.0;
    }
    if (mo->reset) mo->reset(inst->m);
    memset(&inst->life, 0, sizeof inst->life);
    inst->life.state = EE_INSTANTIATED;
    inst->life.last_successful_time = 0.0;
}

ee_instance *ee_new(const ee_model *model, int fmi, const char *name, ee_log_fn log, void *logger, void *env,
                    int logging_on) {
    size_t i;
    ee_instance *inst = (ee_instance *)calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->model = model;
    inst->fmi = fmi;
    inst->log = log;
    inst->logger = logger;
    inst->env = env;
    inst->logging_on = logging_on;
    inst->name = (char *)malloc(strlen(name ? name : "") + 1);
    inst->m = (unsigned char *)malloc(model->size ? model->size : 1);
    if (!inst->name || !inst->m) { ee_free(inst); return NULL; }
    strcpy(inst->name, name ? name : "");
    for (i = 0; i < model->n_variables; i++)
        if (model->variables[i].vr >= inst->time_vr) inst->time_vr = model->variables[i].vr + 1;
    write_starts(inst);
    return inst;
}

void ee_free(ee_instance *inst) {
    if (!inst) return;
    free(inst->name);
    free(inst->m);
    free(inst);
}

void ee_reset(ee_instance *inst) { write_starts(inst); }

ee_status ee_setup(ee_instance *inst, const char *fn, double start, int stop_defined, double stop) {
    char a[32], b[32];
    if (ee_check_state(inst, fn, EE_INSTANTIATED)) return EE_ERROR;
    if (!isfinite(start)) return ee_fail(inst, "%s: expected a finite startTime but was %s", fn, ee_repr(start, a));
    if (stop_defined && !(stop >= start))
        return ee_fail(inst, "%s: expected stopTime >= startTime = %s but was %s", fn, ee_repr(start, a),
                       ee_repr(stop, b));
    inst->life.start_time = start;
    inst->life.stop_defined = stop_defined;
    inst->life.stop_time = stop_defined ? stop : 0.0;
    inst->life.t_next = start;
    inst->life.last_successful_time = start;
    return EE_OK;
}

ee_status ee_enter_init(ee_instance *inst, const char *fn) {
    if (ee_check_state(inst, fn, EE_INSTANTIATED)) return EE_ERROR;
    inst->life.state = EE_INITIALIZATION;
    return EE_OK;
}

ee_status ee_exit_init(ee_instance *inst, const char *fn) {
    ee_status st;
    if (ee_check_state(inst, fn, EE_INITIALIZATION)) return EE_ERROR;
    inst->life.t_next = inst->life.start_time;
    inst->life.last_successful_time = inst->life.start_time;
    inst->where = fn;
    st = inst->model->exit_init(inst, inst->m, inst->life.start_time);
    inst->where = NULL;
    if (st >= EE_ERROR) {
        inst->life.state = EE_ERROR_STATE;
        return st;
    }
    inst->life.state = inst->event_mode_used ? EE_EVENT : EE_STEP;
    return st;
}

ee_status ee_terminate(ee_instance *inst, const char *fn) {
    /* not from the error state: there the standard allows only getters, reset, restoring a state and free */
    if (ee_check_state(inst, fn, EE_STEP | EE_EVENT)) return EE_ERROR;
    inst->life.state = EE_TERMINATED;
    return EE_OK;
}

static const char *type_name(int fmi, ee_type t) {
    if (t == EE_FLOAT64) return fmi == 2 ? "Real" : "Float64";
    if (t == EE_INT32) return fmi == 2 ? "Integer" : "Int32";
    return "Boolean";
}

static const char *causality_name(ee_causality c) {
    switch (c) {
    case EE_PARAMETER: return "a parameter";
    case EE_INPUT: return "an input";
    case EE_OUTPUT: return "an output";
    default: return "a local variable";
    }
}

static const ee_variable *find(const ee_model *mo, unsigned int vr) {
    size_t i;
    if (vr < mo->n_variables && mo->variables[vr].vr == vr) return &mo->variables[vr];
    for (i = 0; i < mo->n_variables; i++)
        if (mo->variables[i].vr == vr) return &mo->variables[i];
    return NULL;
}

/* FMI 3.0: the independent variable time (in the modelDescription, not in the model's table) */
static int is_time(const ee_instance *inst, ee_type type, unsigned int vr) {
    return inst->fmi == 3 && type == EE_FLOAT64 && vr == inst->time_vr;
}

/* look up and type-check every value reference; NULL (after logging) on the first bad one */
static const ee_variable *lookup(ee_instance *inst, const char *fn, ee_type type, unsigned int vr) {
    const ee_variable *v = find(inst->model, vr);
    if (!v) {
        ee_fail(inst, "%s: there is no variable with value reference %u", fn, vr);
        return NULL;
    }
    if (v->type != type) {
        ee_fail(inst, "%s: variable %s (value reference %u) is a %s variable, expected a %s variable", fn, v->name,
                vr, type_name(inst->fmi, v->type), type_name(inst->fmi, type));
        return NULL;
    }
    return v;
}

ee_status ee_get(ee_instance *inst, const char *fn, ee_type type, const unsigned int vr[], size_t n, void *values) {
    size_t i;
    if (ee_check_state(inst, fn, EE_INITIALIZATION | EE_EVENT | EE_STEP | EE_TERMINATED | EE_ERROR_STATE))
        return EE_ERROR;
    if (n == 0) return EE_OK;
    if (!vr || !values)
        return ee_fail(inst, "%s: valueReferences or values is NULL (for %lu values)", fn, (unsigned long)n);
    for (i = 0; i < n; i++)
        if (!is_time(inst, type, vr[i]) && !lookup(inst, fn, type, vr[i])) return EE_ERROR;
    for (i = 0; i < n; i++) {
        const ee_variable *v;
        const unsigned char *p;
        if (is_time(inst, type, vr[i])) {   /* FMI 3.0 time: the current communication point */
            ((double *)values)[i] = inst->life.t_next;
            continue;
        }
        v = find(inst->model, vr[i]);
        p = inst->m + v->offset;
        if (type == EE_FLOAT64) ((double *)values)[i] = *(const double *)p;
        else if (type == EE_INT32) ((int32_t *)values)[i] = *(const int32_t *)p;
        else ((int *)values)[i] = *(const int *)p;
    }
    return EE_OK;
}

ee_status ee_set(ee_instance *inst, const char *fn, ee_type type, const unsigned int vr[], size_t n,
                 const void *values) {
    size_t i;
    char a[32];
    int state = inst->life.state;
    if (ee_check_state(inst, fn, EE_INSTANTIATED | EE_INITIALIZATION | EE_EVENT | EE_STEP)) return EE_ERROR;
    if (n == 0) return EE_OK;
    if (!vr || !values)
        return ee_fail(inst, "%s: valueReferences or values is NULL (for %lu values)", fn, (unsigned long)n);
    for (i = 0; i < n; i++) {
        const ee_variable *v;
        if (is_time(inst, type, vr[i]))
            return ee_fail(inst, "%s: variable time (value reference %u) is the independent variable and cannot be "
                                 "set", fn, vr[i]);
        v = lookup(inst, fn, type, vr[i]);
        if (!v) return EE_ERROR;
        if (v->causality != EE_PARAMETER && v->causality != EE_INPUT)
            return ee_fail(inst, "%s: variable %s (value reference %u) is %s and cannot be set", fn, v->name, v->vr,
                           causality_name(v->causality));
        if (v->causality == EE_PARAMETER && v->variability == EE_FIXED && (state & (EE_STEP | EE_EVENT)))
            return ee_fail(inst, "%s: variable %s (value reference %u) is a fixed parameter and cannot be set after "
                                 "initialisation: expected Instantiated or Initialization Mode but was %s", fn,
                           v->name, v->vr, ee_state_name(inst->fmi, state));
        if (type == EE_FLOAT64 && !isfinite(((const double *)values)[i]))
            return ee_fail(inst, "%s: variable %s (value reference %u): expected a finite value but was %s", fn,
                           v->name, v->vr, ee_repr(((const double *)values)[i], a));
    }
    for (i = 0; i < n; i++) {
        const ee_variable *v = find(inst->model, vr[i]);
        unsigned char *p = inst->m + v->offset;
        if (type == EE_FLOAT64) *(double *)p = ((const double *)values)[i];
        else if (type == EE_INT32) *(int32_t *)p = ((const int32_t *)values)[i];
        else *(int *)p = ((const int *)values)[i] != 0;
    }
    return EE_OK;
}

ee_status ee_step(ee_instance *inst, const char *fn, double t, double h, int early_allowed, double *t_reached) {
    char a[32], b[32], c[32];
    double tol, t_end = t + h, reached = t_end;
    ee_status st;
    *t_reached = t;
    if (ee_check_state(inst, fn, EE_STEP)) return EE_ERROR;
    if (!(h > 0.0) || !isfinite(h))
        return ee_fail(inst, "%s: expected communicationStepSize > 0 but was %s", fn, ee_repr(h, a));
    tol = 1e-9 * (fabs(inst->life.t_next) > 1.0 ? fabs(inst->life.t_next) : 1.0);
    if (!(fabs(t - inst->life.t_next) <= tol))
        return ee_fail(inst, "%s: expected currentCommunicationPoint = %s but was %s", fn,
                       ee_repr(inst->life.t_next, a), ee_repr(t, b));
    if (inst->life.stop_defined && t_end > inst->life.stop_time + tol)
        return ee_fail(inst, "%s: expected currentCommunicationPoint + communicationStepSize <= stopTime = %s but "
                             "was %s + %s = %s", fn, ee_repr(inst->life.stop_time, a), ee_repr(t, b),
                       ee_repr(h, c), ee_repr(t_end, a));
    inst->where = fn;
    st = inst->model->do_step(inst, inst->m, t, h, early_allowed && inst->model->might_return_early, &reached);
    inst->where = NULL;
    if (st >= EE_ERROR) {
        inst->life.state = EE_ERROR_STATE;
        return st;
    }
    if (!(reached > t && reached < t_end)) reached = t_end;   /* a full step (or a model that did not stop) */
    inst->life.t_next = reached;
    inst->life.last_successful_time = reached;
    *t_reached = reached;
    return st;
}

/* ------------------------------------------------------------------ FMU state */
typedef struct {
    uint32_t magic;
    uint32_t fmi;
    uint64_t size;              /* whole blob, bytes */
    uint64_t token_hash;
    ee_life life;
} ee_blob_header;

#define EE_MAGIC 0x45454653u    /* "EEFS" */
#define EE_HEADER ((sizeof(ee_blob_header) + 15) / 16 * 16)

static uint64_t token_hash(const ee_instance *inst) {
    uint64_t h = 1469598103934665603ull;
    const char *s = inst->model->token;
    while (*s) { h ^= (unsigned char)*s++; h *= 1099511628211ull; }
    h ^= (uint64_t)inst->fmi;
    h *= 1099511628211ull;
    return h;
}

size_t ee_state_size(const ee_instance *inst) { return EE_HEADER + inst->model->size; }

static void fill(ee_instance *inst, unsigned char *blob) {
    ee_blob_header hd;
    memset(&hd, 0, sizeof hd);
    hd.magic = EE_MAGIC;
    hd.fmi = (uint32_t)inst->fmi;
    hd.size = ee_state_size(inst);
    hd.token_hash = token_hash(inst);
    hd.life = inst->life;
    memset(blob, 0, EE_HEADER);
    memcpy(blob, &hd, sizeof hd);
    memcpy(blob + EE_HEADER, inst->m, inst->model->size);
}

static ee_status check_blob(ee_instance *inst, const char *fn, const unsigned char *blob, size_t size) {
    ee_blob_header hd;
    if (size < sizeof hd) return ee_fail(inst, "%s: expected an FMU state of %lu bytes but was %lu bytes", fn,
                                         (unsigned long)ee_state_size(inst), (unsigned long)size);
    memcpy(&hd, blob, sizeof hd);
    if (hd.magic != EE_MAGIC || hd.token_hash != token_hash(inst) || hd.size != ee_state_size(inst) ||
        size != ee_state_size(inst))
        return ee_fail(inst, "%s: expected an FMU state of this FMU (%s, FMI %d.0, %lu bytes) but it was not", fn,
                       inst->model->model_name, inst->fmi, (unsigned long)ee_state_size(inst));
    if (!(hd.life.state & EE_ANY_STATE))
        return ee_fail(inst, "%s: the FMU state holds an invalid life-cycle state %d", fn, hd.life.state);
    return EE_OK;
}

ee_status ee_get_state(ee_instance *inst, const char *fn, void **state) {
    if (ee_check_state(inst, fn, EE_ANY_STATE)) return EE_ERROR;
    if (!state) return ee_fail(inst, "%s: FMUstate is NULL", fn);
    if (*state) {   /* overwrite a state from an earlier call, after checking it is one of ours */
        if (check_blob(inst, fn, (const unsigned char *)*state, ee_state_size(inst))) return EE_ERROR;
    } else {
        *state = malloc(ee_state_size(inst));
        if (!*state) return ee_fail(inst, "%s: out of memory", fn);
    }
    fill(inst, (unsigned char *)*state);
    return EE_OK;
}

ee_status ee_set_state(ee_instance *inst, const char *fn, const void *state) {
    const unsigned char *blob = (const unsigned char *)state;
    ee_blob_header hd;
    /* allowed in every state: this is how an instance leaves the error state */
    if (!state) return ee_fail(inst, "%s: FMUstate is NULL", fn);
    if (check_blob(inst, fn, blob, ee_state_size(inst))) return EE_ERROR;
    memcpy(&hd, blob, sizeof hd);
    inst->life = hd.life;
    memcpy(inst->m, blob + EE_HEADER, inst->model->size);
    return EE_OK;
}

ee_status ee_free_state(ee_instance *inst, const char *fn, void **state) {
    (void)fn;
    if (!state || !*state) return EE_OK;
    free(*state);
    *state = NULL;
    (void)inst;
    return EE_OK;
}

ee_status ee_serialize(ee_instance *inst, const char *fn, const void *state, unsigned char *out, size_t size) {
    if (!state || !out) return ee_fail(inst, "%s: FMUstate or serializedState is NULL", fn);
    if (size != ee_state_size(inst))
        return ee_fail(inst, "%s: expected a buffer of %lu bytes but was %lu", fn, (unsigned long)ee_state_size(inst),
                       (unsigned long)size);
    if (check_blob(inst, fn, (const unsigned char *)state, size)) return EE_ERROR;
    memcpy(out, state, size);
    return EE_OK;
}

ee_status ee_deserialize(ee_instance *inst, const char *fn, const unsigned char *in, size_t size, void **state) {
    if (!in || !state) return ee_fail(inst, "%s: serializedState or FMUstate is NULL", fn);
    if (check_blob(inst, fn, in, size)) return EE_ERROR;
    *state = malloc(size);   /* always a new copy (the standard: "constructs a copy of the FMU state") */
    if (!*state) return ee_fail(inst, "%s: out of memory", fn);
    memcpy(*state, in, size);
    return EE_OK;
}
