/* Minimal FMI 2.0 co-simulation host: loads an unzipped FMU's linux64 binary and runs
 * instantiate -> setup -> enter/exit initialisation -> 1000 doStep -> terminate -> free.
 *
 * usage: host <unzipped-fmu-dir> <model-identifier> [libpython]
 *
 * The FMU must have inputs "s0", "v" and output "wheel_twist" (Real); their value references
 * are read from modelDescription.xml. Each step sets s0 = 0.009 and v = 11.111 m/s, advances
 * 1 ms and reads wheel_twist.
 *
 * pythonfmu's wrapper is not linked against libpython (its Py* symbols are undefined), so the
 * host first loads libpython with RTLD_GLOBAL: from argv[3], else the environment variable
 * WHEELSET_LIBPYTHON; neither means "already loaded" (e.g. LD_PRELOAD).
 *
 * With WHEELSET_HOST_FINALIZE=1 in the environment the host calls the wrapper's exported
 * finalizePythonInterpreter() after fmi2FreeInstance (the host-side remedy for unpatched
 * pythonfmu FMUs; a no-op for the patched ones).
 *
 * Exit status: 0 success, 1 usage, 2 loading, 3 an fmi2 call failed, 4 bad output.
 * Build: cc -O1 -o host host.c -ldl
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*Setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*Comp_t)(fmi2Component);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t,
                                const fmi2Real *);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef void (*Free_t)(fmi2Component);

static void logger(fmi2ComponentEnvironment env, fmi2String inst, fmi2Status st,
                   fmi2String cat, fmi2String msg, ...)
{
    char buf[4096];
    va_list ap;
    (void)env;
    va_start(ap, msg);
    vsnprintf(buf, sizeof buf, msg ? msg : "", ap);
    va_end(ap);
    fprintf(stderr, "[%s %d %s] %s\n", inst ? inst : "?", (int)st, cat ? cat : "", buf);
}

static void *sym(void *h, const char *name)
{
    void *p = dlsym(h, name);
    if (!p) {
        fprintf(stderr, "dlsym(%s): %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

#define CHECK(call)                                                          \
    do {                                                                     \
        fmi2Status s_ = (call);                                              \
        if (s_ > fmi2Warning) {                                              \
            fprintf(stderr, "%s returned status %d\n", #call, (int)s_);      \
            return 3;                                                        \
        }                                                                    \
    } while (0)

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    long n;
    char *buf;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    if (buf) buf[n] = 0;
    fclose(f);
    return buf;
}

/* Copy the value of attribute `attr` (e.g. `guid="`) found after `from`, before `end`. */
static int attribute(const char *from, const char *end, const char *attr, char *out, size_t n)
{
    const char *p = strstr(from, attr);
    size_t i = 0;
    if (!p || (end && p > end)) return -1;
    p += strlen(attr);
    while (p[i] && p[i] != '"' && i + 1 < n) {
        out[i] = p[i];
        i++;
    }
    out[i] = 0;
    return 0;
}

/* Crude: the valueReference of the ScalarVariable with name="<name>". */
static int value_reference(const char *xml, const char *name, fmi2ValueReference *vr)
{
    char key[256], val[32];
    const char *p, *end;
    snprintf(key, sizeof key, " name=\"%s\"", name);
    p = strstr(xml, key);
    if (!p) return -1;
    end = strchr(p, '>');
    if (attribute(p, end, "valueReference=\"", val, sizeof val) != 0) return -1;
    *vr = (fmi2ValueReference)strtoul(val, NULL, 10);
    return 0;
}

int main(int argc, char **argv)
{
    char path[4096], so[4096], res[4200], guid[256] = "";
    const char *dir, *model, *libpython;
    char *xml, *absdir;
    fmi2ValueReference vr_s0, vr_v, vr_twist;
    void *h;

    if (argc < 3) {
        fprintf(stderr, "usage: %s <unzipped-fmu-dir> <model-identifier> [libpython]\n", argv[0]);
        return 1;
    }
    absdir = realpath(argv[1], NULL);
    dir = absdir ? absdir : argv[1];
    model = argv[2];
    libpython = argc > 3 ? argv[3] : getenv("WHEELSET_LIBPYTHON");

    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    xml = read_file(path);
    if (!xml) {
        fprintf(stderr, "cannot read %s\n", path);
        return 2;
    }
    attribute(xml, NULL, "guid=\"", guid, sizeof guid);
    if (value_reference(xml, "s0", &vr_s0) || value_reference(xml, "v", &vr_v) ||
        value_reference(xml, "wheel_twist", &vr_twist)) {
        fprintf(stderr, "modelDescription.xml lacks s0, v or wheel_twist\n");
        return 2;
    }
    free(xml);

    if (libpython && *libpython && !dlopen(libpython, RTLD_NOW | RTLD_GLOBAL)) {
        fprintf(stderr, "dlopen(%s): %s\n", libpython, dlerror());
        return 2;
    }
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", dir, model);
    snprintf(res, sizeof res, "file://%s/resources", dir);
    h = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "dlopen(%s): %s\n", so, dlerror());
        return 2;
    }
    {
        Instantiate_t inst = (Instantiate_t)sym(h, "fmi2Instantiate");
        Setup_t setup = (Setup_t)sym(h, "fmi2SetupExperiment");
        Comp_t enter = (Comp_t)sym(h, "fmi2EnterInitializationMode");
        Comp_t exitinit = (Comp_t)sym(h, "fmi2ExitInitializationMode");
        DoStep_t dostep = (DoStep_t)sym(h, "fmi2DoStep");
        Comp_t term = (Comp_t)sym(h, "fmi2Terminate");
        Free_t freeinst = (Free_t)sym(h, "fmi2FreeInstance");
        SetReal_t setreal = (SetReal_t)sym(h, "fmi2SetReal");
        GetReal_t getreal = (GetReal_t)sym(h, "fmi2GetReal");
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
        const fmi2ValueReference in_vr[2] = {vr_s0, vr_v};
        const fmi2Real in[2] = {0.009, 11.111};
        const double step = 1e-3;
        double t = 0.0, twist = 0.0;
        int i;
        fmi2Component c = inst("host", fmi2CoSimulation, guid, res, &cb, 0, 0);

        if (!c) {
            fprintf(stderr, "fmi2Instantiate returned NULL\n");
            return 3;
        }
        CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
        CHECK(setreal(c, in_vr, 2, in));
        CHECK(enter(c));
        CHECK(exitinit(c));
        for (i = 0; i < 1000; i++) {
            CHECK(setreal(c, in_vr, 2, in));
            CHECK(dostep(c, t, step, 1));
            CHECK(getreal(c, &vr_twist, 1, &twist));
            t = (i + 1) * step;
        }
        CHECK(term(c));
        freeinst(c);
        if (getenv("WHEELSET_HOST_FINALIZE") && *getenv("WHEELSET_HOST_FINALIZE") == '1') {
            void (*fin)(void) = (void (*)(void))dlsym(h, "finalizePythonInterpreter");
            if (fin) fin();
        }
        printf("t=%.6g wheel_twist=%.17g\n", t, twist);
        fflush(stdout);
        if (!isfinite(twist)) return 4;
    }
    free(absdir);
    return 0;
}
