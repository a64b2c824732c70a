/* The native runtime's core: adhesion law, the model at an operating point, the time step,
 * the outputs and the poles.  Method: docs/fmu.md, "The native FMU". */
#include "wheelset_core.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define WSN_PI 3.14159265358979323846


/* ---- adhesion law, eqs 20-21 and the slope of eq 26 (rail.adhesion) ---------------------- */

void wsn_adhesion(const wsn_law *law, double s, double v, double *mu, double *slope)
{
    double x = s / law->rho;
    double e = exp(-law->b * v * fabs(s));
    double f = law->a * e + law->c;
    double shape = atan(x) + x / (1.0 + x * x);
    double df = s > 0 ? -law->a * law->b * v * e : (s < 0 ? law->a * law->b * v * e : 0.0);
    double q = 1.0 + x * x;
    *mu = 2.0 / WSN_PI * f * shape;
    *slope = 2.0 / WSN_PI * (df * shape + f * (2.0 / (q * q) / law->rho));
}

/* ---- workspace ------------------------------------------------------------------------------ */

size_t wsn_work_bytes(const wsn_model *md)
{
    size_t m = (size_t)md->m, n = 2 * m;
    size_t doubles = 4 * m * m + WSN_OUTPUTS * n + 7 * (n + WSN_INPUTS) + n * n + 2 * n
                     + n * (n + WSN_INPUTS) + 2 * n;
    size_t complexes = m * m + (size_t)WSN_MAX_CANDIDATES * 10 * m
                       + WSN_VISC_SCRATCH * m;
    doubles += m + n * n;
    /* the inverted matrices with their columns padded to whole vectors, and their scratch
     * (each aligned to a vector: + WSN_VEC) */
    size_t ld = wsn_padded(m), ld2 = wsn_padded(n);
    doubles += 4 * ld * m + ld2 * n + 2 * ld + 7 * WSN_VEC;
    return doubles * sizeof(double) + complexes * sizeof(double _Complex) + 5 * m * sizeof(int);
}

/* p rounded up to a whole vector (the workspace reserves WSN_VEC doubles for it) */
static double *aligned(double *p)
{
    size_t r = (size_t)((uintptr_t)p % (WSN_VEC * sizeof(double))) / sizeof(double);
    return r ? p + (WSN_VEC - r) : p;
}

void wsn_work_init(const wsn_model *md, wsn_work *w, void *memory)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *p = (double *)memory;
    memset(w, 0, sizeof *w);
    w->BK = p; p += 2 * m * m;
    w->BK0 = p; p += 2 * m * m;
    w->P2c = p; p += 2 * n;
    w->C = p; p += WSN_OUTPUTS * n;
    w->t1 = p; p += n + WSN_INPUTS;
    w->t2 = p; p += n + WSN_INPUTS;
    w->t3 = p; p += n + WSN_INPUTS;
    w->t4 = p; p += n + WSN_INPUTS;
    w->t5 = p; p += n + WSN_INPUTS;
    w->acc = p; p += n + WSN_INPUTS;
    w->y = p; p += n + WSN_INPUTS;
    w->phi = p; p += n * (n + WSN_INPUTS);
    w->A = p; p += n * n;
    w->wr = p; p += n;
    w->wi = p; p += n;
    w->pq = p;
    p += 2 * m * m;
    w->Bz = p;
    p += m;
    w->Ag = p;
    p += n * n;
    w->ld = wsn_padded(m);
    w->ld2 = wsn_padded(n);
    w->S = aligned(p); p = w->S + w->ld * m;
    w->Kp = aligned(p); p = w->Kp + w->ld * m;
    w->Li = aligned(p); p = w->Li + w->ld * m;
    w->lu_x = aligned(p); p = w->lu_x + w->ld;
    w->lu_y = aligned(p); p = w->lu_y + w->ld;
    w->Gi = aligned(p); p = w->Gi + w->ld2 * n;
    w->S0 = aligned(p); p = w->S0 + w->ld * m;

    const double *pieces[8] = {md->B0, md->B_b11, md->B_lat, md->B_N, md->B_G,
                               md->K0, md->K_N, md->K_spin};
    for (int j = 0; j < 8; j++) {
        size_t i = 0;
        while (i < m * m && pieces[j][i] == 0.0)
            i++;
        w->zero_piece[j] = i == m * m;
    }
    for (int k = 0; k < 5; k++) {
        double s = 0.0;
        for (size_t i = 0; i < m; i++)
            s += md->Bz0[(size_t)k * m + i] * md->Bz0[(size_t)k * m + i];
        w->bz0norm[k] = sqrt(s);
    }
    double _Complex *z = (double _Complex *)p;
    for (int k = 0; k < WSN_MAX_CANDIDATES; k++) {
        w->cand[k].v = z;
        w->cand[k].w = z + m;
        w->cand[k].Pv = z + 2 * m;
        z += 10 * m;
    }
    w->cv = z;
    z += WSN_VISC_SCRATCH * m;
    w->piv = (int *)z;
    w->pq_piv = w->piv + m;
    w->gpiv = w->pq_piv + m;
    w->perm = w->gpiv + 2 * m;
}

