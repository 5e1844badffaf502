/* The fixed-step loop of eecosim.engine.algorithm in C: Gauss-Seidel or Jacobi steps of FMI 2.0 and FMI 3.0
 * co-simulation FMUs at one step size, zero-order-hold links (the averaged and the interface coupling are such
 * links: the master only moves values), every output the master moves checked to be finite, and the recorder's
 * rows written into a preallocated array.
 *
 * One algorithm, two languages: this file mirrors FixedStepAlgorithm._grid_step (single rate; the package's
 * grid module), _inputs (order 0), _read / _checked (the finiteness check; its transfer module) and
 * Recorder._record operation by operation, in the same order and with the same floating-point expressions
 * (a * y + b, tick / 1e9), so both give the same bits
 * (tests/harness/test_kernel.py). Whatever it does not cover stays in Python (eecosim.engine.kernel decides and
 * says why in meta.json).
 *
 * It calls the FMUs' own fmi2 functions through the pointers the caller took from the loaded binaries. It stops
 * at the first FMI status other than OK (right after that call; a Warning: at the end of that step, which it
 * completes) and at the first non-finite value, and reports where in ek_run; the caller turns that into the
 * error or warning the Python loop raises or records. C99 + libm, no global state, arguments checked.
 *
 * FMI 3.0 (and any run with an FMI 3.0 FMU: snapshot = 1): at the start of every step each FMU's state is saved
 * (fmiNGetFMUState into the same state each time) with the master's values; a doStep that does anything but
 * complete the step plainly -- an early return, eventHandlingNeeded, terminateSimulation or Discard -- is undone
 * (every FMU's state and the master's values restored) and the step is handed back (EK_HANDBACK): the Python loop
 * runs it (its early-return pass, event mode, the termination or the Discard's error) and the kernel goes on after
 * it. A plain step is the Python loop's step, so the two loops give the same bits.
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#define EK_EXPORT __declspec(dllexport)
#else
#define EK_EXPORT __attribute__((visibility("default")))
#endif

typedef int (*ek_get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*ek_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*ek_get_int)(void *, const unsigned int *, size_t, int *);
typedef int (*ek_set_int)(void *, const unsigned int *, size_t, const int *);
typedef int (*ek_do_step)(void *, double, double, int);
/* FMI 3.0: fmi3Get/SetT(instance, vr[], nvr, values[], nValues); fmi3DoStep's four outputs */
typedef int (*ek3_get)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*ek3_set)(void *, const unsigned int *, size_t, const void *, size_t);
typedef int (*ek3_do_step)(void *, double, double, unsigned char, unsigned char *, unsigned char *, unsigned char *,
                           double *);
/* fmi2GetFMUstate / fmi3GetFMUState (instance, state *) and the Set functions (instance, state): the same shapes */
typedef int (*ek_get_state)(void *, void **);
typedef int (*ek_set_state)(void *, void *);

enum { EK_REAL = 0, EK_BOOLEAN = 1, EK_INTEGER = 2,   /* FMI 2.0; Integer: read only (set: the Python loop) */
       EK3_FLOAT64 = 10, EK3_BOOLEAN = 11,           /* FMI 3.0; the integer types: read only */
       EK3_INT8 = 12, EK3_UINT8 = 13, EK3_INT16 = 14, EK3_UINT16 = 15, EK3_INT32 = 16, EK3_UINT32 = 17 };
enum { EK_DONE = 0, EK_STATUS = 1, EK_WARNING = 2, EK_NONFINITE = 3, EK_NONFINITE_ROW = 4, EK_BAD_ARGS = 5,
       EK_HANDBACK = 6 };
enum { EK_OP_SET = 0, EK_OP_STEP = 1, EK_OP_GET = 2, EK_OP_RECORD = 3, EK_OP_GET_STATE = 4, EK_OP_SET_STATE = 5 };

/* one batched get or set (an Accessor's group): values of one FMI type, their value references and positions */
typedef struct {
    int kind;
    size_t n;
    const unsigned int *vr;
    const size_t *pos;
    void *fn;
    double *rbuf;
    int *ibuf;
    void *buf;              /* FMI 3.0: n values of the group's type (8 bytes each at most) */
} ek_group;

typedef struct {
    size_t src, src_pos, dst_pos;
    double a, b;
    int logical_not;
} ek_link;

