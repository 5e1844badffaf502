/* eecosim_stepping.h -- C99 port of fmus/stepping.py (BistableStepper, RigidStepper, RobotStepper and their
 * helpers) and of the per-step logic of the FMU classes fmus/bistable_end_effector.py, rigid_end_effector.py and
 * robot.py (_initialize, _step, _write): bit-identical to the Python.
 *
 * Two levels:
 *
 * 1. Steppers (BistableStepper, RigidStepper, RobotStepper): the Python classes of fmus/stepping.py.
 * 2. FMU cores (BistableFmu, RigidFmu, RobotFmu): a stepper plus the FMU output variables, with
 *    *_initialize (the FMU's _initialize: parameter checks with the FMU's messages, build, start, _write) and
 *    *_do_step (the FMU's _step: advance, then _write(t + h)). The FMI glue only copies inputs in and the
 *    output fields (named exactly as the FMU variables) out.
 *
 * State: every struct here is plain data (no pointers, the parameters are held by value), so the complete FMU
 * state (hidden state included) is saved and restored exactly with memcpy of the *Fmu struct.
 *
 * Checked arguments: functions returning int give EECOSIM_OK or EECOSIM_ERROR with a message in
 * msg[0..msg_size) (msg may be NULL); on error the struct is left unchanged except where noted.
 */
#ifndef EECOSIM_STEPPING_H
#define EECOSIM_STEPPING_H

#include "eecosim_physics.h"

