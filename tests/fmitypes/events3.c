/* "Events3": an FMI 3.0 co-simulation FMU with event mode (hasEventMode = true) and a time event every `period`
 * seconds, for the importer's event-mode protocol (FMI 3.0 §4.2.5):
 *   instantiated with eventModeUsed: fmi3ExitInitializationMode leads to Event Mode; fmi3DoStep reports a time
 *   event in its step with eventHandlingNeeded; the importer then calls fmi3EnterEventMode, fmi3UpdateDiscreteStates
 *   until discreteStatesNeedUpdate is false (this FMU asks for a second iteration after each event), and
 *   fmi3EnterStepMode. Any other order is an Error naming what was expected.
 *   instantiated without it: the FMU handles its events itself (counted in `internal`).
 *
 * With the parameter early (3) and earlyReturnAllowed, a step holding an event ends early at it (earlyReturn,
 * lastSuccessfulTime = the event's time, eventHandlingNeeded).
 *
 * Variables (Events3.xml): parameters period [s] (1), stop_after (2: terminateSimulation once `count` reaches it;
 * 0: never), early (3); outputs x = time (10), count = events handled in Event Mode (11), internal = events the FMU handled
 * itself (12), updates = fmi3UpdateDiscreteStates calls (13). */
#include <math.h>

#define TOKEN "{e7e475-0000-4000-8000-000000000003}"

typedef struct {
    double period, next_event;
    int early;          /* parameter: return early at an event inside a step (when earlyReturnAllowed) */
    int stop_after, count, internal, updates;
    int pending;        /* an event signalled with eventHandlingNeeded, not yet handled */
    int again;          /* fmi3UpdateDiscreteStates asked for another iteration */
} Model;

#include "fmi3_base.h"

static void model_reset(Model *m) {
    memset(m, 0, sizeof *m);
    m->period = 0.25;
}

fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0 || vr[k] == 10) v[k] = c->time;
        else if (vr[k] == 1) v[k] = c->m.period;
        else return bad(c, "fmi3GetFloat64: no Float64 variable %u", vr[k]);
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 1 || c->phase != PH_INIT) return bad(c, "fmi3SetFloat64: %u cannot be set now", vr[k]);
        if (!(v[k] > 0)) return bad(c, "fmi3SetFloat64: period must be > 0 (%u)", vr[k]);
        c->m.period = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        switch (vr[k]) {
        case 2: v[k] = c->m.stop_after; break;
        case 11: v[k] = c->m.count; break;
        case 12: v[k] = c->m.internal; break;
        case 13: v[k] = c->m.updates; break;
        default: return bad(c, "fmi3GetInt32: no Int32 variable %u", vr[k]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 2 || c->phase != PH_INIT) return bad(c, "fmi3SetInt32: %u cannot be set now", vr[k]);
        c->m.stop_after = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 3) return bad(c, "fmi3GetBoolean: no Boolean variable %u", vr[k]);
        v[k] = c->m.early;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv) {
    Instance *c = (Instance *)inst;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 3 || c->phase != PH_INIT) return bad(c, "fmi3SetBoolean: %u cannot be set now", vr[k]);
        c->m.early = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    Instance *c = (Instance *)inst;
    if (c->phase != PH_INIT) { msg(c, fmi3Error, "fmi3ExitInitializationMode: not in Initialization Mode"); return fmi3Error; }
    c->m.next_event = c->time + c->m.period;
    c->phase = c->event_mode_used ? PH_EVENT : PH_STEP;   /* FMI 3.0: with eventModeUsed, on to Event Mode */
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance inst) {
    Instance *c = (Instance *)inst;
    if (!c->event_mode_used) { msg(c, fmi3Error, "fmi3EnterEventMode: instantiated with eventModeUsed = false"); return fmi3Error; }
    if (c->phase != PH_STEP) { msg(c, fmi3Error, "fmi3EnterEventMode: not in Step Mode"); return fmi3Error; }
    c->phase = PH_EVENT;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean *needUpdate, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextDefined, fmi3Float64 *nextTime) {
    Instance *c = (Instance *)inst;
    if (c->phase != PH_EVENT) { msg(c, fmi3Error, "fmi3UpdateDiscreteStates: not in Event Mode"); return fmi3Error; }
    c->m.updates++;
    if (c->m.pending) {
        c->m.count++;
        c->m.pending = 0;
        c->m.again = 1;
        *needUpdate = fmi3True;     /* one more iteration: the importer must loop until false */
    } else {
        c->m.again = 0;
        *needUpdate = fmi3False;
    }
    *terminate = c->m.stop_after > 0 && c->m.count >= c->m.stop_after;
    *nominalsChanged = fmi3False; *valuesChanged = fmi3False;
    *nextDefined = fmi3True; *nextTime = c->m.next_event;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance inst) {
    Instance *c = (Instance *)inst;
    if (c->phase != PH_EVENT) { msg(c, fmi3Error, "fmi3EnterStepMode: not in Event Mode"); return fmi3Error; }
    if (c->m.again || c->m.pending) {
        msg(c, fmi3Error, "fmi3EnterStepMode: call fmi3UpdateDiscreteStates until discreteStatesNeedUpdate = false first");
        return fmi3Error;
    }
    c->phase = PH_STEP;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Instance *c = (Instance *)inst;
    (void)noSetPrior;
    *event = fmi3False; *terminate = fmi3False; *early = fmi3False; *last = t;
    if (c->phase != PH_STEP) {
        msg(c, fmi3Error, "fmi3DoStep at t = %g: not in Step Mode (after an event: fmi3UpdateDiscreteStates, then "
            "fmi3EnterStepMode)", t);
        return fmi3Error;
    }
    if (c->m.pending) {
        msg(c, fmi3Error, "fmi3DoStep at t = %g: the event signalled by the last step was not handled "
            "(eventHandlingNeeded: fmi3EnterEventMode expected)", t);
        return fmi3Error;
    }
    double end = t + h, eps = 1e-9 * fmax(1.0, fabs(end));
    if (c->m.early && c->early_return_allowed && c->event_mode_used && c->m.next_event < end - eps) {
        /* end the step at the event: the importer handles it there and goes on from that time */
        c->m.pending = 1;
        c->time = c->m.next_event;
        c->m.next_event += c->m.period;
        *event = fmi3True; *early = fmi3True; *last = c->time;
        return fmi3OK;
    }
    while (c->m.next_event <= end + eps) {
        if (c->event_mode_used) c->m.pending = 1; else c->m.internal++;
        c->m.next_event += c->m.period;
    }
    c->time = end;
    *event = c->m.pending ? fmi3True : fmi3False;
    *last = end;
    return fmi3OK;
}

#define HAVE_fmi3EnterEventMode
#define HAVE_fmi3UpdateDiscreteStates
#define HAVE_fmi3EnterStepMode
#include "fmi3_unsupported.h"
