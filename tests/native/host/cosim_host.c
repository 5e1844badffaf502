/* cosim_host.c -- a minimal FMI co-simulation host with no Python, for the native FMU tests: load the
 * robot's and the end-effector's binaries, fixed-step Gauss-Seidel coupling (end-effector first, with the robot's
 * outputs at the step start; then the robot with the end-effector's outputs at the step end), CSV on stdout.
 *
 * Builds for Linux (dlopen; link -ldl) and for Windows (LoadLibrary; e.g. x86_64-w64-mingw32-gcc, run under wine).
 *
 * FMI 3.0 too (config line "fmi 3"; "early_return 1" creates the end-effector with earlyReturnAllowed: when it
 * returns early at t_e the robot is stepped to t_e, a row is printed at t_e, and the run goes on from t_e back
 * onto the grid).
 *
 * Usage: cosim_host CONFIG. CONFIG lines (value references, not names: the host reads no XML):
 *   ee PATH.so GUID | robot PATH.so GUID | step H | stop T | fmi 2|3 | early_return 0|1
 *   param ee|robot real|int|bool VR VALUE
 *   connect real|int|bool SRC VR DST VR        (SRC, DST: ee or robot)
 *   record ee|robot real|int|bool VR           (columns after time, in this order)
 * Exit status 0 on success, 1 on a bad configuration, 2 when an FMI call fails. */
#define _POSIX_C_SOURCE 200809L
#ifdef _WIN32
#include <windows.h>
#define LIB_OPEN(path) ((void *)LoadLibraryA(path))
#define LIB_SYM(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#define LIB_CLOSE(lib) FreeLibrary((HMODULE)(lib))
static const char *lib_error(void) { return "LoadLibrary failed"; }
#else
#include <dlfcn.h>
#define LIB_OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define LIB_SYM(lib, name) dlsym(lib, name)
#define LIB_CLOSE(lib) dlclose(lib)
static const char *lib_error(void) { return dlerror(); }
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAXN 1024

typedef struct {
    void *lib;
    fmi2Component c;
    char path[1024], guid[128];
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_int;
    fmi2SetIntegerTYPE *set_int;
    fmi2GetBooleanTYPE *get_bool;
    fmi2SetBooleanTYPE *set_bool;
    fmi2DoStepTYPE *do_step;
    /* FMI 3.0 */
    int fmi;
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free_instance3;
    fmi3EnterInitializationModeTYPE *enter3;
    fmi3ExitInitializationModeTYPE *exit_init3;
    fmi3TerminateTYPE *terminate3;
    fmi3GetFloat64TYPE *get_real3;
    fmi3SetFloat64TYPE *set_real3;
    fmi3GetInt32TYPE *get_int3;
    fmi3SetInt32TYPE *set_int3;
    fmi3GetBooleanTYPE *get_bool3;
    fmi3SetBooleanTYPE *set_bool3;
    fmi3DoStepTYPE *do_step3;
} Fmu;

typedef struct { int comp; int kind; unsigned vr; double value; } Param;          /* comp 0 ee, 1 robot */
typedef struct { int kind; int src; unsigned svr; int dst; unsigned dvr; } Conn;  /* kind 0 real, 1 int, 2 bool */
typedef struct { int comp; int kind; unsigned vr; } Rec;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s] status %d %s: ", name ? name : "?", (int)status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "status %d %s: %s\n", (int)status, category ? category : "", message ? message : "");
}

static void *sym(Fmu *f, const char *name) {
    void *p = LIB_SYM(f->lib, name);
    if (!p) {
        fprintf(stderr, "%s: no symbol %s\n", f->path, name);
        exit(2);
    }
    return p;
}

