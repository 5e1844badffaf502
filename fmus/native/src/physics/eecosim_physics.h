/* eecosim_physics.h -- C99 port of models/ (params.py, contact.py, mechanism.py, end_effector.py, robot.py,
 * controller.py, scenarios.py, integrate.locate): the physics of the robot / bi-stable end-effector / obstacle.
 *
 * Every function mirrors the Python function of the same name with the same floating-point operations in the
 * same order, so the results are bit-identical to CPython's (IEEE doubles, the same libm).  Build with
 * -std=c99 -ffp-contract=off -fno-fast-math (no FMA contraction, no reassociation).  libm only.  No global
 * mutable state: everything lives in caller-owned structs without pointers, so memcpy copies a state exactly.
 *
 * Errors: functions that can refuse an argument return EECOSIM_OK (0) or EECOSIM_ERROR (1) and write a
 * NUL-terminated message into msg[0..msg_size) (msg may be NULL); they never abort.  Numbers in messages are
 * formatted like Python's repr() (eecosim_repr).
 *
 * Equation numbers are those of the paper (bistable-end-effector-paper.md).
 */
#ifndef EECOSIM_PHYSICS_H
#define EECOSIM_PHYSICS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define EECOSIM_OK 0
#define EECOSIM_ERROR 1

/* Python repr() of a float ("0.05", "1e-05", "2.0", "inf", "nan"); returns buf. */
char *eecosim_repr(double v, char *buf, size_t size);

/* ------------------------------------------------------------------ models/params.py */
/* All model parameters, SI units; field names are the paper's symbols (Nomenclature, Tables 1-4), in the order
 * of the Python dataclass (params_name(i) / params_field(p, i) walk them in that order). */
typedef struct Params {
    /* bi-stable mechanism, Table 1 (eqs 1, 2, 14) */
    double N;       /* 1       number of springs */
    double k_b;     /* N/m     stiffness of one spring */
    double L0;      /* m       free length of the springs */
    double H;       /* m       distance upper revolute joint - sliding path */
    double C1;      /* m       neutral position -> forward end-stop */
    double C2;      /* m       neutral position -> back end-stop */
    /* end-effector and contacts, Table 2 (eqs 3, 4, 9, 10) */
    double m_t;     /* kg      tool mass */
    double k_c;     /* N/m^1.5 Hertz stiffness tool-obstacle */
    double e_c;     /* 1       restitution tool-obstacle */
    double k_be;    /* N/m^1.5 Hertz stiffness back end-stop */
    double e_be;    /* 1       restitution back end-stop */
    double k_fe;    /* N/m     stiffness forward end-stop */
    double c_fe;    /* N.s/m   damping forward end-stop */
    /* friction, eq 13 */
    double mu;      /* 1 */
    double v0;      /* m/s */
    /* robot, Table 3 (eqs 5, 7, 11) */
    double m_r;     /* kg */
    double k_r;     /* N/m */
    double c_r;     /* N.s/m */
    /* controller, Table 2 */
    double a_c;     /* m/s^2 */
    double d_c;     /* m/s^2 */
    double V_c;     /* m/s */
    double DT;      /* s */
    /* sensors */
    double s_sensor;    /* m */
    double F_threshold; /* N */
    /* obstacle */
    double x_o;     /* m */
    /* obstacle model: 0 the paper's fixed wall (Hertz), 1 body region transient, 2 body region clamped */
    double obstacle; /* 1 (0, 1 or 2) */
    double k_o;     /* N/m     body region stiffness */
    double c_o;     /* N.s/m   body region damping */
    double m_o;     /* kg      body region effective mass (transient) */
    /* robot transmission: the two-mass (flexible-joint) robot, off with k_g = 0 (models/robot.py T1-T4) */
    double m_m;     /* kg      motor-side mass (reflected to the flange) */
    double k_g;     /* N/m     transmission stiffness; 0 = rigid (Table 3's one-mass robot) */
    double c_g;     /* N.s/m   transmission damping */
} Params;

#define EECOSIM_N_PARAMS 32
#define OBSTACLE_WALL 0
#define OBSTACLE_TRANSIENT 1
#define OBSTACLE_CLAMPED 2
#define HERTZ_M 1.5
#define HERTZ_N 1.5

const char *params_name(int i);               /* i-th field name, NULL out of range */
int params_index(const char *name);            /* field index of name, -1 if unknown */
double *params_field(Params *p, int i);        /* pointer to the i-th field, NULL out of range */
const char *params_unit(const char *name);     /* unit(name), NULL if unknown */
const char *params_description(const char *name); /* description(name), NULL if unknown */
void params_defaults(Params *p);               /* Params() */
double params_C(const Params *p);              /* C = C1 + C2 */
/* Params.validate(): EECOSIM_OK, or EECOSIM_ERROR with the ParameterError message naming the first bad one */
int params_validate(const Params *p, char *msg, size_t msg_size);
/* p.replace(name=value): unknown name -> the Python's "unknown parameter 'x'; known parameters: ..." message;
 * the changed set is validated (params_validate); on error *p is unchanged */
int params_replace(Params *p, const char *name, double value, char *msg, size_t msg_size);
/* simulation_params() / prototype_params() (no overrides; override fields then call params_validate) */
int simulation_params(Params *p, char *msg, size_t msg_size);
int prototype_params(Params *p, char *msg, size_t msg_size);

/* ------------------------------------------------------------------ models/contact.py */
double hysteresis_coefficient(double k, double e, double v_in);                        /* eq 4 */
double hertz_force(double delta, double delta_dot, double k, double chi);              /* eq 3 */
double obstacle_penetration(double x_t, double x_o);
double back_stop_force(double x, double x_dot, double C2, double k_be, double chi_be); /* eq 9 */
double forward_stop_force(double x, double x_dot, double C1, double k_fe, double c_fe);/* eq 10 */
double friction_force(double v_r, double v_t, double F_n, double mu, double v0);       /* eq 13 */
double body_region_force(double delta, double delta_dot, double k_o, double c_o);      /* ISO/TS 15066 A */
double body_region_acceleration(double F_c, double m_o);

