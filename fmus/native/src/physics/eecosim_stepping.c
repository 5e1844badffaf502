/* eecosim_stepping.c -- see eecosim_stepping.h. Mirrors fmus/stepping.py and the FMU classes' per-step logic
 * operation by operation (bit-identical results). */
#include "eecosim_stepping.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* Python's min(a, b) / max(a, b): the first argument unless the second is strictly smaller / larger */
static double py_min(double a, double b) { return b < a ? b : a; }
static double py_max(double a, double b) { return b > a ? b : a; }

static void put_msg(char *msg, size_t size, const char *fmt, ...)
{
    va_list ap;
    if (msg == NULL || size == 0) return;
    va_start(ap, fmt);
    vsnprintf(msg, size, fmt, ap);
    va_end(ap);
}

static void clear_msg(char *msg, size_t size)
{
    if (msg != NULL && size > 0) msg[0] = '\0';
}

/* ------------------------------------------------------------------ helpers */
int check_h_max(double h_max, char *msg, size_t msg_size)
{
    char r[40];
    if (!(h_max > 0 && isfinite(h_max))) {
        put_msg(msg, msg_size, "h_max must be a finite time > 0 s, got %s", eecosim_repr(h_max, r, sizeof r));
        return EECOSIM_ERROR;
    }
    return EECOSIM_OK;
}

