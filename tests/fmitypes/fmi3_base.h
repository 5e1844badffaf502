/* What both FMI 3.0 fixtures of tests/fmitypes share: the instance (a fixture defines Model and TOKEN first),
 * logging, the life-cycle functions that do nothing special, and unsupported(). */
#ifndef FMITYPES_FMI3_BASE_H
#define FMITYPES_FMI3_BASE_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

typedef enum { PH_INSTANTIATED, PH_INIT, PH_EVENT, PH_STEP, PH_TERMINATED } Phase;

typedef struct {
    char name[256];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int event_mode_used, early_return_allowed;
    Phase phase;
    double time;
    Model m;
} Instance;

static void msg(Instance *c, fmi3Status st, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    if (!c->log) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    c->log(c->env, st, st == fmi3OK ? "logAll" : "logStatusError", buf);
}

static fmi3Status bad(Instance *c, const char *fmt, unsigned vr) {
    msg(c, fmi3Error, fmt, vr);
    return fmi3Error;
}

static fmi3Status unsupported(fmi3Instance instance, const char *name) {
    msg((Instance *)instance, fmi3Error, "%s is not provided by this FMU", name);
    return fmi3Error;
}

static void model_reset(Model *m);

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback upd) {
    (void)resources; (void)visible; (void)loggingOn; (void)req; (void)nreq; (void)upd;
    if (!token || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: wrong instantiationToken");
        return NULL;
    }
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->env = env; c->log = log;
    c->event_mode_used = eventModeUsed;
    c->early_return_allowed = earlyReturnAllowed;
    c->phase = PH_INSTANTIATED;
    model_reset(&c->m);
    return c;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stopDef, fmi3Float64 stop) {
    Instance *i = (Instance *)c;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    i->time = start;
    i->phase = PH_INIT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) { ((Instance *)c)->phase = PH_TERMINATED; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c) {
    Instance *i = (Instance *)c;
    model_reset(&i->m); i->phase = PH_INSTANTIATED; i->time = 0.0;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) { (void)s; return unsupported(c, "fmi3GetFMUState"); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { (void)s; return unsupported(c, "fmi3SetFMUState"); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { (void)s; return unsupported(c, "fmi3FreeFMUState"); }

#endif
