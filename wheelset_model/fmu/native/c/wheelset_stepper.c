/* The native core as a library for the Python FMU (fmu.native.stepper): the model is filled in
 * memory by Python from the same table the native FMU's wheelset_data.c is generated from
 * (fmu.native.fields); a workspace per instance; the core's functions.  No FMI here. */
#include "wheelset_core.h"

#include <stddef.h>
#include <stdlib.h>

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


void wsn_stepper_outputs(const wsn_model *md, const wsn_work *w, const double *T, const double *x,
                         double *y, double *xn);

/* One step of the Python FMU: x (the library's coordinates, x_native = T x, T and Ti column-
 * major) advanced in place
 * over h with u held, and the outputs y at the new state; xn: 2m of scratch.  The core's codes
 * (0 done, -1 singular, -2 not finite: x is left unchanged then). */
int wsn_stepper_advance(const wsn_model *md, wsn_work *w, const double *T, const double *Ti,
                        double *x, const double *u, double h, double *y, double *xn)
{
    size_t n = 2 * (size_t)md->m;
    wsn_colsum(T, x, n, xn, n);
    int rc = wsn_step(md, w, xn, u, h);
    if (rc != 0)
        return rc;
    wsn_colsum(Ti, w->t3, n, x, n);
    wsn_stepper_outputs(md, w, T, x, y, xn);
    return 0;
}

/* The outputs y at the library-coordinate state x (xn: scratch): the one function of x both
 * after a step and at a point not stepped yet, so that an output whose rows do not depend on
 * the operating point keeps its bits when the point changes. */
void wsn_stepper_outputs(const wsn_model *md, const wsn_work *w, const double *T, const double *x,
                         double *y, double *xn)
{
    wsn_colsum(T, x, 2 * (size_t)md->m, xn, 2 * (size_t)md->m);
    wsn_outputs(md, w, xn, y);
}

/* max_pole_real into *max_real and stable (0 or 1) returned; -1 when the iteration fails. */
int wsn_stepper_poles(const wsn_model *md, wsn_work *w, double *max_real)
{
    if (wsn_poles(md, w) != 0)
        return -1;
    *max_real = w->max_real;
    return w->stable;
}

/* Forget the held-input step map (formed over the steps after the inputs stop changing): the
 * steps after a saved or a restored state then take the same path, so a restored state repeats
 * the run bit for bit (the step map's products round differently from the solves). */
void wsn_stepper_forget(wsn_work *w)
{
    w->cache_h = 0.0;
    w->cache_cols = 0;
}

/* For the tests: at the prepared point, each tracked pole's bound from its anchor
 * (wsn_candidate_estimate) against the bound formed exactly, on the candidates as they are
 * (both leave the vectors alone; the rest is put back): the largest ratio exact / estimate,
 * at most 1 where every estimate bounds (0: nothing tracked). */
double wsn_stepper_bound_ratio(const wsn_model *md, wsn_work *w)
{
    double worst = 0.0;
    for (int i = 0; i < w->ncand; i++) {
        wsn_pole keep = w->cand[i];
        wsn_candidate_estimate(md, w, &w->cand[i]);
        double estimate = w->cand[i].err;
        wsn_candidate_exact(md, w, &w->cand[i]);
        double exact = w->cand[i].err;
        w->cand[i] = keep;
        if (exact / estimate > worst)
            worst = exact / estimate;
    }
    return worst;
}
