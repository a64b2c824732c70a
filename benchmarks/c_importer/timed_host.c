/* A compiled FMI 2.0 importer that times every communication step of a whole run, as a
 * real-time rig or a system simulator pays it: dlopen(RTLD_NOW | RTLD_LOCAL), no Python, the
 * inputs set at every step, every Real output and `stable` read after it.
 *
 * usage: timed_host <unzipped-fmu-dir> <model-identifier> <scenario> <steps> <step-size>
 *                   [--csv FILE] [name=value ...]
 * An FMI 3.0 FMU (fmiVersion="3.0" in its modelDescription.xml) is run through its fmi3*
 * functions (binaries/x86_64-linux or x86_64-windows), the same run.
 *
 * scenario (t = simulated time, T = steps x step-size):
 *   ramp      s0 = 0.005 + 0.002 t/T, v = 40 km/h + 1 m/s^2 t, torque 500 sin(2 pi 15 t) N.m,
 *             vertical forces 2 kN sin(2 pi 60 t) / 0
 *   speed     s0 held (start value), v = 40 km/h + 1 m/s^2 t, the same torque
 *   constant  every input held at its start value
 *   sweep     s0 = 0.010 + 0.003 t/T (across the adhesion peak), v held, 100 N.m torque
 * name=value sets a start value before fmi2EnterInitializationMode (Real, or String when the
 * value is not a number); the scenario's inputs at t = 0 are set then too. Prints one line of statistics (seconds per step):
 *   steps=N mean=... median=... p99=... max=... first=... failed_at=-1
 * and with --csv the outputs after every step.  Exit status 0 when every call succeeded.
 * Build: cc -O2 -o timed_host timed_host.c -ldl -lm
 * (win64: x86_64-w64-mingw32-gcc -O2 -o timed_host.exe timed_host.c; it then loads
 *  binaries/win64/<model>.dll with LoadLibrary) */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#ifdef _WIN32 /* the same importer for a win64 binary: LoadLibrary/GetProcAddress */
#include <windows.h>
#define PLATFORM "win64"
#define PLATFORM3 "x86_64-windows"
#define SUFFIX ".dll"
#define LOAD(path) ((void *)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#define LOAD_ERROR() "LoadLibrary failed"
#else
#include <dlfcn.h>
#define PLATFORM "linux64"
#define PLATFORM3 "x86_64-linux"
#define SUFFIX ".so"
#define LOAD(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#define LOAD_ERROR() dlerror()
#endif
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Boolean;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} Callbacks;

typedef fmi2Component (*Instantiate_t)(const char *, int, const char *, const char *,
                                       const Callbacks *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*Setup_t)(fmi2Component, fmi2Boolean, double, double, fmi2Boolean, double);
typedef fmi2Status (*Comp_t)(fmi2Component);
typedef fmi2Status (*DoStep_t)(fmi2Component, double, double, fmi2Boolean);
typedef fmi2Status (*SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*GetBool_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *);
typedef fmi2Status (*SetString_t)(fmi2Component, const fmi2ValueReference *, size_t,
                                  const char *const *);
typedef void (*Free_t)(fmi2Component);

/* FMI 3.0 (an FMU whose modelDescription.xml says fmiVersion="3.0"): its functions, called
 * through adapters of the FMI 2.0 shapes above, so that the run below is the same. */
typedef void (*Log3_t)(void *, int, const char *, const char *);
typedef void *(*Instantiate3_t)(const char *, const char *, const char *, bool, bool, bool, bool,
                                const unsigned *, size_t, void *, Log3_t, void *);
