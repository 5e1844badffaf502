/* robot.c -- glue of the Robot native FMU (fmus/robot.py): the variable table (variables.h, generated from the
 * pythonfmu class) and calls into the stepper's FMU core (RobotFmu of eecosim_stepping.h). Parameters over the
 * fig5 scenario's Params, as the pythonfmu class does. A late sensor (the reaction instant had passed) is logged
 * as a warning and the step returns Warning. */
#include <string.h>

#include "model.h"
#include "variables.h"
#include "eecosim_stepping.h"

typedef struct {
    ee_vars v;          /* first: the FMI variables */
    RobotFmu f;         /* the model with its hidden state (plain data) */
} Model;

#define EE_MODEL_STRUCT Model
static const ee_variable VARIABLES[] = {EE_VARIABLE_TABLE};

static void outputs(Model *m) {
    const RobotFmu *f = &m->f;
    m->v.x_r = f->x_r;
    m->v.v_r = f->v_r;
    m->v.x_c = f->x_c;
    m->v.v_c = f->v_c;
    m->v.braking = f->braking != 0;
    m->v.t_detect = f->t_detect;
    m->v.t_react = f->t_react;
    m->v.t_standstill = f->t_standstill;
    m->v.a_r = f->a_r;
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
    if (RobotFmu_initialize(&m->f, &p, m->v.m_t, (int)m->v.reading, m->v.T_scan, m->v.scan_phase, m->v.h_max, t0,
                            msg, sizeof msg) != EECOSIM_OK) {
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
#if EE_MIGHT_RETURN_EARLY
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
    if (m->f.warning[0]) {
        ee_log(inst, EE_WARNING, "%s", m->f.warning);
        return EE_WARNING;
    }
    return EE_OK;
}

const ee_model EE_MODEL = {EE_MODEL_NAME, EE_TOKEN, sizeof(Model), VARIABLES,
                           sizeof VARIABLES / sizeof VARIABLES[0], EE_MIGHT_RETURN_EARLY,
                           NULL, exit_init, do_step};
