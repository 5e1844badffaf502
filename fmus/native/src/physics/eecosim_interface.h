/* eecosim_interface.h -- C99 port of fmus/interface_model.py (the interface-model coupling:
 * InterfaceBistableStepper, InterfaceRobotStepper, _substep_end, _widen) and of the per-step logic of the FMU
 * classes RobotIfm / BistableEndEffectorIfm of fmus/interface_fmus.py: bit-identical to the Python.
 *
 * InterfaceBistableStepper subclasses BistableStepper: here its own fields are InterfaceBistableStepper and its
 * methods take the parent's struct and those fields, (s, q) = the Python self; the parent's helpers are the
 * BistableStepper_* of eecosim_stepping.h (_bound, _fire, _crossed, locate, bistable_rhs_bind). A transient body
 * region (p.obstacle = 1) adds its surface x_s, v_s to the integrated y, before the impulse J (y[ny - 3], y[ny - 2]).
 * InterfaceRobotStepper adds no state to RobotStepper: its methods take a RobotStepper.
 *
 * State: plain data (no pointers), so memcpy of BistableIfmFmu / RobotIfmFmu is an exact FMU state save/restore.
 */
#ifndef EECOSIM_INTERFACE_H
#define EECOSIM_INTERFACE_H

#include "eecosim_stepping.h"

