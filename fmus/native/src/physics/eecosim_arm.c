/* eecosim_arm.c -- see eecosim_arm.h. Mirrors models/arm_joints.py, fmus/arm_stepping.py and fmus/robot_arm.py
 * operation by operation (bit-identical results). */
#include "eecosim_arm.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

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

/* ------------------------------------------------------------------ models/arm_joints.py */
int arm_cholesky(int n, const double *M, double *L)
{
    int i, j, k;
    for (i = 0; i < n * n; i++) L[i] = 0.0;
    for (j = 0; j < n; j++) {
        double d = M[j * n + j], ljj;
        for (k = 0; k < j; k++) d -= L[j * n + k] * L[j * n + k];
        if (!(d > 0.0)) return j;
        ljj = sqrt(d);
        L[j * n + j] = ljj;
        for (i = j + 1; i < n; i++) {
            double a = M[i * n + j];
            for (k = 0; k < j; k++) a -= L[i * n + k] * L[j * n + k];
            L[i * n + j] = a / ljj;
        }
    }
    return -1;
}

void arm_solve(int n, const double *L, const double *b, double *x)
{
    double y[ARM_N_MAX];
    int i, k;
    for (i = 0; i < n; i++) {
        double a = b[i];
        for (k = 0; k < i; k++) a -= L[i * n + k] * y[k];
        y[i] = a / L[i * n + i];
    }
    for (i = 0; i < n; i++) x[i] = 0.0;
    for (i = n - 1; i >= 0; i--) {
        double a = y[i];
        for (k = i + 1; k < n; k++) a -= L[k * n + i] * x[k];
        x[i] = a / L[i * n + i];
    }
}

void arm_inverse(int n, const double *L, double *inv)
{
    double e[ARM_N_MAX], col[ARM_N_MAX];
    int i, j;
    for (j = 0; j < n; j++) {
        for (i = 0; i < n; i++) e[i] = i == j ? 1.0 : 0.0;
        arm_solve(n, L, e, col);
        for (i = 0; i < n; i++) inv[i * n + j] = col[i];
    }
}

void arm_tool_inertia(int n, const double *M, const double *Ju, double m_t, double *out)
{
    int i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) out[i * n + j] = M[i * n + j] + m_t * Ju[i] * Ju[j];
}

double arm_effective_mass(int n, const double *Minv, const double *Ju)
{
    double g = 0.0;
    int i, j;
    for (i = 0; i < n; i++) {
        double r = 0.0;
        for (j = 0; j < n; j++) r += Minv[i * n + j] * Ju[j];
        g += Ju[i] * r;
    }
    return 1.0 / g;
}

double arm_along(int n, const double *gains, const double *Ju)
{
    double acc = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        if (Ju[i] != 0.0) {
            if (gains[i] == 0.0) return 0.0;
            acc += Ju[i] * Ju[i] / gains[i];
        }
    }
    return 1.0 / acc;
}

double arm_frequency_scale(int n, const double *Minv, const double *K)
{
    double w2 = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        double x = Minv[i * n + i] * K[i];
        if (x > w2) w2 = x;
    }
    return sqrt(w2);
}

void arm_state_matrix(int n, const double *Minv, const double *K, const double *D, double W, double *A)
{
    int m = 2 * n, i, j;
    for (i = 0; i < m * m; i++) A[i] = 0.0;
    for (i = 0; i < n; i++) {
        A[i * m + n + i] = W;
        for (j = 0; j < n; j++) {
            A[(n + i) * m + j] = -(Minv[i * n + j] * K[j]) / W;
            A[(n + i) * m + n + j] = -(Minv[i * n + j] * D[j]);
        }
    }
}

void arm_equilibrium(int n, const double *K, const double *Ju, const double *Ms, double F, double acc,
                     double *e_star)
{
    int i;
    for (i = 0; i < n; i++) e_star[i] = -(Ju[i] * F + Ms[i] * acc) / K[i];
}

