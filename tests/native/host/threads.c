/* threads.c -- many instances of one native FMI 2.0 FMU side by side and in threads, for the tests (built with
 * -fsanitize=address,undefined together with the FMU's sources). Each of NTHREADS threads runs two instances
 * interleaved for 1000 steps of 1 ms with a ramp on one Real input, saves the FMU state at step 500, and after the
 * run restores it and steps the last 500 again: the output must come back bit for bit, and every instance of every
 * thread must end with the same output as instance 0 of thread 0. Exit status = the number of failures.
 *
 * Usage: threads LIBRARY.so GUID REAL_INPUT_VR REAL_OUTPUT_VR NTHREADS */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define STEPS 1000
#define SAVE_AT 500
#define MAX_THREADS 64

typedef struct {
    void *lib;
    const char *guid;
    fmi2ValueReference inp, out;
    int index;
    double result[2];
    int failures;
} Job;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category; (void)message;
}

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(job->lib, "fmi2" #name)

static void *run(void *arg) {
    Job *job = (Job *)arg;
    LOAD(Instantiate); LOAD(SetupExperiment); LOAD(EnterInitializationMode); LOAD(ExitInitializationMode);
    LOAD(SetReal); LOAD(GetReal); LOAD(DoStep); LOAD(GetFMUstate); LOAD(SetFMUstate); LOAD(FreeFMUstate);
    LOAD(Terminate); LOAD(FreeInstance);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c[2];
    fmi2FMUstate st[2] = {NULL, NULL};
    char name[32];
    double y[2], again;
    int i, k;
    for (i = 0; i < 2; i++) {
        snprintf(name, sizeof name, "t%d-%d", job->index, i);
        c[i] = Instantiate(name, fmi2CoSimulation, job->guid, "", &cb, fmi2False, fmi2False);
        if (!c[i] || SetupExperiment(c[i], fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
            EnterInitializationMode(c[i]) != fmi2OK || ExitInitializationMode(c[i]) != fmi2OK) {
            printf("thread %d instance %d: set-up failed\n", job->index, i);
            job->failures++;
            return NULL;
        }
    }
    for (k = 0; k < STEPS; k++) {
        double u = 1e-4 * k;
        for (i = 0; i < 2; i++) {   /* the two instances interleaved, step by step */
            if (k == SAVE_AT && GetFMUstate(c[i], &st[i]) != fmi2OK) job->failures++;
            if (SetReal(c[i], &job->inp, 1, &u) != fmi2OK || DoStep(c[i], 1e-3 * k, 1e-3, fmi2True) != fmi2OK) {
                printf("thread %d instance %d: step %d failed\n", job->index, i, k);
                job->failures++;
                return NULL;
            }
        }
    }
    for (i = 0; i < 2; i++) {
        GetReal(c[i], &job->out, 1, &y[i]);
        job->result[i] = y[i];
        if (SetFMUstate(c[i], st[i]) != fmi2OK) job->failures++;
        for (k = SAVE_AT; k < STEPS; k++) {
            double u = 1e-4 * k;
            SetReal(c[i], &job->inp, 1, &u);
            DoStep(c[i], 1e-3 * k, 1e-3, fmi2True);
        }
        GetReal(c[i], &job->out, 1, &again);
        if (memcmp(&again, &y[i], sizeof again) != 0) {
            printf("thread %d instance %d: restored state gives %.17g, not %.17g\n", job->index, i, again, y[i]);
            job->failures++;
        }
        FreeFMUstate(c[i], &st[i]);
        Terminate(c[i]);
        FreeInstance(c[i]);
    }
    return NULL;
}

int main(int argc, char **argv) {
    Job jobs[MAX_THREADS];
    pthread_t th[MAX_THREADS];
    int n, i, failures = 0;
    void *lib;
    if (argc != 6) {
        fprintf(stderr, "usage: %s LIBRARY GUID INPUT_VR OUTPUT_VR NTHREADS\n", argv[0]);
        return 100;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 100;
    }
    n = atoi(argv[5]);
    if (n < 1 || n > MAX_THREADS) return 100;
    for (i = 0; i < n; i++) {
        memset(&jobs[i], 0, sizeof jobs[i]);
        jobs[i].lib = lib;
        jobs[i].guid = argv[2];
        jobs[i].inp = (fmi2ValueReference)strtoul(argv[3], NULL, 10);
        jobs[i].out = (fmi2ValueReference)strtoul(argv[4], NULL, 10);
        jobs[i].index = i;
        if (pthread_create(&th[i], NULL, run, &jobs[i]) != 0) return 100;
    }
    for (i = 0; i < n; i++) pthread_join(th[i], NULL);
    for (i = 0; i < n; i++) {
        failures += jobs[i].failures;
        if (memcmp(jobs[i].result, jobs[0].result, sizeof jobs[0].result[0]) != 0 ||
            memcmp(&jobs[i].result[1], &jobs[0].result[0], sizeof jobs[0].result[0]) != 0) {
            printf("thread %d ends with %.17g / %.17g, thread 0 with %.17g\n", i, jobs[i].result[0],
                   jobs[i].result[1], jobs[0].result[0]);
            failures++;
        }
    }
    printf("%d threads x 2 instances: output %.17g\n", n, jobs[0].result[0]);
    dlclose(lib);
    return failures;
}