#ifdef __cplusplus
extern "C" {
#endif

#define W_FLANGE 0.2   /* omega_r h on the flange's own dynamics inside a substep */
#define W_STOP_IMPACT 0.05   /* omega_fe h while the slider strikes its forward end-stop */
#define REST_REL 0.02        /* ... resting on it: the penetration changes by less than this part per h_stop */
#define H_NEAR_EVENT 5e-6    /* substep floor of a free slider near a switching surface (interface_model.py) */
#define IFM_MODEL_SIZE 8  /* (m, k, c, x_c, v_c, a_c, t_next, a_next): the ifm_* outputs of the robot */
/* the n-state contract (interface_model.py N_STATE_OUTPUTS): ifm_n, A (N x N), B (N x 2), b (N), z (N); N = 14,
 * the 2n joint states of a 7-joint arm (RobotArm, eecosim_arm.h), what the end-effectors take; every loop over the
 * states runs to the model's n. RobotIfm declares them for N = ROBOT_IFM_N = 6 (interface_model.py ROBOT_IFM_N: its
 * variables as before the contract grew; the master wires the names both FMUs declare) */
#define IFM_N_MAX 14
#define ROBOT_IFM_N 6
#define IFM_N_STATE_SIZE_OF(N) (1 + (N) * (N) + 2 * (N) + (N) + (N))
#define IFM_N_STATE_SIZE IFM_N_STATE_SIZE_OF(IFM_N_MAX)
#define IFM_ROBOT_N_STATE_SIZE IFM_N_STATE_SIZE_OF(ROBOT_IFM_N)
#define IFM_NY_MAX (2 + 2 * IFM_N_MAX + 2 + 1)   /* y = (x_t, v_t, z, dz, [x_s, v_s,] J) */
/* for the model glue (after variables.h): the n-state variables are registered one after the other
 * (fmus/interface_fmus.py), all Float64, so they are contiguous doubles in ee_vars, read and written as arrays; these
 * declarations have a negative array size if not (EE_N_STATE_CONTIGUOUS: N = IFM_N_MAX, the end-effectors and
 * RobotArm; EE_ROBOT_N_STATE_CONTIGUOUS: N = ROBOT_IFM_N, RobotIfm) */
#define EE_N_STATE_CONTIGUOUS_OF(name, N, z_last, dz_last) \
    typedef char name[(offsetof(ee_vars, z_last) - offsetof(ee_vars, ifm_n) == \
                       (IFM_N_STATE_SIZE_OF(N) - 1) * sizeof(double) && \
                       offsetof(ee_vars, dz_last) - offsetof(ee_vars, ifm_dz_0) == \
                       ((N) - 1) * sizeof(double)) ? 1 : -1]
#define EE_N_STATE_CONTIGUOUS EE_N_STATE_CONTIGUOUS_OF(ee_n_state_contiguous, IFM_N_MAX, ifm_z_13, ifm_dz_13)
#define EE_ROBOT_N_STATE_CONTIGUOUS \
    EE_N_STATE_CONTIGUOUS_OF(ee_robot_n_state_contiguous, ROBOT_IFM_N, ifm_z_5, ifm_dz_5)

/* fastest_rate(A) of an n x n matrix (row-major) */
double fastest_rate(int n, const double *A);
/* unpack_n_state(values): *n = 0 (ifm_n = 0) or 2..IFM_N_MAX with A, B, b, z (row-major, n x n, n x 2, n, n);
 * EECOSIM_ERROR with the Python's ParameterError message for another ifm_n */
int unpack_n_state(const double values[IFM_N_STATE_SIZE], int *n, double *A, double *B, double *b, double *z,
                   char *msg, size_t msg_size);

/* check_model(t, model): EECOSIM_ERROR with the InterfaceInputError message naming the first ifm_* value that is
 * not finite or out of its range (see fmus/interface_model.py) */
int check_model(double t, const double model[IFM_MODEL_SIZE], char *msg, size_t msg_size);
/* check_n_state_model(t, model, w): the n-state model's command breakpoint and fastest mode w (check_model's rules) */
int check_n_state_model(double t, const double model[IFM_MODEL_SIZE], double w, char *msg, size_t msg_size);
/* _substep_end(t, b, hb) */
double substep_end(double t, double b, double hb);
/* _cut_substep_end(t, b, hb, t_cut) */
double cut_substep_end(double t, double b, double hb, double t_cut);
/* _widen(ext, Fc, F, V, a) */
void widen(double ext[6], double Fc, double F, double V, double a);

/* ------------------------------------------------------------------ InterfaceBistableStepper */
typedef struct InterfaceBistableStepper {
    double dx, dv, valid;         /* forced response at the step end, 1 when the model was used */
    double mkc[3];                /* _mkc: m, k, c of the last model step */
    double cmd[6];                /* _cmd: t0, x_c, v_c, a_c, t_next (-1: none in the step), a_next */
    /* the n-state model of the last step (_lin; n = 0: the one-mass model or none) and its forced response */
    int n;
    double A[IFM_N_MAX * IFM_N_MAX], B[IFM_N_MAX * 2], bF[IFM_N_MAX];
    double dz[IFM_N_MAX];
    double h_impact;              /* substep bound while the slider strikes its forward end-stop */
    double h_near_model;          /* the parent's h_near while the model is integrated */
} InterfaceBistableStepper;

/* __init__: BistableStepper_init, h_near_model = min(h_max, H_NEAR_EVENT), h_impact, dx = dv = valid = 0 */
int InterfaceBistableStepper_init(BistableStepper *s, InterfaceBistableStepper *q, const Params *p, double h_max,
                                  char *msg, size_t msg_size);
/* _command(t) -> (x_c, v_c) */
void InterfaceBistableStepper_command(const InterfaceBistableStepper *q, double t, double *x_c, double *v_c);
/* _deriv(t, X, V, xf, vf, xF, vF, S, W) -> d[5] = (a_t, a_f, a_F, F_robot, F_contact) */
void InterfaceBistableStepper_deriv(const BistableStepper *s, const InterfaceBistableStepper *q, double t, double X,
                                    double V, double xf, double vf, double xF, double vF, double S, double W,
                                    double d[5]);
/* _deriv_b(t, y) -> d[5] and dy[9]: the one-mass model against a transient body region,
 * y = (x_t, v_t, x_f, v_f, x_F, v_F, x_s, v_s, J) */
void InterfaceBistableStepper_deriv_b(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                      const double *y, double d[5], double *dy);
/* _rk4_b(t, y, d1, hs): dy1 the derivative at y (from _deriv_b) -> out[9] */
void InterfaceBistableStepper_rk4_b(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                    const double *y, const double *dy1, double hs, double *out);
/* _striking(y): the slider on its forward end-stop strikes it (its penetration moving) */
int InterfaceBistableStepper_striking(const BistableStepper *s, const double *y);
/* _rk4(t, y, d1, hs) -> out[7]; y = (x_t, v_t, x_f, v_f, x_F, v_F, J) */
void InterfaceBistableStepper_rk4(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                  const double y[7], const double d1[5], double hs, double out[7]);
/* _g_y(y) -> g[4], y of ny values (a transient body region's surface at y[ny - 3]) */
void InterfaceBistableStepper_g_y(const BistableStepper *s, const double *y, int ny, double g[4]);
/* _anchor(t, xf, vf, af) */
void InterfaceBistableStepper_anchor(BistableStepper *s, double t, double xf, double vf, double af);
/* advance(t, h, x_r, v_r, a_r, model): model[IFM_MODEL_SIZE] or NULL or model[0] = 0 (the parent's advance,
 * valid = 0). EECOSIM_ERROR (state unchanged) for a model check_model refuses, then (the parent's argument check)
 * for a step or input that is not finite. */
int InterfaceBistableStepper_advance(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                     double x_r, double v_r, double a_r, const double *model, char *msg,
                                     size_t msg_size);

/* _deriv_n(t, y) -> d[5] (a_t, a_f, unused, F_robot, F_contact) and dy[2 + 2n + 1] */
void InterfaceBistableStepper_deriv_n(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                      const double *y, double d[5], double *dy);
/* _rk4_n(t, y, d1, hs): dy1 the derivative at y (from _deriv_n) -> out[2 + 2n + 1] */
void InterfaceBistableStepper_rk4_n(const BistableStepper *s, const InterfaceBistableStepper *q, double t,
                                    const double *y, const double *dy1, double hs, double *out);
/* advance(t, h, x_r, v_r, a_r, model, linear): lin = the IFM_N_STATE_SIZE values of the n-state contract (or NULL:
 * InterfaceBistableStepper_advance); with ifm_n >= 2 the flange from z, the command from model (not NULL). */
int InterfaceBistableStepper_advance_n(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                       double x_r, double v_r, double a_r, const double *model, const double *lin,
                                       char *msg, size_t msg_size);
/* advance with early return (C only, for FMI 3.0; stop_at_events = 0 is advance_n bit for bit): with
 * stop_at_events != 0 the step ends at the first contact onset or sensor trip located strictly inside (t, t + h)
 * (the model's flange and its forced response integrated to t_e, F_robot_avg = impulse / (t_e - t), *t_reached =
 * t_e; else t + h; t_reached may be NULL); without a model BistableStepper_advance_until */
int InterfaceBistableStepper_advance_until(BistableStepper *s, InterfaceBistableStepper *q, double t, double h,
                                           double x_r, double v_r, double a_r, const double *model,
                                           const double *lin, int stop_at_events, double *t_reached, char *msg,
                                           size_t msg_size);

/* ------------------------------------------------------------------ InterfaceRigidStepper */
/* The fields InterfaceRigidStepper adds to RigidStepper (its methods take the parent and these, (s, q) = self):
 * the interface model's (dx, dv, valid, mkc, cmd, n, A, B, bF, dz of an InterfaceBistableStepper; n = 0: the
 * one-mass model, the Python's _lin None) and h_near. y = (x_f, v_f, x_F, v_F, [x_s, v_s,] J) with one mass,
 * (z, dz, [x_s, v_s,] J) with the n-state model. */
#define IFM_RIGID_NY_MAX (2 * IFM_N_MAX + 2 + 1)
typedef struct InterfaceRigidStepper {
    InterfaceBistableStepper m;
    double h_near;
    /* C only (early return, no Python twin; always 0 without stop_at_events): 1 after an advance_until that stopped
     * at a contact onset, for the next advance's start (the contact held while the flange input, a hair short of
     * the obstacle, still approaches: RigidStepper's resume_contact) */
    int resume_contact;
} InterfaceRigidStepper;

/* __init__: RigidStepper_init, h_near = min(h_max, H_NEAR_EVENT), dx = dv = valid = 0 */
int InterfaceRigidStepper_init(RigidStepper *s, InterfaceRigidStepper *q, const Params *p, double h_max, char *msg,
                               size_t msg_size);
/* _contact(xf, vf, S, W) */
double InterfaceRigidStepper_contact(const RigidStepper *s, double xf, double vf, double S, double W);
/* _deriv(t, y) -> F_contact (returned) and dy[ny] */
double InterfaceRigidStepper_deriv(const RigidStepper *s, const InterfaceRigidStepper *q, double t, const double *y,
                                   int ny, double *dy);
/* _rk4(t, y, d1, hs): dy1 the derivative at y -> out[ny] */
void InterfaceRigidStepper_rk4(const RigidStepper *s, const InterfaceRigidStepper *q, double t, const double *y,
                               int ny, const double *dy1, double hs, double *out);
/* _g_y(y, F) -> g[2] */
void InterfaceRigidStepper_g_y(const RigidStepper *s, const double *y, int ny, double F, double g[2]);
/* _anchor(t, y, d): the flange polynomial at (y[0], y[1], dy[1]) from t */
void InterfaceRigidStepper_anchor(RigidStepper *s, double t, const double *y, const double *dy);
/* _bound_y(y, d, m_f, h_flange) */
double InterfaceRigidStepper_bound_y(const RigidStepper *s, const InterfaceRigidStepper *q, const double *y, int ny,
                                     const double *dy, double m_f, double h_flange);
/* advance(t, h, x_r, v_r, a_r, model, linear): model[IFM_MODEL_SIZE] or NULL / model[0] = 0 (the parent's
 * advance, valid = 0); lin the IFM_N_STATE_SIZE values of the n-state contract or NULL */
int InterfaceRigidStepper_advance_n(RigidStepper *s, InterfaceRigidStepper *q, double t, double h, double x_r,
                                    double v_r, double a_r, const double *model, const double *lin, char *msg,
                                    size_t msg_size);
/* advance with early return (C only, for FMI 3.0; stop_at_events = 0 is advance_n bit for bit): with
 * stop_at_events != 0 the step ends at the first contact onset or force-sensor trip located strictly inside
 * (t, t + h): the state, the forced response over [t, t_e] and the impulse there, F_robot_avg = impulse / (t_e -
 * t), *t_reached = t_e (else t + h; t_reached may be NULL) */
int InterfaceRigidStepper_advance_until(RigidStepper *s, InterfaceRigidStepper *q, double t, double h, double x_r,
                                        double v_r, double a_r, const double *model, const double *lin,
                                        int stop_at_events, double *t_reached, char *msg, size_t msg_size);

/* ------------------------------------------------------------------ InterfaceRobotStepper */
/* interface_n() packed as the IFM_ROBOT_N_STATE_SIZE values (pack_n_state with N = ROBOT_IFM_N; zeros with ifm_n = 0
 * for one mass) */
void InterfaceRobotStepper_interface_n(const RobotStepper *s, double out[IFM_ROBOT_N_STATE_SIZE]);
/* advance_response_n(t, h, dz[4], F_avg, sensor, t_sensor) (the two-mass robot) */
int InterfaceRobotStepper_advance_response_n(RobotStepper *s, double t, double h, const double dz[4], double F_avg,
                                             int sensor, double t_sensor, char *msg, size_t msg_size);
/* interface_command(law, t) -> out[5] = (x_c, v_c, a_c, t_next, a_next): the command part of the interface model */
void interface_command(const MotionLaw *law, double t, double out[5]);
/* interface(t) -> out[IFM_MODEL_SIZE] = (m, k, c, x_c, v_c, a_c, t_next, a_next) */
void InterfaceRobotStepper_interface(const RobotStepper *s, double t, double out[IFM_MODEL_SIZE]);
/* advance_response(t, h, dx, dv, F_avg, sensor, t_sensor) */
int InterfaceRobotStepper_advance_response(RobotStepper *s, double t, double h, double dx, double dv, double F_avg,
                                           int sensor, double t_sensor, char *msg, size_t msg_size);

/* ------------------------------------------------------------------ FMU cores */
/* BistableEndEffectorIfm: BistableEndEffector (BistableFmu, core.model the parent stepper) with the ifm_* inputs
 * (model[IFM_MODEL_SIZE]; ifm_m = model[0] = 0: not used, else checked by check_model) and outputs. */
typedef struct BistableIfmFmu {
    BistableFmu core;
    InterfaceBistableStepper ifm;
    double ifm_dx, ifm_dv, ifm_valid;     /* outputs */
    double ifm_dz[IFM_N_MAX];             /* outputs: the n-state model's forced response */
} BistableIfmFmu;

/* BistableFmu_initialize with the interface stepper (obstacle = 1 refused after the parameter and h_max
 * checks, as the Python's _build) */
int BistableIfmFmu_initialize(BistableIfmFmu *f, const Params *p, double h_max, double start_time, double x_r,
                              double v_r, double a_r, char *msg, size_t msg_size);
int BistableIfmFmu_do_step(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                           const double model[IFM_MODEL_SIZE], char *msg, size_t msg_size);
/* do_step with the n-state inputs lin[IFM_N_STATE_SIZE] (NULL: BistableIfmFmu_do_step) */
int BistableIfmFmu_do_step_n(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                             const double model[IFM_MODEL_SIZE], const double *lin, char *msg, size_t msg_size);
/* do_step_n with early return (FMI 3.0; C only): the outputs written at the time reached *t_reached (see
 * InterfaceBistableStepper_advance_until); stop_at_events = 0 is do_step_n bit for bit */
int BistableIfmFmu_do_step_until(BistableIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                                 const double model[IFM_MODEL_SIZE], const double *lin, int stop_at_events,
                                 double *t_reached, char *msg, size_t msg_size);

/* RigidEndEffectorIfm: RigidEndEffector (RigidFmu, core.model the parent stepper) with the ifm_* inputs and
 * outputs (as BistableIfmFmu) */
typedef struct RigidIfmFmu {
    RigidFmu core;
    InterfaceRigidStepper ifm;
    double ifm_dx, ifm_dv, ifm_valid;
    double ifm_dz[IFM_N_MAX];
} RigidIfmFmu;

int RigidIfmFmu_initialize(RigidIfmFmu *f, const Params *p, double h_max, double start_time, double x_r, double v_r,
                           double a_r, char *msg, size_t msg_size);
int RigidIfmFmu_do_step_n(RigidIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                          const double model[IFM_MODEL_SIZE], const double *lin, char *msg, size_t msg_size);
/* do_step_n with early return (FMI 3.0; C only), as BistableIfmFmu_do_step_until */
int RigidIfmFmu_do_step_until(RigidIfmFmu *f, double t, double h, double x_r, double v_r, double a_r,
                              const double model[IFM_MODEL_SIZE], const double *lin, int stop_at_events,
                              double *t_reached, char *msg, size_t msg_size);

/* RobotIfm: Robot (RobotFmu) exporting its interface model; with ifm_valid = 1 a step ends with F = 0 plus the
 * forced response (ifm_dx, ifm_dv) and F_robot is kept as the step's force; ifm_valid neither 0 nor 1 is refused
 * (EECOSIM_ERROR, the Python's message). */
typedef struct RobotIfmFmu {
    RobotFmu core;
    double ifm_m, ifm_k, ifm_c, ifm_x_c, ifm_v_c, ifm_a_c, ifm_t_next, ifm_a_next;   /* outputs */
    double ifm_lin[IFM_ROBOT_N_STATE_SIZE];   /* outputs: the n-state model (ifm_n, A, B, b, z; N = ROBOT_IFM_N) */
} RobotIfmFmu;

int RobotIfmFmu_initialize(RobotIfmFmu *f, const Params *p, double m_t, int reading, double T_scan,
                           double scan_phase, double h_max, double start_time, char *msg, size_t msg_size);
/* core.warning: the note of a late sensor (also on the response path, where the Python keeps it unlogged) */
int RobotIfmFmu_do_step(RobotIfmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                        double ifm_dx, double ifm_dv, double ifm_valid, char *msg, size_t msg_size);
/* do_step with the n-state response ifm_dz[ROBOT_IFM_N] (used by the two-mass robot; NULL: RobotIfmFmu_do_step) */
int RobotIfmFmu_do_step_n(RobotIfmFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                          double ifm_dx, double ifm_dv, double ifm_valid, const double *ifm_dz, char *msg,
                          size_t msg_size);
void RobotIfmFmu_write(RobotIfmFmu *f, double t);

/* sizeof of the structs above, for bindings (ctypes); 0 for another name */
size_t eecosim_interface_sizeof(const char *type_name);

#ifdef __cplusplus
}
#endif
#endif