static void load(Fmu *f) {
    f->lib = LIB_OPEN(f->path);
    if (!f->lib) {
        fprintf(stderr, "loading %s: %s\n", f->path, lib_error());
        exit(2);
    }
    if (f->fmi == 3) {
        *(void **)&f->instantiate3 = sym(f, "fmi3InstantiateCoSimulation");
        *(void **)&f->free_instance3 = sym(f, "fmi3FreeInstance");
        *(void **)&f->enter3 = sym(f, "fmi3EnterInitializationMode");
        *(void **)&f->exit_init3 = sym(f, "fmi3ExitInitializationMode");
        *(void **)&f->terminate3 = sym(f, "fmi3Terminate");
        *(void **)&f->get_real3 = sym(f, "fmi3GetFloat64");
        *(void **)&f->set_real3 = sym(f, "fmi3SetFloat64");
        *(void **)&f->get_int3 = sym(f, "fmi3GetInt32");
        *(void **)&f->set_int3 = sym(f, "fmi3SetInt32");
        *(void **)&f->get_bool3 = sym(f, "fmi3GetBoolean");
        *(void **)&f->set_bool3 = sym(f, "fmi3SetBoolean");
        *(void **)&f->do_step3 = sym(f, "fmi3DoStep");
        return;
    }
    *(void **)&f->instantiate = sym(f, "fmi2Instantiate");
    *(void **)&f->free_instance = sym(f, "fmi2FreeInstance");
    *(void **)&f->setup = sym(f, "fmi2SetupExperiment");
    *(void **)&f->enter = sym(f, "fmi2EnterInitializationMode");
    *(void **)&f->exit_init = sym(f, "fmi2ExitInitializationMode");
    *(void **)&f->terminate = sym(f, "fmi2Terminate");
    *(void **)&f->get_real = sym(f, "fmi2GetReal");
    *(void **)&f->set_real = sym(f, "fmi2SetReal");
    *(void **)&f->get_int = sym(f, "fmi2GetInteger");
    *(void **)&f->set_int = sym(f, "fmi2SetInteger");
    *(void **)&f->get_bool = sym(f, "fmi2GetBoolean");
    *(void **)&f->set_bool = sym(f, "fmi2SetBoolean");
    *(void **)&f->do_step = sym(f, "fmi2DoStep");
}

static void check(fmi2Status st, const char *what) {
    if (st > fmi2Warning) {
        fprintf(stderr, "%s returned status %d\n", what, (int)st);
        exit(2);
    }
}

static int kind_of(const char *s) {
    if (!strcmp(s, "real")) return 0;
    if (!strcmp(s, "int")) return 1;
    if (!strcmp(s, "bool")) return 2;
    fprintf(stderr, "unknown kind %s\n", s);
    exit(1);
}

static int comp_of(const char *s) {
    if (!strcmp(s, "ee")) return 0;
    if (!strcmp(s, "robot")) return 1;
    fprintf(stderr, "unknown component %s\n", s);
    exit(1);
}

/* a value as a double (Integer, Boolean converted) */
static double get(Fmu *f, int kind, unsigned vr) {
    const fmi2ValueReference r = vr;
    if (f->fmi == 3) {
        const fmi3ValueReference r3 = vr;
        if (kind == 0) {
            fmi3Float64 v;
            check((fmi2Status)f->get_real3(f->c, &r3, 1, &v, 1), "fmi3GetFloat64");
            return v;
        } else if (kind == 1) {
            fmi3Int32 v;
            check((fmi2Status)f->get_int3(f->c, &r3, 1, &v, 1), "fmi3GetInt32");
            return (double)v;
        } else {
            fmi3Boolean v;
            check((fmi2Status)f->get_bool3(f->c, &r3, 1, &v, 1), "fmi3GetBoolean");
            return v ? 1.0 : 0.0;
        }
    }
    if (kind == 0) {
        fmi2Real v;
        check(f->get_real(f->c, &r, 1, &v), "fmi2GetReal");
        return v;
    } else if (kind == 1) {
        fmi2Integer v;
        check(f->get_int(f->c, &r, 1, &v), "fmi2GetInteger");
        return (double)v;
    } else {
        fmi2Boolean v;
        check(f->get_bool(f->c, &r, 1, &v), "fmi2GetBoolean");
        return v ? 1.0 : 0.0;
    }
}

