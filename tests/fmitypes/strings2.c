/* "Strings2": an FMI 2.0 co-simulation FMU with String variables (and an Enumeration, read as Integer).
 *
 * Variables (Strings2.xml): parameter label (String, 1), mode (Enumeration, 2); input u_s (String, 3);
 * outputs y_s = label + ":" + u_s (String, 4), n = its length (Integer, 5), m = mode (Enumeration, 6),
 * x = time (Real, 7). fmi2GetString/fmi2SetString accept only the String references (anything else is an
 * Error), like the other functions their own types. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define GUID "{57r1n65-0000-4000-8000-000000000002}"
#define NBUF 256

typedef struct {
    fmi2CallbackFunctions cb;
    char name[256];
    int initialized;
    double time;
    char label[NBUF], u[NBUF], y[NBUF];
    int mode;
} Instance;

static fmi2Status fail(Instance *c, const char *fmt, unsigned vr) {
    char buf[512];
    snprintf(buf, sizeof buf, fmt, vr);
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", buf);
    return fmi2Error;
}

static void update(Instance *c) { snprintf(c->y, NBUF, "%.100s:%.100s", c->label, c->u); }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources; (void)visible; (void)loggingOn;
    if (!cb || type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    strcpy(c->label, "hi");
    c->mode = 1;
    update(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start, fmi2Boolean d, fmi2Real e) {
    (void)a; (void)b; (void)d; (void)e; ((Instance *)c)->time = start; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { ((Instance *)c)->initialized = 1; update(c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fail(c, "fmi2Reset is not provided (%u)", 0); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *i = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 7) return fail(i, "fmi2GetReal: %u is not a Real variable", vr[k]);
        v[k] = i->time;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    (void)v; return n ? fail(c, "fmi2SetReal: %u cannot be set", vr[0]) : fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *i = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 5) v[k] = (fmi2Integer)strlen(i->y);
        else if (vr[k] == 2 || vr[k] == 6) v[k] = i->mode;
        else return fail(i, "fmi2GetInteger: %u is not an Integer or Enumeration variable", vr[k]);
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Instance *i = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 2 || i->initialized) return fail(i, "fmi2SetInteger: %u cannot be set now", vr[k]);
        if (v[k] < 1 || v[k] > 2) return fail(i, "fmi2SetInteger: mode (%u) has the items 1 and 2", vr[k]);
        i->mode = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)v; return n ? fail(c, "fmi2GetBoolean: no Boolean variable %u", vr[0]) : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)v; return n ? fail(c, "fmi2SetBoolean: no Boolean variable %u", vr[0]) : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *i = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 1) v[k] = i->label;
        else if (vr[k] == 3) v[k] = i->u;
        else if (vr[k] == 4) v[k] = i->y;
        else return fail(i, "fmi2GetString: %u is not a String variable", vr[k]);
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *i = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        if (!v[k]) return fail(i, "fmi2SetString: NULL for %u", vr[k]);
        if (vr[k] == 1 && !i->initialized) snprintf(i->label, NBUF, "%s", v[k]);
        else if (vr[k] == 3) snprintf(i->u, NBUF, "%s", v[k]);
        else return fail(i, "fmi2SetString: %u cannot be set now", vr[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *i = (Instance *)c;
    (void)noSetPrior;
    update(i);
    i->time = t + h;
    return fmi2OK;
}

static fmi2Status no(fmi2Component c, const char *what) { return fail(c, what, 0); }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return no(c, "fmi2GetFMUstate is not provided%.0u"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return no(c, "fmi2SetFMUstate is not provided%.0u"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return no(c, "fmi2FreeFMUstate is not provided%.0u"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return no(c, "not provided%.0u"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return no(c, "not provided%.0u"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)s; (void)b; (void)n; return no(c, "not provided%.0u"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[],
                                        size_t nb, const fmi2Real dv[], fmi2Real df[]) {
    (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)df; return no(c, "not provided%.0u");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return no(c, "not provided%.0u");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return no(c, "not provided%.0u");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return no(c, "not provided%.0u"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)s; (void)v; return no(c, "not provided%.0u"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)s; (void)v; return no(c, "not provided%.0u"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)s; (void)v; return no(c, "not provided%.0u"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)s; (void)v; return no(c, "not provided%.0u"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)s; (void)v; return no(c, "not provided%.0u"); }
