/* robot.c -- glue of the Robot native FMU (fmus/robot.py): the variable table (variables.h, generated from the
 * pythonfmu class) and calls into the stepper's FMU core (RobotFmu of eecosim_stepping.h). Parameters over the
 * fig5 scenario's Params, as the pythonfmu class does. A late sensor (the reaction instant had passed) is logged
 * as a warning and the step returns Warning.
 *
 * With EE_INTERFACE_MODEL (variables.h of RobotIfm, fmus/interface_fmus.py) the glue of RobotIfm: the core is
 * RobotIfmFmu of eecosim_interface.h (the ifm_* outputs, the forced response ifm_dx, ifm_dv, ifm_valid in). */
#include <string.h>

#include "model.h"
#include "variables.h"
#include "eecosim_interface.h"

#if EE_INTERFACE_MODEL
typedef RobotIfmFmu Core;
#define ROBOT(m) (&(m)->f.core)
#else
typedef RobotFmu Core;
#define ROBOT(m) (&(m)->f)
#endif

typedef struct {
    ee_vars v;          /* first: the FMI variables */
    Core f;             /* the model with its hidden state (plain data) */
} Model;

#define EE_MODEL_STRUCT Model
#if EE_INTERFACE_MODEL
EE_ROBOT_N_STATE_CONTIGUOUS;
#endif

static const ee_variable VARIABLES[] = {EE_VARIABLE_TABLE};

static void outputs(Model *m) {
    const RobotFmu *f = ROBOT(m);
    m->v.x_r = f->x_r;
    m->v.v_r = f->v_r;
    m->v.x_c = f->x_c;
    m->v.v_c = f->v_c;
    m->v.braking = f->braking != 0;
    m->v.t_detect = f->t_detect;
    m->v.t_react = f->t_react;
    m->v.t_standstill = f->t_standstill;
    m->v.a_r = f->a_r;
#if EE_INTERFACE_MODEL
    m->v.ifm_m = m->f.ifm_m;
    m->v.ifm_k = m->f.ifm_k;
    m->v.ifm_c = m->f.ifm_c;
    m->v.ifm_x_c = m->f.ifm_x_c;
    m->v.ifm_v_c = m->f.ifm_v_c;
    m->v.ifm_a_c = m->f.ifm_a_c;
    m->v.ifm_t_next = m->f.ifm_t_next;
    m->v.ifm_a_next = m->f.ifm_a_next;
    memcpy(&m->v.ifm_n, m->f.ifm_lin, sizeof m->f.ifm_lin);
#endif
}

static ee_status exit_init(ee_instance *inst, void *mp, double t0) {
    Model *m = (Model *)mp;
    Params p;
    double t_hit, stop;
    char msg[512];
    if (eecosim_scenario("fig5", &p, &t_hit, &stop, NULL, msg, sizeof msg) != EECOSIM_OK) {
        ee_log(inst, EE_ERROR, "%s", msg);
        return EE_ERROR;
    }
    p.m_r = m->v.m_r; p.k_r = m->v.k_r; p.c_r = m->v.c_r; p.a_c = m->v.a_c; p.d_c = m->v.d_c;
    p.V_c = m->v.V_c; p.DT = m->v.DT;
    p.m_m = m->v.m_m; p.k_g = m->v.k_g; p.c_g = m->v.c_g;     /* the two-mass robot (k_g > 0) */
#if EE_INTERFACE_MODEL
    if (RobotIfmFmu_initialize(&m->f, &p, m->v.m_t, (int)m->v.reading, m->v.T_scan, m->v.scan_phase, m->v.h_max,
                               t0, msg, sizeof msg) != EECOSIM_OK) {
#else
    if (RobotFmu_initialize(&m->f, &p, m->v.m_t, (int)m->v.reading, m->v.T_scan, m->v.scan_phase, m->v.h_max, t0,
                            msg, sizeof msg) != EECOSIM_OK) {
#endif
        ee_log(inst, EE_ERROR, "%s", msg);
        return EE_ERROR;
    }
    outputs(m);
    return EE_OK;
}

static ee_status do_step(ee_instance *inst, void *mp, double t, double h, int early, double *t_reached) {
    Model *m = (Model *)mp;
    char msg[512];
    int rc;
#if EE_INTERFACE_MODEL
    /* RobotIfm._step: with ifm_valid = 1 the plant with F = 0 plus the forced response (no early return) */
    (void)early;
    rc = RobotIfmFmu_do_step_n(&m->f, t, h, m->v.F_robot, m->v.sensor, m->v.t_sensor, m->v.ifm_dx, m->v.ifm_dv,
                               m->v.ifm_valid, &m->v.ifm_dz_0, msg, sizeof msg);
    *t_reached = t + h;
#elif EE_MIGHT_RETURN_EARLY
    /* FMI 3.0 early return: at the motion law's breakpoints (end of acceleration, t_react, standstill) */
    rc = RobotFmu_do_step_until(&m->f, t, h, m->v.F_robot, m->v.sensor, m->v.t_sensor, early, t_reached, msg,
                                sizeof msg);
#else
    (void)early;
    rc = RobotFmu_do_step(&m->f, t, h, m->v.F_robot, m->v.sensor, m->v.t_sensor, msg, sizeof msg);
    *t_reached = t + h;
#endif
    if (rc != EECOSIM_OK) {
        ee_log(inst, EE_ERROR, "step from t = %.17g s: %s", t, msg);
        return EE_ERROR;
    }
    outputs(m);
    if (ROBOT(m)->warning[0]) {
        ee_log(inst, EE_WARNING, "%s", ROBOT(m)->warning);
        return EE_WARNING;
    }
    return EE_OK;
}

const ee_model EE_MODEL = {EE_MODEL_NAME, EE_TOKEN, sizeof(Model), VARIABLES,
                           sizeof VARIABLES / sizeof VARIABLES[0], EE_MIGHT_RETURN_EARLY,
                           NULL, exit_init, do_step};
