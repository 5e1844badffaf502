/* robot_arm.c -- glue of the RobotArm native FMU (fmus/robot_arm.py): the variable table (variables.h, generated
 * from the pythonfmu class) and calls into the FMU core RobotArmFmu of eecosim_arm.h. Parameters a_c, d_c, V_c, DT
 * over the fig5 scenario's Params, as the pythonfmu class does; the arm's M_i_j, K_i, D_i, J_u_i, s_i are read as
 * arrays of the variable struct (registered in that order, checked contiguous below). A late sensor (the reaction
 * instant had passed) is logged as a warning and the step returns Warning. The interface model (the ifm_* outputs,
 * the n-state model of the 2n joint states; the forced response ifm_dz_* and ifm_valid in) as RobotIfm's glue
 * (robot.c); FMI 3.0: a step without the forced response returns early at the motion law's breakpoints, as Robot's. */
#include <string.h>

#include "model.h"
#include "variables.h"
#include "eecosim_arm.h"

typedef struct {
    ee_vars v;          /* first: the FMI variables */
    RobotArmFmu f;      /* the model with its hidden state (plain data) */
} Model;

#define EE_MODEL_STRUCT Model
/* M_0_0 .. M_6_6, K_0 .. K_6, D_*, J_u_*, s_* are consecutive doubles of ee_vars */
#define ARM_RUN(first, last, count) (offsetof(ee_vars, last) - offsetof(ee_vars, first) == ((count) - 1) * sizeof(double))
typedef char arm_arrays_contiguous[(ARM_RUN(M_0_0, M_6_6, 49) && ARM_RUN(K_0, K_6, 7) && ARM_RUN(D_0, D_6, 7) &&
                                    ARM_RUN(J_u_0, J_u_6, 7) && ARM_RUN(s_0, s_6, 7) && ARM_N_MAX == 7) ? 1 : -1];

EE_N_STATE_CONTIGUOUS;

static const ee_variable VARIABLES[] = {EE_VARIABLE_TABLE};

static void outputs(Model *m) {
    const RobotArmFmu *f = &m->f;
    m->v.x_r = f->x_r;
    m->v.v_r = f->v_r;
    m->v.x_c = f->x_c;
    m->v.v_c = f->v_c;
    m->v.braking = f->braking != 0;
    m->v.t_detect = f->t_detect;
    m->v.t_react = f->t_react;
    m->v.t_standstill = f->t_standstill;
    m->v.a_r = f->a_r;
    m->v.m_u = f->m_u;
    m->v.k_u = f->k_u;
    m->v.c_u = f->c_u;
    m->v.ifm_m = f->ifm_model[0];
    m->v.ifm_k = f->ifm_model[1];
    m->v.ifm_c = f->ifm_model[2];
    m->v.ifm_x_c = f->ifm_model[3];
    m->v.ifm_v_c = f->ifm_model[4];
    m->v.ifm_a_c = f->ifm_model[5];
    m->v.ifm_t_next = f->ifm_model[6];
    m->v.ifm_a_next = f->ifm_model[7];
    memcpy(&m->v.ifm_n, f->ifm_lin, sizeof f->ifm_lin);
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
    p.a_c = m->v.a_c; p.d_c = m->v.d_c; p.V_c = m->v.V_c; p.DT = m->v.DT;
    if (RobotArmFmu_initialize(&m->f, &p, (int)m->v.n, &m->v.M_0_0, &m->v.K_0, &m->v.D_0, &m->v.J_u_0, &m->v.s_0,
                               m->v.m_t, (int)m->v.reading, m->v.T_scan, m->v.scan_phase, m->v.h_max, t0, msg,
                               sizeof msg) != EECOSIM_OK) {
        ee_log(inst, EE_ERROR, "%s", msg);
        return EE_ERROR;
    }
    outputs(m);
    return EE_OK;
}

static ee_status do_step(ee_instance *inst, void *mp, double t, double h, int early, double *t_reached) {
    Model *m = (Model *)mp;
    char msg[512];
#if !EE_MIGHT_RETURN_EARLY
    early = 0;
#endif
    if (RobotArmFmu_do_step_until(&m->f, t, h, m->v.F_robot, m->v.sensor, m->v.t_sensor, m->v.ifm_valid,
                                  &m->v.ifm_dz_0, early, t_reached, msg, sizeof msg) != EECOSIM_OK) {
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