static void set(Fmu *f, int kind, unsigned vr, double x) {
    const fmi2ValueReference r = vr;
    if (f->fmi == 3) {
        const fmi3ValueReference r3 = vr;
        if (kind == 0) {
            fmi3Float64 v = x;
            check((fmi2Status)f->set_real3(f->c, &r3, 1, &v, 1), "fmi3SetFloat64");
        } else if (kind == 1) {
            fmi3Int32 v = (fmi3Int32)x;
            check((fmi2Status)f->set_int3(f->c, &r3, 1, &v, 1), "fmi3SetInt32");
        } else {
            fmi3Boolean v = x != 0.0;
            check((fmi2Status)f->set_bool3(f->c, &r3, 1, &v, 1), "fmi3SetBoolean");
        }
        return;
    }
    if (kind == 0) {
        fmi2Real v = x;
        check(f->set_real(f->c, &r, 1, &v), "fmi2SetReal");
    } else if (kind == 1) {
        fmi2Integer v = (fmi2Integer)x;
        check(f->set_int(f->c, &r, 1, &v), "fmi2SetInteger");
    } else {
        fmi2Boolean v = x != 0.0;
        check(f->set_bool(f->c, &r, 1, &v), "fmi2SetBoolean");
    }
}

static void print_value(int kind, double v) {
    if (kind == 0) printf(",%.17g", v);
    else printf(",%d", (int)v);
}

