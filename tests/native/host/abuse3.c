/* abuse3.c -- misuse of a native FMI 3.0 FMU from C, for the tests (built with -fsanitize=address,undefined with the
 * FMU's sources), the counterpart of abuse.c: NULL instance and arguments, wrong states, count mismatches, Event
 * Mode without eventModeUsed, garbage FMU states, the unsupported functions. Prints one line per failed
 * expectation; exit status = the number of failures.
 *
 * Usage: abuse3 LIBRARY.so TOKEN REAL_PARAMETER_VR REAL_INPUT_VR REAL_OUTPUT_VR */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static int failures = 0, errors_logged = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)category; (void)message;
    if (status >= fmi3Error) errors_logged++;
}

#define EXPECT(call, want)                                                                                     \
    do {                                                                                                       \
        int got_ = (int)(call);                                                                                \
        if (got_ != (int)(want)) {                                                                             \
            printf("line %d: %s returned %d, expected %d\n", __LINE__, #call, got_, (int)(want));              \
            failures++;                                                                                        \
        }                                                                                                      \
    } while (0)

#define LOAD(name) fmi3##name##TYPE *name = (fmi3##name##TYPE *)dlsym(lib, "fmi3" #name)

int main(int argc, char **argv) {
    void *lib;
    fmi3Instance c;
    fmi3ValueReference par, inp, out, bad = 999999u, vrs[2];
    fmi3Float64 x, xs[2], last = -1.0;
    fmi3Boolean ev, term, early, bs[2] = {fmi3False, fmi3False};   /* read by SetBoolean: initialised (UBSan) */
    fmi3FMUState st = NULL, st2 = NULL;
    size_t size = 0, i;
    unsigned char *buf, *junk;
    const char *token;
    if (argc != 6) {
        fprintf(stderr, "usage: %s LIBRARY TOKEN PARAMETER_VR INPUT_VR OUTPUT_VR\n", argv[0]);
        return 100;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 100;
    }
    token = argv[2];
    par = (fmi3ValueReference)strtoul(argv[3], NULL, 10);
    inp = (fmi3ValueReference)strtoul(argv[4], NULL, 10);
    out = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    {
        LOAD(InstantiateCoSimulation); LOAD(InstantiateModelExchange); LOAD(FreeInstance);
        LOAD(EnterInitializationMode); LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(Reset);
        LOAD(GetFloat64); LOAD(SetFloat64); LOAD(GetBoolean); LOAD(SetBoolean); LOAD(GetInt32); LOAD(DoStep);
        LOAD(GetFMUState); LOAD(SetFMUState); LOAD(FreeFMUState); LOAD(SerializedFMUStateSize);
        LOAD(SerializeFMUState); LOAD(DeserializeFMUState); LOAD(EnterEventMode); LOAD(EnterStepMode);
        LOAD(UpdateDiscreteStates); LOAD(GetFloat32); LOAD(GetClock); LOAD(GetDirectionalDerivative);
        LOAD(SetDebugLogging);
        fmi3Boolean a, b2, c3, d;
        fmi3Float64 e;
        fmi3Int32 n32;

        EXPECT(InstantiateCoSimulation("a", "{nope}", "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL, 1);
        EXPECT(InstantiateCoSimulation("a", NULL, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL, 1);
        EXPECT(InstantiateCoSimulation(NULL, token, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL, 1);
        EXPECT(InstantiateCoSimulation("a", token, "", 0, 0, 0, 0, &out, 1, NULL, logger, NULL) == NULL, 1);
        EXPECT(InstantiateModelExchange("a", token, "", 0, 0, NULL, logger) == NULL, 1);
        c = InstantiateCoSimulation("a", token, NULL, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);   /* no logger */
        EXPECT(c != NULL, 1);
        EXPECT(DoStep(c, 0.0, 1e-3, 0, &ev, &term, &early, &last), fmi3Error);   /* logged nowhere, no crash */
        FreeInstance(c);

        EXPECT(EnterInitializationMode(NULL, 0, 0.0, 0.0, 0, 0.0), fmi3Error);
        EXPECT(ExitInitializationMode(NULL), fmi3Error);
        EXPECT(DoStep(NULL, 0.0, 1e-3, 0, &ev, &term, &early, &last), fmi3Error);
        EXPECT(GetFloat64(NULL, &out, 1, &x, 1), fmi3Error);
        EXPECT(GetFMUState(NULL, &st), fmi3Error);
        EXPECT(EnterStepMode(NULL), fmi3Error);
        EXPECT(GetFloat32(NULL, NULL, 0, NULL, 0), fmi3Error);
        EXPECT(Reset(NULL), fmi3Error);
        FreeInstance(NULL);

        c = InstantiateCoSimulation("abuse3", token, "", 0, 0, 0, 1, NULL, 0, NULL, logger, NULL);
        if (!c) {
            printf("instantiation failed\n");
            return 101;
        }
        EXPECT(SetDebugLogging(c, 1, 1, NULL), fmi3Error);
        Reset(c);
        EXPECT(GetFloat64(c, &out, 1, &x, 1), fmi3Error);                      /* Instantiated */
        Reset(c);
        EXPECT(SetFloat64(c, &inp, 1, xs, 2), fmi3Error);                       /* count mismatch */
        Reset(c);
        EXPECT(SetBoolean(c, NULL, 1, bs, 1), fmi3Error);
        Reset(c);
        EXPECT(EnterEventMode(c), fmi3Error);                                   /* eventModeUsed = false */
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        vrs[0] = inp; vrs[1] = bad; xs[0] = 3.0; xs[1] = 4.0;
        EXPECT(SetFloat64(c, vrs, 2, xs, 2), fmi3Error);
        EXPECT(GetFloat64(c, &inp, 1, &x, 1), fmi3OK);
        EXPECT(x == 0.0, 1);                                                     /* nothing written */
        EXPECT(GetBoolean(c, &out, 1, bs, 1), fmi3Error);                       /* a Float64 */
        EXPECT(GetBoolean(c, &out, 1, NULL, 1), fmi3Error);
        EXPECT(GetInt32(c, &out, 1, &n32, 1), fmi3Error);
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(EnterStepMode(c), fmi3Error);                                    /* not in Event Mode */
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(UpdateDiscreteStates(c, &a, &b2, &c3, &d, &ev, &e), fmi3Error);
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(DoStep(c, 0.0, 1e-3, 0, NULL, &term, &early, &last), fmi3Error);
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(DoStep(c, 0.0, NAN, 0, &ev, &term, &early, &last), fmi3Error);
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        for (i = 0; i < 50; i++) {
            EXPECT(DoStep(c, (double)i * 1e-3, 1e-3, 0, &ev, &term, &early, &last), fmi3OK);
            EXPECT(ev || term || early, 0);
        }
        EXPECT(GetFloat64(c, &par, 1, &x, 1), fmi3OK);
        EXPECT(GetFMUState(c, &st), fmi3OK);
        EXPECT(GetFloat32(c, &out, 1, NULL, 1), fmi3Error);                     /* unsupported type */
        EXPECT(GetFMUState(c, &st2), fmi3OK);                                   /* allowed in the error state */
        EXPECT(SetFMUState(c, st2), fmi3OK);                                    /* ... and restores it */
        EXPECT(DoStep(c, 0.05, 1e-3, 0, &ev, &term, &early, &last), fmi3Error);
        EXPECT(FreeFMUState(c, &st2), fmi3OK);
        EXPECT(SerializedFMUStateSize(c, st, &size), fmi3OK);
        buf = (unsigned char *)malloc(size + 8);
        junk = (unsigned char *)malloc(size + 8);
        for (i = 0; i < size + 8; i++) junk[i] = (unsigned char)(i * 53u + 7u);
        EXPECT(SerializeFMUState(c, st, buf, size + 8), fmi3Error);
        EXPECT(SerializeFMUState(c, st, buf, size), fmi3OK);
        EXPECT(DeserializeFMUState(c, junk, size, &st2), fmi3Error);
        EXPECT(DeserializeFMUState(c, buf, size - 8, &st2), fmi3Error);
        EXPECT(SetFMUState(c, (fmi3FMUState)junk), fmi3Error);
        EXPECT(DeserializeFMUState(c, buf, size, &st2), fmi3OK);
        EXPECT(SetFMUState(c, st2), fmi3OK);
        EXPECT(DoStep(c, 0.05, 1e-3, 0, &ev, &term, &early, &last), fmi3OK);  /* the error state was left */
        EXPECT(last == 0.05 + 1e-3, 1);
        EXPECT(DoStep(c, 0.0, 1e-3, 0, &ev, &term, &early, &last), fmi3Error); /* out of order */
        EXPECT(last == 0.05 + 1e-3, 1);                                          /* the last successful time */
        EXPECT(GetClock(c, NULL, 0, NULL), fmi3Error);
        EXPECT(GetDirectionalDerivative(c, NULL, 0, NULL, 0, NULL, 0, NULL, 0), fmi3Error);
        EXPECT(Terminate(c), fmi3Error);
        EXPECT(FreeFMUState(c, &st), fmi3OK);
        EXPECT(FreeFMUState(c, &st2), fmi3OK);
        EXPECT(st == NULL && st2 == NULL, 1);
        free(buf);
        free(junk);
        FreeInstance(c);

        /* Event Mode when the importer uses it */
        c = InstantiateCoSimulation("events", token, "", 0, 0, 1, 0, NULL, 0, NULL, logger, NULL);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(DoStep(c, 0.0, 1e-3, 0, &ev, &term, &early, &last), fmi3Error);  /* Event Mode */
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(UpdateDiscreteStates(c, &a, &b2, &c3, &d, NULL, &e), fmi3Error);
        Reset(c);
        EXPECT(EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), fmi3OK);
        EXPECT(ExitInitializationMode(c), fmi3OK);
        EXPECT(UpdateDiscreteStates(c, &a, &b2, &c3, &d, &ev, &e), fmi3OK);
        EXPECT(a || b2 || c3 || d || ev, 0);
        EXPECT(EnterStepMode(c), fmi3OK);
        EXPECT(DoStep(c, 0.0, 1e-3, 0, &ev, &term, &early, &last), fmi3OK);
        EXPECT(EnterEventMode(c), fmi3OK);
        EXPECT(Terminate(c), fmi3OK);
        FreeInstance(c);
        (void)SetFloat64;
    }
    if (errors_logged == 0) {
        printf("no error was logged\n");
        failures++;
    }
    dlclose(lib);
    return failures;
}
