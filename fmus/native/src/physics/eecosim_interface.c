/* eecosim_interface.c -- see eecosim_interface.h. Mirrors fmus/interface_model.py and fmus/interface_fmus.py
 * operation by operation (bit-identical results). */
#include "eecosim_interface.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

typedef char ifm_ny_fits_locate[(IFM_NY_MAX <= LOCATE_MAX) ? 1 : -1];   /* locate carries the whole y */

static const char *const IFM_NAMES[IFM_MODEL_SIZE] = {"ifm_m", "ifm_k", "ifm_c", "ifm_x_c", "ifm_v_c", "ifm_a_c",
                                                       "ifm_t_next", "ifm_a_next"};

/* check_t_next(t, tn): the command's next breakpoint ifm_t_next is -1 (none) or a time >= 0 s, not subnormal */
static int check_t_next(double t, double tn, char *msg, size_t msg_size)
{
    char r1[40], r2[40];
    if (!(tn == -1.0 || tn == 0.0 || tn >= DBL_MIN)) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_t_next at t = %s s: expected the command's next breakpoint, a time "
                     ">= 0 s that is not subnormal, or -1 (none) but was %s", eecosim_repr(t, r1, sizeof r1),
                     eecosim_repr(tn, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    return EECOSIM_OK;
}

int check_model(double t, const double model[IFM_MODEL_SIZE], char *msg, size_t msg_size)
{
    char r1[40], r2[40], r3[40], r4[40], r5[40], r6[40];
    double m, k, c, tn, w_r;
    int i;
    if (model == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "check_model: NULL pointer");
        return EECOSIM_ERROR;
    }
    for (i = 0; i < IFM_MODEL_SIZE; i++) {
        if (!isfinite(model[i])) {
            if (msg != NULL && msg_size > 0)
                snprintf(msg, msg_size, "Variable %s at t = %s s: expected a finite value but was %s", IFM_NAMES[i],
                         eecosim_repr(t, r1, sizeof r1), eecosim_repr(model[i], r2, sizeof r2));
            return EECOSIM_ERROR;
        }
    }
    m = model[0]; k = model[1]; c = model[2]; tn = model[6];
    if (!(m >= DBL_MIN)) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_m at t = %s s: expected a plant mass > 0 kg that is not subnormal "
                     "(0: no interface model) but was %s", eecosim_repr(t, r1, sizeof r1),
                     eecosim_repr(m, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    if (!(k >= 0.0)) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_k at t = %s s: expected a plant stiffness >= 0 N/m but was %s",
                     eecosim_repr(t, r1, sizeof r1), eecosim_repr(k, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    if (!(c >= 0.0)) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_c at t = %s s: expected a plant damping >= 0 N.s/m but was %s",
                     eecosim_repr(t, r1, sizeof r1), eecosim_repr(c, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    w_r = sqrt(k / m);
    if (w_r > 0.0 && W_FLANGE / w_r < H_MIN) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variables ifm_k, ifm_m at t = %s s: expected a natural frequency omega = "
                     "sqrt(ifm_k / ifm_m) whose flange substep %s / omega is at least %s s (omega <= 2e6 rad/s) but "
                     "was sqrt(%s / %s) = %s rad/s", eecosim_repr(t, r1, sizeof r1),
                     eecosim_repr(W_FLANGE, r2, sizeof r2), eecosim_repr(H_MIN, r3, sizeof r3),
                     eecosim_repr(k, r4, sizeof r4), eecosim_repr(m, r5, sizeof r5), eecosim_repr(w_r, r6, sizeof r6));
        return EECOSIM_ERROR;
    }
    if (check_t_next(t, tn, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    return EECOSIM_OK;
}

/* the n-state model's checks (ifm_m = 0, ifm_n >= 2) beyond check_step's finite values: the command's next
 * breakpoint as check_model takes it, and a fastest mode w whose substep W_FLANGE / w is not below H_MIN */
int check_n_state_model(double t, const double model[IFM_MODEL_SIZE], double w, char *msg, size_t msg_size)
{
    char r1[40], r2[40], r3[40], r4[40];
    double tn;
    if (model == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "check_n_state_model: NULL pointer");
        return EECOSIM_ERROR;
    }
    tn = model[6];
    if (check_t_next(t, tn, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (w > 0.0 && W_FLANGE / w < H_MIN) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variables ifm_A_* at t = %s s: expected a fastest mode omega whose flange substep "
                     "%s / omega is at least %s s but was omega = %s rad/s", eecosim_repr(t, r1, sizeof r1),
                     eecosim_repr(W_FLANGE, r2, sizeof r2), eecosim_repr(H_MIN, r3, sizeof r3),
                     eecosim_repr(w, r4, sizeof r4));
        return EECOSIM_ERROR;
    }
    return EECOSIM_OK;
}

double substep_end(double t, double b, double hb)
{
    double left = b - t;
    double n = left / hb - 1e-9, count;
    if (n == INFINITY) return t + hb;    /* more substeps than a double counts: one of length hb */
    count = ceil(n);
    return count > 1 ? t + left / count : b;
}

double cut_substep_end(double t, double b, double hb, double t_cut)
{
    /* substeps end on the command's breakpoint (one within 1e-12 s is passed: a substep of a subnormal length
     * would never end the step) */
    if (t < t_cut && t_cut < t + hb && t_cut - t > 1e-12) hb = t_cut - t;
    return substep_end(t, b, hb);
}

void widen(double ext[6], double Fc, double F, double V, double a)
{
    /* max(x, y) / min(x, y) of Python: the first unless the second is strictly larger / smaller */
    if (Fc > ext[0]) ext[0] = Fc;
    if (F > ext[1]) ext[1] = F;
    if (F < ext[2]) ext[2] = F;
    if (V < ext[3]) ext[3] = V;
    if (a < ext[4]) ext[4] = a;
    if (a > ext[5]) ext[5] = a;
}

/* ------------------------------------------------------------------ InterfaceBistableStepper */
int InterfaceBistableStepper_init(BistableStepper *s, InterfaceBistableStepper *q, const Params *p, double h_max,
                                  char *msg, size_t msg_size)
{
    if (s == NULL || q == NULL || p == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "InterfaceBistableStepper_init: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (BistableStepper_init(s, p, h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(q, 0, sizeof *q);
    q->h_near_model = h_max < H_NEAR_EVENT ? h_max : H_NEAR_EVENT;     /* min(h_max, H_NEAR_EVENT) */
    {
        double hi = W_STOP_IMPACT / sqrt(p->k_fe / p->m_t);
        hi = hi < h_max ? hi : h_max;                            /* max(H_MIN, min(h_max, ...)) */
        q->h_impact = H_MIN > hi ? H_MIN : hi;
    }
    q->dx = q->dv = 0.0;
    q->valid = 0.0;
    return EECOSIM_OK;
}

void InterfaceBistableStepper_command(const InterfaceBistableStepper *q, double t, double *x_c, double *v_c)
{
    double t0 = q->cmd[0], xc = q->cmd[1], vc = q->cmd[2], ac = q->cmd[3], tn = q->cmd[4], an = q->cmd[5];
    double tau;
    if (tn > t0 && t > tn) {
        double d = tn - t0;
        double xc1 = xc + d * (vc + 0.5 * ac * d), vc1 = vc + ac * d;
        xc = xc1; vc = vc1;
        t0 = tn; ac = an;
    }
    tau = t - t0;
    *x_c = xc + tau * (vc + 0.5 * ac * tau);
    *v_c = vc + ac * tau;
}

void InterfaceBistableStepper_deriv(const BistableStepper *s, const InterfaceBistableStepper *q, double t, double X,
                                    double V, double xf, double vf, double xF, double vF, double S, double W,
                                    double d[5])
{
    BistableRhs rhs = s->rhs;
    double a_t, F, Fc, xc, vc;
    double m = q->mkc[0], k = q->mkc[1], c = q->mkc[2];
    bistable_rhs_bind(&rhs, t, xf, vf, 0.0, s->chi_c, s->chi_be);
    bistable_rhs(&rhs, t, X, V, S, W, &a_t, &F, &Fc);
    InterfaceBistableStepper_command(q, t, &xc, &vc);
    d[0] = a_t;
    d[1] = (c * (vc - vf) + k * (xc - xf) - F) / m;
    d[2] = (-c * vF - k * xF - F) / m;
    d[3] = F;
    d[4] = Fc;
}

void InterfaceBistableStepper_rk4(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                  const double y[7], const double d1[5], double hs, double out[7])
{
    double X = y[0], V = y[1], xf = y[2], vf = y[3], xF = y[4], vF = y[5], J = y[6];
    double a1 = d1[0], af1 = d1[1], aF1 = d1[2], F1 = d1[3];
    double hh = 0.5 * hs, tm = t + hh, h6;
    double X2, V2, xf2, vf2, xF2, vF2, X3, V3, xf3, vf3, xF3, vF3, X4, V4, xf4, vf4, xF4, vF4;
    double d2[5], d3[5], d4[5], S = s->x_s, W = s->v_s;
    X2 = X + hh * V; V2 = V + hh * a1; xf2 = xf + hh * vf; vf2 = vf + hh * af1; xF2 = xF + hh * vF;
    vF2 = vF + hh * aF1;
    InterfaceBistableStepper_deriv(s, q, tm, X2, V2, xf2, vf2, xF2, vF2, S, W, d2);
    X3 = X + hh * V2; V3 = V + hh * d2[0]; xf3 = xf + hh * vf2; vf3 = vf + hh * d2[1]; xF3 = xF + hh * vF2;
    vF3 = vF + hh * d2[2];
    InterfaceBistableStepper_deriv(s, q, tm, X3, V3, xf3, vf3, xF3, vF3, S, W, d3);
    X4 = X + hs * V3; V4 = V + hs * d3[0]; xf4 = xf + hs * vf3; vf4 = vf + hs * d3[1]; xF4 = xF + hs * vF3;
    vF4 = vF + hs * d3[2];
    InterfaceBistableStepper_deriv(s, q, t + hs, X4, V4, xf4, vf4, xF4, vF4, S, W, d4);
    h6 = hs / 6.0;
    out[0] = X + h6 * (V + 2.0 * (V2 + V3) + V4);
    out[1] = V + h6 * (a1 + 2.0 * (d2[0] + d3[0]) + d4[0]);
    out[2] = xf + h6 * (vf + 2.0 * (vf2 + vf3) + vf4);
    out[3] = vf + h6 * (af1 + 2.0 * (d2[1] + d3[1]) + d4[1]);
    out[4] = xF + h6 * (vF + 2.0 * (vF2 + vF3) + vF4);
    out[5] = vF + h6 * (aF1 + 2.0 * (d2[2] + d3[2]) + d4[2]);
    out[6] = J + h6 * (F1 + 2.0 * (d2[3] + d3[3]) + d4[3]);
}

/* one RK4 step of the list y (ny values) from t over hs with deriv(t, y) its derivative (dy1 at y): _rk4_list */
typedef void (*ListDeriv)(const BistableStepper *, const InterfaceBistableStepper *, double, const double *,
                          double *, double *);

static void InterfaceBistableStepper_rk4_list(ListDeriv deriv, const BistableStepper *s, const InterfaceBistableStepper *q, int ny, double t,
                     const double *y, const double *k1, double hs, double *out)
{
    int i;
    double hh = 0.5 * hs, tm = t + hh, h6, y2[IFM_NY_MAX] = {0.0}, y3[IFM_NY_MAX] = {0.0}, y4[IFM_NY_MAX] = {0.0};
    double k2[IFM_NY_MAX] = {0.0}, k3[IFM_NY_MAX] = {0.0}, k4[IFM_NY_MAX] = {0.0}, d[5];
    for (i = 0; i < ny; i++) y2[i] = y[i] + hh * k1[i];
    deriv(s, q, tm, y2, d, k2);
    for (i = 0; i < ny; i++) y3[i] = y[i] + hh * k2[i];
    deriv(s, q, tm, y3, d, k3);
    for (i = 0; i < ny; i++) y4[i] = y[i] + hs * k3[i];
    deriv(s, q, t + hs, y4, d, k4);
    h6 = hs / 6.0;
    for (i = 0; i < ny; i++) out[i] = y[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

void InterfaceBistableStepper_deriv_b(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                      const double *y, double d[5], double *dy)
{
    InterfaceBistableStepper_deriv(s, q, t, y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], d);
    dy[0] = y[1]; dy[1] = d[0]; dy[2] = y[3]; dy[3] = d[1]; dy[4] = y[5]; dy[5] = d[2]; dy[6] = y[7];
    dy[7] = body_region_acceleration(d[4], s->p.m_o);
    dy[8] = d[3];
}

void InterfaceBistableStepper_rk4_b(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                    const double *y, const double *dy1, double hs, double *out)
{
    InterfaceBistableStepper_rk4_list(InterfaceBistableStepper_deriv_b, s, q, 9, t, y, dy1, hs, out);
}

int InterfaceBistableStepper_striking(const BistableStepper *s, const double *y)
{
    double d = y[0] - y[2];
    return fabs(y[1] - y[3]) * s->h_stop >= REST_REL * d;
}

void InterfaceBistableStepper_g_y(const BistableStepper *s, const double *y, int ny, double g[4])
{
    const Params *p = &s->p;
    double d = y[0] - y[2];
    g[0] = y[0] - (s->body ? y[ny - 3] : s->x_s);
    g[1] = d;
    g[2] = -p->C2 - (d + p->C1);
    g[3] = (p->C1 - p->s_sensor) - (d + p->C1);
}

void InterfaceBistableStepper_anchor(BistableStepper *s, double t, double xf, double vf, double af)
{
    s->xr0 = xf; s->vr = vf; s->ar = af; s->t0 = t;
}

/* ------------------------------------------------------------------ the n-state model */
double fastest_rate(int n, const double *A)
{
    double P[IFM_N_MAX * IFM_N_MAX], Q[IFM_N_MAX * IFM_N_MAX], norm = 0.0;
    int i, j, k;
    memcpy(P, A, sizeof(double) * (size_t)(n * n));
    for (k = 0; k < 3; k++) {
        matmul(n, P, P, Q);
        memcpy(P, Q, sizeof(double) * (size_t)(n * n));
    }
    for (i = 0; i < n; i++) {
        double r = 0.0;
        for (j = 0; j < n; j++) r += fabs(P[i * n + j]);
        if (r > norm) norm = r;
    }
    return sqrt(sqrt(sqrt(norm)));
}

int unpack_n_state(const double values[IFM_N_STATE_SIZE], int *n_out, double *A, double *B, double *b, double *z,
                   char *msg, size_t msg_size)
{
    const int N = IFM_N_MAX;
    double v = values[0];
    int n, i, j, o;
    char r[40];
    if (v == 0.0) {
        *n_out = 0;
        return EECOSIM_OK;
    }
    if (!(isfinite(v) && v == trunc(v) && 2 <= v && v <= N)) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_n: expected 0 (no n-state model) or a whole number of states from "
                     "2 to %d but was %s", N, eecosim_repr(v, r, sizeof r));
        return EECOSIM_ERROR;
    }
    n = (int)v;
    o = 1;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) A[i * n + j] = values[o + i * N + j];
    o += N * N;
    for (i = 0; i < n; i++) {
        B[2 * i] = values[o + 2 * i];
        B[2 * i + 1] = values[o + 2 * i + 1];
    }
    o += 2 * N;
    for (i = 0; i < n; i++) b[i] = values[o + i];
    o += N;
    for (i = 0; i < n; i++) z[i] = values[o + i];
    *n_out = n;
    return EECOSIM_OK;
}

void InterfaceBistableStepper_deriv_n(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                      const double *y, double d[5], double *dy)
{
    BistableRhs rhs = s->rhs;
    int n = q->n, i, j, o;
    double a_t, F, Fc, xc, vc, S, W;
    if (s->body) {
        S = y[2 + 2 * n]; W = y[3 + 2 * n];
    } else {
        S = s->x_s; W = s->v_s;
    }
    bistable_rhs_bind(&rhs, t, y[2], y[3], 0.0, s->chi_c, s->chi_be);
    bistable_rhs(&rhs, t, y[0], y[1], S, W, &a_t, &F, &Fc);
    InterfaceBistableStepper_command(q, t, &xc, &vc);
    dy[0] = y[1];
    dy[1] = a_t;
    for (i = 0; i < n; i++) {
        double acc = q->A[i * n] * y[2];
        for (j = 1; j < n; j++) acc += q->A[i * n + j] * y[2 + j];
        dy[2 + i] = acc + q->B[2 * i] * xc + q->B[2 * i + 1] * vc + q->bF[i] * F;
    }
    for (i = 0; i < n; i++) {
        double acc = q->A[i * n] * y[2 + n];
        for (j = 1; j < n; j++) acc += q->A[i * n + j] * y[2 + n + j];
        dy[2 + n + i] = acc + q->bF[i] * F;
    }
    o = 2 + 2 * n;
    if (s->body) {
        dy[o++] = W;
        dy[o++] = body_region_acceleration(Fc, s->p.m_o);
    }
    dy[o] = F;
    d[0] = a_t; d[1] = dy[3]; d[2] = 0.0; d[3] = F; d[4] = Fc;
}

void InterfaceBistableStepper_rk4_n(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                    const double *y, const double *k1, double hs, double *out)
{
    InterfaceBistableStepper_rk4_list(InterfaceBistableStepper_deriv_n, s, q, 2 + 2 * q->n + (s->body ? 2 : 0) + 1, t, y, k1, hs, out);
}

/* the derivative and the RK4 step of either model: the one-mass (q->n = 0; y of 7) or the n-state one */
static void any_deriv(const BistableStepper *s, const InterfaceBistableStepper *q, double t, const double *y,
                      double d[5], double *dy)
{
    if (q->n >= 2)
        InterfaceBistableStepper_deriv_n(s, q, t, y, d, dy);
    else if (s->body)
        InterfaceBistableStepper_deriv_b(s, q, t, y, d, dy);
    else
        InterfaceBistableStepper_deriv(s, q, t, y[0], y[1], y[2], y[3], y[4], y[5], s->x_s, s->v_s, d);
}

static void any_rk4(const BistableStepper *s, const InterfaceBistableStepper *q, double t, const double *y,
                    const double d1[5], const double *dy1, double hs, double *out)
{
    if (q->n >= 2)
        InterfaceBistableStepper_rk4_n(s, q, t, y, dy1, hs, out);
    else if (s->body)
        InterfaceBistableStepper_rk4_b(s, q, t, y, dy1, hs, out);
    else
        InterfaceBistableStepper_rk4(s, q, t, y, d1, hs, out);
}

/* the trial of locate: one RK4 step of length tau from the substep start */
typedef struct InterfaceTrial {
    const BistableStepper *s;
    const InterfaceBistableStepper *q;
    double t;
    int ny;
    const double *y, *d1, *dy1;
} InterfaceTrial;

static void interface_trial(void *ctx, double tau, double *y, double *g)
{
    const InterfaceTrial *c = (const InterfaceTrial *)ctx;
    any_rk4(c->s, c->q, c->t, c->y, c->d1, c->dy1, tau, y);
    InterfaceBistableStepper_g_y(c->s, y, c->ny, g);
}

static int interface_integrate_loop(BistableStepper *s, InterfaceBistableStepper *q, double t, double h, double *y,
                                    int ny, double h_flange, int stop_at_events, double *t_reached, char *msg,
                                    size_t msg_size);

/* _integrate(t, h, y, d1, h_flange, deriv, rk4): the step's loop of either model (y of ny values), the parent's
 * substep floor near a switch h_near_model meanwhile. C only: with stop_at_events the step ends at the first
 * contact onset or sensor trip strictly inside (t, t + h) (early return; *t_reached the time reached). */
static int interface_integrate(BistableStepper *s, InterfaceBistableStepper *q, double t, double h, double *y,
                               int ny, double h_flange, int stop_at_events, double *t_reached, char *msg,
                               size_t msg_size)
{
    double h_near = s->h_near;
    int rc;
    s->h_near = q->h_near_model;
    rc = interface_integrate_loop(s, q, t, h, y, ny, h_flange, stop_at_events, t_reached, msg, msg_size);
    s->h_near = h_near;
    return rc;
}

static int interface_integrate_loop(BistableStepper *s, InterfaceBistableStepper *q, double t, double h, double *y,
                                    int ny, double h_flange, int stop_at_events, double *t_reached, char *msg,
                                    size_t msg_size)
{
    double d1[5], dy1[IFM_NY_MAX], g[4], a1, F1, Fc1, ext[6], b, t_cut, t_start = t;
    int pushing, n_onsets, i, stopped = 0;
    long long n_sub = 0, n_rhs = 0;
    any_deriv(s, q, t, y, d1, dy1);
    InterfaceBistableStepper_anchor(s, t, y[2], y[3], d1[1]);
    InterfaceBistableStepper_g_y(s, y, ny, g);
    if (BistableStepper_crossed(s, g)) {
        BistableStepper_fire(s, t, y[0], y[1], g);
        any_deriv(s, q, t, y, d1, dy1);
    }
    a1 = d1[0]; F1 = d1[3]; Fc1 = d1[4];
    ext[0] = Fc1; ext[1] = F1; ext[2] = F1; ext[3] = y[1]; ext[4] = a1; ext[5] = a1;
    pushing = Fc1 > 0.0;
    n_onsets = s->n_onsets;
    b = t + h;
    t_cut = q->cmd[4];
    while (t < b) {
        double hb, t_end, hs, yn[IFM_NY_MAX], gn[4];
        if (s->body)
            hb = BistableStepper_bound(s, t, y[0], y[1], a1, y[ny - 3], y[ny - 2]);
        else
            hb = BistableStepper_bound(s, t, y[0], y[1], a1, s->x_s, s->v_s);
        if (h_flange < hb) hb = h_flange;
        if (s->sides[1] > 0 && q->h_impact < hb && InterfaceBistableStepper_striking(s, y)) hb = q->h_impact;
        t_end = cut_substep_end(t, b, hb, t_cut);
        hs = t_end - t;
        if (hs <= 0.0) {
            t = t_end;
            continue;
        }
        any_rk4(s, q, t, y, d1, dy1, hs, yn);
        n_sub += 1;
        n_rhs += 4;
        InterfaceBistableStepper_g_y(s, yn, ny, gn);
        if (BistableStepper_crossed(s, gn)) {
            InterfaceTrial tr;
            int sd[4], j;
            double g_lo[4], tau, ye[IFM_NY_MAX], dd[5], ddy[IFM_NY_MAX];
            tr.s = s; tr.q = q; tr.t = t; tr.ny = ny; tr.y = y; tr.d1 = d1; tr.dy1 = dy1;
            for (j = 0; j < 4; j++) sd[j] = s->active[j] ? s->sides[j] : 0;
            InterfaceBistableStepper_g_y(s, y, ny, g_lo);
            if (locate(interface_trial, &tr, 4, sd, g_lo, gn, ny, yn, hs, 1e-12, &tau, ye) != EECOSIM_OK) {
                if (msg != NULL && msg_size > 0)
                    snprintf(msg, msg_size, "InterfaceBistableStepper_advance: internal error in locate");
                return EECOSIM_ERROR;
            }
            t = tau == hs ? t_end : t + tau;
            for (j = 0; j < ny; j++) y[j] = ye[j];
            any_deriv(s, q, t, y, dd, ddy);
            InterfaceBistableStepper_anchor(s, t, y[2], y[3], dd[1]);
            InterfaceBistableStepper_g_y(s, y, ny, g);
            /* early return: a contact onset (switch 0) or the sensor trip (3) strictly inside the step */
            if ((BistableStepper_fire(s, t, y[0], y[1], g) & ((1 << 0) | (1 << 3))) && stop_at_events &&
                t_start < t && t < b)
                stopped = 1;
        } else {
            int j;
            t = t_end;
            for (j = 0; j < ny; j++) y[j] = yn[j];
        }
        any_deriv(s, q, t, y, d1, dy1);
        InterfaceBistableStepper_anchor(s, t, y[2], y[3], d1[1]);
        n_rhs += 1;
        a1 = d1[0]; F1 = d1[3]; Fc1 = d1[4];
        widen(ext, Fc1, F1, y[1], a1);
        if (Fc1 > 0.0 && !pushing) n_onsets += 1;
        pushing = Fc1 > 0.0;
        if (stopped) break;
    }
    s->x_t = y[0]; s->v_t = y[1];
    if (s->body) {
        s->x_s = y[ny - 3]; s->v_s = y[ny - 2];
    }
    q->valid = 1.0;
    s->F_robot_avg = stopped ? y[ny - 1] / (t - t_start) : y[ny - 1] / h;
    if (t_reached != NULL) *t_reached = stopped ? t : t_start + h;
    for (i = 0; i < 6; i++) s->ext[i] = ext[i];
    s->n_onsets = n_onsets; s->pushing = pushing;
    s->n_substeps += n_sub;
    s->n_rhs += n_rhs;
    return EECOSIM_OK;
}

int InterfaceBistableStepper_advance(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                     double x_r, double v_r, double a_r, const double *model, char *msg,
                                     size_t msg_size)
{
    return InterfaceBistableStepper_advance_n(s, q, t, h, x_r, v_r, a_r, model, NULL, msg, msg_size);
}

int InterfaceBistableStepper_advance_n(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                       double x_r, double v_r, double a_r, const double *model, const double *lin,
                                       char *msg, size_t msg_size)
{
    return InterfaceBistableStepper_advance_until(s, q, t, h, x_r, v_r, a_r, model, lin, 0, NULL, msg, msg_size);
}

int InterfaceBistableStepper_advance_until(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                           double x_r, double v_r, double a_r, const double *model,
                                           const double *lin, int stop_at_events, double *t_reached, char *msg,
                                           size_t msg_size)
{
    double in[3 + IFM_MODEL_SIZE + IFM_N_STATE_SIZE], w_r, h_flange, y[IFM_NY_MAX];
    double A[IFM_N_MAX * IFM_N_MAX], B[IFM_N_MAX * 2], bF[IFM_N_MAX], z[IFM_N_MAX];
    int i, n = 0, n_in;
    if (s == NULL || q == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "InterfaceBistableStepper_advance: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (lin != NULL && unpack_n_state(lin, &n, A, B, bF, z, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (n >= 2 && model == NULL) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "InterfaceBistableStepper_advance: the n-state model needs the command (model)");
        return EECOSIM_ERROR;
    }
    if (n < 2 && (model == NULL || model[0] == 0.0)) {
        if (BistableStepper_advance_until(s, t, h, x_r, v_r, a_r, stop_at_events, t_reached, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
        q->valid = 0.0; q->dx = 0.0; q->dv = 0.0;
        for (i = 0; i < IFM_N_MAX; i++) q->dz[i] = 0.0;
        return EECOSIM_OK;
    }
    if (n < 2 && check_model(t, model, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    in[0] = x_r; in[1] = v_r; in[2] = a_r;
    for (i = 0; i < IFM_MODEL_SIZE; i++) in[3 + i] = model[i];
    n_in = 3 + IFM_MODEL_SIZE;
    if (n >= 2)
        for (i = 0; i < IFM_N_STATE_SIZE; i++) in[n_in++] = lin[i];
    if (check_step("InterfaceBistableStepper_advance", t, h, in, n_in, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (n >= 2 && check_n_state_model(t, model, fastest_rate(n, A), msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    for (i = 0; i < IFM_N_MAX; i++) q->dz[i] = 0.0;
    q->cmd[0] = t; q->cmd[1] = model[3]; q->cmd[2] = model[4]; q->cmd[3] = model[5];
    q->cmd[4] = (t < model[6] && model[6] < t + h) ? model[6] : -1.0;
    q->cmd[5] = model[7];
    if (n >= 2) {
        double w;
        q->n = n;
        memcpy(q->A, A, sizeof(double) * (size_t)(n * n));
        memcpy(q->B, B, sizeof(double) * (size_t)(2 * n));
        memcpy(q->bF, bF, sizeof(double) * (size_t)n);
        w = fastest_rate(n, A);
        h_flange = w > 0.0 ? W_FLANGE / w : INFINITY;
        int ny = 2 + 2 * n;
        y[0] = s->x_t; y[1] = s->v_t;
        for (i = 0; i < n; i++) { y[2 + i] = z[i]; y[2 + n + i] = 0.0; }
        if (s->body) {
            y[ny++] = s->x_s; y[ny++] = s->v_s;
        }
        y[ny++] = 0.0;
        if (interface_integrate(s, q, t, h, y, ny, h_flange, stop_at_events, t_reached, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
        for (i = 0; i < n; i++) q->dz[i] = y[2 + n + i];
        q->dx = q->dz[0]; q->dv = q->dz[1];
    } else {
        q->n = 0;
        q->mkc[0] = model[0]; q->mkc[1] = model[1]; q->mkc[2] = model[2];
        w_r = sqrt(model[1] / model[0]);
        h_flange = w_r > 0.0 ? W_FLANGE / w_r : INFINITY;
        int ny = 6;
        y[0] = s->x_t; y[1] = s->v_t; y[2] = x_r; y[3] = v_r; y[4] = 0.0; y[5] = 0.0;
        if (s->body) {     /* the body region's surface x_s, v_s: two more states */
            y[ny++] = s->x_s; y[ny++] = s->v_s;
        }
        y[ny++] = 0.0;
        if (interface_integrate(s, q, t, h, y, ny, h_flange, stop_at_events, t_reached, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
        q->dx = y[4]; q->dv = y[5];
    }
    if (msg != NULL && msg_size > 0) msg[0] = '\0';
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ InterfaceRigidStepper */
int InterfaceRigidStepper_init(RigidStepper *s, InterfaceRigidStepper *q, const Params *p, double h_max, char *msg,
                               size_t msg_size)
{
    if (s == NULL || q == NULL || p == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "InterfaceRigidStepper_init: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (RigidStepper_init(s, p, h_max, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(q, 0, sizeof *q);
    q->h_near = h_max < H_NEAR_EVENT ? h_max : H_NEAR_EVENT;     /* min(h_max, H_NEAR_EVENT) */
    return EECOSIM_OK;
}

double InterfaceRigidStepper_contact(const RigidStepper *s, double xf, double vf, double S, double W)
{
    const Params *p = &s->p;
    if (p->obstacle == 0.0) return hertz_force(xf - p->x_o, vf, p->k_c, s->chi_c);
    return body_region_force(xf - S, vf - W, p->k_o, p->c_o);
}

double InterfaceRigidStepper_deriv(const RigidStepper *s, const InterfaceRigidStepper *q, double t, const double *y,
                                   int ny, double *dy)
{
    const InterfaceBistableStepper *m = &q->m;
    double S, W, xf = y[0], vf = y[1], F, xc, vc;
    int i, j, o;
    if (s->body) {
        S = y[ny - 3]; W = y[ny - 2];
    } else {
        S = s->x_s; W = s->v_s;
    }
    F = InterfaceRigidStepper_contact(s, xf, vf, S, W);
    InterfaceBistableStepper_command(m, t, &xc, &vc);
    if (m->n < 2) {
        double mm = m->mkc[0], k = m->mkc[1], c = m->mkc[2], xF = y[2], vF = y[3];
        dy[0] = vf;
        dy[1] = (c * (vc - vf) + k * (xc - xf) - F) / mm;
        dy[2] = vF;
        dy[3] = (-c * vF - k * xF - F) / mm;
        o = 4;
    } else {
        int n = m->n;
        for (i = 0; i < n; i++) {
            double acc = m->A[i * n] * y[0];
            for (j = 1; j < n; j++) acc += m->A[i * n + j] * y[j];
            dy[i] = acc + m->B[2 * i] * xc + m->B[2 * i + 1] * vc + m->bF[i] * F;
        }
        for (i = 0; i < n; i++) {
            double acc = m->A[i * n] * y[n];
            for (j = 1; j < n; j++) acc += m->A[i * n + j] * y[n + j];
            dy[n + i] = acc + m->bF[i] * F;
        }
        o = 2 * n;
    }
    if (s->body) {
        dy[o++] = W;
        dy[o++] = body_region_acceleration(F, s->p.m_o);
    }
    dy[o] = F;
    return F;
}

void InterfaceRigidStepper_rk4(const RigidStepper *s, const InterfaceRigidStepper *q, double t, const double *y,
                               int ny, const double *k1, double hs, double *out)
{
    int i;
    double hh = 0.5 * hs, tm = t + hh, h6, yy[IFM_RIGID_NY_MAX] = {0.0};
    double k2[IFM_RIGID_NY_MAX] = {0.0}, k3[IFM_RIGID_NY_MAX] = {0.0}, k4[IFM_RIGID_NY_MAX] = {0.0};
    for (i = 0; i < ny; i++) yy[i] = y[i] + hh * k1[i];
    InterfaceRigidStepper_deriv(s, q, tm, yy, ny, k2);
    for (i = 0; i < ny; i++) yy[i] = y[i] + hh * k2[i];
    InterfaceRigidStepper_deriv(s, q, tm, yy, ny, k3);
    for (i = 0; i < ny; i++) yy[i] = y[i] + hs * k3[i];
    InterfaceRigidStepper_deriv(s, q, t + hs, yy, ny, k4);
    h6 = hs / 6.0;
    for (i = 0; i < ny; i++) out[i] = y[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

void InterfaceRigidStepper_g_y(const RigidStepper *s, const double *y, int ny, double F, double g[2])
{
    g[0] = y[0] - (s->body ? y[ny - 3] : s->x_s);
    g[1] = F - s->p.F_threshold;
}

void InterfaceRigidStepper_anchor(RigidStepper *s, double t, const double *y, const double *dy)
{
    s->xr0 = y[0]; s->vr = y[1]; s->ar = dy[1]; s->t0 = t;
}

double InterfaceRigidStepper_bound_y(const RigidStepper *s, const InterfaceRigidStepper *q, const double *y, int ny,
                                     const double *dy, double m_f, double h_flange)
{
    const Params *p = &s->p;
    double xf = y[0], vf = y[1], S, W, h_rest, hb;
    if (s->body) {
        S = y[ny - 3]; W = y[ny - 2];
    } else {
        S = s->x_s; W = s->v_s;
    }
    h_rest = RIGID_H_REST > s->h_max ? RIGID_H_REST : s->h_max;     /* max(h_max, RIGID_H_REST) */
    if (s->sides[0] > 0) {
        if (p->obstacle == 0.0) {
            hb = hertz_bound(xf - p->x_o, p->k_c, s->chi_c, m_f, s->h_max, vf, h_rest, 0.02);
        } else {
            double m_c = s->body ? m_f * p->m_o / (m_f + p->m_o) : m_f;
            hb = linear_bound(xf - S, p->k_o, p->c_o, m_c, s->h_max, vf - W, h_rest, 0.02);
        }
    } else {
        hb = 0.5 * arrival(S - xf, vf - W, fabs(dy[1]));
        if (hb < q->h_near) hb = q->h_near;
    }
    if (h_flange < hb) hb = h_flange;
    return hb > H_MIN ? hb : H_MIN;
}

/* the trial of locate: one RK4 step of length tau from the substep start */
typedef struct RigidIfmTrial {
    const RigidStepper *s;
    const InterfaceRigidStepper *q;
    double t;
    int ny;
    const double *y, *dy1;
} RigidIfmTrial;

static void rigid_ifm_trial(void *ctx, double tau, double *y, double *g)
{
    const RigidIfmTrial *c = (const RigidIfmTrial *)ctx;
    double dy[IFM_RIGID_NY_MAX], F;
    InterfaceRigidStepper_rk4(c->s, c->q, c->t, c->y, c->ny, c->dy1, tau, y);
    F = InterfaceRigidStepper_deriv(c->s, c->q, c->t + tau, y, c->ny, dy);
    InterfaceRigidStepper_g_y(c->s, y, c->ny, F, g);
}

/* _integrate(t, h, y, m_f, h_flange) */
static int interface_rigid_integrate(RigidStepper *s, InterfaceRigidStepper *q, double t, double h, double *y, int ny,
                                     double m_f, double h_flange, int stop_at_events, double *t_reached, char *msg,
                                     size_t msg_size)
{
    int body = s->body, pushing, n_onsets, stopped = 0, hold;
    double dy1[IFM_RIGID_NY_MAX], g[2], F1, F0, Fmax, b, t_cut, t_start = t;
    long long n_sub = 0, n_rhs = 0;
    F1 = InterfaceRigidStepper_deriv(s, q, t, y, ny, dy1);
    InterfaceRigidStepper_anchor(s, t, y, dy1);
    InterfaceRigidStepper_g_y(s, y, ny, F1, g);
    /* C only (early return): after a step stopped at a contact onset the flange input may start a hair short of
     * the obstacle (the robot's exact propagation plus the forced response against this stepper's RK4, ~1e-9 m
     * at 12 ms); while it still approaches the contact is held (no falling edge, no second onset or early
     * return, chi kept, the onset counter going on from "pushing"): its force is 0 until the flange is there, and a
     * flange that turns back first ends the contact at that substep end */
    hold = stop_at_events && q->resume_contact && s->sides[0] > 0 && !(g[0] > 0.0) && y[1] > 0.0;
    if (hold) g[0] = 0x1p-1074;
    q->resume_contact = 0;
    if (RigidStepper_crossed(s, g)) {
        RigidStepper_fire(s, t, g, body ? y[ny - 3] : s->x_s, body ? y[ny - 2] : s->v_s);
        F1 = InterfaceRigidStepper_deriv(s, q, t, y, ny, dy1);
    }
    F0 = F1;
    Fmax = F0; pushing = hold ? s->pushing : F0 > 0.0; n_onsets = s->n_onsets;
    b = t + h;
    t_cut = q->m.cmd[4];
    while (t < b) {
        double hb, t_end, hs, yn[IFM_RIGID_NY_MAX], dyn[IFM_RIGID_NY_MAX], Fn, gn[2];
        int j;
        hb = InterfaceRigidStepper_bound_y(s, q, y, ny, dy1, m_f, h_flange);
        t_end = cut_substep_end(t, b, hb, t_cut);
        hs = t_end - t;
        if (hs <= 0.0) {
            t = t_end;
            continue;
        }
        InterfaceRigidStepper_rk4(s, q, t, y, ny, dy1, hs, yn);
        Fn = InterfaceRigidStepper_deriv(s, q, t_end, yn, ny, dyn);
        n_sub += 1;
        n_rhs += 4;
        InterfaceRigidStepper_g_y(s, yn, ny, Fn, gn);
        if (RigidStepper_crossed(s, gn)) {
            RigidIfmTrial tr;
            int sd[2], rose;
            double g_lo[2], tau, ye[IFM_RIGID_NY_MAX];
            tr.s = s; tr.q = q; tr.t = t; tr.ny = ny; tr.y = y; tr.dy1 = dy1;
            for (j = 0; j < 2; j++) sd[j] = s->active[j] ? s->sides[j] : 0;
            InterfaceRigidStepper_g_y(s, y, ny, F1, g_lo);
            if (locate(rigid_ifm_trial, &tr, 2, sd, g_lo, gn, ny, yn, hs, T_TOL, &tau, ye) != EECOSIM_OK) {
                if (msg != NULL && msg_size > 0)
                    snprintf(msg, msg_size, "InterfaceRigidStepper_advance: internal error in locate");
                return EECOSIM_ERROR;
            }
            t = tau == hs ? t_end : t + tau;
            for (j = 0; j < ny; j++) y[j] = ye[j];
            F1 = InterfaceRigidStepper_deriv(s, q, t, y, ny, dy1);
            InterfaceRigidStepper_anchor(s, t, y, dy1);
            InterfaceRigidStepper_g_y(s, y, ny, F1, g);
            rose = RigidStepper_fire(s, t, g, body ? y[ny - 3] : s->x_s, body ? y[ny - 2] : s->v_s);
            F1 = InterfaceRigidStepper_deriv(s, q, t, y, ny, dy1);
            n_rhs += 2;
            /* early return: a contact onset (switch 0) or the sensor trip (1) strictly inside the step */
            if ((rose & 3) && stop_at_events && t_start < t && t < b) {
                stopped = 1;
                q->resume_contact = rose & 1;
            }
        } else {
            t = t_end;
            for (j = 0; j < ny; j++) { y[j] = yn[j]; dy1[j] = dyn[j]; }
            F1 = Fn;
        }
        InterfaceRigidStepper_anchor(s, t, y, dy1);
        F0 = F1;
        if (F0 > Fmax) Fmax = F0;
        if (F0 > 0.0) {
            if (!pushing) n_onsets += 1;
            pushing = 1;
        } else {
            pushing = 0;
        }
        if (stopped) break;
    }
    if (body) {
        s->x_s = y[ny - 3]; s->v_s = y[ny - 2];
    }
    q->m.valid = 1.0;
    s->F_robot_avg = stopped ? y[ny - 1] / (t - t_start) : y[ny - 1] / h;
    if (t_reached != NULL) *t_reached = stopped ? t : t_start + h;
    s->F_contact_max = Fmax; s->pushing = pushing; s->n_onsets = n_onsets;
    s->n_substeps += n_sub;
    s->n_rhs += n_rhs;
    return EECOSIM_OK;
}

int InterfaceRigidStepper_advance_n(RigidStepper *s, InterfaceRigidStepper *q, double t, double h, double x_r,
                                    double v_r, double a_r, const double *model, const double *lin, char *msg,
                                    size_t msg_size)
{
    return InterfaceRigidStepper_advance_until(s, q, t, h, x_r, v_r, a_r, model, lin, 0, NULL, msg, msg_size);
}

int InterfaceRigidStepper_advance_until(RigidStepper *s, InterfaceRigidStepper *q, double t, double h, double x_r,
                                        double v_r, double a_r, const double *model, const double *lin,
                                        int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    InterfaceBistableStepper *m;
    double in[3 + IFM_MODEL_SIZE + IFM_N_STATE_SIZE], h_flange, m_f, y[IFM_RIGID_NY_MAX];
    double A[IFM_N_MAX * IFM_N_MAX], B[IFM_N_MAX * 2], bF[IFM_N_MAX], z[IFM_N_MAX];
    int i, n = 0, n_in, ny;
    if (s == NULL || q == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "InterfaceRigidStepper_advance: NULL pointer");
        return EECOSIM_ERROR;
    }
    m = &q->m;
    if (lin != NULL && unpack_n_state(lin, &n, A, B, bF, z, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (n >= 2 && model == NULL) {
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "InterfaceRigidStepper_advance: the n-state model needs the command (model)");
        return EECOSIM_ERROR;
    }
    if (n < 2 && (model == NULL || model[0] == 0.0)) {
        q->resume_contact = 0;
        if (RigidStepper_advance_until(s, t, h, x_r, v_r, a_r, stop_at_events, t_reached, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
        m->valid = 0.0; m->dx = 0.0; m->dv = 0.0;
        for (i = 0; i < IFM_N_MAX; i++) m->dz[i] = 0.0;
        return EECOSIM_OK;
    }
    if (n < 2 && check_model(t, model, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    in[0] = x_r; in[1] = v_r; in[2] = a_r;
    for (i = 0; i < IFM_MODEL_SIZE; i++) in[3 + i] = model[i];
    n_in = 3 + IFM_MODEL_SIZE;
    if (n >= 2)
        for (i = 0; i < IFM_N_STATE_SIZE; i++) in[n_in++] = lin[i];
    if (check_step("InterfaceRigidStepper_advance", t, h, in, n_in, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (n >= 2) {
        double w = fastest_rate(n, A);
        if (check_n_state_model(t, model, w, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
        m->n = n;
        memcpy(m->A, A, sizeof(double) * (size_t)(n * n));
        memcpy(m->B, B, sizeof(double) * (size_t)(2 * n));
        memcpy(m->bF, bF, sizeof(double) * (size_t)n);
        h_flange = w > 0.0 ? W_FLANGE / w : INFINITY;
        for (i = 0; i < n; i++) { y[i] = z[i]; y[n + i] = 0.0; }
        ny = 2 * n;
        m_f = bF[1] != 0.0 ? 1.0 / fabs(bF[1]) : INFINITY;
    } else {
        double w_r;
        m->n = 0;
        m->mkc[0] = model[0]; m->mkc[1] = model[1]; m->mkc[2] = model[2];
        w_r = sqrt(model[1] / model[0]);
        h_flange = w_r > 0.0 ? W_FLANGE / w_r : INFINITY;
        y[0] = x_r; y[1] = v_r; y[2] = 0.0; y[3] = 0.0;
        ny = 4;
        m_f = model[0];
    }
    m->cmd[0] = t; m->cmd[1] = model[3]; m->cmd[2] = model[4]; m->cmd[3] = model[5];
    m->cmd[4] = (t < model[6] && model[6] < t + h) ? model[6] : -1.0;
    m->cmd[5] = model[7];
    if (s->body) {
        y[ny++] = s->x_s; y[ny++] = s->v_s;
    }
    y[ny++] = 0.0;
    if (interface_rigid_integrate(s, q, t, h, y, ny, m_f, h_flange, stop_at_events, t_reached, msg, msg_size)
        != EECOSIM_OK)
        return EECOSIM_ERROR;
    for (i = 0; i < IFM_N_MAX; i++) m->dz[i] = 0.0;
    if (n >= 2) {
        for (i = 0; i < n; i++) m->dz[i] = y[n + i];
    } else {
        m->dz[0] = y[2]; m->dz[1] = y[3];
    }
    m->dx = m->dz[0]; m->dv = m->dz[1];
    if (msg != NULL && msg_size > 0) msg[0] = '\0';
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ InterfaceRobotStepper */
void interface_command(const MotionLaw *law, double t, double out[5])
{
    Command cmd = MotionLaw_command(law, t);
    double st[4], later[4], t_next, a_c, a_next;
    int ns = MotionLaw_switch_times(law, st), nl = 0, i, k;
    for (i = 0; i < ns; i++) {          /* sorted(b for b in switch_times if b > t) */
        double bb = st[i];
        if (bb > t) {
            k = nl++;
            while (k > 0 && later[k - 1] > bb) { later[k] = later[k - 1]; k--; }
            later[k] = bb;
        }
    }
    t_next = nl > 0 ? later[0] : -1.0;
    if (nl > 0) {
        double after;
        a_c = MotionLaw_command(law, 0.5 * (t + t_next)).acc;
        after = nl > 1 ? later[1] : t_next + 1.0;
        a_next = MotionLaw_command(law, 0.5 * (t_next + after)).acc;
    } else {
        a_c = MotionLaw_command(law, t + 1.0).acc;
        a_next = a_c;
    }
    out[0] = cmd.x_c; out[1] = cmd.v_c; out[2] = a_c;
    out[3] = t_next; out[4] = a_next;
}

void InterfaceRobotStepper_interface(const RobotStepper *s, double t, double out[IFM_MODEL_SIZE])
{
    if (s->two) {      /* no one-mass model: the n-state one (interface_n) */
        out[0] = 0.0; out[1] = 0.0; out[2] = 0.0;
    } else {
        out[0] = s->m; out[1] = s->k_r; out[2] = s->c_r;
    }
    interface_command(&s->law, t, out + 3);
}

void InterfaceRobotStepper_interface_n(const RobotStepper *s, double out[IFM_ROBOT_N_STATE_SIZE])
{
    const int N = ROBOT_IFM_N;
    double mf, mm, kg, cg, kr, cr, A[16], B[8], b[4], z[4];
    int i, j, o;
    for (i = 0; i < IFM_ROBOT_N_STATE_SIZE; i++) out[i] = 0.0;
    if (!s->two) return;
    mf = s->m_f; mm = s->m_m; kg = s->k_g; cg = s->c_g; kr = s->k_r; cr = s->c_r;
    A[0] = 0.0;       A[1] = 1.0;       A[2] = 0.0;                A[3] = 0.0;
    A[4] = -kg / mf;  A[5] = -cg / mf;  A[6] = kg / mf;            A[7] = cg / mf;
    A[8] = 0.0;       A[9] = 0.0;       A[10] = 0.0;               A[11] = 1.0;
    A[12] = kg / mm;  A[13] = cg / mm;  A[14] = -(kr + kg) / mm;   A[15] = -(cr + cg) / mm;
    B[0] = 0.0; B[1] = 0.0; B[2] = 0.0; B[3] = 0.0; B[4] = 0.0; B[5] = 0.0; B[6] = kr / mm; B[7] = cr / mm;
    b[0] = 0.0; b[1] = -1.0 / mf; b[2] = 0.0; b[3] = 0.0;
    z[0] = s->x_r; z[1] = s->v_r; z[2] = s->x_m; z[3] = s->v_m;
    out[0] = 4.0;
    o = 1;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) out[o + i * N + j] = A[i * 4 + j];
    o += N * N;
    for (i = 0; i < 4; i++) { out[o + 2 * i] = B[2 * i]; out[o + 2 * i + 1] = B[2 * i + 1]; }
    o += 2 * N;
    for (i = 0; i < 4; i++) out[o + i] = b[i];
    o += N;
    for (i = 0; i < 4; i++) out[o + i] = z[i];
}

int InterfaceRobotStepper_advance_response(RobotStepper *s, double t, double h, double dx, double dv, double F_avg,
                                           int sensor, double t_sensor, char *msg, size_t msg_size)
{
    double in[3];
    in[0] = dx; in[1] = dv; in[2] = F_avg;
    if (check_step("InterfaceRobotStepper_advance_response", t, h, in, 3, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (RobotStepper_advance(s, t, h, 0.0, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->x_r += dx;
    s->v_r += dv;
    s->F = F_avg;
    return EECOSIM_OK;
}

int InterfaceRobotStepper_advance_response_n(RobotStepper *s, double t, double h, const double dz[4], double F_avg,
                                             int sensor, double t_sensor, char *msg, size_t msg_size)
{
    double in[5];
    in[0] = dz[0]; in[1] = dz[1]; in[2] = dz[2]; in[3] = dz[3]; in[4] = F_avg;
    if (check_step("InterfaceRobotStepper_advance_response", t, h, in, 5, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (RobotStepper_advance(s, t, h, 0.0, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    s->x_r += dz[0];
    s->v_r += dz[1];
    s->x_m += dz[2];
    s->v_m += dz[3];
    s->F = F_avg;
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ FMU cores */
int BistableIfmFmu_initialize(BistableIfmFmu *f, const Params *p, double h_max, double start_time, double x_r,
                              double v_r, double a_r, char *msg, size_t msg_size)
{
    BistableIfmFmu g;
    if (f == NULL || p == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "BistableIfmFmu_initialize: NULL pointer");
        return EECOSIM_ERROR;
    }
    /* the parent's checks (parameters, h_max, the inputs), then the subclass's refusal in _build */
    if (BistableFmu_initialize(&g.core, p, h_max, start_time, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (InterfaceBistableStepper_init(&g.core.model, &g.ifm, p, h_max, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    BistableStepper_start(&g.core.model, start_time, x_r, v_r, a_r);
    BistableFmu_write(&g.core, start_time);
    g.core.F_robot_avg = g.core.F_robot;
    g.ifm_dx = g.ifm_dv = g.ifm_valid = 0.0;
    memset(g.ifm_dz, 0, sizeof g.ifm_dz);
    *f = g;
    return EECOSIM_OK;
}

int BistableIfmFmu_do_step(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                           const double model[IFM_MODEL_SIZE], char *msg, size_t msg_size)
{
    return BistableIfmFmu_do_step_n(f, t, h, x_r, v_r, a_r, model, NULL, msg, msg_size);
}

int BistableIfmFmu_do_step_n(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                             const double model[IFM_MODEL_SIZE], const double *lin, char *msg, size_t msg_size)
{
    return BistableIfmFmu_do_step_until(f, t, h, x_r, v_r, a_r, model, lin, 0, NULL, msg, msg_size);
}

int BistableIfmFmu_do_step_until(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                                 const double model[IFM_MODEL_SIZE], const double *lin, int stop_at_events,
                                 double *t_reached, char *msg, size_t msg_size)
{
    int rc, i;
    double te = t + h;
    if (f == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "BistableIfmFmu_do_step: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (lin != NULL && lin[0] != 0.0)      /* the n-state model (the command from model) */
        rc = InterfaceBistableStepper_advance_until(&f->core.model, &f->ifm, t, h, x_r, v_r, a_r, model, lin,
                                                    stop_at_events, &te, msg, msg_size);
    else
        rc = InterfaceBistableStepper_advance_until(&f->core.model, &f->ifm, t, h, x_r, v_r, a_r,
                                                    (model != NULL && model[0] != 0.0) ? model : NULL, NULL,
                                                    stop_at_events, &te, msg, msg_size);
    if (rc != EECOSIM_OK) return EECOSIM_ERROR;
    if (!stop_at_events) te = t + h;
    BistableFmu_write(&f->core, te);
    f->core.F_robot_avg = f->core.model.F_robot_avg;
    f->ifm_dx = f->ifm.dx; f->ifm_dv = f->ifm.dv; f->ifm_valid = f->ifm.valid;
    for (i = 0; i < IFM_N_MAX; i++) f->ifm_dz[i] = f->ifm.dz[i];
    if (t_reached != NULL) *t_reached = te;
    return EECOSIM_OK;
}

int RigidIfmFmu_initialize(RigidIfmFmu *f, const Params *p, double h_max, double start_time, double x_r, double v_r,
                           double a_r, char *msg, size_t msg_size)
{
    RigidIfmFmu g;
    if (f == NULL || p == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "RigidIfmFmu_initialize: NULL pointer");
        return EECOSIM_ERROR;
    }
    /* the parent's checks (parameters, h_max, the inputs), then the subclass's stepper (_build) */
    if (RigidFmu_initialize(&g.core, p, h_max, start_time, x_r, v_r, a_r, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (InterfaceRigidStepper_init(&g.core.model, &g.ifm, p, h_max, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    RigidStepper_start(&g.core.model, start_time, x_r, v_r, a_r);
    RigidFmu_write(&g.core, start_time);
    g.core.F_robot_avg = g.core.F_robot;
    g.ifm_dx = g.ifm_dv = g.ifm_valid = 0.0;
    memset(g.ifm_dz, 0, sizeof g.ifm_dz);
    *f = g;
    return EECOSIM_OK;
}

int RigidIfmFmu_do_step_n(RigidIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                          const double model[IFM_MODEL_SIZE], const double *lin, char *msg, size_t msg_size)
{
    return RigidIfmFmu_do_step_until(f, t, h, x_r, v_r, a_r, model, lin, 0, NULL, msg, msg_size);
}

int RigidIfmFmu_do_step_until(RigidIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                              const double model[IFM_MODEL_SIZE], const double *lin, int stop_at_events,
                              double *t_reached, char *msg, size_t msg_size)
{
    int i;
    double te = t + h;
    const double *mdl = (model != NULL && model[0] != 0.0) ? model : NULL;
    if (f == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "RigidIfmFmu_do_step: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (lin != NULL && lin[0] != 0.0) mdl = model;      /* the n-state model (the command from model) */
    if (InterfaceRigidStepper_advance_until(&f->core.model, &f->ifm, t, h, x_r, v_r, a_r, mdl,
                                            (lin != NULL && lin[0] != 0.0) ? lin : NULL, stop_at_events, &te, msg,
                                            msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (!stop_at_events) te = t + h;
    RigidFmu_write(&f->core, te);
    f->core.F_robot_avg = f->core.model.F_robot_avg;
    f->ifm_dx = f->ifm.m.dx; f->ifm_dv = f->ifm.m.dv; f->ifm_valid = f->ifm.m.valid;
    for (i = 0; i < IFM_N_MAX; i++) f->ifm_dz[i] = f->ifm.m.dz[i];
    if (t_reached != NULL) *t_reached = te;
    return EECOSIM_OK;
}

void RobotIfmFmu_write(RobotIfmFmu *f, double t)
{
    double o[IFM_MODEL_SIZE];
    RobotFmu_write(&f->core, t);
    InterfaceRobotStepper_interface(&f->core.model, t, o);
    InterfaceRobotStepper_interface_n(&f->core.model, f->ifm_lin);
    f->ifm_m = o[0]; f->ifm_k = o[1]; f->ifm_c = o[2]; f->ifm_x_c = o[3]; f->ifm_v_c = o[4]; f->ifm_a_c = o[5];
    f->ifm_t_next = o[6]; f->ifm_a_next = o[7];
}

int RobotIfmFmu_initialize(RobotIfmFmu *f, const Params *p, double m_t, int reading, double T_scan,
                           double scan_phase, double h_max, double start_time, char *msg, size_t msg_size)
{
    RobotIfmFmu g;
    if (f == NULL || p == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "RobotIfmFmu_initialize: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (RobotFmu_initialize(&g.core, p, m_t, reading, T_scan, scan_phase, h_max, start_time, msg, msg_size)
        != EECOSIM_OK)
        return EECOSIM_ERROR;
    RobotIfmFmu_write(&g, start_time);
    *f = g;
    return EECOSIM_OK;
}

int RobotIfmFmu_do_step(RobotIfmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                        double ifm_dx, double ifm_dv, double ifm_valid, char *msg, size_t msg_size)
{
    return RobotIfmFmu_do_step_n(f, t, h, F_robot, sensor, t_sensor, ifm_dx, ifm_dv, ifm_valid, NULL, msg, msg_size);
}

int RobotIfmFmu_do_step_n(RobotIfmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                          double ifm_dx, double ifm_dv, double ifm_valid, const double *ifm_dz, char *msg,
                          size_t msg_size)
{
    static const double zero[ROBOT_IFM_N] = {0.0};
    int rc;
    if (f == NULL) {
        if (msg != NULL && msg_size > 0) snprintf(msg, msg_size, "RobotIfmFmu_do_step: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (!(ifm_valid == 0.0 || ifm_valid == 1.0)) {
        char r1[40], r2[40];
        if (msg != NULL && msg_size > 0)
            snprintf(msg, msg_size, "Variable ifm_valid at t = %s s: expected 1 (the end-effector's forced response "
                     "ifm_dx, ifm_dv over the step) or 0 (none) but was %s", eecosim_repr(t, r1, sizeof r1),
                     eecosim_repr(ifm_valid, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    if (!(ifm_valid > 0.5)) {     /* Robot's step: the input force held */
        if (RobotFmu_do_step(&f->core, t, h, F_robot, sensor, t_sensor, msg, msg_size) != EECOSIM_OK)
            return EECOSIM_ERROR;
        RobotIfmFmu_write(f, t + h);
        return EECOSIM_OK;
    }
    f->core.warning[0] = '\0';
    if (f->core.model.two)      /* the end-effector used the n-state model */
        rc = InterfaceRobotStepper_advance_response_n(&f->core.model, t, h, ifm_dz != NULL ? ifm_dz : zero, F_robot,
                                                      sensor != 0, t_sensor, msg, msg_size);
    else
        rc = InterfaceRobotStepper_advance_response(&f->core.model, t, h, ifm_dx, ifm_dv, F_robot, sensor != 0,
                                                    t_sensor, msg, msg_size);
    if (rc != EECOSIM_OK) return EECOSIM_ERROR;
    if (f->core.model.note[0] != '\0') {
        memcpy(f->core.warning, f->core.model.note, sizeof f->core.warning);
        f->core.model.note[0] = '\0';
    }
    RobotIfmFmu_write(f, t + h);
    return EECOSIM_OK;
}

size_t eecosim_interface_sizeof(const char *type_name)
{
    static const struct { const char *name; size_t size; } T[] = {
        {"InterfaceBistableStepper", sizeof(InterfaceBistableStepper)}, {"BistableIfmFmu", sizeof(BistableIfmFmu)},
        {"RobotIfmFmu", sizeof(RobotIfmFmu)}, {"InterfaceRigidStepper", sizeof(InterfaceRigidStepper)},
        {"RigidIfmFmu", sizeof(RigidIfmFmu)},
    };
    size_t i;
    if (type_name == NULL) return 0;
    for (i = 0; i < sizeof T / sizeof T[0]; i++)
        if (strcmp(T[i].name, type_name) == 0) return T[i].size;
    return 0;
}