/* ---- the model at an operating point ----------------------------------------------------------
 * Coordinates with M = I.  B and K are kept column by column (w->BK: the 2m columns of
 * [B K], each m long), so every product below is a sum of contiguous columns. */

wsn_law wsn_law_at(const wsn_model *md, double rho, double scale)
{
    wsn_law law = md->law;
    law.rho = rho;
    law.a *= scale;
    law.c *= scale;
    return law;
}

int wsn_prepare(const wsn_model *md, wsn_work *w, double s0, double v, double rho, double scale,
                double A, int nonlinear)
{
    size_t m = (size_t)md->m, n = 2 * m;
    wsn_law law = wsn_law_at(md, rho, scale);
    wsn_adhesion(&law, s0, v, &w->mu0, &w->slope);
    w->b11 = md->normal_load * w->slope / v;
    double omega0 = md->spin_per_speed * v;
    const double *bp[4] = {md->B_b11, md->B_lat, md->B_N, md->B_G};
    const double *kp[2] = {md->K_N, md->K_spin};
    w->v = v; /* (wsn_coefficients: the pieces' coefficients from b11, mu0 and v) */
    double tb[5], tk[3]; /* 1 and the pieces' coefficients */
    wsn_coefficients(md, w, tb, tk);
    w->bk_ready = 0; /* B(p), K(p) when they are read (wsn_ensure_bk) */
    if (A > 0.0)     /* the realisation below starts from them */
        wsn_ensure_bk(md, w);
    w->nonlinear = nonlinear;
    w->BKs = w->BK;
    if (nonlinear) { /* A0: without b11 and the mu0 normal-load terms, both in f_c (checked) */
        double bc0[4] = {0.0, 1.0 / v, 0.0, omega0}, kc0[2] = {0.0, omega0 * omega0};
        wsn_affine(w->BK0, m * m, md->B0, 4, bp, bc0, w->zero_piece + 1);
        wsn_affine(w->BK0 + m * m, m * m, md->K0, 2, kp, kc0, w->zero_piece + 6);
        w->BKs = w->BK0;
    }
    w->p2_h = 0.0;
    /* the output rows, kept column by column (C(k, j) = w->C[j WSN_OUTPUTS + k]) */
    double *C = w->C;
    const size_t no = WSN_OUTPUTS;
    for (size_t j = 0; j < n; j++) {
        double *cj = C + j * no;
        cj[0] = md->C_fixed[j];
        for (size_t k = 0; k < 2; k++) {
            cj[1 + k] = md->C_kin[k * n + j] / v;
            cj[3 + k] = w->b11 * md->C_creep[k * n + j] + w->mu0 * md->C_normal[k * n + j];
        }
        for (size_t k = 0; k < 4; k++)
            cj[5 + k] = md->C_fixed[(1 + k) * n + j];
    }
    for (size_t i = 0; i < m; i++) { /* B(p) z0 for the deflated zero pole */
        double s = 0.0;
        for (int k = 0; k < 5; k++)
            s += tb[k] * md->Bz0[(size_t)k * m + i];
        w->Bz[i] = s;
    }
    double F0 = w->mu0 * md->normal_load;
    double y0[WSN_OUTPUTS] = {0.0, s0, s0, F0, F0, 0.0, 0.0, 0.0, 0.0};
    memcpy(w->y0, y0, sizeof y0);
    w->s0 = s0;
    w->rho = rho;
    w->scale = scale;
    w->valid = 1;
    w->h_lu = 0.0;
    w->cache_cols = 0;
    w->poles_valid = 0;
    w->serial++;
    w->visc = A;
    if (A > 0.0) { /* the realised system; its poles are known exactly then */
        w->valid = 0;
        if (wsn_realise(md, w) != 0)
            return -1;
        w->valid = 1;
        w->tracked = 0; /* an elastic point after this one starts the tracking afresh */
        w->poles_valid = 1;
        if (nonlinear && md->contact_active) /* A0 = A - B_c (b11 C_c + mu0 C_n): in f_c */
            for (size_t j = 0; j < n; j++)
                for (size_t i = 0; i < m; i++)
                    for (int k = 0; k < 2; k++)
                        w->Ag[j * n + i] -= md->Fc[i * 2 + k] * (w->b11 * md->C_creep[k * n + j]
                                            + (md->loads ? w->mu0 * md->C_normal[k * n + j] : 0.0));
    }
    return 0;
}