int check_step(const char *who, double t, double h, const double *in, int n_in, char *msg, size_t msg_size)
{
    char r1[40], r2[40];
    int i;
    if (!(h > 0.0 && isfinite(h))) {
        put_msg(msg, msg_size, "%s: expected a step size h > 0 s but was %s", who, eecosim_repr(h, r1, sizeof r1));
        return EECOSIM_ERROR;
    }
    if (!isfinite(t) || !isfinite(t + h)) {
        put_msg(msg, msg_size, "%s: expected a finite time t but was %s (h = %s)", who, eecosim_repr(t, r1, sizeof r1),
                eecosim_repr(h, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    for (i = 0; i < n_in; i++) {
        if (!isfinite(in[i])) {
            put_msg(msg, msg_size, "%s: expected finite inputs but input %d was %s", who, i,
                    eecosim_repr(in[i], r1, sizeof r1));
            return EECOSIM_ERROR;
        }
    }
    return EECOSIM_OK;
}

/* Substep bound for a Hertz contact (eq 3): omega h <= 0.05 (W_REST resting), damping rate h <= 0.5 */
double hertz_bound(double delta, double k, double chi, double m, double h_cap, double delta_dot,
                   double h_rest, double rel)
{
    double sq, omega, rate, wh, h;
    int resting;
    if (delta <= 0.0) return 1e-5;
    sq = sqrt(delta);
    omega = sqrt(1.5 * k * sq / m);
    rate = chi * delta * sq / m;
    resting = delta > 1e-7 && fabs(delta_dot) * h_rest < rel * delta;
    wh = resting ? W_REST : 0.05;
    h = omega > 0.0 ? wh / omega : 1e-5;
    if (rate * h > 0.5) h = 0.5 / rate;
    if (delta <= 1e-7) return py_min(h, 1e-5);
    return py_min(h, (resting && h_rest > h_cap) ? h_rest : h_cap);
}

/* Substep bound for a body region's linear contact: omega h <= 0.05 (W_REST resting), damping rate h <= 0.5 */
double linear_bound(double delta, double k, double c, double m, double h_cap, double delta_dot, double h_rest,
                    double rel)
{
    double omega = sqrt(k / m);
    int resting = delta > 1e-7 && fabs(delta_dot) * h_rest < rel * delta;
    double h = (resting ? W_REST : 0.05) / omega;
    double rate = c / m;
    if (rate * h > 0.5) h = 0.5 / rate;
    return py_min(h, (resting && h_rest > h_cap) ? h_rest : h_cap);
}

double arrival(double d, double w, double a)
{
    if (d <= 0.0) return 0.0;
    if (w < 0.0) w = 0.0;
    if (a > 0.0) return 2.0 * d / (w + sqrt(w * w + 2.0 * a * d));
    return w > 0.0 ? d / w : INFINITY;
}

/* ------------------------------------------------------------------ bistable_rhs */
void bistable_rhs_init(BistableRhs *r, const Params *p)
{
    r->C1 = p->C1; r->H = p->H; r->L0 = p->L0; r->m_t = p->m_t;
    r->HH = p->H * p->H;
    r->NKb = p->N * p->k_b;
    r->mC2 = -p->C2;
    r->x_o = p->x_o; r->k_c = p->k_c; r->k_be = p->k_be; r->k_fe = p->k_fe; r->c_fe = p->c_fe;
    r->mu = p->mu; r->v0 = p->v0;
    r->t0 = r->xr0 = r->vr = r->ar = r->half_ar = r->chi_c = r->chi_be = 0.0;
    r->obstacle = p->obstacle; r->k_o = p->k_o; r->c_o = p->c_o;
}

void bistable_rhs_bind(BistableRhs *r, double t0, double xr0, double vr, double ar, double chi_c, double chi_be)
{
    r->t0 = t0; r->xr0 = xr0; r->vr = vr; r->ar = ar; r->chi_c = chi_c; r->chi_be = chi_be;
    r->half_ar = 0.5 * ar;
}

/* eecosim.models.end_effector.bistable_forces inlined (eqs 1-3, 9, 10, 12-14), flange at xr0 + vr tau + ar tau^2 / 2 */
void bistable_rhs(const BistableRhs *r, double t, double X, double V, double S, double W, double *a_t,
                  double *F_robot, double *F_contact)
{
    double tau = t - r->t0;
    double vf = r->vr + r->ar * tau;
    double x = X - (r->xr0 + tau * (r->vr + r->half_ar * tau)) + r->C1;
    double L = sqrt(r->HH + x * x);                       /* eq 2 */
    double spring = r->NKb * (r->L0 - L) / L;
    double F_b = spring * x;                              /* eq 1 */
    double d, F_c, F_e;
    if (r->obstacle == 0.0) {
        d = X - r->x_o;
        if (d > 0.0) {                                    /* eq 3 */
            F_c = d * sqrt(d) * (r->k_c + r->chi_c * V);
            if (F_c <= 0.0) F_c = 0.0;
        } else {
            F_c = 0.0;
        }
    } else {
        d = X - S;
        if (d > 0.0) {                                    /* body region (ISO/TS 15066 Annex A) */
            F_c = r->k_o * d + r->c_o * (V - W);
            if (F_c <= 0.0) F_c = 0.0;
        } else {
            F_c = 0.0;
        }
    }
    if (x > r->C1) {                                      /* eq 10 */
        F_e = -r->k_fe * (x - r->C1) - r->c_fe * (V - vf);
        if (F_e >= 0.0) F_e = 0.0;
    } else if (x < r->mC2) {                              /* eq 9 */
        d = r->mC2 - x;
        F_e = d * sqrt(d) * (r->k_be + r->chi_be * -(V - vf));
        if (F_e <= 0.0) F_e = 0.0;
    } else {
        F_e = 0.0;
    }
    if (r->mu != 0.0) {                                   /* eq 13, 14 */
        double F_f = r->mu * fabs(spring * r->H) * tanh((vf - V) / r->v0);
        *a_t = (F_b - F_c + F_e + F_f) / r->m_t;          /* eq 12 */
        *F_robot = F_b + F_e + F_f;
    } else {
        *a_t = (F_b - F_c + F_e + 0.0) / r->m_t;
        *F_robot = F_b + F_e + 0.0;
    }
    *F_contact = F_c;
}

/* ------------------------------------------------------------------ BistableStepper */
int BistableStepper_init(BistableStepper *s, const Params *p, double h_max, char *msg, size_t msg_size)
{
    int j;
    if (s == NULL || p == NULL) { put_msg(msg, msg_size, "BistableStepper_init: NULL pointer"); return EECOSIM_ERROR; }
    if (check_h_max(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(s, 0, sizeof *s);
    s->p = *p;
    s->h_max = h_max;
    s->xr0 = s->vr = s->ar = s->t0 = 0.0;
    s->x_t = s->v_t = 0.0;
    s->x_s = p->x_o; s->v_s = 0.0;
    s->body = p->obstacle == 1.0;
    s->m_contact = p->obstacle != 1.0 ? p->m_t : p->m_t * p->m_o / (p->m_t + p->m_o);
    s->chi_c = s->chi_be = 0.0;
    s->sensor = 0;
    s->t_sensor = -1.0;
    s->F_robot_avg = 0.0;
    for (j = 0; j < 6; j++) s->ext[j] = 0.0;
    s->n_onsets = 0;
    s->pushing = 0;
    s->t_contact = s->t_backstop = -1.0;
    for (j = 0; j < 4; j++) { s->sides[j] = -1; s->active[j] = 1; }
    s->n_substeps = s->n_rhs = s->n_events = 0;
    s->h_stop = py_max(H_MIN, py_min(h_max, K_STOP / sqrt(p->k_fe / p->m_t)));   /* on the forward end-stop */
    s->h_cap = py_min(h_max, H_CONTACT);
    s->h_rest = h_max;
    s->h_near = py_min(h_max, H_NEAR);
    s->h_spring = 0.05 / sqrt(p->N * p->k_b * (p->L0 - p->H) / p->H / p->m_t);
    s->h_friction = (p->mu != 0.0) ? s->h_stop : INFINITY;
    bistable_rhs_init(&s->rhs, p);
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

double BistableStepper_flange(const BistableStepper *s, double t)
{
    double tau = t - s->t0;
    return s->xr0 + tau * (s->vr + 0.5 * s->ar * tau);
}

double BistableStepper_flange_v(const BistableStepper *s, double t) { return s->vr + s->ar * (t - s->t0); }

void BistableStepper_g(const BistableStepper *s, double t, double X, double S, double g[4])
{
    const Params *p = &s->p;
    double tau = t - s->t0;
    double d = X - (s->xr0 + tau * (s->vr + 0.5 * s->ar * tau));
    g[0] = X - S;
    g[1] = d;
    g[2] = -p->C2 - (d + p->C1);
    g[3] = (p->C1 - p->s_sensor) - (d + p->C1);
}

static int bistable_crossed(const BistableStepper *s, const double g[4])
{
    int j;
    for (j = 0; j < 4; j++)
        if (s->active[j] && ((g[j] > 0.0) != (s->sides[j] > 0))) return 1;
    return 0;
}

/* _fire: flip the crossed switches, capture chi at an onset (eq 4), latch the sensor, note first onsets */
static int bistable_fire(BistableStepper *s, double t, double X, double V, const double g[4])
{
    const Params *p = &s->p;
    int j, rose = 0;
    (void)X;
    for (j = 0; j < 4; j++) {
        int rising;
        if (!(s->active[j] && ((g[j] > 0.0) != (s->sides[j] > 0)))) continue;
        rising = s->sides[j] < 0;
        s->sides[j] = -s->sides[j];
        s->n_events += 1;
        if (j == 3) s->active[3] = 0;
        if (!rising) continue;
        rose |= 1 << j;
        if (j == 0) {
            if (p->obstacle == 0.0) s->chi_c = hysteresis_coefficient(p->k_c, p->e_c, V);   /* not a body region */
            if (s->t_contact < 0.0) s->t_contact = t;
        } else if (j == 2) {
            s->chi_be = hysteresis_coefficient(p->k_be, p->e_be, -(V - BistableStepper_flange_v(s, t)));
            if (s->t_backstop < 0.0) s->t_backstop = t;
        } else if (j == 3) {
            s->sensor = 1;
            s->t_sensor = t;
        }
    }
    for (j = 0; j < 4; j++)   /* a discrete update may move a switching surface: re-read the sides */
        if (s->active[j]) s->sides[j] = g[j] > 0.0 ? 1 : -1;
    return rose;
}

int BistableStepper_crossed(const BistableStepper *s, const double g[4]) { return bistable_crossed(s, g); }

int BistableStepper_fire(BistableStepper *s, double t, double X, double V, const double g[4])
{
    return bistable_fire(s, t, X, V, g);
}

double BistableStepper_bound(const BistableStepper *s, double t, double X, double V, double a_t, double S,
                             double W)
{
    const Params *p = &s->p;
    const int *sides = s->sides;
    double h = s->h_max, b;
    int is_free = 1;
    if (sides[1] > 0) {
        h = s->h_stop;
        is_free = 0;
    }
    if (sides[0] > 0) {
        if (p->obstacle == 0.0)
            b = hertz_bound(X - p->x_o, p->k_c, s->chi_c, p->m_t, s->h_cap, V, s->h_rest, 0.02);
        else
            b = linear_bound(X - S, p->k_o, p->c_o, s->m_contact, s->h_cap, V - W, s->h_rest, 0.02);
        if (b < h) h = b;
        is_free = 0;
    }
    if (sides[2] > 0 || is_free) {
        double tau = t - s->t0;
        double x = X - (s->xr0 + tau * (s->vr + 0.5 * s->ar * tau)) + p->C1;
        if (sides[2] > 0) {
            b = hertz_bound(-p->C2 - x, p->k_be, s->chi_be, p->m_t, s->h_cap, -(V - (s->vr + s->ar * tau)),
                            s->h_rest, 0.02);
            if (b < h) h = b;
        } else {
            /* free slider: the obstacle ahead of the tool, the end-stops and the sensor plane around x */
            double xd = V - (s->vr + s->ar * tau);
            double acc = fabs(a_t) + fabs(s->ar);
            double T = arrival(S - X, V - W, fabs(a_t));
            double T1 = arrival(p->C1 - x, xd, acc), T2 = arrival(x + p->C2, -xd, acc);
            T = py_min(py_min(T, T1), T2);
            if (s->active[3]) T = py_min(T, arrival(x - (p->C1 - p->s_sensor), -xd, acc));
            b = 0.5 * T;
            if (b < s->h_near) b = s->h_near;
            if (s->h_spring < b) b = s->h_spring;
            if (b < h) h = b;
        }
    }
    if (s->h_friction < h) h = s->h_friction;
    return h > H_MIN ? h : H_MIN;
}

BistableForces BistableStepper_outputs(const BistableStepper *s, double t)
{
    return bistable_forces(&s->p, BistableStepper_flange(s, t), BistableStepper_flange_v(s, t), s->x_t, s->v_t,
                           s->chi_c, s->chi_be, s->x_s, s->v_s);
}

void BistableStepper_start(BistableStepper *s, double t0, double x_r, double v_r, double a_r)
{
    double g[4];
    BistableForces f;
    int j;
    s->xr0 = x_r; s->vr = v_r; s->ar = a_r; s->t0 = t0;
    s->x_t = x_r + preload_slider_position(&s->p) - s->p.C1;
    s->v_t = v_r;
    s->x_s = s->p.x_o; s->v_s = 0.0;
    BistableStepper_g(s, t0, s->x_t, s->x_s, g);
    for (j = 0; j < 4; j++) s->sides[j] = g[j] > 0.0 ? 1 : -1;
    f = BistableStepper_outputs(s, t0);
    s->ext[0] = f.F_contact; s->ext[1] = f.F_robot; s->ext[2] = f.F_robot;
    s->ext[3] = s->v_t; s->ext[4] = f.a_t; s->ext[5] = f.a_t;
    s->pushing = f.F_contact > 0.0;
}

/* one fused RK4 step of length hs from (t, X, V, J, S, W) to t_end (= t + hs as the caller has it), first stage
 * (a1, F1, Fc1) kept: the tool, the impulse
 * and (body != 0) the body region's mass (x_s' = v_s, v_s' = F_contact / m_o); y = x_t, v_t, impulse, x_s, v_s */
static void bistable_rk4(const BistableRhs *rhs, int body, double m_o, double t, double hs, double t_end, double X,
                         double V, double J, double S, double W, double a1, double F1, double Fc1, double y[5])
{
    double hh = 0.5 * hs, tm = t + hh;
    double X2, V2, X3, V3, X4, V4, a2, a3, a4, F2, F3, F4, Fc, h6;
    X2 = X + hh * V; V2 = V + hh * a1;
    if (body) {
        double b1, b2, b3, b4, S2, W2, S3, W3, S4, W4;
        b1 = Fc1 / m_o;
        S2 = S + hh * W; W2 = W + hh * b1;
        bistable_rhs(rhs, tm, X2, V2, S2, W2, &a2, &F2, &Fc);
        b2 = Fc / m_o;
        X3 = X + hh * V2; V3 = V + hh * a2;
        S3 = S + hh * W2; W3 = W + hh * b2;
        bistable_rhs(rhs, tm, X3, V3, S3, W3, &a3, &F3, &Fc);
        b3 = Fc / m_o;
        X4 = X + hs * V3; V4 = V + hs * a3;
        S4 = S + hs * W3; W4 = W + hs * b3;
        bistable_rhs(rhs, t_end, X4, V4, S4, W4, &a4, &F4, &Fc);
        b4 = Fc / m_o;
        h6 = hs / 6.0;
        y[3] = S + h6 * (W + 2.0 * (W2 + W3) + W4);
        y[4] = W + h6 * (b1 + 2.0 * (b2 + b3) + b4);
    } else {
        bistable_rhs(rhs, tm, X2, V2, S, W, &a2, &F2, &Fc);
        X3 = X + hh * V2; V3 = V + hh * a2;
        bistable_rhs(rhs, tm, X3, V3, S, W, &a3, &F3, &Fc);
        X4 = X + hs * V3; V4 = V + hs * a3;
        bistable_rhs(rhs, t_end, X4, V4, S, W, &a4, &F4, &Fc);
        h6 = hs / 6.0;
        y[3] = S; y[4] = W;
    }
    y[0] = X + h6 * (V + 2.0 * (V2 + V3) + V4);
    y[1] = V + h6 * (a1 + 2.0 * (a2 + a3) + a4);
    y[2] = J + h6 * (F1 + 2.0 * (F2 + F3) + F4);
}

/* the trial of _locate: one RK4 step of length tau from the substep start (first stage a1, F1, Fc1 kept) */
typedef struct BistableTrial {
    const BistableStepper *s;
    const BistableRhs *rhs;
    double t, X, V, J, S, W, a1, F1, Fc1;
    int trials;
} BistableTrial;

static void bistable_trial(void *ctx, double tau, double *y, double *g)
{
    BistableTrial *c = (BistableTrial *)ctx;
    c->trials += 1;
    bistable_rk4(c->rhs, c->s->body, c->s->p.m_o, c->t, tau, c->t + tau, c->X, c->V, c->J, c->S, c->W, c->a1, c->F1,
                 c->Fc1, y);
    BistableStepper_g(c->s, c->t + tau, y[0], y[3], g);
}

int BistableStepper_advance(BistableStepper *s, double t, double h, double x_r, double v_r, double a_r,
                            char *msg, size_t msg_size)
{
    return BistableStepper_advance_until(s, t, h, x_r, v_r, a_r, 0, NULL, msg, msg_size);
}

int BistableStepper_advance_until(BistableStepper *s, double t, double h, double x_r, double v_r, double a_r,
                                  int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double in[3];
    BistableRhs rhs;
    double t0, X, V, J, S, W, a1, F1, Fc1, e0, e1, e2, e3, e4, e5, g[4];
    double C1, mC2, cs, half_ar, b, h_stop;
    int pushing, n_onsets, stopped;
    long long n_sub = 0, n_rhs = 0;
    int *sides, *active;
    if (s == NULL) { put_msg(msg, msg_size, "BistableStepper_advance: NULL pointer"); return EECOSIM_ERROR; }
    in[0] = x_r; in[1] = v_r; in[2] = a_r;
    if (check_step("BistableStepper_advance", t, h, in, 3, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->xr0 = x_r; s->vr = v_r; s->ar = a_r; s->t0 = t;
    t0 = t;
    stopped = 0;
    rhs = s->rhs;
    bistable_rhs_bind(&rhs, t0, x_r, v_r, a_r, s->chi_c, s->chi_be);
    X = s->x_t; V = s->v_t; J = 0.0;
    S = s->x_s; W = s->v_s;
    bistable_rhs(&rhs, t, X, V, S, W, &a1, &F1, &Fc1);
    e0 = Fc1; e1 = F1; e2 = F1; e3 = V; e4 = a1; e5 = a1;   /* extremes over the step, from its start */
    pushing = Fc1 > 0.0;
    n_onsets = s->n_onsets;
    BistableStepper_g(s, t, X, S, g);
    if (bistable_crossed(s, g)) {        /* an input jump between steps moved the state across a switch */
        bistable_fire(s, t, X, V, g);
        bistable_rhs_bind(&rhs, t0, x_r, v_r, a_r, s->chi_c, s->chi_be);
        bistable_rhs(&rhs, t, X, V, S, W, &a1, &F1, &Fc1);
        n_rhs += 1;
    }
    C1 = s->p.C1;
    mC2 = -s->p.C2;
    cs = s->p.C1 - s->p.s_sensor;
    half_ar = 0.5 * a_r;
    sides = s->sides; active = s->active;
    b = t + h;
    h_stop = s->h_stop;
    while (t < b) {
        double hb, rest, n, t_end, hs, yn[5];
        double tau, d;
        if (sides[1] > 0 && sides[0] < 0 && sides[2] < 0)
            hb = h_stop;     /* on the forward end-stop only: the common case, a constant bound */
        else
            hb = BistableStepper_bound(s, t, X, V, a1, S, W);
        rest = b - t;
        n = ceil(rest / hb - 1e-9);
        t_end = n <= 1 ? b : t + rest / n;
        hs = t_end - t;
        if (hs <= 0.0) {
            t = t_end;
            continue;
        }
        /* one fused RK4 step (first stage = the right-hand side at the substep start, kept from the last one) */
        bistable_rk4(&rhs, s->body, s->p.m_o, t, hs, t_end, X, V, J, S, W, a1, F1, Fc1, yn);
        n_sub += 1;
        n_rhs += 4;
        /* the switches at the substep end */
        tau = t_end - t0;
        d = yn[0] - (x_r + tau * (v_r + half_ar * tau));
        if ((((yn[0] - yn[3]) > 0.0) != (sides[0] > 0)) ||
            (active[1] && ((d > 0.0) != (sides[1] > 0))) ||
            (active[2] && ((mC2 - (d + C1) > 0.0) != (sides[2] > 0))) ||
            (active[3] && ((cs - (d + C1) > 0.0) != (sides[3] > 0)))) {
            /* _locate: the earliest switch crossing in (t, t_end] */
            BistableTrial tr;
            int sd[4], j;
            double g_lo[4], g_hi[4], y[5], tau_ev, t_ev, gg[4];
            int rose;
            tr.s = s; tr.rhs = &rhs; tr.t = t; tr.X = X; tr.V = V; tr.J = J; tr.S = S; tr.W = W; tr.a1 = a1;
            tr.F1 = F1; tr.Fc1 = Fc1; tr.trials = 0;
            for (j = 0; j < 4; j++) sd[j] = active[j] ? sides[j] : 0;
            BistableStepper_g(s, t, X, S, g_lo);
            BistableStepper_g(s, t_end, yn[0], yn[3], g_hi);
            if (locate(bistable_trial, &tr, 4, sd, g_lo, g_hi, 5, yn, hs, T_TOL, &tau_ev, y) != EECOSIM_OK) {
                /* cannot happen: a crossing was just seen at g_hi */
                put_msg(msg, msg_size, "BistableStepper_advance: internal error in locate");
                return EECOSIM_ERROR;
            }
            t_ev = tau_ev == hs ? t_end : t + tau_ev;
            X = y[0]; V = y[1]; J = y[2]; S = y[3]; W = y[4];
            n_rhs += (long long)tr.trials * 3;
            BistableStepper_g(s, t_ev, X, S, gg);
            rose = bistable_fire(s, t_ev, X, V, gg);
            bistable_rhs_bind(&rhs, t0, x_r, v_r, a_r, s->chi_c, s->chi_be);
            t = t_ev;
            /* early return: a contact onset or the sensor trip strictly inside the step */
            if (stop_at_events && (rose & ((1 << BISTABLE_CONTACT) | (1 << BISTABLE_SENSOR))) && t0 < t && t < b)
                stopped = 1;
        } else {
            t = t_end; X = yn[0]; V = yn[1]; J = yn[2]; S = yn[3]; W = yn[4];
        }
        bistable_rhs(&rhs, t, X, V, S, W, &a1, &F1, &Fc1);
        n_rhs += 1;
        /* step extremes and contact onsets at the substep end (or the event) */
        if (Fc1 > e0) e0 = Fc1;
        if (F1 > e1) e1 = F1;
        else if (F1 < e2) e2 = F1;
        if (V < e3) e3 = V;
        if (a1 < e4) e4 = a1;
        else if (a1 > e5) e5 = a1;
        if (Fc1 > 0.0) {
            if (!pushing) n_onsets += 1;
            pushing = 1;
        } else {
            pushing = 0;
        }
        if (stopped) break;
    }
    s->x_t = X; s->v_t = V;
    s->x_s = S; s->v_s = W;
    s->F_robot_avg = stopped ? J / (t - t0) : J / h;
    if (t_reached != NULL) *t_reached = stopped ? t : t0 + h;
    s->ext[0] = e0; s->ext[1] = e1; s->ext[2] = e2; s->ext[3] = e3; s->ext[4] = e4; s->ext[5] = e5;
    s->n_onsets = n_onsets; s->pushing = pushing;
    s->n_substeps += n_sub;
    s->n_rhs += n_rhs;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ RigidStepper */
int RigidStepper_init(RigidStepper *s, const Params *p, double h_max, char *msg, size_t msg_size)
{
    if (s == NULL || p == NULL) { put_msg(msg, msg_size, "RigidStepper_init: NULL pointer"); return EECOSIM_ERROR; }
    if (check_h_max(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(s, 0, sizeof *s);
    s->p = *p;
    s->h_max = h_max;
    s->xr0 = s->vr = s->ar = s->t0 = 0.0;
    s->chi_c = 0.0;
    s->sensor = 0;
    s->t_sensor = -1.0;
    s->F_robot_avg = 0.0;
    s->F_contact_max = 0.0;
    s->n_onsets = 0;
    s->pushing = 0;
    s->t_contact = -1.0;
    s->sides[0] = s->sides[1] = -1;
    s->active[0] = s->active[1] = 1;
    s->n_substeps = s->n_rhs = s->n_events = 0;
    s->resume_contact = 0;
    s->x_s = p->x_o; s->v_s = 0.0;
    s->body = p->obstacle == 1.0;
    s->h_body = s->body ? 0.05 / sqrt(p->k_o / p->m_o) : INFINITY;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

double RigidStepper_flange(const RigidStepper *s, double t)
{
    double tau = t - s->t0;
    return s->xr0 + tau * (s->vr + 0.5 * s->ar * tau);
}

/* eq 3 (or the body region's law, surface at S moving at W) on the prescribed flange motion */
double RigidStepper_force_at(const RigidStepper *s, double t, double S, double W)
{
    double tau = t - s->t0;
    const Params *p = &s->p;
    if (p->obstacle == 0.0)
        return hertz_force(s->xr0 + tau * (s->vr + 0.5 * s->ar * tau) - p->x_o, s->vr + s->ar * tau, p->k_c,
                           s->chi_c);
    return body_region_force(s->xr0 + tau * (s->vr + 0.5 * s->ar * tau) - S, (s->vr + s->ar * tau) - W, p->k_o,
                             p->c_o);
}

double RigidStepper_force(const RigidStepper *s, double t) { return RigidStepper_force_at(s, t, s->x_s, s->v_s); }

void RigidStepper_rk4(const RigidStepper *s, double t, double hs, double S, double W, double J, double F0,
                      double out[3])
{
    double m_o = s->p.m_o;
    double hh = 0.5 * hs, tm = t + hh;
    double b1, b2, b3, b4, S2, W2, S3, W3, S4, W4, F2, F3, F4, h6;
    b1 = F0 / m_o;
    S2 = S + hh * W; W2 = W + hh * b1;
    F2 = RigidStepper_force_at(s, tm, S2, W2);
    b2 = F2 / m_o;
    S3 = S + hh * W2; W3 = W + hh * b2;
    F3 = RigidStepper_force_at(s, tm, S3, W3);
    b3 = F3 / m_o;
    S4 = S + hs * W3; W4 = W + hs * b3;
    F4 = RigidStepper_force_at(s, t + hs, S4, W4);
    b4 = F4 / m_o;
    h6 = hs / 6.0;
    out[0] = S + h6 * (W + 2.0 * (W2 + W3) + W4);
    out[1] = W + h6 * (b1 + 2.0 * (b2 + b3) + b4);
    out[2] = J + h6 * (F0 + 2.0 * (F2 + F3) + F4);
}

static void rigid_g(const RigidStepper *s, double t, double F, double S, double g[2])
{
    g[0] = RigidStepper_flange(s, t) - S;
    g[1] = F - s->p.F_threshold;
}

static int rigid_crossed(const RigidStepper *s, const double g[2])
{
    int j;
    for (j = 0; j < 2; j++)
        if (s->active[j] && ((g[j] > 0.0) != (s->sides[j] > 0))) return 1;
    return 0;
}

static int rigid_fire(RigidStepper *s, double t, const double g_in[2], double S, double W)
{
    double g[2];
    int j, rose = 0;
    for (j = 0; j < 2; j++) {
        int rising;
        if (!(s->active[j] && ((g_in[j] > 0.0) != (s->sides[j] > 0)))) continue;
        rising = s->sides[j] < 0;
        s->sides[j] = -s->sides[j];
        s->n_events += 1;
        if (j == 1) s->active[1] = 0;
        if (rising) rose |= 1 << j;
        if (rising && j == 0) {
            if (s->p.obstacle == 0.0)   /* eq 4; a body region has no hysteresis coefficient */
                s->chi_c = hysteresis_coefficient(s->p.k_c, s->p.e_c, s->vr + s->ar * (t - s->t0));
            if (s->t_contact < 0.0) s->t_contact = t;
        } else if (rising && j == 1) {
            s->sensor = 1;
            s->t_sensor = t;
        }
    }
    rigid_g(s, t, RigidStepper_force_at(s, t, S, W), S, g);   /* the captured chi changes the force: re-read */
    for (j = 0; j < 2; j++)
        if (s->active[j]) s->sides[j] = g[j] > 0.0 ? 1 : -1;
    return rose;
}

int RigidStepper_crossed(const RigidStepper *s, const double g[2]) { return rigid_crossed(s, g); }

int RigidStepper_fire(RigidStepper *s, double t, const double g[2], double S, double W)
{
    return rigid_fire(s, t, g, S, W);
}

/* _reachable: the surface at S at t, moving at W */
static int rigid_reachable(const RigidStepper *s, double t, double b, double S, double W)
{
    double t1 = t - s->t0, t2 = b - s->t0;
    double ar = s->ar, top;
    if (W == 0.0) {
        top = py_max(RigidStepper_flange(s, t), RigidStepper_flange(s, b));
        if (ar < 0.0) {
            double tv = -s->vr / ar;
            if (t1 < tv && tv < t2) top = py_max(top, RigidStepper_flange(s, s->t0 + tv));
        }
        return top > S - 1e-12;
    }
    top = py_max(RigidStepper_flange(s, t) - S, RigidStepper_flange(s, b) - (S + W * (b - t)));
    if (ar < 0.0) {
        double tv = (W - s->vr) / ar;
        if (t1 < tv && tv < t2) top = py_max(top, RigidStepper_flange(s, s->t0 + tv) - (S + W * (s->t0 + tv - t)));
    }
    return top > -1e-12;
}

void RigidStepper_start(RigidStepper *s, double t0, double x_r, double v_r, double a_r)
{
    double F, g[2];
    int j;
    s->xr0 = x_r; s->vr = v_r; s->ar = a_r; s->t0 = t0;
    s->x_s = s->p.x_o; s->v_s = 0.0;
    F = RigidStepper_force(s, t0);
    rigid_g(s, t0, F, s->x_s, g);
    for (j = 0; j < 2; j++) s->sides[j] = g[j] > 0.0 ? 1 : -1;
    s->F_contact_max = F;
    s->pushing = F > 0.0;
}

typedef struct RigidTrial { const RigidStepper *s; double t0_, J0, Fa, S0, W0; } RigidTrial;

/* y = impulse, force at the end, x_s, v_s */
static void rigid_trial(void *ctx, double tau, double *y, double *g)
{
    const RigidTrial *c = (const RigidTrial *)ctx;
    if (c->s->body) {
        double o[3];
        RigidStepper_rk4(c->s, c->t0_, tau, c->S0, c->W0, c->J0, c->Fa, o);
        y[1] = RigidStepper_force_at(c->s, c->t0_ + tau, o[0], o[1]);
        y[0] = o[2]; y[2] = o[0]; y[3] = o[1];
    } else {
        double fm = RigidStepper_force_at(c->s, c->t0_ + 0.5 * tau, c->S0, c->W0);
        double f1 = RigidStepper_force_at(c->s, c->t0_ + tau, c->S0, c->W0);
        y[0] = c->J0 + tau / 6.0 * (c->Fa + 2.0 * (fm + fm) + f1);
        y[1] = f1; y[2] = c->S0; y[3] = c->W0;
    }
    rigid_g(c->s, c->t0_ + tau, y[1], y[2], g);
}

int RigidStepper_advance(RigidStepper *s, double t, double h, double x_r, double v_r, double a_r,
                         char *msg, size_t msg_size)
{
    return RigidStepper_advance_until(s, t, h, x_r, v_r, a_r, 0, NULL, msg, msg_size);
}

int RigidStepper_advance_until(RigidStepper *s, double t, double h, double x_r, double v_r, double a_r,
                               int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double in[3], F0, Fmax, g[2], J, S, W, b, F_thr, h_in, h_out, h_rest, t_start = t;
    int pushing, n_onsets, stopped = 0, holding = 0, stopped_onset = 0;
    long long n_sub = 0, n_rhs = 0;
    int *sides, *active;
    if (s == NULL) { put_msg(msg, msg_size, "RigidStepper_advance: NULL pointer"); return EECOSIM_ERROR; }
    in[0] = x_r; in[1] = v_r; in[2] = a_r;
    if (check_step("RigidStepper_advance", t, h, in, 3, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->xr0 = x_r; s->vr = v_r; s->ar = a_r; s->t0 = t;
    S = s->x_s; W = s->v_s;
    F0 = RigidStepper_force_at(s, t, S, W);
    Fmax = F0; pushing = F0 > 0.0; n_onsets = s->n_onsets;
    rigid_g(s, t, F0, S, g);
    if (stop_at_events && s->resume_contact && s->sides[0] > 0 && !(g[0] > 0.0) && v_r > 0.0) {
        /* (early return only) the step continues from an early return at a contact onset, and the flange input
         * lies a hair short of the obstacle (the robot's x_r(t_e) vs this stepper's extrapolation over the
         * stopped step) while it still approaches: that onset stands -- hold the contact side (no falling edge
         * here, no second onset, no second early return) until the flange passes x_o */
        holding = 1;
        pushing = 1;
        g[0] = 1.0;            /* the contact switch is not crossed at the step start */
    }
    if (rigid_crossed(s, g)) {
        rigid_fire(s, t, g, S, W);
        if (holding) s->sides[0] = 1;
        F0 = RigidStepper_force_at(s, t, S, W);
    }
    J = 0.0;
    b = t + h;
    sides = s->sides; active = s->active;
    F_thr = s->p.F_threshold;
    h_in = s->h_max; h_out = py_max(s->h_max, H_FREE_MAX);
    h_rest = py_max(s->h_max, RIGID_H_REST);
    while (t < b) {
        double hb, rest, n, t_end, hs, F1, Jn, Sn, Wn, gc;
        int held = holding;    /* the contact side is held over this substep (no contact crossing in it) */
        if (sides[0] < 0 && !rigid_reachable(s, t, b, S, W)) {
            /* the flange stays short of the obstacle: zero force to the end of the step */
            S = S + W * (b - t);
            t = b; F0 = 0.0;
            n_sub += 1;
            pushing = 0;
            break;
        }
        if (sides[0] > 0) {
            /* in contact: h_max; resting on it (penetration changes by < 2 % per RIGID_H_REST) up to that */
            double tau = t - s->t0;
            double d = s->xr0 + tau * (s->vr + 0.5 * s->ar * tau) - S;
            hb = fabs((s->vr + s->ar * tau) - W) * h_rest < 0.02 * d ? h_rest : h_in;
            if (s->h_body < hb) hb = s->h_body;
        } else {
            hb = h_out;
        }
        rest = b - t;
        n = ceil(rest / hb - 1e-9);
        t_end = n <= 1 ? b : t + rest / n;
        hs = t_end - t;
        if (hs <= 0.0) {
            t = t_end;
            continue;
        }
        if (s->body) {
            double o[3];
            RigidStepper_rk4(s, t, hs, S, W, J, F0, o);
            Sn = o[0]; Wn = o[1]; Jn = o[2];
            F1 = RigidStepper_force_at(s, t_end, Sn, Wn);
            n_rhs += 4;
        } else {
            double Fm = RigidStepper_force_at(s, t + 0.5 * hs, S, W);
            F1 = RigidStepper_force_at(s, t_end, S, W);
            Jn = J + hs / 6.0 * (F0 + 2.0 * (Fm + Fm) + F1);   /* Simpson */
            Sn = S; Wn = W;
            n_rhs += 2;
        }
        n_sub += 1;
        gc = RigidStepper_flange(s, t_end) - Sn;
        if (held) {
            if (gc > 0.0) {
                holding = 0;   /* the flange has passed the obstacle: the held contact is the inputs' too */
            } else if (!(s->vr + s->ar * (t_end - s->t0) > 0.0)) {
                /* the flange turned back short of the obstacle: the contact ends at this substep end */
                holding = 0;
                held = 0;
                sides[0] = -1;
                s->n_events += 1;
                pushing = 0;
            }
        }
        if ((!held && ((gc > 0.0) != (sides[0] > 0))) || (active[1] && ((F1 - F_thr > 0.0) != (sides[1] > 0)))) {
            RigidTrial tr;
            int sd[2], j;
            double g_lo[2], g_hi[2], y_hi[4], y[4], tau_ev, gg[2];
            int rose;
            tr.s = s; tr.t0_ = t; tr.J0 = J; tr.Fa = F0; tr.S0 = S; tr.W0 = W;
            for (j = 0; j < 2; j++) sd[j] = active[j] ? sides[j] : 0;
            if (held) sd[0] = 0;   /* the held contact switch is no candidate (its g is short at the start) */
            rigid_g(s, t, F0, S, g_lo);
            g_hi[0] = gc; g_hi[1] = F1 - F_thr;
            y_hi[0] = Jn; y_hi[1] = F1; y_hi[2] = Sn; y_hi[3] = Wn;
            if (locate(rigid_trial, &tr, 2, sd, g_lo, g_hi, 4, y_hi, hs, T_TOL, &tau_ev, y) != EECOSIM_OK) {
                put_msg(msg, msg_size, "RigidStepper_advance: internal error in locate");
                return EECOSIM_ERROR;
            }
            t = tau_ev == hs ? t_end : t + tau_ev;
            J = y[0]; S = y[2]; W = y[3];
            rigid_g(s, t, y[1], S, gg);
            if (held) gg[0] = sides[0] > 0 ? 1.0 : -1.0;   /* (cannot be crossed: F = 0 while short) */
            rose = rigid_fire(s, t, gg, S, W);
            if ((rose & 3) && stop_at_events && t_start < t && t < b) {
                stopped = 1;
                stopped_onset = rose & 1;
            }
            if (held && RigidStepper_flange(s, t) - S <= 0.0) {
                sides[0] = 1;  /* rigid_fire re-read the sides: the hold goes on */
                holding = 1;
            } else if (held) {
                holding = 0;
            }
            F0 = RigidStepper_force_at(s, t, S, W);
        } else {
            t = t_end; J = Jn; F0 = F1; S = Sn; W = Wn;
        }
        if (F0 > Fmax) Fmax = F0;
        if (F0 > 0.0) {
            if (!pushing) n_onsets += 1;
            pushing = 1;
        } else if (!holding) {
            pushing = 0;
        }
        if (stopped) break;
    }
    s->F_robot_avg = stopped ? J / (t - t_start) : J / h;
    if (t_reached != NULL) *t_reached = stopped ? t : t_start + h;
    /* the hold goes on into the next step (the flange still short at this step's end), or starts after a stop at
       a contact onset; never without stop_at_events */
    s->resume_contact = stop_at_events && (holding || stopped_onset);
    s->x_s = S; s->v_s = W;
    s->F_contact_max = Fmax; s->pushing = pushing; s->n_onsets = n_onsets;
    s->n_substeps += n_sub;
    s->n_rhs += n_rhs;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ expm */
void matmul(int n, const double *A, const double *B, double *out)
{
    int i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double acc = A[i * n] * B[j];
            for (k = 1; k < n; k++) acc += A[i * n + k] * B[k * n + j];
            out[i * n + j] = acc;
        }
    }
}

void expm(int n, const double *A, double h, double *out)
{
    double X[EXPM_N_MAX * EXPM_N_MAX], T[EXPM_N_MAX * EXPM_N_MAX], P[EXPM_N_MAX * EXPM_N_MAX];
    double norm = 0.0, scale = 1.0;
    int i, j, k, squarings = 0, nn;
    if (n < 1 || n > EXPM_N_MAX) return;
    nn = n * n;
    for (i = 0; i < nn; i++) X[i] = A[i] * h;
    for (j = 0; j < n; j++) {
        double col = 0.0;
        for (i = 0; i < n; i++) col += fabs(X[i * n + j]);
        if (col > norm) norm = col;
    }
    while (norm > 0.5) {
        norm *= 0.5;
        scale *= 0.5;
        squarings++;
    }
    for (i = 0; i < nn; i++) X[i] = X[i] * scale;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) out[i * n + j] = T[i * n + j] = i == j ? 1.0 : 0.0;
    for (k = 1; k <= EXPM_ORDER; k++) {
        matmul(n, T, X, P);
        for (i = 0; i < nn; i++) {
            T[i] = P[i] / (double)k;
            out[i] = out[i] + T[i];
        }
    }
    for (k = 0; k < squarings; k++) {
        matmul(n, out, out, P);
        memcpy(out, P, sizeof(double) * (size_t)nn);
    }
}

/* ------------------------------------------------------------------ RobotStepper */
int RobotStepper_init(RobotStepper *s, double m, double k_r, double c_r, const MotionLaw *law, double DT,
                      int reading, double T_scan, double phase, double h_max, char *msg, size_t msg_size)
{
    if (s == NULL || law == NULL) { put_msg(msg, msg_size, "RobotStepper_init: NULL pointer"); return EECOSIM_ERROR; }
    if (reading != READING_WORST_CASE && reading != READING_SAMPLED) {
        put_msg(msg, msg_size, "unknown controller reading %d; expected one of ('worst_case', 'sampled')", reading);
        return EECOSIM_ERROR;
    }
    if (check_h_max(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(s, 0, sizeof *s);
    s->m = m; s->k_r = k_r; s->c_r = c_r;
    s->law = *law;
    s->DT = DT; s->reading = reading; s->T_scan = T_scan; s->phase = phase;
    s->h_max = h_max;
    s->x_r = s->v_r = 0.0;
    s->F = 0.0;
    s->t_detect = s->t_react = -1.0;
    s->n_substeps = s->n_rhs = s->n_events = 0;
    s->alpha = c_r / (2.0 * m);
    s->w2 = k_r / m;
    s->phi_n = s->phi_next = 0;
    s->note[0] = '\0';
    s->two = 0;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

int RobotStepper_set_transmission(RobotStepper *s, double m_m, double k_g, double c_g, char *msg, size_t msg_size)
{
    char r1[40], r2[40], r3[40];
    double mf, W, k_r, c_r;
    if (s == NULL) { put_msg(msg, msg_size, "RobotStepper_set_transmission: NULL pointer"); return EECOSIM_ERROR; }
    s->m_m = m_m; s->k_g = k_g; s->c_g = c_g;
    if (!(k_g > 0.0)) {            /* the Python's self.two = k_g > 0.0 */
        s->two = 0;
        s->m_f = s->m;
        clear_msg(msg, msg_size);
        return EECOSIM_OK;
    }
    if (!(0.0 < m_m && m_m < s->m && isfinite(m_m))) {
        put_msg(msg, msg_size, "two-mass robot: the motor side m_m must be in (0, %s) kg, got %s",
                eecosim_repr(s->m, r1, sizeof r1), eecosim_repr(m_m, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    if (!(c_g >= 0.0 && isfinite(k_g) && isfinite(c_g))) {
        put_msg(msg, msg_size, "two-mass robot: k_g and c_g must be finite and c_g >= 0, got %s, %s",
                eecosim_repr(k_g, r1, sizeof r1), eecosim_repr(c_g, r3, sizeof r3));
        return EECOSIM_ERROR;
    }
    s->two = 1;
    s->m_f = mf = s->m - m_m;
    s->W = W = two_mass_frequency(m_m, mf, k_g);
    k_r = s->k_r; c_r = s->c_r;
    s->A[0] = 0.0;             s->A[1] = W;          s->A[2] = 0.0;                       s->A[3] = 0.0;
    s->A[4] = -k_g / mf / W;   s->A[5] = -c_g / mf;  s->A[6] = k_g / mf / W;              s->A[7] = c_g / mf;
    s->A[8] = 0.0;             s->A[9] = 0.0;        s->A[10] = 0.0;                      s->A[11] = W;
    s->A[12] = k_g / m_m / W;  s->A[13] = c_g / m_m; s->A[14] = -(k_r + k_g) / m_m / W;   s->A[15] = -(c_r + c_g) / m_m;
    s->x_m = s->v_m = 0.0;
    s->phi4_n = s->phi4_next = 0;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

/* _phi4: exp(A h) of the two-mass robot (cached) */
static void robot_phi4(RobotStepper *s, double h, double P[16])
{
    int i;
    for (i = 0; i < s->phi4_n; i++) {
        if (s->phi4_h[i] == h) {
            memcpy(P, s->phi4[i], sizeof s->phi4[i]);
            return;
        }
    }
    expm(4, s->A, h, P);
    i = s->phi4_n < ROBOT_PHI_CACHE ? s->phi4_n++ : s->phi4_next;
    if (s->phi4_n == ROBOT_PHI_CACHE) s->phi4_next = (i + 1) % ROBOT_PHI_CACHE;
    s->phi4_h[i] = h;
    memcpy(s->phi4[i], P, sizeof s->phi4[i]);
}

/* _propagate_two_mass(t, cuts, F_robot) */
static void robot_propagate_two_mass(RobotStepper *s, double t, const double *cuts, int nc, double F_robot)
{
    const MotionLaw *law = &s->law;
    double W = s->W, x = s->x_r, v = s->v_r, xm = s->x_m, vm = s->v_m, a = t;
    Command c0 = MotionLaw_command(law, a);
    int i;
    for (i = 0; i < nc; i++) {
        double bb = cuts[i], span = bb - a, acc, em_star, er_star, u0, u1, u2, u3, P[16];
        Command c1;
        if (span <= 0.0) continue;
        c1 = MotionLaw_command(law, bb);
        acc = MotionLaw_command(law, a + 0.5 * span).acc;
        em_star = -(F_robot + s->m * acc) / s->k_r;
        er_star = em_star - (F_robot + s->m_f * acc) / s->k_g;
        u0 = x - c0.x_c - er_star;
        u1 = (v - c0.v_c) / W;
        u2 = xm - c0.x_c - em_star;
        u3 = (vm - c0.v_c) / W;
        robot_phi4(s, span, P);
        x = c1.x_c + er_star + (P[0] * u0 + P[1] * u1 + P[2] * u2 + P[3] * u3);
        v = c1.v_c + W * (P[4] * u0 + P[5] * u1 + P[6] * u2 + P[7] * u3);
        xm = c1.x_c + em_star + (P[8] * u0 + P[9] * u1 + P[10] * u2 + P[11] * u3);
        vm = c1.v_c + W * (P[12] * u0 + P[13] * u1 + P[14] * u2 + P[15] * u3);
        s->n_substeps += 1;
        a = bb;
        c0 = c1;
    }
    s->x_r = x; s->v_r = v; s->x_m = xm; s->v_m = vm;
}

/* transition matrix of u'' + 2 alpha u' + w2 u = 0 over h */
void RobotStepper_phi(RobotStepper *s, double h, double phi[4])
{
    double a, w2, disc, C, S, E, wd;
    int i;
    for (i = 0; i < s->phi_n; i++) {
        if (s->phi_h[i] == h) {
            phi[0] = s->phi[i][0]; phi[1] = s->phi[i][1]; phi[2] = s->phi[i][2]; phi[3] = s->phi[i][3];
            return;
        }
    }
    a = s->alpha; w2 = s->w2;
    disc = a * a - w2;
    if (disc < 0.0) {
        /* two reads of a volatile: no sincos fusion (the Python calls cos and sin) */
        volatile double arg;
        wd = sqrt(-disc);
        arg = wd * h;
        C = cos(arg);
        S = sin(arg) / wd;
    } else if (disc > 0.0) {
        volatile double arg;
        wd = sqrt(disc);
        arg = wd * h;
        C = cosh(arg);
        S = sinh(arg) / wd;
    } else {
        C = 1.0; S = h;
    }
    E = exp(-a * h);
    phi[0] = E * (C + a * S);
    phi[1] = E * S;
    phi[2] = -w2 * E * S;
    phi[3] = E * (C - a * S);
    i = s->phi_n < ROBOT_PHI_CACHE ? s->phi_n++ : s->phi_next;
    if (s->phi_n == ROBOT_PHI_CACHE) s->phi_next = (i + 1) % ROBOT_PHI_CACHE;
    s->phi_h[i] = h;
    s->phi[i][0] = phi[0]; s->phi[i][1] = phi[1]; s->phi[i][2] = phi[2]; s->phi[i][3] = phi[3];
}

int RobotStepper_advance(RobotStepper *s, double t, double h, double F_robot, int sensor, double t_sensor,
                         char *msg, size_t msg_size)
{
    return RobotStepper_advance_until(s, t, h, F_robot, sensor, t_sensor, 0, NULL, msg, msg_size);
}

/* _react(t, h, sensor, t_sensor): the controller's reaction to the sensor (at most once) */
int RobotStepper_react(RobotStepper *s, double t, double h, int sensor, double t_sensor, char *msg, size_t msg_size)
{
    if (sensor && s->t_detect < 0.0) {
        /* the trip time may lie inside this step (Gauss-Seidel with the end-effector first) or before it */
        double t_trip = (0.0 <= t_sensor && t_sensor <= t + h) ? t_sensor : t;
        double t_detect, t_react;
        if (controller_times(t_trip, s->DT, s->reading, &s->T_scan, s->phase, &t_detect, &t_react, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
        if (t_react < t) {
            char r1[40], r2[40];
            eecosim_repr(t_react, r1, sizeof r1);
            eecosim_repr(t, r2, sizeof r2);
            snprintf(s->note, sizeof s->note, "the controller reaction instant %s s had passed when the sensor "
                     "reached the robot at %s s; braking from %s s (shorten the step)", r1, r2, r2);
            t_react = t;
            t_detect = s->reading == READING_WORST_CASE ? py_min(t_detect, t) : t;
        }
        s->t_detect = t_detect;
        s->t_react = t_react;
        MotionLaw_brake(&s->law, t_react);
    }
    return EECOSIM_OK;
}

/* _cuts(t, t1): the motion law's breakpoints in (t, t1), sorted, then t1; returns their count */
int RobotStepper_cuts(const RobotStepper *s, double t, double t1, double cuts[5])
{
    double st[4];
    int nc = 0, ns, i, k;
    ns = MotionLaw_switch_times(&s->law, st);
    for (i = 0; i < ns; i++) {          /* sorted(b for b in switch_times if t < b < t1) */
        double bb = st[i];
        if (t < bb && bb < t1) {
            k = nc++;
            while (k > 0 && cuts[k - 1] > bb) { cuts[k] = cuts[k - 1]; k--; }
            cuts[k] = bb;
        }
    }
    cuts[nc++] = t1;
    return nc;
}

int RobotStepper_advance_until(RobotStepper *s, double t, double h, double F_robot, int sensor, double t_sensor,
                               int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double in[2], cuts[5], x, v, a;
    Command c0;
    int nc, i;
    MotionLaw *law;
    if (s == NULL) { put_msg(msg, msg_size, "RobotStepper_advance: NULL pointer"); return EECOSIM_ERROR; }
    in[0] = F_robot; in[1] = t_sensor;
    if (check_step("RobotStepper_advance", t, h, in, 2, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->note[0] = '\0';
    law = &s->law;
    if (RobotStepper_react(s, t, h, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->F = F_robot;
    nc = RobotStepper_cuts(s, t, t + h, cuts);
    if (stop_at_events && nc > 1) nc = 1;   /* (early return, C only) end at the first breakpoint inside */
    if (s->two) {
        robot_propagate_two_mass(s, t, cuts, nc, F_robot);
        if (t_reached != NULL) *t_reached = cuts[nc - 1];
        clear_msg(msg, msg_size);
        return EECOSIM_OK;
    }
    x = s->x_r; v = s->v_r;
    a = t;
    c0 = MotionLaw_command(law, a);
    for (i = 0; i < nc; i++) {
        double bb = cuts[i], span = bb - a, acc, e_star, u, ud, phi[4];
        Command c1;
        if (span <= 0.0) continue;
        c1 = MotionLaw_command(law, bb);
        acc = MotionLaw_command(law, a + 0.5 * span).acc;
        e_star = -(F_robot + s->m * acc) / s->k_r;
        u = x - c0.x_c - e_star;
        ud = v - c0.v_c;
        RobotStepper_phi(s, span, phi);
        x = c1.x_c + e_star + (phi[0] * u + phi[1] * ud);
        v = c1.v_c + (phi[2] * u + phi[3] * ud);
        s->n_substeps += 1;
        a = bb;
        c0 = c1;
    }
    s->x_r = x; s->v_r = v;
    if (t_reached != NULL) *t_reached = cuts[nc - 1];
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

double RobotStepper_acceleration(const RobotStepper *s, double t, const Command *c)
{
    Command cc;
    if (c == NULL) {
        cc = MotionLaw_command(&s->law, t);
        c = &cc;
    }
    if (s->two)
        return flange_acceleration(transmission_force(s->x_m, s->v_m, s->x_r, s->v_r, s->k_g, s->c_g), s->F, s->m_f);
    return robot_acceleration(c->x_c, c->v_c, s->x_r, s->v_r, s->F, s->m, s->k_r, s->c_r);
}

double RobotStepper_motor_acceleration(const RobotStepper *s, double t, const Command *c)
{
    Command cc;
    double F_g;
    if (c == NULL) {
        cc = MotionLaw_command(&s->law, t);
        c = &cc;
    }
    F_g = transmission_force(s->x_m, s->v_m, s->x_r, s->v_r, s->k_g, s->c_g);
    return motor_acceleration(c->x_c, c->v_c, s->x_m, s->v_m, F_g, s->m_m, s->k_r, s->c_r);
}

/* ------------------------------------------------------------------ FMU cores */
int fmu_h_max_check(double h_max, char *msg, size_t msg_size)
{
    char r[40];
    if (!(h_max > 0)) {
        put_msg(msg, msg_size, "Variable h_max: expected a substep bound > 0 s but was %s",
                eecosim_repr(h_max, r, sizeof r));
        return EECOSIM_ERROR;
    }
    return EECOSIM_OK;
}

void BistableFmu_write(BistableFmu *f, double t)
{
    const BistableStepper *m = &f->model;
    BistableForces o = BistableStepper_outputs(m, t);
    f->F_robot = o.F_robot; f->F_contact = o.F_contact; f->a_t = o.a_t; f->x = o.x;
    f->x_t = m->x_t; f->v_t = m->v_t; f->delta = m->x_t - m->x_s;
    f->x_obstacle = m->x_s; f->v_obstacle = m->v_s;
    f->sensor = m->sensor; f->t_sensor = m->t_sensor;
    f->F_contact_max = m->ext[0]; f->F_robot_max = m->ext[1]; f->F_robot_min = m->ext[2];
    f->v_t_min = m->ext[3]; f->a_t_min = m->ext[4]; f->a_t_max = m->ext[5];
    f->n_onsets = m->n_onsets; f->t_contact = m->t_contact; f->t_backstop = m->t_backstop;
}

int BistableFmu_initialize(BistableFmu *f, const Params *p, double h_max, double start_time, double x_r,
                           double v_r, double a_r, char *msg, size_t msg_size)
{
    BistableStepper m;
    double in[4];
    if (f == NULL || p == NULL) { put_msg(msg, msg_size, "BistableFmu_initialize: NULL pointer"); return EECOSIM_ERROR; }
    if (params_validate(p, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (fmu_h_max_check(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    in[0] = start_time; in[1] = x_r; in[2] = v_r; in[3] = a_r;
    if (check_step("BistableFmu_initialize", start_time, 1.0, in, 4, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (BistableStepper_init(&m, p, h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(f, 0, sizeof *f);
    f->model = m;
    BistableStepper_start(&f->model, start_time, x_r, v_r, a_r);
    BistableFmu_write(f, start_time);
    f->F_robot_avg = f->F_robot;
    return EECOSIM_OK;
}

int BistableFmu_do_step(BistableFmu *f, double t, double h, double x_r, double v_r, double a_r,
                        char *msg, size_t msg_size)
{
    if (f == NULL) { put_msg(msg, msg_size, "BistableFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
    if (BistableStepper_advance(&f->model, t, h, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    BistableFmu_write(f, t + h);
    f->F_robot_avg = f->model.F_robot_avg;
    return EECOSIM_OK;
}

int BistableFmu_do_step_until(BistableFmu *f, double t, double h, double x_r, double v_r, double a_r,
                              int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double te;
    if (f == NULL) { put_msg(msg, msg_size, "BistableFmu_do_step_until: NULL pointer"); return EECOSIM_ERROR; }
    if (!stop_at_events) {
        if (BistableFmu_do_step(f, t, h, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
        if (t_reached != NULL) *t_reached = t + h;
        return EECOSIM_OK;
    }
    if (BistableStepper_advance_until(&f->model, t, h, x_r, v_r, a_r, 1, &te, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    BistableFmu_write(f, te);
    f->F_robot_avg = f->model.F_robot_avg;
    if (t_reached != NULL) *t_reached = te;
    return EECOSIM_OK;
}

void RigidFmu_write(RigidFmu *f, double t)
{
    const RigidStepper *m = &f->model;
    double F = RigidStepper_force(m, t);
    f->F_robot = f->F_contact = F;
    f->delta = RigidStepper_flange(m, t) - m->x_s;
    f->x_obstacle = m->x_s; f->v_obstacle = m->v_s;
    f->sensor = m->sensor; f->t_sensor = m->t_sensor;
    f->F_contact_max = f->F_robot_max = m->F_contact_max;
    f->n_onsets = m->n_onsets; f->t_contact = m->t_contact;
}

int RigidFmu_initialize(RigidFmu *f, const Params *p, double h_max, double start_time, double x_r, double v_r,
                        double a_r, char *msg, size_t msg_size)
{
    RigidStepper m;
    double in[4];
    if (f == NULL || p == NULL) { put_msg(msg, msg_size, "RigidFmu_initialize: NULL pointer"); return EECOSIM_ERROR; }
    if (params_validate(p, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (fmu_h_max_check(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    in[0] = start_time; in[1] = x_r; in[2] = v_r; in[3] = a_r;
    if (check_step("RigidFmu_initialize", start_time, 1.0, in, 4, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (RigidStepper_init(&m, p, h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(f, 0, sizeof *f);
    f->model = m;
    RigidStepper_start(&f->model, start_time, x_r, v_r, a_r);
    RigidFmu_write(f, start_time);
    f->F_robot_avg = f->F_robot;
    return EECOSIM_OK;
}

int RigidFmu_do_step(RigidFmu *f, double t, double h, double x_r, double v_r, double a_r,
                     char *msg, size_t msg_size)
{
    if (f == NULL) { put_msg(msg, msg_size, "RigidFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
    if (RigidStepper_advance(&f->model, t, h, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    RigidFmu_write(f, t + h);
    f->F_robot_avg = f->model.F_robot_avg;
    return EECOSIM_OK;
}

int RigidFmu_do_step_until(RigidFmu *f, double t, double h, double x_r, double v_r, double a_r,
                           int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double te;
    if (f == NULL) { put_msg(msg, msg_size, "RigidFmu_do_step_until: NULL pointer"); return EECOSIM_ERROR; }
    if (!stop_at_events) {
        if (RigidFmu_do_step(f, t, h, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
        if (t_reached != NULL) *t_reached = t + h;
        return EECOSIM_OK;
    }
    if (RigidStepper_advance_until(&f->model, t, h, x_r, v_r, a_r, 1, &te, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    RigidFmu_write(f, te);
    f->F_robot_avg = f->model.F_robot_avg;
    if (t_reached != NULL) *t_reached = te;
    return EECOSIM_OK;
}

void RobotFmu_write(RobotFmu *f, double t)
{
    const RobotStepper *m = &f->model;
    Command c = MotionLaw_command(&m->law, t);
    double t_stop;
    f->x_r = m->x_r; f->v_r = m->v_r; f->x_c = c.x_c; f->v_c = c.v_c;
    f->a_r = RobotStepper_acceleration(m, t, &c);
    f->braking = 0.0 <= m->t_react && m->t_react <= t;
    f->t_detect = (0.0 <= m->t_detect && m->t_detect <= t) ? m->t_detect : -1.0;
    f->t_react = (0.0 <= m->t_react && m->t_react <= t) ? m->t_react : -1.0;
    t_stop = m->law.t_stop;
    f->t_standstill = t_stop <= t ? t_stop : -1.0;
}

/* Robot._check_controller: reading, T_scan, h_max, the start time (and, C only, a finite scan_phase) */
int fmu_check_controller(int reading, double T_scan, double scan_phase, double h_max, double start_time, char *msg,
                         size_t msg_size)
{
    char r[40];
    if (reading != 0 && reading != 1) {
        put_msg(msg, msg_size, "Variable reading: expected 0 (worst case) or 1 (sampled) but was %d", reading);
        return EECOSIM_ERROR;
    }
    if (!(T_scan > 0 && isfinite(T_scan))) {
        put_msg(msg, msg_size, "Variable T_scan: expected a scan period > 0 s but was %s",
                eecosim_repr(T_scan, r, sizeof r));
        return EECOSIM_ERROR;
    }
    if (fmu_h_max_check(h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (start_time != 0.0) {
        put_msg(msg, msg_size, "startTime: expected 0 (the motion law starts at t = 0) but was %s",
                eecosim_repr(start_time, r, sizeof r));
        return EECOSIM_ERROR;
    }
    if (!isfinite(scan_phase)) {
        put_msg(msg, msg_size, "Variable scan_phase: expected a finite time but was %s",
                eecosim_repr(scan_phase, r, sizeof r));
        return EECOSIM_ERROR;
    }
    return EECOSIM_OK;
}

int RobotFmu_initialize(RobotFmu *f, const Params *p, double m_t, int reading, double T_scan, double scan_phase,
                        double h_max, double start_time, char *msg, size_t msg_size)
{
    RobotStepper m;
    MotionLaw law;
    char r[40];
    if (f == NULL || p == NULL) { put_msg(msg, msg_size, "RobotFmu_initialize: NULL pointer"); return EECOSIM_ERROR; }
    if (params_validate(p, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (!(m_t >= 0)) {
        put_msg(msg, msg_size, "Variable m_t: expected a tool mass >= 0 kg but was %s", eecosim_repr(m_t, r, sizeof r));
        return EECOSIM_ERROR;
    }
    if (fmu_check_controller(reading, T_scan, scan_phase, h_max, start_time, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    MotionLaw_init(&law, p->a_c, p->V_c, p->d_c);
    if (RobotStepper_init(&m, p->m_r + m_t, p->k_r, p->c_r, &law, p->DT, reading, T_scan, scan_phase, h_max,
                          msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (RobotStepper_set_transmission(&m, p->m_m, p->k_g, p->c_g, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    memset(f, 0, sizeof *f);
    f->model = m;
    RobotFmu_write(f, start_time);
    f->warning[0] = '\0';
    return EECOSIM_OK;
}

int RobotFmu_do_step(RobotFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                     char *msg, size_t msg_size)
{
    if (f == NULL) { put_msg(msg, msg_size, "RobotFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
    f->warning[0] = '\0';
    if (RobotStepper_advance(&f->model, t, h, F_robot, sensor != 0, t_sensor, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (f->model.note[0] != '\0') {
        memcpy(f->warning, f->model.note, sizeof f->warning);
        f->model.note[0] = '\0';      /* m.notes.clear() */
    }
    RobotFmu_write(f, t + h);
    return EECOSIM_OK;
}

int RobotFmu_do_step_until(RobotFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                           int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double te;
    if (f == NULL) { put_msg(msg, msg_size, "RobotFmu_do_step_until: NULL pointer"); return EECOSIM_ERROR; }
    if (!stop_at_events) {
        if (RobotFmu_do_step(f, t, h, F_robot, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
        if (t_reached != NULL) *t_reached = t + h;
        return EECOSIM_OK;
    }
    f->warning[0] = '\0';
    if (RobotStepper_advance_until(&f->model, t, h, F_robot, sensor != 0, t_sensor, 1, &te, msg, msg_size)
        != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (f->model.note[0] != '\0') {
        memcpy(f->warning, f->model.note, sizeof f->warning);
        f->model.note[0] = '\0';
    }
    RobotFmu_write(f, te);
    if (t_reached != NULL) *t_reached = te;
    return EECOSIM_OK;
}

size_t eecosim_sizeof(const char *type_name)
{
    static const struct { const char *name; size_t size; } T[] = {
        {"Params", sizeof(Params)}, {"BistableForces", sizeof(BistableForces)}, {"Command", sizeof(Command)},
        {"MotionLaw", sizeof(MotionLaw)}, {"BistableRhs", sizeof(BistableRhs)},
        {"BistableStepper", sizeof(BistableStepper)}, {"RigidStepper", sizeof(RigidStepper)},
        {"RobotStepper", sizeof(RobotStepper)}, {"BistableFmu", sizeof(BistableFmu)},
        {"RigidFmu", sizeof(RigidFmu)}, {"RobotFmu", sizeof(RobotFmu)},
    };
    size_t i;
    if (type_name == NULL) return 0;
    for (i = 0; i < sizeof T / sizeof T[0]; i++)
        if (strcmp(T[i].name, type_name) == 0) return T[i].size;
    return 0;
}