/* ------------------------------------------------------------------ models/mechanism.py */
double spring_length(double x, double H);                                          /* eq 2 */
double bistable_force(double x, double N, double k_b, double L0, double H);        /* eq 1 */
double normal_force(double x, double N, double k_b, double L0, double H);          /* eq 14 */

/* ------------------------------------------------------------------ models/end_effector.py */
typedef struct BistableForces {
    double x;         /* slider coordinate [m] */
    double x_dot;     /* slider velocity relative to the flange [m/s] */
    double F_b;       /* eq 1 */
    double F_n;       /* eq 14 */
    double F_contact; /* eq 3, >= 0 */
    double F_e;       /* eq 10 (<= 0) or eq 9 (>= 0) */
    double F_f;       /* eq 13 */
    double F_robot;   /* F_b + F_e + F_f */
    double a_t;       /* eq 12 */
} BistableForces;

double slider_coordinate(double x_r, double x_t, double C1);
/* obstacle_force: the wall (Hertz at x_o, chi_c) or a body region (surface x_s moving at v_s) */
double obstacle_force(const Params *p, double x_t, double v_t, double chi_c, double x_s, double v_s);
/* x_s, v_s: the obstacle surface (the Python defaults are x_o, 0) */
BistableForces bistable_forces(const Params *p, double x_r, double v_r, double x_t, double v_t,
                               double chi_c, double chi_be, double x_s, double v_s);
double preload_slider_position(const Params *p);
double obstacle_chi(const Params *p, double v_approach);
double back_stop_chi(const Params *p, double v_approach);
double rigid_contact_force(const Params *p, double x_t, double v_t, double chi_c, double x_s, double v_s);
double rigid_robot_mass(const Params *p);

/* ------------------------------------------------------------------ models/robot.py */
double robot_acceleration(double x_c, double v_c, double x_r, double v_r, double F_robot,
                          double m, double k_r, double c_r);                       /* eq 11 */
/* the two-mass robot (T1-T4) */
double transmission_force(double x_m, double v_m, double x_r, double v_r, double k_g, double c_g);   /* T1 */
double motor_acceleration(double x_c, double v_c, double x_m, double v_m, double F_g, double m_m, double k_r,
                          double c_r);                                                          /* T2 */
double flange_acceleration(double F_g, double F_robot, double m_f);                             /* T3 */
double two_mass_frequency(double m_m, double m_f, double k_g);                                  /* T4 */

/* ------------------------------------------------------------------ models/controller.py */
#define READING_WORST_CASE 0   /* "worst_case" */
#define READING_SAMPLED 1      /* "sampled" */

typedef struct Command { double x_c, v_c, acc; } Command;

/* MotionLaw: t_brake and t_stop are +inf before braking. x_cruise0 caches 0.5 * a_c * t_cruise ** 2 (the
 * same double the Python computes in _free). */
typedef struct MotionLaw {
    double a_c, V_c, d_c, t_cruise, t_brake, xb, vb, t_stop;
    double x_cruise0;
} MotionLaw;

void MotionLaw_init(MotionLaw *law, double a_c, double V_c, double d_c);
Command MotionLaw_free(const MotionLaw *law, double t);      /* _free */
void MotionLaw_brake(MotionLaw *law, double t_brake);
Command MotionLaw_command(const MotionLaw *law, double t);
int MotionLaw_switch_times(const MotionLaw *law, double out[4]); /* returns the count (0, t_cruise, t_brake, t_stop) */

/* controller_times(t_trip, DT, reading, T_scan, phase); T_scan NULL = None (defaults to DT) */
int controller_times(double t_trip, double DT, int reading, const double *T_scan, double phase,
                     double *t_detect, double *t_react, char *msg, size_t msg_size);

/* ------------------------------------------------------------------ models/scenarios.py */
#define T_SETTLE 0.8
#define T_AFTER 0.6
double commanded_position(const Params *p, double t);
/* place_obstacle(p): p->x_o set (and validated), *t_hit written */
int place_obstacle(Params *p, double t_settle, double *t_hit, char *msg, size_t msg_size);
/* scenario(name) without overrides: "fig4", "fig5", "fig6", "fig12", "prototype"; writes the params, the
 * nominal hit time, the stop time and (if configuration != NULL) "bistable" / "rigid" */
int eecosim_scenario(const char *name, Params *p, double *t_hit, double *stop_time, const char **configuration,
                     char *msg, size_t msg_size);

/* ------------------------------------------------------------------ models/integrate.py: locate */
#define LOCATE_MAX 33  /* most switches / state components (33: the interface end-effector with the 14 model
                        * states of a 7-joint arm, their forced response and a transient body region) */
/* trial(ctx, tau, y_out[ny], g_out[n]): one integration step of length tau from the substep start */
typedef void (*LocateTrial)(void *ctx, double tau, double *y, double *g);
/* locate(trial, sides, g_lo, g_hi, y_hi, width, tol) -> (tau, y): *tau_out, y_out[ny]. n, ny <= LOCATE_MAX.
 * EECOSIM_ERROR if no switch is crossed at g_hi (the Python raises IndexError) or n / ny out of range. */
int locate(LocateTrial trial, void *ctx, int n, const int *sides, const double *g_lo, const double *g_hi,
           int ny, const double *y_hi, double width, double tol, double *tau_out, double *y_out);

#ifdef __cplusplus
}
#endif
#endif