typedef struct {
    void *component;
    void *do_step;
    size_t n_out;
    double *out;            /* the outputs the master moves: FixedStepAlgorithm.out[i] */
    size_t n_get;
    ek_group *get;
    size_t n_in;
    double *in;             /* the input values of a step */
    size_t n_set;
    ek_group *set;
    size_t n_links;
    const ek_link *links;
    double *t_now;          /* the slave's time as FmuSlave._t has it (the end of its last step): its log lines' */
    int fmi;                /* 2 or 3 */
    void *get_state, *set_state;   /* with snapshot: fmiNGetFMUState / fmiNSetFMUState */
    void *state;            /* the state saved at the step's start (allocated by the FMU at the first save) */
    double *saved_out;      /* n_out values: out at the step's start */
    double saved_t;
} ek_slave;

typedef struct {           /* one component's columns of the recorder */
    size_t slave;
    size_t n_get;
    ek_group *get;
    size_t n;               /* columns */
    double *vals;           /* scratch: the values in the recorder's order */
} ek_record;

typedef struct {
    size_t n_slaves;
    ek_slave *slaves;
    const size_t *order;
    int jacobi;
    int64_t t0, base, every; /* ticks; every = 0: a row at every communication point */
    size_t n_record;
    ek_record *record;
    size_t n_cols;           /* time + the recorded columns */
    double *rows;            /* row-major, n_cols each, room for rows_cap rows */
    size_t rows_cap, n_rows;
    /* why the last ek_run_steps stopped (code) and where */
    int code, op, status;
    size_t who, group, rec;  /* rec: the recorder's component (op EK_OP_RECORD) */
    int64_t tick;
    double *progress;        /* NULL, or a double that gets each completed step's end time [s] (a shared heartbeat) */
    const size_t *step_order;  /* Jacobi: the order the slaves step in (NULL: order) */
    int snapshot;            /* save every FMU's state at each step's start, hand back a step that is not plain */
} ek_run;

static int call_group3(void *c, ek_group *g, double *vec, int get)
{
    size_t j;
    int st;
    if (!get) {
        if (g->kind == EK3_FLOAT64) {
            double *v = (double *)g->buf;
            for (j = 0; j < g->n; j++)
                v[j] = vec[g->pos[j]];
        } else {   /* EK3_BOOLEAN: Fmi3Adapter.boolean, bool(v > 0.5) */
            unsigned char *v = (unsigned char *)g->buf;
            for (j = 0; j < g->n; j++)
                v[j] = vec[g->pos[j]] > 0.5;
        }
        return ((ek3_set)g->fn)(c, g->vr, g->n, g->buf, g->n);
    }
    st = ((ek3_get)g->fn)(c, g->vr, g->n, g->buf, g->n);
    for (j = 0; j < g->n; j++) {   /* the slave's value: a Float64 as it is, float() of the others */
        double x;
        switch (g->kind) {
        case EK3_FLOAT64: x = ((const double *)g->buf)[j]; break;
        case EK3_BOOLEAN: x = ((const unsigned char *)g->buf)[j] != 0; break;
        case EK3_INT8: x = ((const int8_t *)g->buf)[j]; break;
        case EK3_UINT8: x = ((const uint8_t *)g->buf)[j]; break;
        case EK3_INT16: x = ((const int16_t *)g->buf)[j]; break;
        case EK3_UINT16: x = ((const uint16_t *)g->buf)[j]; break;
        case EK3_INT32: x = ((const int32_t *)g->buf)[j]; break;
        default: x = ((const uint32_t *)g->buf)[j]; break;
        }
        vec[g->pos[j]] = x;
    }
    return st;
}

static int call_group(void *c, ek_group *g, double *vec, int get)
{
    size_t j;
    if (g->kind >= EK3_FLOAT64)
        return call_group3(c, g, vec, get);
    if (g->kind == EK_REAL) {
        if (get) {
            int st = ((ek_get_real)g->fn)(c, g->vr, g->n, g->rbuf);
            for (j = 0; j < g->n; j++)
                vec[g->pos[j]] = g->rbuf[j];
            return st;
        }
        for (j = 0; j < g->n; j++)
            g->rbuf[j] = vec[g->pos[j]];
        return ((ek_set_real)g->fn)(c, g->vr, g->n, g->rbuf);
    }
    if (get) {
        int st = ((ek_get_int)g->fn)(c, g->vr, g->n, g->ibuf);
        for (j = 0; j < g->n; j++)
            vec[g->pos[j]] = (double)g->ibuf[j];   /* the slave's float(value) of a Boolean or an Integer */
        return st;
    }
    for (j = 0; j < g->n; j++)
        g->ibuf[j] = vec[g->pos[j]] > 0.5;   /* Fmi2Adapter.boolean: int(v > 0.5) */
    return ((ek_set_int)g->fn)(c, g->vr, g->n, g->ibuf);
}

