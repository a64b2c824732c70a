/* FMU state of the native FMU, independent of the FMI version: get/set/free and a fixed little
 * binary layout for serialisation; every restored state passes the setters' checks or is
 * refused. */
#include "wheelset_instance.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

size_t wsn_state_size(const Instance *c)
{
    return sizeof(State) + 2 * (size_t)c->md->m * sizeof(double);
}

static void *alloc_bytes(Instance *c, size_t n)
{
    return c->alloc(n, 1);
}

static void release(Instance *c, void *p)
{
    c->release(p);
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
    const unsigned vrs[5] = {VR_S0, VR_V, VR_A, VR_RHO, VR_SCALE};
    const double vals[5] = {s->in.s0, s->in.v, s->in.A, s->in.rho, s->in.scale};
    for (int i = 0; i < 5; i++) {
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
    if (!(isfinite(s->cache_h) && s->cache_h >= 0.0) || s->cache_cols > 2 * s->m + WSN_INPUTS
        || (s->cache_h == 0.0 && s->cache_cols != 0) || s->reserved != 0)
        return "the step map's progress is not one this FMU writes";
    return NULL;
}

/* The instance's inputs, state vector and step-map progress into s. */
static void fill(Instance *c, State *s)
{
    s->in = c->in;
    s->cache_cols = (unsigned)wsn_cache_progress(&c->w, &s->cache_h);
    s->reserved = 0;
    memcpy(s->x, c->x, 2 * (size_t)c->md->m * sizeof(double));
}

static State *capture(Instance *c)
{
    State *s = alloc_bytes(c, wsn_state_size(c));
    if (!s)
        return NULL;
    s->magic = STATE_MAGIC;
    s->m = (unsigned)c->md->m;
    fill(c, s);
    return s;
}

static wsn_status restore(Instance *c, const State *s, const char *what)
{
    char buf[200];
    const char *p = state_problem(c, s, buf, sizeof buf);
    if (p) {
        wsn_log(c, WSN_ERROR, "%s refused: %s", what, p);
        return WSN_ERROR;
    }
    c->in = s->in;
    memcpy(c->x, s->x, 2 * (size_t)c->md->m * sizeof(double));
    memset(c->refused, 0, sizeof c->refused);
    if (s->cache_h > 0.0) { /* the run's model and step map, so the next steps equal its own */
        if (wsn_ensure_model(c, what) != 0)
            return WSN_ERROR;
        if (wsn_cache_restore(c->md, &c->w, s->cache_h, s->cache_cols) != 0) {
            wsn_log(c, WSN_ERROR, "%s: the step map could not be formed again", what);
            return WSN_ERROR;
        }
    } else
        wsn_cache_restore(c->md, &c->w, 0.0, 0);
    return WSN_OK;
}

wsn_status wsn_get_state(Instance *c, void **state)
{
    if (*state) { /* overwrite a state of ours */
        State *s = *state;
        if (s->magic == STATE_MAGIC && s->m == (unsigned)c->md->m) {
            fill(c, s);
            return WSN_OK;
        }
    }
    *state = capture(c);
    return *state ? WSN_OK : WSN_ERROR;
}

wsn_status wsn_set_state(Instance *c, const void *state)
{
    if (!state) {
        wsn_log(c, WSN_ERROR, "setFMUstate refused: no state");
        return WSN_ERROR;
    }
    return restore(c, state, "setFMUstate");
}

wsn_status wsn_free_state(Instance *c, void **state)
{
    if (state && *state) {
        release(c, *state);
        *state = NULL;
    }
    return WSN_OK;
}

wsn_status wsn_serialize(Instance *c, const void *state, unsigned char data[], size_t size)
{
    if (!state || size < wsn_state_size(c)) {
        wsn_log(c, WSN_ERROR, "serializeFMUstate: buffer of %zu bytes, %zu needed", size,
                wsn_state_size(c));
        return WSN_ERROR;
    }
    memcpy(data, state, wsn_state_size(c));
    return WSN_OK;
}

wsn_status wsn_deserialize(Instance *c, const unsigned char data[], size_t size, void **state)
{
    if (size != wsn_state_size(c)) {
        wsn_log(c, WSN_ERROR, "deSerializeFMUstate refused: %zu bytes, a state of this FMU has %zu",
                size, wsn_state_size(c));
        return WSN_ERROR;
    }
    State *s = alloc_bytes(c, size);
    if (!s)
        return WSN_ERROR;
    memcpy(s, data, size);
    char buf[200];
    const char *p = state_problem(c, s, buf, sizeof buf);
    if (p) {
        wsn_log(c, WSN_ERROR, "deSerializeFMUstate refused: %s", p);
        release(c, s);
        return WSN_ERROR;
    }
    *state = s;
    return WSN_OK;
}