void arm_propagate(int n, const double *P, const double *s, const double *e_star, double W, double x_c0,
                   double v_c0, double x_c1, double v_c1, double *dq, double *dqd)
{
    double y[ARM_NS_MAX];
    int m = 2 * n, i, k;
    for (i = 0; i < n; i++) {
        y[i] = dq[i] - s[i] * x_c0 - e_star[i];
        y[n + i] = (dqd[i] - s[i] * v_c0) / W;
    }
    for (i = 0; i < n; i++) {
        double a = P[i * m] * y[0], b = P[(n + i) * m] * y[0];
        for (k = 1; k < m; k++) {
            a += P[i * m + k] * y[k];
            b += P[(n + i) * m + k] * y[k];
        }
        dq[i] = s[i] * x_c1 + e_star[i] + a;
        dqd[i] = s[i] * v_c1 + W * b;
    }
}

double arm_dot(int n, const double *a, const double *b)
{
    double acc = 0.0;
    int i;
    for (i = 0; i < n; i++) acc += a[i] * b[i];
    return acc;
}

double arm_acceleration(int n, const double *Minv, const double *K, const double *D, const double *Ju,
                        const double *s, const double *dq, const double *dqd, double x_c, double v_c, double F)
{
    double tau[ARM_N_MAX], a = 0.0;
    int i, j;
    for (i = 0; i < n; i++) tau[i] = K[i] * (s[i] * x_c - dq[i]) + D[i] * (s[i] * v_c - dqd[i]) - Ju[i] * F;
    for (i = 0; i < n; i++) {
        double r = 0.0;
        for (j = 0; j < n; j++) r += Minv[i * n + j] * tau[j];
        a += Ju[i] * r;
    }
    return a;
}

/* (R7)-(R9): the interface model */
typedef char arm_ifm_fits[(IFM_N_MAX >= ARM_NS_MAX) ? 1 : -1];   /* the contract carries the 2n joint states */

int arm_pivot(int n, const double *Ju)
{
    int r = 0, i;
    for (i = 1; i < n; i++)
        if (fabs(Ju[i]) > fabs(Ju[r])) r = i;
    return r;
}

void arm_to_flange(int n, const double *Ju, int r, const double *dq, double *p)
{
    int j, k = 1;
    p[0] = arm_dot(n, Ju, dq);
    for (j = 0; j < n; j++)
        if (j != r) p[k++] = Ju[r] * dq[j];
}

void arm_from_flange(int n, const double *Ju, int r, const double *p, double *dq)
{
    double acc = p[0];
    int j, k = 1;
    for (j = 0; j < n; j++) dq[j] = 0.0;
    for (j = 0; j < n; j++) {
        if (j != r) {
            dq[j] = p[k] / Ju[r];
            acc -= Ju[j] * dq[j];
            k++;
        }
    }
    dq[r] = acc / Ju[r];
}

void arm_flange_rate(int n, const double *Minv, const double *Ju, int r, const double *tau, double *out)
{
    double a[ARM_N_MAX];
    int i, j;
    for (i = 0; i < n; i++) {
        double acc = 0.0;
        for (j = 0; j < n; j++) acc += Minv[i * n + j] * tau[j];
        a[i] = acc;
    }
    arm_to_flange(n, Ju, r, a, out);
}