#ifdef __cplusplus
extern "C" {
#endif

/* constants of fmus/stepping.py */
#define BISTABLE_H_MAX 1e-3
#define RIGID_H_MAX 1e-5
#define ROBOT_H_MAX 1e-4
#define H_FREE_MAX 1e-4
#define RIGID_H_REST 1e-3
#define H_MIN 1e-7
#define K_STOP 0.3
#define H_CONTACT 1e-4
#define W_REST 0.2
#define H_NEAR 1e-4
#define T_TOL 1e-12

/* ------------------------------------------------------------------ helpers of fmus/stepping.py */
int check_h_max(double h_max, char *msg, size_t msg_size);                            /* _check_h_max */
double hertz_bound(double delta, double k, double chi, double m, double h_cap, double delta_dot,
                   double h_rest, double rel);                                        /* _hertz_bound */
/* _linear_bound: a body region's linear contact */
double linear_bound(double delta, double k, double c, double m, double h_cap, double delta_dot, double h_rest,
                    double rel);
/* _arrival; where 2 a d underflows to 0 (a d < ~1e-308, not physical) the Python raises ZeroDivisionError
 * and this returns +inf */
double arrival(double d, double w, double a);

/* bistable_rhs(p) -> bind(t0, x_r0, v_r, a_r, chi_c, chi_be) -> rhs(t, x_t, v_t, x_s, v_s) */
typedef struct BistableRhs {
    /* constants from p (bistable_rhs_init) */
    double C1, H, L0, m_t, HH, NKb, mC2, x_o, k_c, k_be, k_fe, c_fe, mu, v0;
    /* binding (bistable_rhs_bind) */
    double t0, xr0, vr, ar, half_ar, chi_c, chi_be;
    /* the obstacle model (p->obstacle; Python: wall = p.obstacle == 0) and the body region's law */
    double obstacle, k_o, c_o;
} BistableRhs;
void bistable_rhs_init(BistableRhs *r, const Params *p);
void bistable_rhs_bind(BistableRhs *r, double t0, double xr0, double vr, double ar, double chi_c, double chi_be);
/* S, W: the obstacle surface x_s, v_s (used by a body region only) */
void bistable_rhs(const BistableRhs *r, double t, double X, double V, double S, double W, double *a_t,
                  double *F_robot, double *F_contact);

/* ------------------------------------------------------------------ BistableStepper */
#define BISTABLE_CONTACT 0       /* switch g = x_t - x_s */
#define BISTABLE_FORWARD_STOP 1  /* g = x - C1 */
#define BISTABLE_BACK_STOP 2     /* g = -C2 - x */
#define BISTABLE_SENSOR 3        /* g = (C1 - s_sensor) - x, latched */

typedef struct BistableStepper {
    Params p;
    double h_max;
    double xr0, vr, ar, t0;       /* flange motion of the current step (Python _xr0, _vr, _ar, _t0) */
    double x_t, v_t;              /* continuous state */
    double chi_c, chi_be;         /* captured hysteresis coefficients (eq 4) */
    int sensor;                   /* latched inductive sensor (0/1) */
    double t_sensor;
    double F_robot_avg;           /* impulse / step of the last advance */
    double ext[6];                /* F_contact_max, F_robot_max, F_robot_min, v_t_min, a_t_min, a_t_max */
    int n_onsets;
    int pushing;                  /* Python _pushing */
    double t_contact, t_backstop;
    int sides[4];
    int active[4];
    long long n_substeps, n_rhs, n_events;
    double h_stop, h_cap, h_rest, h_near, h_spring, h_friction;
    BistableRhs rhs;              /* constants of bistable_rhs(p); the binding fields are scratch */
    double x_s, v_s;              /* obstacle surface (moves only for a transient body region, p.obstacle = 1) */
    double m_contact;             /* mass on a body region's spring: m_t, or m_t m_o / (m_t + m_o) transient */
    int body;                     /* p.obstacle == 1 */
} BistableStepper;

int BistableStepper_init(BistableStepper *s, const Params *p, double h_max, char *msg, size_t msg_size);
void BistableStepper_start(BistableStepper *s, double t0, double x_r, double v_r, double a_r);
/* EECOSIM_ERROR (state unchanged) if h is not a finite number > 0 or an argument is not finite */
int BistableStepper_advance(BistableStepper *s, double t, double h, double x_r, double v_r, double a_r,
                            char *msg, size_t msg_size);
/* advance with early return: with stop_at_events != 0 the integration ends at the first contact onset (rising
 * edge of the contact switch, every one) or sensor trip located strictly inside (t, t + h); then x_t, v_t,
 * the extremes and the counters are those at that instant t_e, F_robot_avg = impulse over [t, t_e] / (t_e - t)
 * and *t_reached = t_e. Otherwise (no such event, or stop_at_events == 0) exactly BistableStepper_advance and
 * *t_reached = t + h. t_reached may be NULL. */
int BistableStepper_advance_until(BistableStepper *s, double t, double h, double x_r, double v_r, double a_r,
                                  int stop_at_events, double *t_reached, char *msg, size_t msg_size);
BistableForces BistableStepper_outputs(const BistableStepper *s, double t);
double BistableStepper_flange(const BistableStepper *s, double t);     /* _flange */
double BistableStepper_flange_v(const BistableStepper *s, double t);   /* _flange_v */
void BistableStepper_g(const BistableStepper *s, double t, double X, double S, double g[4]);  /* _g */
double BistableStepper_bound(const BistableStepper *s, double t, double X, double V, double a_t, double S,
                             double W);                                                         /* _bound */
/* _crossed: whether an active switch is crossed at the switch values g */
int BistableStepper_crossed(const BistableStepper *s, const double g[4]);
/* _fire at (t, x_t = X, v_t = V) with the switch values g; returns the bit mask (1 << switch) of the rising edges */
int BistableStepper_fire(BistableStepper *s, double t, double X, double V, const double g[4]);
/* the argument check of the steppers' advance: h finite > 0, t and t + h finite, in[0..n_in) finite; the message
 * names `who` */
int check_step(const char *who, double t, double h, const double *in, int n_in, char *msg, size_t msg_size);

/* ------------------------------------------------------------------ RigidStepper */
typedef struct RigidStepper {
    Params p;
    double h_max;
    double xr0, vr, ar, t0;
    double chi_c;
    int sensor;
    double t_sensor;
    double F_robot_avg;
    double F_contact_max;
    int n_onsets;
    int pushing;
    double t_contact;
    int sides[2];                 /* contact: g = x_r - x_o; sensor: g = F_contact - F_threshold */
    int active[2];
    long long n_substeps, n_rhs, n_events;
    /* C only (early return, no Python twin; always 0 without stop_at_events): 1 after an advance_until that
     * stopped at a contact onset, until the flange (with the next steps' inputs) has reached the obstacle again;
     * see RigidStepper_advance_until */
    int resume_contact;
    double x_s, v_s;              /* obstacle surface (moves only for a transient body region) */
    double h_body;                /* 0.05 / sqrt(k_o / m_o) transient, inf otherwise */
    int body;                     /* p.obstacle == 1 */
} RigidStepper;

int RigidStepper_init(RigidStepper *s, const Params *p, double h_max, char *msg, size_t msg_size);
void RigidStepper_start(RigidStepper *s, double t0, double x_r, double v_r, double a_r);
int RigidStepper_advance(RigidStepper *s, double t, double h, double x_r, double v_r, double a_r,
                         char *msg, size_t msg_size);
/* as BistableStepper_advance_until: contact onset or force-sensor trip. The contact is held across an early
 * return at a contact onset: the next advance_until (stop_at_events != 0) that finds the flange input a hair short
 * of the obstacle while it still approaches (the robot's exact x_r(t_e) vs this stepper's quadratic
 * extrapolation of the flange over the stopped step, ~1e-13 m) keeps the contact side (no falling edge, no
 * second onset, no second early return, chi not re-captured) until the flange passes x_o; the force is 0 until
 * then. If the flange turns back before reaching the obstacle, the contact ends there (a falling edge at that
 * substep end). The bi-stable stepper needs no such rule: its contact switch is its own state x_t - x_o,
 * continuous across steps, and its sensor latches. */
int RigidStepper_advance_until(RigidStepper *s, double t, double h, double x_r, double v_r, double a_r,
                               int stop_at_events, double *t_reached, char *msg, size_t msg_size);
double RigidStepper_force(const RigidStepper *s, double t);                       /* force (surface now) */
double RigidStepper_force_at(const RigidStepper *s, double t, double S, double W); /* force_at */
/* _rk4: x_s, v_s, impulse after hs from t */
void RigidStepper_rk4(const RigidStepper *s, double t, double hs, double S, double W, double J, double F0,
                      double out[3]);
double RigidStepper_flange(const RigidStepper *s, double t);
/* _crossed(g), _fire(t, g, S, W) (for the interface-model subclass; _fire returns the rising switches' bits) */
int RigidStepper_crossed(const RigidStepper *s, const double g[2]);
int RigidStepper_fire(RigidStepper *s, double t, const double g[2], double S, double W);

/* ------------------------------------------------------------------ RobotStepper */
#define ROBOT_PHI_CACHE 4
#define EECOSIM_NOTE_SIZE 320

typedef struct RobotStepper {
    double m, k_r, c_r;
    MotionLaw law;
    double DT;
    int reading;                  /* READING_WORST_CASE / READING_SAMPLED */
    double T_scan, phase, h_max;
    double x_r, v_r;              /* state */
    double F;                     /* force of the last step */
    double t_detect, t_react;     /* -1 before */
    long long n_substeps, n_rhs, n_events;
    double alpha, w2;
    /* transition-matrix cache (values do not depend on it) */
    double phi_h[ROBOT_PHI_CACHE];
    double phi[ROBOT_PHI_CACHE][4];
    int phi_n, phi_next;
    /* the Python self.notes: set by an advance whose reaction instant had passed (empty otherwise);
       RobotStepper_advance clears it first */
    char note[EECOSIM_NOTE_SIZE];
    /* the two-mass robot (RobotStepper_set_transmission; two = 0: Table 3's one mass, these fields unused) */
    int two;
    double m_m, k_g, c_g, m_f, W;   /* W = omega_g (T4), the velocity unit of the balanced A */
    double x_m, v_m;              /* motor-side state */
    double A[16];                 /* balanced error dynamics, row-major */
    double phi4_h[ROBOT_PHI_CACHE];
    double phi4[ROBOT_PHI_CACHE][16];
    int phi4_n, phi4_next;
} RobotStepper;

/* expm(A, h) of fmus/stepping.py for an n x n matrix (row-major, n <= EXPM_N_MAX): the same operations in the
 * same order (scaling and squaring, EXPM_ORDER Taylor terms) */
#define EXPM_ORDER 14
#define EXPM_N_MAX 14   /* the RobotArm's 2 x 7 joint states */
void expm(int n, const double *A, double h, double *out);
/* matmul(A, B) of fmus/stepping.py (n x n, row-major; out may not alias A or B) */
void matmul(int n, const double *A, const double *B, double *out);

int RobotStepper_init(RobotStepper *s, double m, double k_r, double c_r, const MotionLaw *law, double DT,
                      int reading, double T_scan, double phase, double h_max, char *msg, size_t msg_size);
int RobotStepper_advance(RobotStepper *s, double t, double h, double F_robot, int sensor, double t_sensor,
                         char *msg, size_t msg_size);
/* advance with early return (C only): with stop_at_events != 0 the step ends at the first breakpoint of the
 * motion law strictly inside (t, t + h) -- end of acceleration (V_c / a_c), braking start (t_react), standstill
 * (t_stop) -- where the exact propagation has a piece boundary anyway: the state there is the one the whole step
 * passes through, bit for bit, and *t_reached = that breakpoint. Otherwise exactly RobotStepper_advance and
 * *t_reached = t + h (t_reached may be NULL). The braking start is known from the step in which the sensor input
 * is first true (t_react = controller_times of the trip), so a later step stops there. */
int RobotStepper_advance_until(RobotStepper *s, double t, double h, double F_robot, int sensor, double t_sensor,
                               int stop_at_events, double *t_reached, char *msg, size_t msg_size);
/* the Python constructor's m_m, k_g, c_g with k_g > 0: the two-mass robot (the constructor's ValueError messages);
 * call after RobotStepper_init, before the first advance */
int RobotStepper_set_transmission(RobotStepper *s, double m_m, double k_g, double c_g, char *msg, size_t msg_size);
/* motor_acceleration(t, c) of the two-mass robot; c may be NULL */
double RobotStepper_motor_acceleration(const RobotStepper *s, double t, const Command *c);
/* acceleration(t, c): c may be NULL (then law.command(t)) */
double RobotStepper_acceleration(const RobotStepper *s, double t, const Command *c);
void RobotStepper_phi(RobotStepper *s, double h, double phi[4]);   /* _phi */
/* _react: the controller's reaction to the sensor input (t_detect, t_react, braking; at most once); the late-
 * reaction note in s->note */
int RobotStepper_react(RobotStepper *s, double t, double h, int sensor, double t_sensor, char *msg, size_t msg_size);
/* _cuts(t, t1): the ends of the pieces of [t, t1] (the motion law's breakpoints inside, sorted, then t1) */
int RobotStepper_cuts(const RobotStepper *s, double t, double t1, double cuts[5]);
/* the FMUs' h_max check ("Variable h_max: expected a substep bound > 0 s but was ...") */
int fmu_h_max_check(double h_max, char *msg, size_t msg_size);
/* Robot._check_controller: reading 0/1, T_scan > 0 finite, h_max > 0, start time 0 (and, C only, a finite
 * scan_phase), with the FMU's messages */
int fmu_check_controller(int reading, double T_scan, double scan_phase, double h_max, double start_time, char *msg,
                         size_t msg_size);

/* ------------------------------------------------------------------ FMU cores */
/* BistableEndEffector. Inputs x_r, v_r, a_r; parameters: the 17 of PARAMETERS (N .. s_sensor) and the obstacle
 * model's obstacle, k_o, c_o, m_o over the fig5 scenario's Params, and h_max (default BISTABLE_H_MAX). */
typedef struct BistableFmu {
    BistableStepper model;        /* hidden state */
    /* outputs, named as the FMU variables */
    double F_robot, F_robot_avg, F_contact, x_t, v_t, a_t, x, delta;
    int sensor;                   /* Boolean */
    double t_sensor;
    double F_contact_max, F_robot_max, F_robot_min, v_t_min, a_t_min, a_t_max;
    int n_onsets;                 /* Integer */
    double t_contact, t_backstop;
    double x_obstacle, v_obstacle;
} BistableFmu;

/* _initialize(start_time) (also what the constructor does with the default params at t = 0): p validated
 * (ParameterError message), h_max > 0 ("Variable h_max: ..."), stepper built and started, outputs written,
 * F_robot_avg = F_robot. */
int BistableFmu_initialize(BistableFmu *f, const Params *p, double h_max, double start_time, double x_r,
                           double v_r, double a_r, char *msg, size_t msg_size);
int BistableFmu_do_step(BistableFmu *f, double t, double h, double x_r, double v_r, double a_r,
                        char *msg, size_t msg_size);
/* Like BistableFmu_do_step, but with stop_at_events != 0 the step ends at the first contact onset or sensor trip
 * located strictly inside (t, t + h): the state, the step extremes and the outputs are those at t_e
 * (_write(t_e)), F_robot_avg = impulse over [t, t_e] / (t_e - t), and *t_reached = t_e. Otherwise (no such
 * event, or stop_at_events == 0) exactly BistableFmu_do_step (bit-identical) and *t_reached = t + h.
 * An event located at t itself (a switch crossed by the input jump at the step start) does not stop the step;
 * nor does one located exactly at t + h. (For FMI 3.0 early return; no Python twin.) */
int BistableFmu_do_step_until(BistableFmu *f, double t, double h, double x_r, double v_r, double a_r,
                              int stop_at_events, double *t_reached, char *msg, size_t msg_size);
void BistableFmu_write(BistableFmu *f, double t);    /* _write(t) (F_robot_avg not touched) */

/* RigidEndEffector. Parameters k_c, e_c, x_o, F_threshold, obstacle, k_o, c_o, m_o over the fig4 scenario's
 * Params, h_max (default RIGID_H_MAX). */
typedef struct RigidFmu {
    RigidStepper model;
    double F_robot, F_robot_avg, F_contact, delta;
    int sensor;
    double t_sensor;
    double F_contact_max, F_robot_max;
    int n_onsets;
    double t_contact;
    double x_obstacle, v_obstacle;
} RigidFmu;

int RigidFmu_initialize(RigidFmu *f, const Params *p, double h_max, double start_time, double x_r, double v_r,
                        double a_r, char *msg, size_t msg_size);
int RigidFmu_do_step(RigidFmu *f, double t, double h, double x_r, double v_r, double a_r,
                     char *msg, size_t msg_size);
int RigidFmu_do_step_until(RigidFmu *f, double t, double h, double x_r, double v_r, double a_r,
                           int stop_at_events, double *t_reached, char *msg, size_t msg_size);
void RigidFmu_write(RigidFmu *f, double t);

/* Robot. Parameters m_r, k_r, c_r, a_c, d_c, V_c, DT over the fig5 scenario's Params; m_t (default 0),
 * reading (0 worst case, 1 sampled), T_scan (default DT of fig5 = 0.016), scan_phase (0), h_max
 * (ROBOT_H_MAX). Inputs F_robot, sensor, t_sensor. */
typedef struct RobotFmu {
    RobotStepper model;
    double x_r, v_r, x_c, v_c;
    int braking;                  /* Boolean */
    double t_detect, t_react, t_standstill, a_r;
    /* a warning the FMU logs after do_step (the Python logs each note with Fmi2Status.warning); empty if none */
    char warning[EECOSIM_NOTE_SIZE];
} RobotFmu;

int RobotFmu_initialize(RobotFmu *f, const Params *p, double m_t, int reading, double T_scan, double scan_phase,
                        double h_max, double start_time, char *msg, size_t msg_size);
int RobotFmu_do_step(RobotFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                     char *msg, size_t msg_size);
/* Like RobotFmu_do_step, but with stop_at_events != 0 the step ends at the first motion-law breakpoint strictly
 * inside (t, t + h) (RobotStepper_advance_until): state and outputs there (_write(t_e)), *t_reached = t_e.
 * Otherwise exactly RobotFmu_do_step and *t_reached = t + h. (For FMI 3.0 early return; no Python twin.) */
int RobotFmu_do_step_until(RobotFmu *f, double t, double h, double F_robot, int sensor, double t_sensor,
                           int stop_at_events, double *t_reached, char *msg, size_t msg_size);
void RobotFmu_write(RobotFmu *f, double t);

/* sizeof of the structs, for bindings (ctypes) to check their layout */
size_t eecosim_sizeof(const char *type_name);

#ifdef __cplusplus
}
#endif
#endif
