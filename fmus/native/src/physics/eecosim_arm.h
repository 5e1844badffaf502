/* eecosim_arm.h -- C99 port of models/arm_joints.py (the n joints of a robot arm linearised at the contact pose,
 * equations R0-R6 there), of ArmStepper (fmus/arm_stepping.py) and of the RobotArm FMU's per-step logic
 * (fmus/robot_arm.py: _initialize, _step, _write): the same names, the same operations in the same order, so the
 * same bits (tests/native/test_physics_diff.py).
 *
 * Matrices are flat, row-major, n x n (M, L, Minv; row length n) or 2n x 2n (A, P). The RobotArm's parameters
 * come as arrays of ARM_N_MAX (M: ARM_N_MAX x ARM_N_MAX, row length ARM_N_MAX); entries beyond n are ignored.
 * Every struct is plain data (the FMU state is a byte copy).
 *
 * The interface model (R7)-(R9): the arm's exact n-state model of 2n states (the contract of eecosim_interface.h,
 * IFM_N_MAX = 2 ARM_N_MAX), exported by RobotArm, which ends a step with the end-effector's forced response. */
#ifndef EECOSIM_ARM_H
#define EECOSIM_ARM_H

#include "eecosim_interface.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ARM_N_MAX 7
#define ARM_S_TOL 1e-9
#define ARM_NS_MAX (2 * ARM_N_MAX)

/* the functions of models/arm_joints.py */
int arm_cholesky(int n, const double *M, double *L);           /* returns -1, or the first bad pivot's joint */
void arm_solve(int n, const double *L, const double *b, double *x);
void arm_inverse(int n, const double *L, double *inv);
void arm_tool_inertia(int n, const double *M, const double *Ju, double m_t, double *out);
double arm_effective_mass(int n, const double *Minv, const double *Ju);
double arm_along(int n, const double *gains, const double *Ju);
double arm_frequency_scale(int n, const double *Minv, const double *K);
void arm_state_matrix(int n, const double *Minv, const double *K, const double *D, double W, double *A);
void arm_equilibrium(int n, const double *K, const double *Ju, const double *Ms, double F, double acc,
                     double *e_star);
/* dq, dqd updated in place */
void arm_propagate(int n, const double *P, const double *s, const double *e_star, double W, double x_c0,
                   double v_c0, double x_c1, double v_c1, double *dq, double *dqd);
double arm_dot(int n, const double *a, const double *b);
double arm_acceleration(int n, const double *Minv, const double *K, const double *D, const double *Ju,
                        const double *s, const double *dq, const double *dqd, double x_c, double v_c, double F);
/* the interface model (R7)-(R9): the pivot joint r, p = T dq, dq = T^-1 p, G tau = T M^-1 tau, and (A, B, b) of the
 * 2n states (A 2n x 2n, B 2n x 2, b 2n, row-major) */
int arm_pivot(int n, const double *Ju);
void arm_to_flange(int n, const double *Ju, int r, const double *dq, double *p);
void arm_from_flange(int n, const double *Ju, int r, const double *p, double *dq);
void arm_flange_rate(int n, const double *Minv, const double *Ju, int r, const double *tau, double *out);
void arm_interface_model(int n, const double *Minv, const double *K, const double *D, const double *Ju,
                         const double *s, int r, double *A, double *B, double *b);
/* arm_check(n, M, K, D, Ju, s, m_t): EECOSIM_OK, or EECOSIM_ERROR with the Python's message */
int arm_check(int n, const double *M, const double *K, const double *D, const double *Ju, const double *s,
              double m_t, char *msg, size_t msg_size);

/* ArmStepper of fmus/arm_stepping.py: the controller of RobotStepper (r: law, reading, t_detect, t_react, F,
 * x_r, v_r = the TCP along u, counters) around the n joints */
typedef struct ArmStepper {
    RobotStepper r;
    int n;
    double K[ARM_N_MAX], D[ARM_N_MAX], Ju[ARM_N_MAX], s[ARM_N_MAX];
    double M[ARM_N_MAX * ARM_N_MAX];        /* n x n, the tool included (R0) */
    double Minv[ARM_N_MAX * ARM_N_MAX];
    double Ms[ARM_N_MAX];
    double m_u, k_u, c_u, W;
    double A[ARM_NS_MAX * ARM_NS_MAX];
    double dq[ARM_N_MAX], dqd[ARM_N_MAX];   /* state */
    /* transition-matrix cache (values do not depend on it) */
    double P_h[ROBOT_PHI_CACHE];
    double P[ROBOT_PHI_CACHE][ARM_NS_MAX * ARM_NS_MAX];
    int P_n, P_next;
    /* the interface model (R7)-(R9), fixed by the parameters: the pivot joint and A, B, b of the 2n states */
    int pivot;
    double ifm_A[ARM_NS_MAX * ARM_NS_MAX], ifm_B[2 * ARM_NS_MAX], ifm_b[ARM_NS_MAX];
} ArmStepper;