void arm_interface_model(int n, const double *Minv, const double *K, const double *D, const double *Ju,
                         const double *s, int r, double *A, double *B, double *b)
{
    double e[ARM_N_MAX] = {0.0}, u[ARM_N_MAX] = {0.0}, tk[ARM_N_MAX] = {0.0}, td[ARM_N_MAX] = {0.0};
    double gk[ARM_N_MAX], gd[ARM_N_MAX], gf[ARM_N_MAX];
    int m = 2 * n, i, j, k;
    for (i = 0; i < m * m; i++) A[i] = 0.0;
    for (i = 0; i < m * 2; i++) B[i] = 0.0;
    for (i = 0; i < m; i++) b[i] = 0.0;
    for (k = 0; k < n; k++) A[2 * k * m + 2 * k + 1] = 1.0;
    for (j = 0; j < n; j++) {
        for (i = 0; i < n; i++) e[i] = 0.0;
        e[j] = 1.0;
        arm_from_flange(n, Ju, r, e, u);           /* column j of T^-1 */
        for (i = 0; i < n; i++) { tk[i] = K[i] * u[i]; td[i] = D[i] * u[i]; }
        arm_flange_rate(n, Minv, Ju, r, tk, gk);
        arm_flange_rate(n, Minv, Ju, r, td, gd);
        for (k = 0; k < n; k++) {
            A[(2 * k + 1) * m + 2 * j] = -gk[k];
            A[(2 * k + 1) * m + 2 * j + 1] = -gd[k];
        }
    }
    for (i = 0; i < n; i++) { tk[i] = K[i] * s[i]; td[i] = D[i] * s[i]; }
    arm_flange_rate(n, Minv, Ju, r, tk, gk);
    arm_flange_rate(n, Minv, Ju, r, td, gd);
    arm_flange_rate(n, Minv, Ju, r, Ju, gf);
    for (k = 0; k < n; k++) {
        B[(2 * k + 1) * 2] = gk[k];
        B[(2 * k + 1) * 2 + 1] = gd[k];
        b[2 * k + 1] = -gf[k];
    }
}

