/* The native core as a library for the Python FMU (fmu.native.stepper): the model is filled in
 * memory by Python from the same table the native FMU's wheelset_data.c is generated from
 * (fmu.native.fields); a workspace per instance; the core's functions.  No FMI here. */
#include "wheelset_core.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* sizeof and a checksum of fields spread over the struct: Python checks its view of the
 * layout (parsed from wheelset_core.h) against the compiler's. */
size_t wsn_model_bytes(void) { return sizeof(wsn_model); }

double wsn_model_check(const wsn_model *md)
{
    return md->m + md->law.rho + md->order + md->track_radius + md->loads + md->nl_rate_step
           + md->visc_im + md->freezing_frequency + md->B0[0] + md->K_visc[0];
}

wsn_work *wsn_work_new(const wsn_model *md)
{
    wsn_work *w = calloc(1, sizeof *w);
    void *memory = calloc(1, wsn_work_bytes(md));
    if (!w || !memory) {
        free(w);
        free(memory);
        return NULL;
    }
    wsn_work_init(md, w, memory); /* the first array of the workspace starts the memory */
    return w;
}

void wsn_work_delete(wsn_work *w)
{
    if (w) {
        free(w->BK);
        free(w);
    }
}

const double *wsn_work_state(const wsn_work *w) { return w->t3; }
double wsn_work_max_real(const wsn_work *w) { return w->max_real; }
int wsn_work_stable(const wsn_work *w) { return w->stable; }

/* One step of the Python FMU: x (native coordinates) advanced in place over h with u held and
 * the outputs y at the new state; the core's codes (0 done, -1 singular, -2 not finite, with x
 * then unspecified: the caller reloads it). */
int wsn_stepper_advance(const wsn_model *md, wsn_work *w, double *x, const double *u, double h,
                        double *y)
{
    int rc = wsn_step(md, w, x, u, h);
    if (rc != 0)
        return rc;
    memcpy(x, w->t3, 2 * (size_t)md->m * sizeof(double));
    wsn_outputs(md, w, x, y);
    return 0;
}

/* max_pole_real into *max_real and stable (0 or 1) returned; -1 when the iteration fails. */
int wsn_stepper_poles(const wsn_model *md, wsn_work *w, double *max_real)
{
    if (wsn_poles(md, w) != 0)
        return -1;
    *max_real = w->max_real;
    return w->stable;
}