int ArmStepper_init(ArmStepper *a, int n, const double *M, const double *K, const double *D, const double *Ju,
                    const double *s, double m_t, const MotionLaw *law, double DT, int reading, double T_scan,
                    double phase, double h_max, char *msg, size_t msg_size);
int ArmStepper_advance(ArmStepper *a, double t, double h, double F_robot, int sensor, double t_sensor, char *msg,
                       size_t msg_size);
/* advance with early return (C only, for FMI 3.0; stop_at_events = 0 is ArmStepper_advance bit for bit): with
 * stop_at_events != 0 the step ends at the first breakpoint of the motion law inside (t, t + h) (end of
 * acceleration, t_react, standstill), *t_reached (may be NULL) the time reached, as RobotStepper_advance_until */
int ArmStepper_advance_until(ArmStepper *a, double t, double h, double F_robot, int sensor, double t_sensor,
                             int stop_at_events, double *t_reached, char *msg, size_t msg_size);
double ArmStepper_acceleration(const ArmStepper *a, double t, const Command *c);   /* c may be NULL */
/* interface(t) -> out[IFM_MODEL_SIZE] = (0, 0, 0, x_c, v_c, a_c, t_next, a_next): no one-mass model */
void ArmStepper_interface(const ArmStepper *a, double t, double out[IFM_MODEL_SIZE]);
/* interface_n() packed as the IFM_N_STATE_SIZE values (pack_n_state): ifm_n = 2n, A, B, b (R9), z = (p_0, p_0',
 * ...) (R7) */
void ArmStepper_interface_n(const ArmStepper *a, double out[IFM_N_STATE_SIZE]);
/* advance_response_n(t, h, dz[2n], F_avg, sensor, t_sensor): the arm at F = 0 plus T^-1 dz on the joints */
int ArmStepper_advance_response_n(ArmStepper *a, double t, double h, const double *dz, double F_avg, int sensor,
                                  double t_sensor, char *msg, size_t msg_size);

/* RobotArm. Parameters a_c, d_c, V_c, DT over the fig5 scenario's Params, m_t, reading, T_scan, scan_phase,
 * h_max, n and the arrays M, K, D, J_u, s. Inputs F_robot, sensor, t_sensor. */
typedef struct RobotArmFmu {
    ArmStepper model;
    double x_r, v_r, x_c, v_c;
    int braking;
    double t_detect, t_react, t_standstill, a_r;
    double m_u, k_u, c_u;
    char warning[EECOSIM_NOTE_SIZE];
    double ifm_model[IFM_MODEL_SIZE];     /* outputs ifm_m ... ifm_a_next (ifm_m = 0: the n-state model) */
    double ifm_lin[IFM_N_STATE_SIZE];     /* outputs: the n-state model (ifm_n = 2n, A, B, b, z) */
} RobotArmFmu;

int RobotArmFmu_initialize(RobotArmFmu *f, const Params *p, int n, const double *M, const double *K,
                           const double *D, const double *Ju, const double *s, double m_t, int reading,
                           double T_scan, double scan_phase, double h_max, double start_time, char *msg,
                           size_t msg_size);
int RobotArmFmu_do_step(RobotArmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor, char *msg,
                        size_t msg_size);
/* RobotArm._step: with ifm_valid = 1 the arm at F = 0 plus the forced response ifm_dz[2n] (never early), with 0
 * RobotArmFmu_do_step, returning early (FMI 3.0, stop_at_events != 0) at the motion law's first breakpoint inside
 * the step; ifm_valid neither 0 nor 1 is refused (the Python's message). *t_reached (may be NULL): the time
 * reached, the outputs written there. core.warning: a late sensor's note. */
int RobotArmFmu_do_step_until(RobotArmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                              double ifm_valid, const double *ifm_dz, int stop_at_events, double *t_reached,
                              char *msg, size_t msg_size);
void RobotArmFmu_write(RobotArmFmu *f, double t);

size_t eecosim_arm_sizeof(const char *type_name);   /* ArmStepper, RobotArmFmu */

#ifdef __cplusplus
}
#endif
#endif