int arm_check(int n, const double *M, const double *K, const double *D, const double *Ju, const double *s,
              double m_t, char *msg, size_t msg_size)
{
    const int N = ARM_N_MAX;
    double Mn[ARM_N_MAX * ARM_N_MAX] = {0.0}, Mt[ARM_N_MAX * ARM_N_MAX], L[ARM_N_MAX * ARM_N_MAX], js;
    char r1[40], r2[40];
    int i, j, k, moving = 0;
    if (M == NULL || K == NULL || D == NULL || Ju == NULL || s == NULL) {
        put_msg(msg, msg_size, "arm_check: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (!(1 <= n && n <= N)) {
        put_msg(msg, msg_size, "Variable n: expected the number of joints, a whole number from 1 to %d, but was %d",
                N, n);
        return EECOSIM_ERROR;
    }
    for (i = 0; i < n; i++)
        for (j = i + 1; j < n; j++)
            if (M[i * N + j] != M[j * N + i]) {
                put_msg(msg, msg_size, "Variables M_%d_%d, M_%d_%d: expected a symmetric joint-space inertia but "
                        "M_%d_%d = %s and M_%d_%d = %s", i, j, j, i, i, j, eecosim_repr(M[i * N + j], r1, sizeof r1),
                        j, i, eecosim_repr(M[j * N + i], r2, sizeof r2));
                return EECOSIM_ERROR;
            }
    for (i = 0; i < n; i++)
        if (!(K[i] > 0.0)) {
            put_msg(msg, msg_size, "Variable K_%d: expected a joint stiffness > 0 N.m/rad (the joint controller holds "
                    "every joint) but was %s", i, eecosim_repr(K[i], r1, sizeof r1));
            return EECOSIM_ERROR;
        }
    for (i = 0; i < n; i++)
        if (!(D[i] >= 0.0)) {
            put_msg(msg, msg_size, "Variable D_%d: expected a joint damping >= 0 N.m.s/rad but was %s", i,
                    eecosim_repr(D[i], r1, sizeof r1));
            return EECOSIM_ERROR;
        }
    if (!(m_t >= 0.0)) {
        put_msg(msg, msg_size, "Variable m_t: expected a tool mass >= 0 kg but was %s",
                eecosim_repr(m_t, r1, sizeof r1));
        return EECOSIM_ERROR;
    }
    for (i = 0; i < n; i++)
        if (Ju[i] != 0.0) moving = 1;
    if (!moving) {
        put_msg(msg, msg_size, "Variables J_u_*: expected the TCP to move along u with some joint but J_u = 0 (a "
                "singular direction: the mount, not the arm, takes the impact)");
        return EECOSIM_ERROR;
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) Mn[i * n + j] = M[i * N + j];
    arm_tool_inertia(n, Mn, Ju, m_t, Mt);
    k = arm_cholesky(n, Mt, L);
    if (k >= 0) {
        put_msg(msg, msg_size, "Variables M_*: expected a positive definite joint-space inertia but its pivot at "
                "joint %d is not > 0 (zero or missing inertia, or M_%d_%d = %s too small)", k, k, k,
                eecosim_repr(M[k * N + k], r1, sizeof r1));
        return EECOSIM_ERROR;
    }
    {   /* the divisors of m_u (R3) and of T^-1 (R7) */
        double x[ARM_N_MAX], g;
        int r = arm_pivot(n, Ju);
        arm_solve(n, L, Ju, x);
        g = arm_dot(n, Ju, x);
        if (!(fabs(Ju[r]) >= DBL_MIN && g >= DBL_MIN && g < INFINITY)) {
            char r3[40];
            put_msg(msg, msg_size, "Variable J_u_%d: expected the TCP to move along u (its largest J_u_i and "
                    "J_u M^-1 J_u^T = 1 / m_u normal numbers > 0) but J_u_%d = %s and J_u M^-1 J_u^T = %s (a nearly "
                    "singular direction)", r, r, eecosim_repr(Ju[r], r1, sizeof r1), eecosim_repr(g, r3, sizeof r3));
            return EECOSIM_ERROR;
        }
    }
    js = arm_dot(n, Ju, s);
    if (!(fabs(js - 1.0) <= ARM_S_TOL)) {
        put_msg(msg, msg_size, "Variables s_*, J_u_*: expected a joint motion s that moves the TCP 1 m along u per "
                "metre (J_u s = 1 within %s) but J_u s = %s", eecosim_repr(ARM_S_TOL, r1, sizeof r1),
                eecosim_repr(js, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ ArmStepper (fmus/arm_stepping.py) */
int ArmStepper_init(ArmStepper *a, int n, const double *M, const double *K, const double *D, const double *Ju,
                    const double *s, double m_t, const MotionLaw *law, double DT, int reading, double T_scan,
                    double phase, double h_max, char *msg, size_t msg_size)
{
    ArmStepper x;
    double Mn[ARM_N_MAX * ARM_N_MAX] = {0.0}, L[ARM_N_MAX * ARM_N_MAX];
    int i, j;
    if (a == NULL || law == NULL) { put_msg(msg, msg_size, "ArmStepper_init: NULL pointer"); return EECOSIM_ERROR; }
    if (arm_check(n, M, K, D, Ju, s, m_t, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    memset(&x, 0, sizeof x);
    x.n = n;
    for (i = 0; i < n; i++) {
        x.K[i] = K[i]; x.D[i] = D[i]; x.Ju[i] = Ju[i]; x.s[i] = s[i];
        for (j = 0; j < n; j++) Mn[i * n + j] = M[i * ARM_N_MAX + j];
    }
    arm_tool_inertia(n, Mn, x.Ju, m_t, x.M);
    arm_cholesky(n, x.M, L);
    arm_inverse(n, L, x.Minv);
    x.m_u = arm_effective_mass(n, x.Minv, x.Ju);
    x.k_u = arm_along(n, x.K, x.Ju);
    x.c_u = arm_along(n, x.D, x.Ju);
    if (RobotStepper_init(&x.r, x.m_u, x.k_u, x.c_u, law, DT, reading, T_scan, phase, h_max, msg, msg_size)
        != EECOSIM_OK)
        return EECOSIM_ERROR;
    for (i = 0; i < n; i++) x.Ms[i] = arm_dot(n, &x.M[i * n], x.s);
    x.W = arm_frequency_scale(n, x.Minv, x.K);
    arm_state_matrix(n, x.Minv, x.K, x.D, x.W, x.A);
    x.P_n = x.P_next = 0;
    x.pivot = arm_pivot(n, x.Ju);
    arm_interface_model(n, x.Minv, x.K, x.D, x.Ju, x.s, x.pivot, x.ifm_A, x.ifm_B, x.ifm_b);
    *a = x;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

/* _P: exp(A h) (cached) */
static void arm_P(ArmStepper *a, double h, double *P)
{
    int i, m = 2 * a->n;
    size_t size = sizeof(double) * (size_t)(m * m);
    for (i = 0; i < a->P_n; i++) {
        if (a->P_h[i] == h) {
            memcpy(P, a->P[i], size);
            return;
        }
    }
    expm(m, a->A, h, P);
    i = a->P_n < ROBOT_PHI_CACHE ? a->P_n++ : a->P_next;
    if (a->P_n == ROBOT_PHI_CACHE) a->P_next = (i + 1) % ROBOT_PHI_CACHE;
    a->P_h[i] = h;
    memcpy(a->P[i], P, size);
}

int ArmStepper_advance(ArmStepper *a, double t, double h, double F_robot, int sensor, double t_sensor, char *msg,
                       size_t msg_size)
{
    return ArmStepper_advance_until(a, t, h, F_robot, sensor, t_sensor, 0, NULL, msg, msg_size);
}

int ArmStepper_advance_until(ArmStepper *a, double t, double h, double F_robot, int sensor, double t_sensor,
                             int stop_at_events, double *t_reached, char *msg, size_t msg_size)
{
    double in[2], cuts[5], e_star[ARM_N_MAX], P[ARM_NS_MAX * ARM_NS_MAX], at;
    RobotStepper *r;
    Command c0;
    int nc, i, n;
    if (a == NULL) { put_msg(msg, msg_size, "ArmStepper_advance: NULL pointer"); return EECOSIM_ERROR; }
    in[0] = F_robot; in[1] = t_sensor;
    if (check_step("ArmStepper_advance", t, h, in, 2, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    r = &a->r;
    n = a->n;
    r->note[0] = '\0';
    if (RobotStepper_react(r, t, h, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    r->F = F_robot;
    nc = RobotStepper_cuts(r, t, t + h, cuts);
    if (stop_at_events && nc > 1) nc = 1;   /* (early return, C only) end at the first breakpoint inside */
    at = t;
    c0 = MotionLaw_command(&r->law, at);
    for (i = 0; i < nc; i++) {
        double bb = cuts[i], span = bb - at, acc;
        Command c1;
        if (span <= 0.0) continue;
        c1 = MotionLaw_command(&r->law, bb);
        acc = MotionLaw_command(&r->law, at + 0.5 * span).acc;
        arm_equilibrium(n, a->K, a->Ju, a->Ms, F_robot, acc, e_star);
        arm_P(a, span, P);
        arm_propagate(n, P, a->s, e_star, a->W, c0.x_c, c0.v_c, c1.x_c, c1.v_c, a->dq, a->dqd);
        r->n_substeps += 1;
        at = bb;
        c0 = c1;
    }
    r->x_r = arm_dot(n, a->Ju, a->dq);
    r->v_r = arm_dot(n, a->Ju, a->dqd);
    if (t_reached != NULL) *t_reached = cuts[nc - 1];
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

double ArmStepper_acceleration(const ArmStepper *a, double t, const Command *c)
{
    Command cc;
    if (c == NULL) {
        cc = MotionLaw_command(&a->r.law, t);
        c = &cc;
    }
    return arm_acceleration(a->n, a->Minv, a->K, a->D, a->Ju, a->s, a->dq, a->dqd, c->x_c, c->v_c, a->r.F);
}

void ArmStepper_interface(const ArmStepper *a, double t, double out[IFM_MODEL_SIZE])
{
    out[0] = 0.0; out[1] = 0.0; out[2] = 0.0;
    interface_command(&a->r.law, t, out + 3);
}

void ArmStepper_interface_n(const ArmStepper *a, double out[IFM_N_STATE_SIZE])
{
    const int N = IFM_N_MAX;
    double p[ARM_N_MAX], pd[ARM_N_MAX], z[ARM_NS_MAX];
    int n = a->n, m = 2 * a->n, i, j, k, o;
    for (i = 0; i < IFM_N_STATE_SIZE; i++) out[i] = 0.0;
    arm_to_flange(n, a->Ju, a->pivot, a->dq, p);
    arm_to_flange(n, a->Ju, a->pivot, a->dqd, pd);
    for (k = 0; k < n; k++) { z[2 * k] = p[k]; z[2 * k + 1] = pd[k]; }
    out[0] = (double)m;
    o = 1;
    for (i = 0; i < m; i++)
        for (j = 0; j < m; j++) out[o + i * N + j] = a->ifm_A[i * m + j];
    o += N * N;
    for (i = 0; i < m; i++) { out[o + 2 * i] = a->ifm_B[2 * i]; out[o + 2 * i + 1] = a->ifm_B[2 * i + 1]; }
    o += 2 * N;
    for (i = 0; i < m; i++) out[o + i] = a->ifm_b[i];
    o += N;
    for (i = 0; i < m; i++) out[o + i] = z[i];
}

int ArmStepper_advance_response_n(ArmStepper *a, double t, double h, const double *dz, double F_avg, int sensor,
                                  double t_sensor, char *msg, size_t msg_size)
{
    double in[ARM_NS_MAX + 1], dp[ARM_N_MAX] = {0.0}, dpd[ARM_N_MAX] = {0.0}, ddq[ARM_N_MAX], ddqd[ARM_N_MAX];
    int n, i, k;
    if (a == NULL || dz == NULL) {
        put_msg(msg, msg_size, "ArmStepper_advance_response_n: NULL pointer");
        return EECOSIM_ERROR;
    }
    n = a->n;
    for (i = 0; i < 2 * n; i++) in[i] = dz[i];
    in[2 * n] = F_avg;
    if (check_step("ArmStepper_advance_response", t, h, in, 2 * n + 1, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (ArmStepper_advance(a, t, h, 0.0, sensor, t_sensor, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    for (k = 0; k < n; k++) { dp[k] = dz[2 * k]; dpd[k] = dz[2 * k + 1]; }
    arm_from_flange(n, a->Ju, a->pivot, dp, ddq);
    arm_from_flange(n, a->Ju, a->pivot, dpd, ddqd);
    for (i = 0; i < n; i++) { a->dq[i] = a->dq[i] + ddq[i]; a->dqd[i] = a->dqd[i] + ddqd[i]; }
    a->r.x_r = arm_dot(n, a->Ju, a->dq);
    a->r.v_r = arm_dot(n, a->Ju, a->dqd);
    a->r.F = F_avg;
    return EECOSIM_OK;
}

/* ------------------------------------------------------------------ RobotArm (fmus/robot_arm.py) */
void RobotArmFmu_write(RobotArmFmu *f, double t)
{
    const ArmStepper *a = &f->model;
    const RobotStepper *m = &a->r;
    Command c = MotionLaw_command(&m->law, t);
    double t_stop;
    f->x_r = m->x_r; f->v_r = m->v_r; f->x_c = c.x_c; f->v_c = c.v_c;
    f->a_r = ArmStepper_acceleration(a, t, &c);
    f->braking = 0.0 <= m->t_react && m->t_react <= t;
    f->t_detect = (0.0 <= m->t_detect && m->t_detect <= t) ? m->t_detect : -1.0;
    f->t_react = (0.0 <= m->t_react && m->t_react <= t) ? m->t_react : -1.0;
    t_stop = m->law.t_stop;
    f->t_standstill = t_stop <= t ? t_stop : -1.0;
    f->m_u = a->m_u; f->k_u = a->k_u; f->c_u = a->c_u;
    ArmStepper_interface(a, t, f->ifm_model);
    ArmStepper_interface_n(a, f->ifm_lin);
}

int RobotArmFmu_initialize(RobotArmFmu *f, const Params *p, int n, const double *M, const double *K,
                           const double *D, const double *Ju, const double *s, double m_t, int reading,
                           double T_scan, double scan_phase, double h_max, double start_time, char *msg,
                           size_t msg_size)
{
    MotionLaw law;
    if (f == NULL || p == NULL) {
        put_msg(msg, msg_size, "RobotArmFmu_initialize: NULL pointer");
        return EECOSIM_ERROR;
    }
    if (params_validate(p, msg, msg_size) != EECOSIM_OK) return EECOSIM_ERROR;
    if (fmu_check_controller(reading, T_scan, scan_phase, h_max, start_time, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    MotionLaw_init(&law, p->a_c, p->V_c, p->d_c);
    memset(f, 0, sizeof *f);
    if (ArmStepper_init(&f->model, n, M, K, D, Ju, s, m_t, &law, p->DT, reading, T_scan, scan_phase, h_max, msg,
                        msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    RobotArmFmu_write(f, start_time);
    f->warning[0] = '\0';
    return EECOSIM_OK;
}

int RobotArmFmu_do_step(RobotArmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor, char *msg,
                        size_t msg_size)
{
    if (f == NULL) { put_msg(msg, msg_size, "RobotArmFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
    f->warning[0] = '\0';
    if (ArmStepper_advance(&f->model, t, h, F_robot, sensor != 0, t_sensor, msg, msg_size) != EECOSIM_OK)
        return EECOSIM_ERROR;
    if (f->model.r.note[0] != '\0') {
        memcpy(f->warning, f->model.r.note, sizeof f->warning);
        f->model.r.note[0] = '\0';      /* m.notes.clear() */
    }
    RobotArmFmu_write(f, t + h);
    return EECOSIM_OK;
}

int RobotArmFmu_do_step_until(RobotArmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                              double ifm_valid, const double *ifm_dz, int stop_at_events, double *t_reached,
                              char *msg, size_t msg_size)
{
    double te = t + h;
    if (f == NULL) { put_msg(msg, msg_size, "RobotArmFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
    if (!(ifm_valid == 0.0 || ifm_valid == 1.0)) {
        char r1[40], r2[40];
        put_msg(msg, msg_size, "Variable ifm_valid at t = %s s: expected 1 (the end-effector's forced response "
                "ifm_dz_* over the step) or 0 (none) but was %s", eecosim_repr(t, r1, sizeof r1),
                eecosim_repr(ifm_valid, r2, sizeof r2));
        return EECOSIM_ERROR;
    }
    f->warning[0] = '\0';
    if (ifm_valid > 0.5) {      /* the end-effector integrated the arm's n-state model over the step */
        if (ifm_dz == NULL) { put_msg(msg, msg_size, "RobotArmFmu_do_step: NULL pointer"); return EECOSIM_ERROR; }
        if (ArmStepper_advance_response_n(&f->model, t, h, ifm_dz, F_robot, sensor != 0, t_sensor, msg, msg_size)
            != EECOSIM_OK)
            return EECOSIM_ERROR;
    } else if (ArmStepper_advance_until(&f->model, t, h, F_robot, sensor != 0, t_sensor, stop_at_events, &te, msg,
                                        msg_size) != EECOSIM_OK) {
        return EECOSIM_ERROR;
    }
    if (!stop_at_events) te = t + h;
    if (f->model.r.note[0] != '\0') {
        memcpy(f->warning, f->model.r.note, sizeof f->warning);
        f->model.r.note[0] = '\0';      /* m.notes.clear() */
    }
    RobotArmFmu_write(f, te);
    if (t_reached != NULL) *t_reached = te;
    clear_msg(msg, msg_size);
    return EECOSIM_OK;
}

size_t eecosim_arm_sizeof(const char *type_name)
{
    if (type_name == NULL) return 0;
    if (strcmp(type_name, "ArmStepper") == 0) return sizeof(ArmStepper);
    if (strcmp(type_name, "RobotArmFmu") == 0) return sizeof(RobotArmFmu);
    return 0;
}