/* a status other than OK stops the run there (EK_STATUS) unless it is a Warning (the step goes on) */
static int check_status(ek_run *r, int st, size_t who, int op, size_t group, int64_t tick, int *warned)
{
    if (st == 0)
        return 0;
    r->status = st;
    r->who = who;
    r->op = op;
    r->group = group;
    r->tick = tick;
    if (st == 1) {
        if (!*warned) {
            *warned = 1;
            r->code = EK_WARNING;
        }
        return 0;
    }
    r->code = EK_STATUS;
    return 1;
}

static void inputs(ek_run *r, ek_slave *s)
{
    size_t k;
    for (k = 0; k < s->n_links; k++) {
        const ek_link *l = &s->links[k];
        double y = r->slaves[l->src].out[l->src_pos];
        s->in[l->dst_pos] = l->logical_not ? (y > 0.5 ? 0.0 : 1.0) : l->a * y + l->b;
    }
}

static int set_inputs(ek_run *r, size_t i, int64_t t, int *warned)
{
    ek_slave *s = &r->slaves[i];
    size_t g;
    if (s->n_in == 0)
        return 0;
    inputs(r, s);
    for (g = 0; g < s->n_set; g++)
        if (check_status(r, call_group(s->component, &s->set[g], s->in, 0), i, EK_OP_SET, g, t, warned))
            return 1;
    return 0;
}

/* every slave's state and the master's values as they were at the step's start; 1 (EK_STATUS) where an FMU refused */
static int roll_back(ek_run *r, int64_t t, int *warned)
{
    size_t i, j;
    for (i = 0; i < r->n_slaves; i++) {
        ek_slave *s = &r->slaves[i];
        if (check_status(r, ((ek_set_state)s->set_state)(s->component, s->state), i, EK_OP_SET_STATE, 0, t, warned))
            return 1;
        for (j = 0; j < s->n_out; j++)
            s->out[j] = s->saved_out[j];
        *s->t_now = s->saved_t;
    }
    return 0;
}

static int save(ek_run *r, int64_t t, int *warned)
{
    size_t i, j;
    for (i = 0; i < r->n_slaves; i++) {
        ek_slave *s = &r->slaves[i];
        if (check_status(r, ((ek_get_state)s->get_state)(s->component, &s->state), i, EK_OP_GET_STATE, 0, t,
                         warned))
            return 1;
        for (j = 0; j < s->n_out; j++)
            s->saved_out[j] = s->out[j];
        s->saved_t = *s->t_now;
    }
    return 0;
}

static int step(ek_run *r, size_t i, int64_t t, int *warned)
{
    ek_slave *s = &r->slaves[i];
    double ts = (double)t / 1e9, hs = (double)r->base / 1e9;
    int st;
    if (s->fmi == 3) {
        unsigned char ev = 0, term = 0, early = 0;
        double last = 0.0;
        /* noSetFMUStatePriorToCurrentPoint false: the kernel may set the state saved at the step's start */
        st = ((ek3_do_step)s->do_step)(s->component, ts, hs, 0, &ev, &term, &early, &last);
        if (st <= 2 && (st == 2 || ev || term || early)) {   /* not a plain step: the Python loop runs it */
            if (roll_back(r, t, warned))
                return 1;
            r->code = EK_HANDBACK;
            r->who = i;
            r->tick = t;
            return 1;
        }
    } else {
        st = ((ek_do_step)s->do_step)(s->component, ts, hs, 1);
    }
    if (st <= 1)
        *s->t_now = ts + hs;
    return check_status(r, st, i, EK_OP_STEP, 0, t, warned);
}

static int read_outputs(ek_run *r, size_t i, int64_t t_end, int *warned)
{
    ek_slave *s = &r->slaves[i];
    size_t g, j;
    for (g = 0; g < s->n_get; g++)
        if (check_status(r, call_group(s->component, &s->get[g], s->out, 1), i, EK_OP_GET, g, t_end, warned))
            return 1;
    for (j = 0; j < s->n_out; j++)
        if (!isfinite(s->out[j])) {
            r->code = EK_NONFINITE;
            r->who = i;
            r->tick = t_end;
            return 1;
        }
    return 0;
}

