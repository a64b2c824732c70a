/* FMU state of the native FMU: get/set/free and a fixed little binary layout for
 * serialisation; every restored state passes the setters' checks or is refused. */
#include "fmi2Functions.h"
#include "wheelset_core.h"
#include "wheelset_data.h"
#include "wheelset_fmi.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static size_t state_bytes(const Instance *c)
{
    return sizeof(State) + 2 * (size_t)c->md->m * sizeof(double);
}

static void *alloc_bytes(Instance *c, size_t n)
{
    return c->cb.allocateMemory ? c->cb.allocateMemory(n, 1) : calloc(n, 1);
}

static void release(Instance *c, void *p)
{
    if (c->cb.freeMemory)
        c->cb.freeMemory(p);
    else
        free(p);
}

/* The problem with a state (NULL when it can be restored). */
static const char *state_problem(const Instance *c, const State *s, char *buf, size_t len)
{
    if (s->magic != STATE_MAGIC)
        return "not a state of this FMU";
    if (s->m != (unsigned)c->md->m)
        return "the state belongs to a model of another size";
    if (!isfinite(s->in.time))
        return "time is not a finite number";
    if (s->in.nonlinear != 0 && s->in.nonlinear != 1)
        return "contact_model is neither 'linear' nor 'nonlinear'";
    const fmi2ValueReference vrs[4] = {VR_S0, VR_V, VR_A, VR_RHO};
    const double vals[4] = {s->in.s0, s->in.v, s->in.A, s->in.rho};
    for (int i = 0; i < 4; i++) {
        const char *p = wsn_real_problem(c->md, vrs[i], vals[i], buf, len);
        if (p)
            return p;
    }
    for (int i = 0; i < WSN_INPUTS; i++)
        if (!isfinite(s->in.u[i]))
            return "an excitation is not a finite number";
    for (unsigned i = 0; i < 2 * s->m; i++)
        if (!isfinite(s->x[i]))
            return "the state vector is not finite";
    return NULL;
}

static State *capture(Instance *c)
{
    State *s = alloc_bytes(c, state_bytes(c));
    if (!s)
        return NULL;
    s->magic = STATE_MAGIC;
    s->m = (unsigned)c->md->m;
    s->in = c->in;
    memcpy(s->x, c->x, 2 * (size_t)c->md->m * sizeof(double));
    return s;
}

static fmi2Status restore(Instance *c, const State *s, const char *what)
{
    char buf[200];
    const char *p = state_problem(c, s, buf, sizeof buf);
    if (p) {
        wsn_log(c, fmi2Error, "%s refused: %s", what, p);
        return fmi2Error;
    }
    c->in = s->in;
    memcpy(c->x, s->x, 2 * (size_t)c->md->m * sizeof(double));
    memset(c->refused, 0, sizeof c->refused);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    Instance *c = comp;
    if (*state) { /* overwrite a state of ours */
        State *s = *state;
        if (s->magic == STATE_MAGIC && s->m == (unsigned)c->md->m) {
            s->in = c->in;
            memcpy(s->x, c->x, 2 * (size_t)c->md->m * sizeof(double));
            return fmi2OK;
        }
    }
    *state = capture(c);
    return *state ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    if (!state) {
        wsn_log(comp, fmi2Error, "setFMUstate refused: no state");
        return fmi2Error;
    }
    return restore(comp, state, "setFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    if (state && *state) {
        release(comp, *state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)state;
    *size = state_bytes(comp);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte data[],
                                 size_t size)
{
    Instance *c = comp;
    if (!state || size < state_bytes(c)) {
        wsn_log(c, fmi2Error, "serializeFMUstate: buffer of %zu bytes, %zu needed", size,
                state_bytes(c));
        return fmi2Error;
    }
    memcpy(data, state, state_bytes(c));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte data[], size_t size,
                                   fmi2FMUstate *state)
{
    Instance *c = comp;
    if (size != state_bytes(c)) {
        wsn_log(c, fmi2Error, "deSerializeFMUstate refused: %zu bytes, a state of this FMU has %zu",
                size, state_bytes(c));
        return fmi2Error;
    }
    State *s = alloc_bytes(c, size);
    if (!s)
        return fmi2Error;
    memcpy(s, data, size);
    char buf[200];
    const char *p = state_problem(c, s, buf, sizeof buf);
    if (p) {
        wsn_log(c, fmi2Error, "deSerializeFMUstate refused: %s", p);
        release(c, s);
        return fmi2Error;
    }
    *state = s;
    return fmi2OK;
}