typedef int (*Enter3_t)(void *, bool, double, double, bool, double);
typedef int (*SetF64_t)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*GetF64_t)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*GetB3_t)(void *, const unsigned *, size_t, bool *, size_t);
typedef int (*SetS3_t)(void *, const unsigned *, size_t, const char *const *, size_t);
typedef int (*DoStep3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
static struct {
    Enter3_t enter;
    SetF64_t set;
    GetF64_t get;
    GetB3_t get_bool;
    SetS3_t set_string;
    DoStep3_t step;
} f3;

static void logger3(void *env, int st, const char *cat, const char *msg)
{
    (void)env;
    fprintf(stderr, "[timed %d %s] %s\n", st, cat ? cat : "", msg ? msg : "");
}

static fmi2Status setup3(fmi2Component c, fmi2Boolean a, double b, double t, fmi2Boolean d, double e)
{
    (void)c; (void)a; (void)b; (void)t; (void)d; (void)e; /* the start time goes with enter */
    return fmi2OK;
}
static fmi2Status enter3(fmi2Component c) { return (fmi2Status)f3.enter(c, false, 0.0, 0.0, false, 0.0); }
static fmi2Status set_real3(fmi2Component c, const fmi2ValueReference *vr, size_t n, const double *x)
{
    return (fmi2Status)f3.set(c, vr, n, x, n);
}
static fmi2Status get_real3(fmi2Component c, const fmi2ValueReference *vr, size_t n, double *x)
{
    return (fmi2Status)f3.get(c, vr, n, x, n);
}
static fmi2Status get_bool3(fmi2Component c, const fmi2ValueReference *vr, size_t n, fmi2Boolean *x)
{
    bool b[16];
    fmi2Status st = n <= 16 ? (fmi2Status)f3.get_bool(c, vr, n, b, n) : fmi2Error;
    for (size_t i = 0; st == fmi2OK && i < n; i++)
        x[i] = b[i];
    return st;
}
static fmi2Status set_string3(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                              const char *const *x)
{
    return (fmi2Status)f3.set_string(c, vr, n, x, n);
}
static fmi2Status do_step3(fmi2Component c, double t, double h, fmi2Boolean no_set)
{
    bool event, terminate, early;
    double last;
    return (fmi2Status)f3.step(c, t, h, no_set, &event, &terminate, &early, &last);
}

static void logger(void *env, const char *inst, fmi2Status st, const char *cat, const char *msg, ...)
{
    char buf[4096];
    va_list ap;
    (void)env;
    va_start(ap, msg);
    vsnprintf(buf, sizeof buf, msg ? msg : "", ap);
    va_end(ap);
    fprintf(stderr, "[%s %d %s] %s\n", inst ? inst : "?", (int)st, cat ? cat : "", buf);
}

/* Value references of the wheelset FMUs (docs/fmu.md; the same in both runtimes). */
enum { S0 = 0, V = 1, TORQUE = 3, VL = 4, VR = 5, OUT0 = 6, NOUT = 10, STABLE = 16 };
static const char *const NAMES[] = {"s0", "v", "A", "torque_excitation", "vertical_force_left",
    "vertical_force_right", "alpha", "beta", "N0", "r", "rho_ad", "rayleigh_a", "rayleigh_b",
    "torque_position", "freezing_frequency", "preset", "freezing", "contact_model", "modes",
    "discretisation"};
static const unsigned VRS[] = {0, 1, 2, 3, 4, 5, 17, 18, 19, 20, 21, 22, 23, 24, 25, 27, 28, 37,
                               26, 38};

static double now(void)
{
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
#endif
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void *sym(void *lib, const char *name)
{
    void *p = SYMBOL(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

static void inputs(const char *scenario, double t, double T, double s0_start, double v_start,
                   double u[5])
{
    double v40 = 40.0 / 3.6, torque = 500.0 * sin(2 * M_PI * 15.0 * t);
    u[0] = s0_start;
    u[1] = v_start;
    u[2] = u[3] = u[4] = 0.0;
    if (!strcmp(scenario, "ramp")) {
        u[0] = 0.005 + 0.002 * t / T;
        u[1] = v40 + t;
        u[2] = torque;
        u[3] = 2000.0 * sin(2 * M_PI * 60.0 * t);
    } else if (!strcmp(scenario, "speed")) {
        u[1] = v40 + t;
        u[2] = torque;
    } else if (!strcmp(scenario, "sweep")) {
        u[0] = 0.010 + 0.003 * t / T;
        u[2] = 0.2 * torque;
    }
}

static int set_start(fmi2Component c, SetReal_t setReal, SetString_t setString, const char *arg,
                     double *s0, double *v)
{
    char name[64];
    const char *eq = strchr(arg, '=');
    if (!eq || eq - arg >= (long)sizeof name)
        return -1;
    memcpy(name, arg, (size_t)(eq - arg));
    name[eq - arg] = '\0';
    for (size_t i = 0; i < sizeof VRS / sizeof VRS[0]; i++)
        if (!strcmp(name, NAMES[i])) {
            char *end;
            double x = strtod(eq + 1, &end);
            fmi2ValueReference vr = VRS[i];
            if (*end == '\0' && end != eq + 1) {
                if (vr == S0)
                    *s0 = x;
                if (vr == V)
                    *v = x;
                return setReal(c, &vr, 1, &x) == fmi2OK ? 0 : -1;
            }
            const char *s = eq + 1;
            return setString(c, &vr, 1, &s) == fmi2OK ? 0 : -1;
        }
    fprintf(stderr, "unknown variable %s\n", name);
    return -1;
}

/* The importer's view of an FMU: the FMI 2.0 shapes (FMI 3.0 through the adapters above). */
typedef struct {
    Setup_t setup;
    Comp_t enter, exitInit, term;
    DoStep_t doStep;
    SetReal_t setReal;
    GetReal_t getReal;
    GetBool_t getBool;
    SetString_t setString;
    Free_t freeInst;
} Api;

/* The instantiation token (guid) and version of the unzipped FMU in dir; 0, or -1 printed. */
static int read_description(const char *dir, char *guid, size_t len, int *v3)
{
    char path[4096], line[8192];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *md = fopen(path, "r");
    if (!md) {
        fprintf(stderr, "cannot read %s\n", path);
        return -1;
    }
    *v3 = 0;
    while (fgets(line, sizeof line, md) && !guid[0]) {
        *v3 |= strstr(line, "fmiVersion=\"3.0\"") != NULL;
        char *g = strstr(line, *v3 ? "instantiationToken=\"" : "guid=\"");
        if (g) {
            g += *v3 ? 20 : 6;
            size_t k = strcspn(g, "\"");
            memcpy(guid, g, k < len ? k : len - 1);
        }
    }
    fclose(md);
    return 0;
}

/* Load the binary, find its functions and instantiate it (NULL printed on failure). */
static fmi2Component load(const char *dir, const char *model, Api *api)
{
    char path[4096], uri[4200], guid[128] = "", fn[64];
    int v3;
    if (read_description(dir, guid, sizeof guid, &v3) != 0)
        return NULL;
    snprintf(path, sizeof path, "%s/binaries/%s/%s" SUFFIX, dir, v3 ? PLATFORM3 : PLATFORM, model);
    void *lib = LOAD(path);
    if (!lib) {
        fprintf(stderr, "loading %s: %s\n", path, LOAD_ERROR());
        return NULL;
    }
    const char *pre = v3 ? "fmi3" : "fmi2";
#define FN(name) (snprintf(fn, sizeof fn, "%s%s", pre, name), sym(lib, fn))
    Api a = {setup3, enter3, (Comp_t)FN("ExitInitializationMode"), (Comp_t)FN("Terminate"),
             do_step3, set_real3, get_real3, get_bool3, set_string3, (Free_t)FN("FreeInstance")};
    static Callbacks cb = {logger, calloc, free, NULL, NULL};
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    *api = a;
    if (v3) {
        f3.enter = (Enter3_t)FN("EnterInitializationMode");
        f3.set = (SetF64_t)FN("SetFloat64");
        f3.get = (GetF64_t)FN("GetFloat64");
        f3.get_bool = (GetB3_t)FN("GetBoolean");
        f3.set_string = (SetS3_t)FN("SetString");
        f3.step = (DoStep3_t)FN("DoStep");
        return ((Instantiate3_t)FN("InstantiateCoSimulation"))("timed", guid, uri, false, false,
                                                               false, false, NULL, 0, NULL, logger3,
                                                               NULL);
    }
    api->setup = (Setup_t)FN("SetupExperiment");
    api->enter = (Comp_t)FN("EnterInitializationMode");
    api->doStep = (DoStep_t)FN("DoStep");
    api->setReal = (SetReal_t)FN("SetReal");
    api->getReal = (GetReal_t)FN("GetReal");
    api->getBool = (GetBool_t)FN("GetBoolean");
    api->setString = (SetString_t)FN("SetString");
    return ((Instantiate_t)FN("Instantiate"))("timed", 1, guid, uri, &cb, 0, 0);
#undef FN
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s <fmu-dir> <model-identifier> <ramp|speed|constant|sweep> "
                "<steps> <step-size> [--csv FILE] [name=value ...]\n", argv[0]);
        return 1;
    }
    const char *scenario = argv[3];
    int steps = atoi(argv[4]), first_arg = 6;
    double h = strtod(argv[5], NULL);
    FILE *csv = NULL;
    if (argc > 7 && !strcmp(argv[6], "--csv")) {
        csv = fopen(argv[7], "w");
        first_arg = 8;
    }
    Api api;
    fmi2Component c = load(argv[1], argv[2], &api);
    if (!c)
        return 3;
    double s0 = 0.009, v = 40.0 / 3.6;
    if (api.setup(c, 0, 0.0, 0.0, 0, 0.0) != fmi2OK)
        return 3;
    for (int k = first_arg; k < argc; k++)
        if (set_start(c, api.setReal, api.setString, argv[k], &s0, &v) != 0)
            return 3;
    double *dt = malloc(sizeof(double) * (size_t)steps), y[NOUT], T = steps * h, u[5];
    const fmi2ValueReference in_vr[5] = {S0, V, TORQUE, VL, VR};
    inputs(scenario, 0.0, T, s0, v, u); /* the run's first inputs are its start values */
    if (api.setReal(c, in_vr, 5, u) != fmi2OK || api.enter(c) != fmi2OK || api.exitInit(c) != fmi2OK)
        return 3;
    fmi2ValueReference out_vr[NOUT], st_vr = STABLE;
    for (int k = 0; k < NOUT; k++)
        out_vr[k] = OUT0 + (unsigned)k;
    int failed = -1;
    for (int i = 0; i < steps; i++) {
        double t = i * h;
        fmi2Boolean stable;
        inputs(scenario, t, T, s0, v, u);
        double t0 = now();
        fmi2Status st = api.setReal(c, in_vr, 5, u);
        if (st == fmi2OK)
            st = api.doStep(c, t, h, 1);
        if (st == fmi2OK)
            st = api.getReal(c, out_vr, NOUT, y);
        if (st == fmi2OK)
            st = api.getBool(c, &st_vr, 1, &stable);
        dt[i] = now() - t0;
        if (st != fmi2OK) {
            failed = i;
            steps = i;
            break;
        }
        if (csv) {
            fprintf(csv, "%.17g", t + h);
            for (int k = 0; k < NOUT; k++)
                fprintf(csv, ",%.17g", y[k]);
            fprintf(csv, ",%d\n", stable ? 1 : 0);
        }
    }
    double first = steps ? dt[0] : 0.0, mean = 0.0;
    for (int i = 0; i < steps; i++)
        mean += dt[i];
    mean /= steps > 0 ? steps : 1;
    qsort(dt, (size_t)steps, sizeof(double), cmp);
    printf("steps=%d mean=%.9g median=%.9g p99=%.9g max=%.9g first=%.9g failed_at=%d\n", steps,
           mean, steps ? dt[steps / 2] : 0.0, steps ? dt[(int)(0.99 * (steps - 1))] : 0.0,
           steps ? dt[steps - 1] : 0.0, first, failed);
    api.term(c);
    api.freeInst(c);
    if (csv)
        fclose(csv);
    free(dt);
    return failed >= 0 ? 3 : 0;
}
