/* host.c: a master that is not Python. It loads one of our standalone FMI 2.0 FMUs (its
 * unpacked folder and model identifier on the command line), runs it for N steps of H
 * seconds with its parameters' and inputs' start values, and prints the last value of
 * every Real output. Used by tests/test_native_fmus.py: the FMU needs no Python, and its
 * process ends cleanly, run after run.
 *
 *     host UNZIPDIR IDENTIFIER GUID N H
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    (void)category;
    fprintf(stderr, "[%s %d] ", name, (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

#define LOAD(T, name) T *name = (T *)dlsym(lib, #name); if (!name) { \
    fprintf(stderr, "missing %s\n", #name); return 3; }

int main(int argc, char **argv) {
    char path[4096];
    void *lib;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    int n, k;
    double h, t = 0.0;
    fmi2ValueReference vr[64];
    double value[64];
    size_t n_vr = 0;
    if (argc != 6) {
        fprintf(stderr, "usage: host UNZIPDIR IDENTIFIER GUID N H\n");
        return 2;
    }
    n = atoi(argv[4]);
    h = atof(argv[5]);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 3;
    }
    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate)
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
        LOAD(fmi2DoStepTYPE, fmi2DoStep)
        LOAD(fmi2GetRealTYPE, fmi2GetReal)
        LOAD(fmi2TerminateTYPE, fmi2Terminate)
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance)
        char uri[4200];
        snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
        c = fmi2Instantiate("host", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2False);
        if (!c) return 4;
        if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 5;
        if (fmi2EnterInitializationMode(c) != fmi2OK) return 5;
        if (fmi2ExitInitializationMode(c) != fmi2OK) return 5;
        for (k = 0; k < n; k++) {
            if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) return 6;
            t = (k + 1) * h;
        }
        /* every Real variable with a value reference the FMU answers (outputs included) */
        for (k = 0; k < 64; k++) {
            fmi2ValueReference one = (fmi2ValueReference)k;
            double v;
            if (fmi2GetReal(c, &one, 1, &v) == fmi2OK) {
                vr[n_vr] = one;
                value[n_vr++] = v;
            }
        }
        for (k = 0; k < (int)n_vr; k++) printf("%u %.17g\n", vr[k], value[k]);
        if (fmi2Terminate(c) != fmi2OK) return 7;
        fmi2FreeInstance(c);
    }
    if (dlclose(lib) != 0) return 8;
    return 0;
}