static int record_row(ek_run *r, int64_t tick, int *warned)
{
    double *row = r->rows + r->n_rows * r->n_cols;
    size_t k, g, j, col = 1;
    row[0] = (double)tick / 1e9;
    for (k = 0; k < r->n_record; k++) {
        ek_record *rec = &r->record[k];
        ek_slave *s = &r->slaves[rec->slave];
        r->rec = k;
        for (g = 0; g < rec->n_get; g++)
            if (check_status(r, call_group(s->component, &rec->get[g], rec->vals, 1), rec->slave, EK_OP_RECORD,
                             g, tick, warned))
                return 1;
        for (j = 0; j < rec->n; j++)
            row[col++] = rec->vals[j];
    }
    for (j = 0; j < r->n_cols; j++)
        if (!isfinite(row[j])) {   /* not recorded (the row stays in the buffer after the last one, for the message) */
            r->code = EK_NONFINITE_ROW;
            r->tick = tick;
            return 1;
        }
    r->n_rows++;
    return 0;
}

static int args_ok(const ek_run *r, int64_t n_steps)
{
    size_t i;
    if (r == NULL || r->slaves == NULL || r->order == NULL || r->base <= 0 || n_steps < 0 || r->every < 0)
        return 0;
    if ((r->n_record > 0 && (size_t)n_steps > r->rows_cap) || (r->n_record > 0 && (r->record == NULL || r->rows == NULL)))
        return 0;
    for (i = 0; i < r->n_slaves; i++) {
        const ek_slave *s = &r->slaves[i];
        if (r->order[i] >= r->n_slaves || s->component == NULL || s->do_step == NULL || s->t_now == NULL)
            return 0;
        if ((s->n_out && s->out == NULL) || (s->n_in && (s->in == NULL || s->links == NULL)))
            return 0;
        if (s->fmi != 2 && s->fmi != 3)
            return 0;
        if ((r->snapshot || s->fmi == 3) && (s->get_state == NULL || s->set_state == NULL ||
                                             (s->n_out && s->saved_out == NULL)))
            return 0;
        if (r->step_order != NULL && r->step_order[i] >= r->n_slaves)
            return 0;
    }
    for (i = 0; i < r->n_slaves && !r->snapshot; i++)
        if (r->slaves[i].fmi == 3)   /* an FMI 3.0 step that is not plain is handed back from the saved states */
            return 0;
    return 1;
}

/* Steps first_step .. first_step + n_steps - 1 (step k: from tick t0 + k * base); returns the steps completed.
 * Rows are written from rows[0] (n_rows counts them; rows_cap >= n_steps). code: EK_DONE, or why it stopped. */
EK_EXPORT int64_t ek_run_steps(ek_run *r, int64_t first_step, int64_t n_steps)
{
    int64_t k;
    size_t o;
    int warned = 0;
    const size_t *step_order;
    if (!args_ok(r, n_steps))
        return r == NULL ? -1 : (r->code = EK_BAD_ARGS, -1);
    r->code = EK_DONE;
    r->n_rows = 0;
    step_order = r->step_order != NULL ? r->step_order : r->order;
    for (k = 0; k < n_steps; k++) {
        int64_t t = r->t0 + (first_step + k) * r->base, end = t + r->base;
        if (r->snapshot && save(r, t, &warned))
            return k;
        if (r->jacobi) {
            for (o = 0; o < r->n_slaves; o++)
                if (set_inputs(r, r->order[o], t, &warned))
                    return k;
            for (o = 0; o < r->n_slaves; o++)
                if (step(r, step_order[o], t, &warned))
                    return k;
            for (o = 0; o < r->n_slaves; o++)
                if (read_outputs(r, r->order[o], end, &warned))
                    return k;
        } else {
            for (o = 0; o < r->n_slaves; o++) {
                size_t i = r->order[o];
                if (set_inputs(r, i, t, &warned) || step(r, i, t, &warned) || read_outputs(r, i, end, &warned))
                    return k;
            }
        }
        if (r->n_record && (r->every == 0 || (end - r->t0) % r->every == 0))
            if (record_row(r, end, &warned))
                return k;
        if (r->progress != NULL)
            *r->progress = (double)end / 1e9;   /* seconds(end), as the Python observers write it */
        if (warned)
            return k + 1;
    }
    return k;
}
