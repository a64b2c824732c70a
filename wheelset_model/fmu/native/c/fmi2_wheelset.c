/* FMI 2.0 co-simulation API of the native wheelset-rail FMU: a thin layer over wheelset_core.
 * Variables and value references are those of the pythonfmu FMU (docs/fmu.md). */
#include "fmi2Functions.h"
#include "wheelset_core.h"
#include "wheelset_data.h"
#include "wheelset_fmi.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void wsn_log(Instance *c, fmi2Status st, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (c->cb.logger && (st >= fmi2Warning || c->logging))
        c->cb.logger(c->cb.componentEnvironment, c->name, st,
                     st >= fmi2Error ? "logStatusError" : "logAll", "%s", msg);
}

static void *alloc_(Instance *c, size_t n)
{
    return c->cb.allocateMemory ? c->cb.allocateMemory(n, 1) : calloc(n, 1);
}

static void free_(const fmi2CallbackFunctions *cb, void *p)
{
    if (!p)
        return;
    if (cb->freeMemory)
        cb->freeMemory(p);
    else
        free(p);
}

/* ---- start values and checks ---------------------------------------------------------------- */

void wsn_start_values(Instance *c)
{
    c->in.time = 0.0;
    c->in.s0 = WSN_START_S0;
    c->in.v = WSN_START_V;
    c->in.A = 0.0;
    memset(c->in.u, 0, sizeof c->in.u);
    c->in.rho = c->md->law.rho;
    c->in.nonlinear = 0;
    memset(c->x, 0, 2 * (size_t)c->md->m * sizeof(double));
    memset(c->refused, 0, sizeof c->refused);
    c->w.valid = 0;
    c->w.tracked = 0; /* the poles of the next start point from a full solution */
}

/* x as the shortest text that reads back as the same double (like Python's repr). */
static const char *shortest(double x, char *buf, size_t len)
{
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buf, len, "%.*g", digits, x);
        if (strtod(buf, NULL) == x || !isfinite(x))
            break;
    }
    return buf;
}

/* The problem with a Real value (NULL when fine), naming the variable, value and range. */
const char *wsn_real_problem(const wsn_model *md, fmi2ValueReference vr, double x, char *buf,
                             size_t len)
{
    const char *name = vr < WSN_VARIABLE_COUNT ? WSN_VARIABLE_NAMES[vr] : "?";
    char num[32];
    int bad = !isfinite(x) || (vr == VR_S0 && !(fabs(x) < 1.0)) ||
              (vr == VR_V && !(x >= md->min_speed)) ||
              (vr == VR_A && !(x >= 0.0 && 1.0 + x * md->visc_re > 0.0)) ||
              (vr == VR_RHO && !(x > 0.0));
    if (!bad) /* the path of every step: no formatting */
        return NULL;
    shortest(x, num, sizeof num);
    if (!isfinite(x)) {
        snprintf(buf, len, "%s = %s: must be a finite number", name, num);
        return buf;
    }
    if (vr == VR_S0 && !(fabs(x) < 1.0))
        snprintf(buf, len, "s0 = %s: must be |s0| < 1", num);
    else if (vr == VR_V && !(x >= md->min_speed))
        snprintf(buf, len, "v = %s m/s: must be >= %.6g m/s (1 km/h); creep damping f_ij/v "
                 "is unbounded at standstill", num, md->min_speed);
    else if (vr == VR_A && x < 0.0)
        snprintf(buf, len, "A = %s: must be >= 0 (0: elastic shaft)", num);
    else if (vr == VR_A && x > 0.0)
        snprintf(buf, len, "A = %s: Re(E* / E) = 1 - Gamma_c(w) = %.6g at the freezing frequency w "
                 "= %.6g rad/s: must be > 0; A must be below %.6g for this kernel", num,
                 1.0 + x * md->visc_re, md->freezing_frequency, -1.0 / md->visc_re);
    else if (vr == VR_RHO && !(x > 0.0))
        snprintf(buf, len, "rho_ad = %s: must be > 0", num);
    else
        return NULL;
    return buf;
}

int wsn_pending(const Instance *c)
{
    for (int i = 0; i < WSN_VARIABLE_COUNT; i++)
        if (c->refused[i][0])
            return i;
    return -1;
}

int wsn_ensure_model(Instance *c, const char *what)
{
    wsn_work *w = &c->w;
    if (w->valid && w->s0 == c->in.s0 && w->v == c->in.v && w->rho == c->in.rho
        && w->nonlinear == c->in.nonlinear && w->visc == c->in.A)
        return 0;
    if (wsn_prepare(c->md, w, c->in.s0, c->in.v, c->in.rho, c->in.A, c->in.nonlinear) == 0)
        return 0;
    wsn_log(c, fmi2Error, "%s: the realisation of the viscoelastic shaft failed at s0 = %g, v = %g "
            "m/s, A = %g (an eigenvalue iteration did not converge, or two modes reached one "
            "frozen root)", what, c->in.s0, c->in.v, c->in.A);
    return -1;
}

/* ---- life cycle ---------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resourceLocation;
    (void)visible;
    if (!functions)
        return NULL;
    Instance probe;
    memset(&probe, 0, sizeof probe);
    probe.cb = *functions;
    snprintf(probe.name, sizeof probe.name, "%s", instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        wsn_log(&probe, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, WSN_GUID) != 0) {
        wsn_log(&probe, fmi2Error, "fmi2Instantiate: GUID %s does not match this binary's %s",
              guid ? guid : "(null)", WSN_GUID);
        return NULL;
    }
    Instance *c = alloc_(&probe, sizeof *c);
    if (!c)
        return NULL;
    *c = probe;
    c->md = &WSN_MODEL;
    c->logging = loggingOn;
    size_t n = 2 * (size_t)c->md->m;
    c->memory = alloc_(c, n * sizeof(double) + wsn_work_bytes(c->md));
    if (!c->memory) {
        free_(functions, c);
        return NULL;
    }
    c->x = (double *)c->memory;
    wsn_work_init(c->md, &c->w, c->x + n);
    c->mode = MODE_INSTANTIATED;
    wsn_start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    Instance *c = comp;
    if (!c)
        return;
    fmi2CallbackFunctions cb = c->cb;
    free_(&cb, c->memory);
    free_(&cb, c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)n;
    (void)cat;
    ((Instance *)comp)->logging = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined;
    (void)tol;
    (void)stopDefined;
    (void)stop;
    Instance *c = comp;
    if (!isfinite(start)) {
        wsn_log(c, fmi2Error, "fmi2SetupExperiment: startTime = %g: must be finite", start);
        return fmi2Error;
    }
    c->in.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    ((Instance *)comp)->mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = comp;
    c->mode = MODE_STEP;
    int p = wsn_pending(c);
    if (p >= 0) {
        wsn_log(c, fmi2Error, "initialisation failed: %s", c->refused[p]);
        return fmi2Error;
    }
    if (wsn_ensure_model(c, "initialisation failed") != 0)
        return fmi2Error;
    /* the poles of the start point, and the tracking of those that can reach the axis: set-up,
     * so that no step pays for a full eigen-solution */
    if (wsn_poles(c->md, &c->w) != 0) {
        wsn_log(c, fmi2Error, "initialisation failed: the eigenvalue iteration did not converge");
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    ((Instance *)comp)->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = comp;
    wsn_start_values(c);
    c->mode = MODE_INSTANTIATED;
    return fmi2OK;
}