/* ---- the time step -------------------------------------------------------------------------------
 * x = [q'; q] advances over h with u held by N equal substeps of the L-stable rational
 * approximation R(z) = P(z) / (1 - gamma z)^k of exp(z) (order k), applied in partial fractions
 * to the system augmented by the constant input (fmu.native.method).  Every solve with (I - c A),
 * c = gamma hs, reduces to one with S = I + c B + c^2 K (m x m), factorised once per step. */

/* r <- (I - c A)^{-1} (r + c Bin u tau):  a = S^-1 (r1 + c (F u tau - K r2)),  b = r2 + c a
 * (tmp: 2m of scratch) */
static void solve_stage(const wsn_model *md, wsn_work *w, double *r, const double *fu, double tau,
                        double c, double *tmp)
{
    size_t m = (size_t)md->m;
    double *r1 = r, *r2 = r + m, *rhs = w->t5;
    if (w->visc > 0.0) { /* the general system: r <- Gi (r + c tau [F u; 0]) */
        size_t n = 2 * m;
        memcpy(rhs, r, n * sizeof(double));
        for (size_t i = 0; i < m; i++)
            rhs[i] += c * tau * fu[i];
        wsn_dense_colsum(w->Gi, w->ld2, rhs, n, r, n);
        return;
    }
    wsn_dense_colsum_padded(w->Kp, w->ld, r2, m, tmp);
    if (w->lu) { /* the right-hand side in the factorisation's row order */
        const int *perm = w->perm;
        for (size_t i = 0; i < m; i++) {
            size_t p = (size_t)perm[i];
            rhs[i] = r1[p] + c * (fu[p] * tau - tmp[p]);
        }
        wsn_lu_apply(w->S, w->Li, m, w->ld, rhs, w->lu_y, tmp);
    } else {
        for (size_t i = 0; i < m; i++)
            rhs[i] = r1[i] + c * (fu[i] * tau - tmp[i]);
        wsn_dense_colsum_padded(w->S, w->ld, rhs, m, tmp);
    }
    for (size_t i = 0; i < m; i++) {
        r1[i] = tmp[i];
        r2[i] += c * tmp[i];
    }
}

/* One substep hs of the rational approximation, in place:
 * R(hs A_aug) [y; tau; 1] = sum_j c_j (I - gamma hs A_aug)^-j [y; tau; 1] for the forcing
 * Bin fu held (ramp = 0: tau = 1 throughout) or rising as t/hs from 0 (ramp = 1: the j-th
 * solve sees tau_j = j gamma, the exact action of the nilpotent part).  nl: the nonlinear
 * contact's approximation (md->nl_order ...) instead of the linear step's; the factorisation
 * must be that of c = gamma hs of the one chosen (wsn_gamma). */
void wsn_substep(const wsn_model *md, wsn_work *w, double *y, const double *fu, double hs,
                 int ramp, int nl)
{
    size_t n = 2 * (size_t)md->m;
    double gamma = wsn_gamma(md, nl), c = gamma * hs, *acc = w->acc, *tmp = w->t2;
    const double *cf = nl ? md->nl_fractions : md->fractions;
    int order = nl ? md->nl_order : md->order;
    for (int j = 0; j < order; j++) {
        solve_stage(md, w, y, fu, ramp ? (j + 1) * gamma : 1.0, c, tmp);
        if (j == 0) /* (0 + the first term: the same bits as a sum from zero) */
            for (size_t i = 0; i < n; i++)
                acc[i] = cf[0] * y[i];
        else
            for (size_t i = 0; i < n; i++)
                acc[i] += cf[j] * y[i];
    }
    memcpy(y, acc, n * sizeof(double));
}

/* One application of the step map to y (u held), in place: N substeps. */
static void step_map(const wsn_model *md, wsn_work *w, double *y, const double *fu, int N, double hs)
{
    for (int sub = 0; sub < N; sub++)
        wsn_substep(md, w, y, fu, hs, 0, 0);
}