/* one step of f from t over h; returns the time reached (< t + h after an FMI 3.0 early return) */
static double step(Fmu *f, double t, double h) {
    if (f->fmi == 3) {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        check((fmi2Status)f->do_step3(f->c, t, h, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep");
        return early ? last : t + h;
    }
    check(f->do_step(f->c, t, h, fmi2True), "fmi2DoStep");
    return t + h;
}

static void print_row(Fmu *fmu, const Rec *recs, int nr, double t) {
    int i;
    printf("%.17g", t);
    for (i = 0; i < nr; i++) print_value(recs[i].kind, get(&fmu[recs[i].comp], recs[i].kind, recs[i].vr));
    printf("\n");
}

int main(int argc, char **argv) {
    Fmu fmu[2];
    Param params[MAXN];
    Conn conns[MAXN];
    Rec recs[MAXN];
    int np = 0, nc = 0, nr = 0, i, have[2] = {0, 0}, fmi = 2, early_return = 0;
    double h = 0.0, stop = 0.0;
    long long k, n, h_ticks;
    char line[2048];
    FILE *cfg;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const char *names[2] = {"ee", "robot"};

    if (argc != 2) {
        fprintf(stderr, "usage: %s CONFIG\n", argv[0]);
        return 1;
    }
    cfg = fopen(argv[1], "r");
    if (!cfg) {
        perror(argv[1]);
        return 1;
    }
    memset(fmu, 0, sizeof fmu);
    while (fgets(line, sizeof line, cfg)) {
        char a[64], b[64], c[64], d[64];
        unsigned v1, v2;
        double x;
        if (sscanf(line, "%63s", a) != 1) continue;
        if (!strcmp(a, "ee") || !strcmp(a, "robot")) {
            Fmu *f = &fmu[comp_of(a)];
            if (sscanf(line, "%*s %1023s %127s", f->path, f->guid) != 2) goto bad;
            have[comp_of(a)] = 1;
        } else if (!strcmp(a, "fmi")) {
            if (sscanf(line, "%*s %d", &fmi) != 1 || (fmi != 2 && fmi != 3)) goto bad;
        } else if (!strcmp(a, "early_return")) {
            if (sscanf(line, "%*s %d", &early_return) != 1) goto bad;
        } else if (!strcmp(a, "step")) {
            if (sscanf(line, "%*s %lf", &h) != 1) goto bad;
        } else if (!strcmp(a, "stop")) {
            if (sscanf(line, "%*s %lf", &stop) != 1) goto bad;
        } else if (!strcmp(a, "param") && np < MAXN) {
            if (sscanf(line, "%*s %63s %63s %u %lf", b, c, &v1, &x) != 4) goto bad;
            params[np].comp = comp_of(b);
            params[np].kind = kind_of(c);
            params[np].vr = v1;
            params[np++].value = x;
        } else if (!strcmp(a, "connect") && nc < MAXN) {
            if (sscanf(line, "%*s %63s %63s %u %63s %u", b, c, &v1, d, &v2) != 5) goto bad;
            conns[nc].kind = kind_of(b);
            conns[nc].src = comp_of(c);
            conns[nc].svr = v1;
            conns[nc].dst = comp_of(d);
            conns[nc++].dvr = v2;
        } else if (!strcmp(a, "record") && nr < MAXN) {
            if (sscanf(line, "%*s %63s %63s %u", b, c, &v1) != 3) goto bad;
            recs[nr].comp = comp_of(b);
            recs[nr].kind = kind_of(c);
            recs[nr++].vr = v1;
        } else {
        bad:
            fprintf(stderr, "bad configuration line: %s", line);
            return 1;
        }
    }
    fclose(cfg);
    if (!have[0] || !have[1] || !(h > 0.0) || !(stop > 0.0)) {
        fprintf(stderr, "the configuration needs ee, robot, step > 0 and stop > 0\n");
        return 1;
    }
    for (i = 0; i < 2; i++) {
        fmu[i].fmi = fmi;
        load(&fmu[i]);
        if (fmi == 3)
            fmu[i].c = fmu[i].instantiate3(names[i], fmu[i].guid, "", fmi3False, fmi3False, fmi3False,
                                           i == 0 && early_return ? fmi3True : fmi3False, NULL, 0, NULL, logger3,
                                           NULL);
        else
            fmu[i].c = fmu[i].instantiate(names[i], fmi2CoSimulation, fmu[i].guid, "", &cb, fmi2False, fmi2False);
        if (!fmu[i].c) {
            fprintf(stderr, "instantiation of %s failed\n", names[i]);
            return 2;
        }
    }
    for (i = 0; i < 2; i++) {
        int j;
        if (fmi == 3) {
            check((fmi2Status)fmu[i].enter3(fmu[i].c, fmi3False, 0.0, 0.0, fmi3True, stop),
                  "fmi3EnterInitializationMode");
        } else {
            check(fmu[i].setup(fmu[i].c, fmi2False, 0.0, 0.0, fmi2True, stop), "fmi2SetupExperiment");
            check(fmu[i].enter(fmu[i].c), "fmi2EnterInitializationMode");
        }
        for (j = 0; j < np; j++)
            if (params[j].comp == i) set(&fmu[i], params[j].kind, params[j].vr, params[j].value);
        if (fmi == 3) check((fmi2Status)fmu[i].exit_init3(fmu[i].c), "fmi3ExitInitializationMode");
        else check(fmu[i].exit_init(fmu[i].c), "fmi2ExitInitializationMode");
    }
    printf("time");
    for (i = 0; i < nr; i++) printf(",%s.%u", names[recs[i].comp], recs[i].vr);
    printf("\n");
    print_row(fmu, recs, nr, 0.0);
    /* the harness' time base: communication point k is (k * step_ticks) / 1e9, ticks of 1 ns */
    h_ticks = llround(h * 1e9);
    n = llround(stop * 1e9) / h_ticks;
    h = (double)h_ticks / 1e9;
    {
        /* Gauss-Seidel: ee, then robot; each gets its inputs just before its step. On the grid a step is h; after
         * an early return of the ee at t_e the robot is stepped to t_e too, a row is printed at t_e, and the next
         * step goes from t_e to the next grid point */
        double t = 0.0;
        int on_grid = 1;
        k = 0;
        while (k < n) {
            double target = (double)((k + 1) * h_ticks) / 1e9, hs = on_grid ? h : target - t, reached;
            for (i = 0; i < nc; i++)
                if (conns[i].dst == 0)
                    set(&fmu[0], conns[i].kind, conns[i].dvr, get(&fmu[conns[i].src], conns[i].kind, conns[i].svr));
            reached = step(&fmu[0], t, hs);
            for (i = 0; i < nc; i++)
                if (conns[i].dst == 1)
                    set(&fmu[1], conns[i].kind, conns[i].dvr, get(&fmu[conns[i].src], conns[i].kind, conns[i].svr));
            if (reached < t + hs) {   /* early return */
                step(&fmu[1], t, reached - t);
                print_row(fmu, recs, nr, reached);
                t = reached;
                on_grid = 0;
            } else {
                step(&fmu[1], t, hs);
                print_row(fmu, recs, nr, target);
                t = target;
                on_grid = 1;
                k++;
            }
        }
    }
    for (i = 0; i < 2; i++) {
        if (fmi == 3) {
            check((fmi2Status)fmu[i].terminate3(fmu[i].c), "fmi3Terminate");
            fmu[i].free_instance3(fmu[i].c);
        } else {
            check(fmu[i].terminate(fmu[i].c), "fmi2Terminate");
            fmu[i].free_instance(fmu[i].c);
        }
        LIB_CLOSE(fmu[i].lib);
    }
    return 0;
}
