/* The native FMU's instance, independent of the FMI version: the logger, start values, the
 * checks of every value, the model at the current operating point and the life cycle
 * (wheelset_instance.h).  Variables and value references are those of the pythonfmu FMU. */
#include "wheelset_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void wsn_log(const Instance *c, wsn_status st, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (c->logger && (st >= WSN_WARNING || c->logging))
        c->logger(c, st, st >= WSN_ERROR ? "logStatusError" : "logAll", msg);
}

/* ---- start values and checks ---------------------------------------------------------------- */

static void start_values(Instance *c)
{
    c->in.time = 0.0;
    c->in.s0 = WSN_START_S0;
    c->in.v = WSN_START_V;
    c->in.A = 0.0;
    memset(c->in.u, 0, sizeof c->in.u);
    c->in.rho = c->md->law.rho;
    c->in.scale = 1.0;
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
const char *wsn_real_problem(const wsn_model *md, unsigned vr, double x, char *buf,
                             size_t len)
{
    const char *name = vr < WSN_VARIABLE_COUNT ? WSN_VARIABLE_NAMES[vr] : "?";
    char num[32];
    int bad = !isfinite(x) || (vr == VR_S0 && !(fabs(x) < 1.0)) ||
              (vr == VR_V && !(x >= md->min_speed)) ||
              (vr == VR_A && !(x >= 0.0 && 1.0 + x * md->visc_re > 0.0)) ||
              (vr == VR_RHO && !(x > 0.0)) ||
              (vr == VR_SCALE && !(x > 0.0 && x <= WSN_MAX_ADHESION_SCALE));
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
    else if (vr == VR_SCALE)
        snprintf(buf, len, "adhesion_scale = %s: must be in (0, %g] (1: the law as given; "
                 "mu(s, v) times this factor)", num, WSN_MAX_ADHESION_SCALE);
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
        && w->scale == c->in.scale && w->nonlinear == c->in.nonlinear && w->visc == c->in.A)
        return 0;
    if (wsn_prepare(c->md, w, c->in.s0, c->in.v, c->in.rho, c->in.scale, c->in.A,
                    c->in.nonlinear) == 0)
        return 0;
    wsn_log(c, WSN_ERROR, "%s: the realisation of the viscoelastic shaft failed at s0 = %g, v = %g "
            "m/s, A = %g (an eigenvalue iteration did not converge, or two modes reached one "
            "frozen root)", what, c->in.s0, c->in.v, c->in.A);
    return -1;
}

/* ---- life cycle ---------------------------------------------------------------------------- */

Instance *wsn_instantiate(const wsn_host *host, const char *name, const char *token,
                          const char *refusal, int logging)
{
    Instance probe;
    memset(&probe, 0, sizeof probe);
    probe.logger = host->logger;
    probe.env = host->env;
    probe.api_logger = host->api_logger;
    probe.alloc = host->alloc ? host->alloc : calloc;
    probe.release = host->release ? host->release : free;
    snprintf(probe.name, sizeof probe.name, "%s", name ? name : "");
    if (refusal) { /* the API layer's (another interface type) */
        wsn_log(&probe, WSN_ERROR, "%s: %s", host->api, refusal);
        return NULL;
    }
    if (!token || strcmp(token, WSN_GUID) != 0) {
        wsn_log(&probe, WSN_ERROR, "%s: %s %s does not match this binary's %s", host->api,
                host->token_name, token ? token : "(null)", WSN_GUID);
        return NULL;
    }
    Instance *c = probe.alloc(1, sizeof *c);
    if (!c)
        return NULL;
    *c = probe;
    c->md = &WSN_MODEL;
    c->logging = logging;
    size_t n = 2 * (size_t)c->md->m;
    c->memory = c->alloc(1, n * sizeof(double) + wsn_work_bytes(c->md));
    if (!c->memory) {
        c->release(c);
        return NULL;
    }
    c->x = (double *)c->memory;
    wsn_work_init(c->md, &c->w, c->x + n);
    c->mode = MODE_INSTANTIATED;
    start_values(c);
    return c;
}

void wsn_free_instance(Instance *c)
{
    if (!c)
        return;
    void (*release)(void *) = c->release;
    release(c->memory);
    release(c);
}

wsn_status wsn_setup(Instance *c, double start)
{
    if (!isfinite(start)) {
        wsn_log(c, WSN_ERROR, "startTime = %g: must be finite", start);
        return WSN_ERROR;
    }
    c->in.time = start;
    return WSN_OK;
}

wsn_status wsn_enter_initialisation(Instance *c)
{
    c->mode = MODE_INIT;
    return WSN_OK;
}

wsn_status wsn_exit_initialisation(Instance *c)
{
    c->mode = MODE_STEP;
    int p = wsn_pending(c);
    if (p >= 0) {
        wsn_log(c, WSN_ERROR, "initialisation failed: %s", c->refused[p]);
        return WSN_ERROR;
    }
    if (wsn_ensure_model(c, "initialisation failed") != 0)
        return WSN_ERROR;
    /* the poles of the start point, and the tracking of those that can reach the axis: set-up,
     * so that no step pays for a full eigen-solution */
    if (wsn_poles(c->md, &c->w) != 0) {
        wsn_log(c, WSN_ERROR, "initialisation failed: the eigenvalue iteration did not converge");
        return WSN_ERROR;
    }
    return WSN_OK;
}

wsn_status wsn_terminate(Instance *c)
{
    c->mode = MODE_TERMINATED;
    return WSN_OK;
}

wsn_status wsn_reset(Instance *c)
{
    start_values(c);
    c->mode = MODE_INSTANTIATED;
    return WSN_OK;
}
