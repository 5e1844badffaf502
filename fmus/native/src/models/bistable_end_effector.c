/* bistable_end_effector.c -- glue of the BistableEndEffector native FMU (fmus/bistable_end_effector.py): the
 * variable table (variables.h, generated from the pythonfmu class) and calls into the stepper's FMU core
 * (BistableFmu of eecosim_stepping.h). Parameters over the fig5 scenario's Params, as the pythonfmu class does.
 *
 * With EE_INTERFACE_MODEL (variables.h of BistableEndEffectorIfm, fmus/interface_fmus.py) the glue of
 * BistableEndEffectorIfm: the core is BistableIfmFmu of eecosim_interface.h (the robot's ifm_* in, the forced
 * response ifm_dx, ifm_dv, ifm_valid out; FMI 3.0: early return at a contact onset and the sensor trip). */
#include <string.h>

#include "model.h"
#include "variables.h"
#include "eecosim_interface.h"

#if EE_INTERFACE_MODEL
typedef BistableIfmFmu Core;
#define BISTABLE(m) (&(m)->f.core)
#else
typedef BistableFmu Core;
#define BISTABLE(m) (&(m)->f)
#endif

typedef struct {
    ee_vars v;          /* first: the FMI variables */
    Core f;             /* the model with its hidden state (plain data) */
} Model;

#define EE_MODEL_STRUCT Model
#if EE_INTERFACE_MODEL
EE_N_STATE_CONTIGUOUS;
#endif

static const ee_variable VARIABLES[] = {EE_VARIABLE_TABLE};

static void outputs(Model *m) {
    const BistableFmu *f = BISTABLE(m);
    m->v.F_robot = f->F_robot;
    m->v.F_robot_avg = f->F_robot_avg;
    m->v.F_contact = f->F_contact;
    m->v.x_t = f->x_t;
    m->v.v_t = f->v_t;
    m->v.a_t = f->a_t;
    m->v.x = f->x;
    m->v.delta = f->delta;
    m->v.sensor = f->sensor != 0;
    m->v.t_sensor = f->t_sensor;
    m->v.F_contact_max = f->F_contact_max;
    m->v.F_robot_max = f->F_robot_max;
    m->v.F_robot_min = f->F_robot_min;
    m->v.v_t_min = f->v_t_min;
    m->v.a_t_min = f->a_t_min;
    m->v.a_t_max = f->a_t_max;
    m->v.n_onsets = (int32_t)f->n_onsets;
    m->v.t_contact = f->t_contact;
    m->v.t_backstop = f->t_backstop;
    m->v.x_obstacle = f->x_obstacle;
    m->v.v_obstacle = f->v_obstacle;
#if EE_INTERFACE_MODEL
    m->v.ifm_dx = m->f.ifm_dx;
    m->v.ifm_dv = m->f.ifm_dv;
    m->v.ifm_valid = m->f.ifm_valid;
    memcpy(&m->v.ifm_dz_0, m->f.ifm_dz, sizeof m->f.ifm_dz);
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
    /* _DEFAULT.params.replace(**{name: getattr(self, name) for name in PARAMETERS}) */
    p.N = m->v.N; p.k_b = m->v.k_b; p.L0 = m->v.L0; p.H = m->v.H; p.C1 = m->v.C1; p.C2 = m->v.C2;
    p.m_t = m->v.m_t; p.k_c = m->v.k_c; p.e_c = m->v.e_c; p.k_be = m->v.k_be; p.e_be = m->v.e_be;
    p.k_fe = m->v.k_fe; p.c_fe = m->v.c_fe; p.mu = m->v.mu; p.v0 = m->v.v0; p.x_o = m->v.x_o;
    p.s_sensor = m->v.s_sensor;
    p.obstacle = (double)m->v.obstacle; p.k_o = m->v.k_o; p.c_o = m->v.c_o; p.m_o = m->v.m_o;
#if EE_INTERFACE_MODEL
    if (BistableIfmFmu_initialize(&m->f, &p, m->v.h_max, t0, m->v.x_r, m->v.v_r, m->v.a_r, msg, sizeof msg)
        != EECOSIM_OK) {
#else
    if (BistableFmu_initialize(&m->f, &p, m->v.h_max, t0, m->v.x_r, m->v.v_r, m->v.a_r, msg, sizeof msg)
        != EECOSIM_OK) {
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
    {   /* the robot's interface model at the step start (ifm_m = 0: not connected, the parent's step) */
        const double model[IFM_MODEL_SIZE] = {m->v.ifm_m, m->v.ifm_k, m->v.ifm_c, m->v.ifm_x_c, m->v.ifm_v_c,
                                              m->v.ifm_a_c, m->v.ifm_t_next, m->v.ifm_a_next};
        /* FMI 3.0 with early return: at a contact onset or the sensor trip inside the step */
        rc = BistableIfmFmu_do_step_until(&m->f, t, h, m->v.x_r, m->v.v_r, m->v.a_r, model, &m->v.ifm_n,
                                          EE_MIGHT_RETURN_EARLY && early, t_reached, msg, sizeof msg);
    }
#elif EE_MIGHT_RETURN_EARLY
    rc = BistableFmu_do_step_until(&m->f, t, h, m->v.x_r, m->v.v_r, m->v.a_r, early, t_reached, msg, sizeof msg);
#else
    (void)early;
    rc = BistableFmu_do_step(&m->f, t, h, m->v.x_r, m->v.v_r, m->v.a_r, msg, sizeof msg);
    *t_reached = t + h;
#endif
    if (rc != EECOSIM_OK) {
        ee_log(inst, EE_ERROR, "step from t = %.17g s: %s", t, msg);
        return EE_ERROR;
    }
    outputs(m);
    return EE_OK;
}

const ee_model EE_MODEL = {EE_MODEL_NAME, EE_TOKEN, sizeof(Model), VARIABLES,
                           sizeof VARIABLES / sizeof VARIABLES[0], EE_MIGHT_RETURN_EARLY,
                           NULL, exit_init, do_step};