/* Column j of the step map [Phi Gamma] for the current model and step into col (n entries). */
static void map_column(const wsn_model *md, wsn_work *w, size_t j, int N, double hs, double *col)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *fu = w->t4;
    memset(col, 0, n * sizeof(double));
    memset(fu, 0, m * sizeof(double));
    if (j < n)
        col[j] = 1.0;
    else
        for (size_t i = 0; i < m; i++)
            fu[i] = md->F[i * WSN_INPUTS + (j - n)];
    step_map(md, w, col, fu, N, hs);
}

/* Substeps of a step h [s] (at most md->max_substep each). */
static int substeps(const wsn_model *md, double h)
{
    double Nf = ceil(h / md->max_substep * (1.0 - 1e-12));
    return Nf < 1.0 ? 1 : (int)Nf;
}

size_t wsn_cache_progress(const wsn_work *w, double *h)
{
    int have = w->cache_serial == w->serial && w->cache_h > 0.0;
    *h = have ? w->cache_h : 0.0;
    return have ? w->cache_cols : 0;
}

int wsn_cache_restore(const wsn_model *md, wsn_work *w, double h, size_t cols)
{
    size_t n = 2 * (size_t)md->m, total = n + WSN_INPUTS;
    if (!(h > 0.0)) { /* the run had no map of this model: the next steps start one */
        w->cache_h = 0.0;
        w->cache_cols = 0;
        return 0;
    }
    int N = substeps(md, h);
    double hs = h / N;
    if (!(w->cache_serial == w->serial && w->cache_h == h)) {
        w->cache_serial = w->serial;
        w->cache_h = h;
        w->cache_cols = 0;
    }
    cols = cols < total ? cols : total;
    if (w->cache_cols >= cols) { /* the columns beyond are the same numbers, formed later */
        w->cache_cols = cols;
        return 0;
    }
    if (wsn_factorise(md, w, md->gamma * hs, md->order * N) != 0)
        return -1;
    for (; w->cache_cols < cols; w->cache_cols++)
        map_column(md, w, w->cache_cols, N, hs, w->phi + w->cache_cols * n);
    return 0;
}

int wsn_step(const wsn_model *md, wsn_work *w, double *x, const double *u, double h)
{
    size_t m = (size_t)md->m, n = 2 * m, cols = n + WSN_INPUTS;
    int N = substeps(md, h);
    double hs = h / N, *y = w->t3;
    int same = w->cache_serial == w->serial && w->cache_h == h;
    if (same && w->cache_cols == cols) { /* inputs held: x <- Phi x + Gamma u */
        memcpy(w->y, x, n * sizeof(double));
        memcpy(w->y + n, u, WSN_INPUTS * sizeof(double));
        wsn_dense_colsum(w->phi, n, w->y, cols, y, n);
    } else {
        if (wsn_factorise(md, w, md->gamma * hs, md->order * N) != 0)
            return -1;
        double *fu = w->t4; /* generalised input force F u (m entries) */
        for (size_t i = 0; i < m; i++) {
            double s = 0.0;
            for (int j = 0; j < WSN_INPUTS; j++)
                s += md->F[i * WSN_INPUTS + j] * u[j];
            fu[i] = s;
        }
        memcpy(y, x, n * sizeof(double));
        step_map(md, w, y, fu, N, hs);
        if (!same) { /* a new model or step: a cache starts when the next step is the same */
            w->cache_serial = w->serial;
            w->cache_h = h;
            w->cache_cols = 0;
        } else /* the same again: spread forming the step map over the following steps */
            for (int k = 0; k < WSN_CACHE_COLUMNS && w->cache_cols < cols; k++, w->cache_cols++)
                map_column(md, w, w->cache_cols, N, hs, w->phi + w->cache_cols * n);
    }
    double norm = 0.0;
    for (size_t i = 0; i < n; i++)
        norm += y[i] * y[i];
    return isfinite(norm) ? 0 : -2; /* the new state is w->t3, taken by the caller */
}

void wsn_outputs(const wsn_model *md, const wsn_work *w, const double *x, double *y)
{
    wsn_dense_colsum(w->C, WSN_OUTPUTS, x, 2 * (size_t)md->m, y, WSN_OUTPUTS);
    for (int k = 0; k < WSN_OUTPUTS; k++)
        y[k] += w->y0[k];
    double f[2], s[2];
    if (w->nonlinear) { /* the full law at the actual slips (eq 23), wherever the slips are */
        wsn_wheel_forces(md, w, x, f, s);
        y[3] = w->y0[3] + f[0];
        y[4] = w->y0[4] + f[1];
    }
}

