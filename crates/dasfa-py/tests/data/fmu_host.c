/* A minimal FMI 2.0 co-simulation host for the valgrind check of
 * test_fmu.py: it loads the FMU's shared library with dlopen, runs two
 * instances through instantiate / setup / init / steps with a changing
 * input / reset / steps / terminate / free, makes a few bad calls (step
 * before initialization, NaN input, unknown value reference), and unloads
 * the library. Everything it allocates it frees, so what valgrind reports
 * is the FMU's. The types are those of the FMI 2.0 standard's
 * fmi2FunctionTypes.h, written out here so the test needs no headers.
 *
 * usage: fmu_host LIBRARY GUID RESOURCE_URI INPUT_VR OUTPUT_VR STEPS
 * exit status: 0 when every good call returned fmi2OK and every bad call
 * an error, 1 otherwise. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal */

typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*instantiate_t)(const char *, int, const char *, const char *,
                                       const fmi2CallbackFunctions *, int, int);
typedef fmi2Status (*setup_t)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*comp_t)(fmi2Component);
typedef void (*free_t)(fmi2Component);
typedef fmi2Status (*step_t)(fmi2Component, double, double, int);
typedef fmi2Status (*real_t)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*set_real_t)(fmi2Component, const fmi2ValueReference *, size_t, const double *);

static int logged = 0;

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
    logged++;
}

static int failures = 0;

static void expect(int ok, const char *what) {
    if (!ok) {
        fprintf(stderr, "fmu_host: %s\n", what);
        failures++;
    }
}

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: fmu_host LIBRARY GUID RESOURCE_URI INPUT_VR OUTPUT_VR STEPS\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmu_host: %s\n", dlerror());
        return 2;
    }
    instantiate_t inst = (instantiate_t)dlsym(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)dlsym(lib, "fmi2SetupExperiment");
    comp_t enter = (comp_t)dlsym(lib, "fmi2EnterInitializationMode");
    comp_t exit_init = (comp_t)dlsym(lib, "fmi2ExitInitializationMode");
    comp_t reset = (comp_t)dlsym(lib, "fmi2Reset");
    comp_t terminate = (comp_t)dlsym(lib, "fmi2Terminate");
    free_t free_instance = (free_t)dlsym(lib, "fmi2FreeInstance");
    step_t do_step = (step_t)dlsym(lib, "fmi2DoStep");
    real_t get_real = (real_t)dlsym(lib, "fmi2GetReal");
    set_real_t set_real = (set_real_t)dlsym(lib, "fmi2SetReal");
    if (!inst || !setup || !enter || !exit_init || !reset || !terminate || !free_instance ||
        !do_step || !get_real || !set_real) {
        fprintf(stderr, "fmu_host: an FMI 2.0 function is missing\n");
        return 2;
    }
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in = (fmi2ValueReference)atoi(argv[4]);
    fmi2ValueReference out = (fmi2ValueReference)atoi(argv[5]);
    fmi2ValueReference bad = 999999;
    int steps = atoi(argv[6]);
    const double h = 0.01;
    for (int instance = 0; instance < 2; instance++) {
        fmi2Component c = inst("host", 1, argv[2], argv[3], &cb, 0, 1);
        expect(c != NULL, "fmi2Instantiate returned NULL");
        if (!c)
            break;
        expect(do_step(c, 0.0, h, 1) >= 3, "a step before initialization was accepted");
        for (int round = 0; round < 2; round++) {
            expect(setup(c, 0, 0.0, 0.0, 0, 0.0) == 0, "fmi2SetupExperiment");
            expect(enter(c) == 0, "fmi2EnterInitializationMode");
            expect(exit_init(c) == 0, "fmi2ExitInitializationMode");
            double t = 0.0, y = 0.0;
            for (int k = 0; k < steps; k++) {
                double u = 0.1 * (k % 5) - 0.2;
                expect(set_real(c, &in, 1, &u) == 0, "fmi2SetReal");
                expect(do_step(c, t, h, 1) == 0, "fmi2DoStep");
                t += h;
                expect(get_real(c, &out, 1, &y) == 0 && isfinite(y), "fmi2GetReal");
            }
            double nan = NAN;
            expect(set_real(c, &in, 1, &nan) >= 3, "a NaN input was accepted");
            expect(get_real(c, &bad, 1, &y) >= 3, "an unknown value reference was accepted");
            if (round == 0)
                expect(reset(c) == 0, "fmi2Reset");
        }
        expect(terminate(c) == 0, "fmi2Terminate");
        free_instance(c);
    }
    expect(logged > 0, "the bad calls logged nothing");
    dlclose(lib);
    return failures ? 1 : 0;
}
