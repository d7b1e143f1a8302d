/* Minimal FMI 2.0 co-simulation C host: dlopen, instantiate, 100 steps, terminate, free, exit 0.
 * usage: chost <unzipped fmu dir> <modelIdentifier> <guid> <init sets> <step sets> <gets> [global]
 *   sets: "<vr>=<value>,..." (init: in initialisation mode; step: before every doStep), gets: "<vr>,..."
 * Value references come from the caller (looked up by name in modelDescription.xml). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String inst, fmi2Status st, fmi2String cat,
                   fmi2String msg, ...) {
    char text[4096]; va_list ap; va_start(ap, msg); vsnprintf(text, sizeof text, msg, ap); va_end(ap);
    (void)env; printf("  [log %s status=%d %s] %s\n", inst, (int)st, cat ? cat : "", text);
}
#define LOAD(T, name) T name = (T)dlsym(lib, #name); if (!name) { printf("no %s\n", #name); return 3; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ != fmi2OK) { printf("%s -> %d\n", #call, (int)s_); return 4; } } while (0)

int main(int argc, char **argv) {
    setvbuf(stdout, NULL, _IONBF, 0);
    if (argc < 7) { fprintf(stderr, "usage: %s dir id guid initsets stepsets gets [global]\n", argv[0]); return 2; }
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    int mode = RTLD_NOW | (argc > 7 && !strcmp(argv[7], "global") ? RTLD_GLOBAL : RTLD_LOCAL);
    void *lib = dlopen(path, mode);
    if (!lib) { printf("dlopen failed: %s\n", dlerror()); return 3; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate) LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal) LOAD(fmi2GetRealTYPE *, fmi2GetReal) LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate) LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2True);
    if (!c) { printf("fmi2Instantiate returned NULL\n"); return 5; }
    fmi2ValueReference vr[3][64]; fmi2Real val[3][64]; size_t n[3] = {0, 0, 0};
    for (int a = 0; a < 3; a++)  /* 0: init sets, 1: step sets, 2: gets */
        for (char *t = strtok(argv[4 + a], ","); t && n[a] < 64; t = strtok(NULL, ","))
            if (sscanf(t, "%u=%lf", &vr[a][n[a]], &val[a][n[a]]) >= 1) n[a]++;
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(fmi2EnterInitializationMode(c));
    if (n[0]) CHECK(fmi2SetReal(c, vr[0], n[0], val[0]));
    CHECK(fmi2ExitInitializationMode(c));
    const double dt = 5e-4;
    for (int k = 0; k < 100; k++) {
        if (n[1]) CHECK(fmi2SetReal(c, vr[1], n[1], val[1]));  /* inputs held constant */
        CHECK(fmi2DoStep(c, k * dt, dt, fmi2True));
    }
    CHECK(fmi2GetReal(c, vr[2], n[2], val[2]));
    printf("t = %g s:", 100 * dt);
    for (size_t i = 0; i < n[2]; i++) printf(" vr%u=%.17g", vr[2][i], val[2][i]);
    printf("\n");
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    printf("freed; exiting with 0\n");
    return 0;
}
