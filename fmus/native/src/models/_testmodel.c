/* _testmodel.c -- a tiny model on the FMI layer for the layer's own tests (tests/native): a damped oscillator
 * m x'' + c x' + k x = F, explicit substeps, and an event (x crosses 0 downwards) at which an FMI 3.0 step may
 * return early. Not a product FMU; its variables are described in tests/native/test_native_fmus.py. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "variables.h"

typedef struct {
    ee_vars v;      /* first: the FMI variables (offsets of the generated table) */
    double a;       /* hidden state: acceleration of the last substep */
} Model;

#define EE_MODEL_STRUCT Model
static const ee_variable VARIABLES[] = {EE_VARIABLE_TABLE};

static ee_status exit_init(ee_instance *inst, void *mp, double t0) {
    Model *m = (Model *)mp;
    char a[32];
    (void)t0;
    if (!(m->v.m > 0.0)) {
        ee_log(inst, EE_ERROR, "Variable m: expected a mass > 0 kg but was %s", ee_repr(m->v.m, a));
        return EE_ERROR;
    }
    if (m->v.n_sub < 1) {
        ee_log(inst, EE_ERROR, "Variable n_sub: expected a number of substeps >= 1 but was %d", (int)m->v.n_sub);
        return EE_ERROR;
    }
    m->v.x = m->v.x0;
    m->v.v = 0.0;
    m->a = 0.0;
    return EE_OK;
}

static ee_status do_step(ee_instance *inst, void *mp, double t, double h, int early, double *t_reached) {
    Model *m = (Model *)mp;
    int i;
    double hs = h / m->v.n_sub, x = m->v.x, v = m->v.v;
    (void)inst;
    for (i = 0; i < m->v.n_sub; i++) {
        double F = m->v.on ? m->v.F : 0.0;
        double acc = (F - m->v.c * v - m->v.k * x) / m->v.m;
        double vn = v + hs * acc, xn = x + hs * vn;
        if (x > 0.0 && xn <= 0.0 && !m->v.crossed) {
            double tau = hs * x / (x - xn);   /* linear location of the crossing inside the substep */
            double te = t + i * hs + tau;
            m->v.crossed = 1;
            m->v.n_cross += 1;
            m->v.t_cross = te;
            if (early && te < t + h) {
                m->v.v = v + tau * acc;
                m->v.x = x + tau * m->v.v;
                m->a = acc;
                *t_reached = te;
                return EE_OK;
            }
        }
        x = xn;
        v = vn;
        m->a = acc;
    }
    m->v.x = x;
    m->v.v = v;
    *t_reached = t + h;
    return EE_OK;
}

const ee_model EE_MODEL = {EE_MODEL_NAME, EE_TOKEN, sizeof(Model), VARIABLES,
                           sizeof VARIABLES / sizeof VARIABLES[0], EE_MIGHT_RETURN_EARLY,
                           NULL, exit_init, do_step};
