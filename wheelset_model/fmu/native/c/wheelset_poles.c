/* max_pole_real and stable at every new operating point, without an eigen-solution per step.
 *
 * The poles that can reach the imaginary axis are few and low (|lambda| <= R_track, checked on
 * a grid of operating points when the FMU is built).  Once, all eigenvalues are computed
 * (wheelset_eigen.c); each candidate pole with |lambda| <= R_track gets its right and left
 * vectors of the quadratic eigenproblem Q(l) = l^2 I + l B + K by inverse iteration, and the
 * products of the model's pieces with them (both poles of a complex pair: where a pair meets
 * the real axis it becomes two real poles, and two real poles that meet become a pair; a
 * pole whose vector is lost so shows as two candidates on one value, and the tracking starts
 * again from a full eigen-solution, which also gives that step's answer).  At a new operating point each candidate's
 * two-sided Rayleigh functional (a root of w^H Q(l) v = 0, O(pieces) work) and a residual bound
 * kappa |Q(rho) v| / |v| follow from those products; a candidate whose bound matters for the
 * outputs (it could be the largest real part) and exceeds the tolerance is refined by inverse
 * iteration at the current point.  docs/fmu.md, "The native FMU".
 *
 * The free rotation's zero pole (K z0 = 0 at every operating point, z0 = md->z0) is deflated:
 * the candidates are eigenpairs of Q~(l) = Q(l) (P + z0 z0^T / l), P = I - z0 z0^T,
 *   Q~(l) = Q(l) + (1 - l) (B z0) z0^T + l (1 - l) z0 z0^T,   det Q~ = det Q / l,
 * whose eigenvalues are the poles without that zero, so a pole crossing the axis cannot be
 * captured by it.  Q~'s vector u and Q's vector v: u = (P + l z0 z0^T) v. */
#include "wheelset_core.h"

#include <complex.h>
#include <math.h>
#include <string.h>

typedef double complex cplx;

#define NB 5 /* B pieces: B0, b11, 1/v, mu0, omega0 */
#define NK 3 /* K pieces: K0, mu0, omega0^2 */

void wsn_coefficients(const wsn_model *md, const wsn_work *w, double tb[5], double tk[3])
{
    double omega0 = md->spin_per_speed * w->v;
    tb[0] = 1.0;
    tb[1] = w->b11;
    tb[2] = 1.0 / w->v;
    tb[3] = w->mu0;
    tb[4] = omega0;
    tk[0] = 1.0;
    tk[1] = w->mu0;
    tk[2] = omega0 * omega0;
}

static const double *piece(const wsn_model *md, int j)
{
    const double *p[NB + NK] = {md->B0, md->B_b11, md->B_lat, md->B_N, md->B_G,
                                md->K0, md->K_N, md->K_spin};
    return p[j];
}

/* y = X v for a real column-major m x m X and complex v; yh = w^H X (as a column) */
static void cmatvec(const double *X, const cplx *v, cplx *y, size_t m)
{
    for (size_t i = 0; i < m; i++)
        y[i] = 0.0;
    for (size_t j = 0; j < m; j++) {
        const double *c = X + j * m;
        cplx vj = v[j];
        for (size_t i = 0; i < m; i++)
            y[i] += c[i] * vj;
    }
}

static cplx cdot(const cplx *a, const cplx *b, size_t m) /* a^H b */
{
    cplx s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += conj(a[i]) * b[i];
    return s;
}

static double cnorm(const cplx *a, size_t m)
{
    double s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += creal(a[i]) * creal(a[i]) + cimag(a[i]) * cimag(a[i]);
    return sqrt(s);
}

/* ---- one candidate ----------------------------------------------------------------------------- */

/* Products of every piece with the candidate's vectors: Pv[j] = X_j v, s[j] = w^H X_j v. */
static void candidate_products(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    for (int j = 0; j < NB + NK; j++) {
        cplx *Pv = c->Pv + (size_t)j * m;
        cmatvec(piece(md, j), c->v, Pv, m);
        c->s[j] = cdot(c->w, Pv, m);
    }
    c->sI = cdot(c->w, c->v, m);
    c->zv = 0.0;
    c->wz = 0.0;
    for (size_t i = 0; i < m; i++) {
        c->zv += md->z0[i] * c->v[i];
        c->wz += conj(c->w[i]) * md->z0[i];
    }
    for (int j = 0; j < NB; j++) {
        const double *bz = md->Bz0 + (size_t)j * m;
        c->wBz[j] = 0.0;
        for (size_t i = 0; i < m; i++)
            c->wBz[j] += conj(c->w[i]) * bz[i];
    }
    c->vnorm = cnorm(c->v, m);
    c->wnorm = cnorm(c->w, m);
    (void)w;
}

/* Rayleigh functional of Q~ at the current point (root of a l^2 + b l + c nearest the last
 * value) and the residual bound kappa |Q~(rho) v| / |v|. */
static void candidate_update(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    double tb[NB], tk[NK];
    wsn_coefficients(md, w, tb, tk);
    cplx wBv = 0.0, wKv = 0.0, wBz = 0.0, zz = c->wz * c->zv;
    for (int j = 0; j < NB; j++) {
        wBv += tb[j] * c->s[j];
        wBz += tb[j] * c->wBz[j];
    }
    for (int j = 0; j < NK; j++)
        wKv += tk[j] * c->s[NB + j];
    cplx a = c->sI - zz, b = wBv - wBz * c->zv + zz, q = wKv + wBz * c->zv;
    cplx disc = csqrt(b * b - 4.0 * a * q);
    cplx r1 = (-b + disc) / (2.0 * a), r2 = (-b - disc) / (2.0 * a);
    cplx rho = cabs(r1 - c->lam) <= cabs(r2 - c->lam) ? r1 : r2;
    double res = 0.0;
    cplx f1 = (1.0 - rho) * c->zv, f2 = rho * (1.0 - rho) * c->zv, rt[NB];
    for (int j = 0; j < NB; j++)
        rt[j] = rho * tb[j];
    for (size_t i = 0; i < m; i++) {
        cplx r = rho * rho * c->v[i] + f1 * w->Bz[i] + f2 * md->z0[i];
        for (int j = 0; j < NB; j++)
            r += rt[j] * c->Pv[(size_t)j * m + i];
        for (int j = 0; j < NK; j++)
            r += tk[j] * c->Pv[(size_t)(NB + j) * m + i];
        res += creal(r) * creal(r) + cimag(r) * cimag(r);
    }
    cplx d = 2.0 * rho * a + b; /* w^H Q~'(rho) v */
    c->lam = rho;
    c->err = md->pole_safety * c->wnorm * sqrt(res) / (cabs(d) > 0 ? cabs(d) : 1e-300);
    if (!isfinite(c->err) || !isfinite(creal(rho)) || !isfinite(cimag(rho)))
        c->err = INFINITY;
}

/* Inverse iteration at the current point from the candidate's vectors and value. */
static void candidate_refine(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations)
{
    size_t m = (size_t)md->m;
    for (int it = 0; it < iterations; it++) {
        wsn_q_factor(md, w, c->lam);
        wsn_q_solve(md, w, c->v, 0);
        wsn_q_solve(md, w, c->w, 1);
        double nv = cnorm(c->v, m), nw = cnorm(c->w, m);
        for (size_t i = 0; i < m; i++) {
            c->v[i] /= nv;
            c->w[i] /= nw;
        }
        candidate_products(md, w, c);
        candidate_update(md, w, c);
        if (c->err <= md->pole_tolerance)
            break;
    }
}

/* ---- a pole lost where two meet -------------------------------------------------------------------
 * Two candidates on one value: where two real poles meet and become a pair, the second is the
 * conjugate of the first; where a pair meets the real axis and splits, the second is the other
 * real pole nearby, found by inverse iteration next to the first with the first deflated
 * (distinct eigenpairs of l^2 M + l B + K satisfy w_a^H ((l_a + l_b) M + B) v_b = 0). */

static void conjugate_candidate(const wsn_model *md, const wsn_pole *src, wsn_pole *dst)
{
    size_t m = (size_t)md->m;
    for (size_t i = 0; i < 10 * m; i++) /* v, w and the 8 piece products are contiguous */
        dst->v[i] = conj(src->v[i]);
    for (int j = 0; j < 8; j++)
        dst->s[j] = conj(src->s[j]);
    for (int j = 0; j < 5; j++)
        dst->wBz[j] = conj(src->wBz[j]);
    dst->sI = conj(src->sI);
    dst->zv = conj(src->zv);
    dst->wz = conj(src->wz);
    dst->lam = conj(src->lam);
    dst->vnorm = src->vnorm;
    dst->wnorm = src->wnorm;
    dst->err = src->err;
}

/* y = G x with G = s M~ + B~ (trans = 0) or y = G^H x (trans = 1); M~ = P, B~ = B P + z0 z0^T */
static void deflated_g(const wsn_model *md, const wsn_work *w, cplx s, const cplx *x, cplx *y,
                       int trans)
{
    size_t m = (size_t)md->m;
    const double *B = w->BK, *z = md->z0;
    cplx zx = 0.0, zy = 0.0, *px = y; /* px: P x, then the result */
    for (size_t i = 0; i < m; i++)
        zx += z[i] * x[i];
    cplx *tmp = w->cand[WSN_MAX_CANDIDATES - 1].Pv + 7 * m; /* scratch: the last slot's tail */
    for (size_t i = 0; i < m; i++)
        px[i] = x[i] - z[i] * zx;
    for (size_t i = 0; i < m; i++) { /* tmp = B (P x) or B^T x */
        cplx acc = 0.0;
        for (size_t j = 0; j < m; j++)
            acc += (trans ? B[i * m + j] : B[j * m + i]) * (trans ? x[j] : px[j]);
        tmp[i] = acc;
    }
    if (trans) { /* G^H x = conj(s) P x + P B^T x + z0 z0^T x */
        for (size_t i = 0; i < m; i++)
            zy += z[i] * tmp[i];
        for (size_t i = 0; i < m; i++)
            y[i] = conj(s) * px[i] + tmp[i] - z[i] * zy + z[i] * zx;
    } else
        for (size_t i = 0; i < m; i++)
            y[i] = s * px[i] + tmp[i] + z[i] * zx;
}

static int reseed_candidate(const wsn_model *md, wsn_work *w, const wsn_pole *keep, wsn_pole *lost)
{
    size_t m = (size_t)md->m;
    if (cimag(keep->lam) != 0.0) {
        conjugate_candidate(md, keep, lost);
        return 0;
    }
    if (w->ncand >= WSN_MAX_CANDIDATES) /* the scratch below is the last slot */
        return -1;
    double off = 1e-3 * (1.0 + cabs(keep->lam));
    cplx sigma = keep->lam + off, *gk = lost->Pv, *hk = lost->Pv + m;
    deflated_g(md, w, keep->lam + sigma, keep->v, gk, 0);
    deflated_g(md, w, keep->lam + sigma, keep->w, hk, 1);
    cplx dv = cdot(hk, keep->v, m), dw = cdot(keep->w, gk, m);
    if (cabs(dv) == 0.0 || cabs(dw) == 0.0)
        return -1;
    for (size_t i = 0; i < m; i++) {
        lost->v[i] = 1.0 + 0.37 * (double)(i % 11);
        lost->w[i] = 1.0 - 0.29 * (double)(i % 7);
    }
    wsn_q_factor(md, w, sigma);
    for (int it = 0; it < 8; it++) {
        cplx a = cdot(hk, lost->v, m) / dv, b = conj(cdot(lost->w, gk, m) / dw);
        for (size_t i = 0; i < m; i++) {
            lost->v[i] -= a * keep->v[i];
            lost->w[i] -= b * keep->w[i];
        }
        wsn_q_solve(md, w, lost->v, 0);
        wsn_q_solve(md, w, lost->w, 1);
        double nv = cnorm(lost->v, m), nw = cnorm(lost->w, m);
        for (size_t i = 0; i < m; i++) {
            lost->v[i] /= nv;
            lost->w[i] /= nw;
        }
    }
    lost->lam = sigma;
    candidate_products(md, w, lost);
    candidate_update(md, w, lost);
    candidate_refine(md, w, lost, 2);
    return cabs(lost->lam - keep->lam) <= md->duplicate_tolerance * (1.0 + cabs(keep->lam)) ? -1 : 0;
}

/* ---- all poles ------------------------------------------------------------------------------- */

static int full_solution(const wsn_model *md, wsn_work *w);

/* The candidates from a full eigen-solution at the current point. */
static int track_from_scratch(const wsn_model *md, wsn_work *w)
{
    size_t m = (size_t)md->m, n = 2 * m;
    if (full_solution(md, w) != 0)
        return -1;
    size_t zero = w->zero_index;
    w->ncand = 0;
    for (size_t i = 0; i < n && w->ncand < WSN_MAX_CANDIDATES; i++) {
        cplx l = w->wr[i] + I * w->wi[i];
        if (cabs(l) > md->track_radius || i == zero)
            continue;
        wsn_pole *c = &w->cand[w->ncand++];
        for (size_t k = 0; k < m; k++) { /* a start vector with every component */
            c->v[k] = 1.0 + 0.1 * (double)k + 0.01 * I * (double)(k % 7);
            c->w[k] = 1.0 - 0.05 * (double)k + 0.02 * I * (double)(k % 5);
        }
        c->lam = l * (1.0 + 1e-10) + 1e-10;
        candidate_refine(md, w, c, 4);
    }
    w->tracked = 1;
    return 0;
}

/* Every eigenvalue of A = [[-B, -K], [I, 0]] (exact, O(n^3)); w->max_real, w->radius. */
static int full_solution(const wsn_model *md, wsn_work *w)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *A = w->A;
    const double *B = w->BK, *K = w->BK + m * m;
    memset(A, 0, n * n * sizeof(double));
    for (size_t i = 0; i < m; i++) {
        for (size_t j = 0; j < m; j++) {
            A[i * n + j] = -B[j * m + i];
            A[i * n + m + j] = -K[j * m + i];
        }
        A[(m + i) * n + i] = 1.0;
    }
    if (wsn_eigenvalues(A, (int)n, w->wr, w->wi) != 0)
        return -1;
    double mr = -INFINITY, big = 0.0;
    for (size_t i = 0; i < n; i++) {
        if (w->wr[i] > mr)
            mr = w->wr[i];
        double a = hypot(w->wr[i], w->wi[i]);
        if (a > big)
            big = a;
    }
    w->radius = big;
    w->full_serial = w->serial;
    /* the free rotation's zero pole: the eigenvalue nearest 0; it counts as 0 and is left out
     * of the tracking, unless another one is as near (a pole crossing the axis there): then
     * both are tracked */
    size_t zero = n, second = n;
    for (size_t i = 0; md->has_zero && i < n; i++) {
        double a = hypot(w->wr[i], w->wi[i]);
        if (zero == n || a < hypot(w->wr[zero], w->wi[zero])) {
            second = zero;
            zero = i;
        } else if (second == n || a < hypot(w->wr[second], w->wi[second]))
            second = i;
    }
    if (zero < n) {
        mr = 0.0;
        for (size_t i = 0; i < n; i++)
            if (i != zero && w->wr[i] > mr)
                mr = w->wr[i];
    }
    if (second < n && hypot(w->wr[second], w->wi[second]) < md->zero_separation)
        zero = n;
    w->zero_index = zero;
    w->max_real = mr;
    return 0;
}

static double stability_threshold(const wsn_model *md, double radius)
{
    return md->stability_tolerance * (radius > 1.0 ? radius : 1.0);
}

/* The largest real part from the candidates, refining those that could be it. 0: done,
 * -1: a candidate did not converge (the caller falls back to the full solution). */
static int tracked_maximum(const wsn_model *md, wsn_work *w, double *mr)
{
    for (int i = 0; i < w->ncand; i++)
        candidate_update(md, w, &w->cand[i]);
    for (int i = 0; i < w->ncand; i++) { /* a pole lost: not finite, or two on one */
        cplx li = w->cand[i].lam;
        if (!isfinite(creal(li)) || !isfinite(cimag(li)))
            return -1;
        for (int j = i + 1; j < w->ncand; j++)
            if (cabs(li - w->cand[j].lam) <= md->duplicate_tolerance * (1.0 + cabs(li)) &&
                reseed_candidate(md, w, &w->cand[i], &w->cand[j]) != 0)
                return -1;
    }
    double floor = md->has_zero ? 0.0 : -INFINITY, lower = floor;
    for (int i = 0; i < w->ncand; i++)
        if (creal(w->cand[i].lam) - w->cand[i].err > lower)
            lower = creal(w->cand[i].lam) - w->cand[i].err;
    double best = floor;
    for (int i = 0; i < w->ncand; i++) {
        wsn_pole *c = &w->cand[i];
        if (creal(c->lam) + c->err >= lower && c->err > md->pole_tolerance) {
            candidate_refine(md, w, c, 6);
            /* still not known well enough: near a double pole the first-order bound is far
             * larger than the error of the converged value; such a pole decides nothing while
             * it lies a margin left of the largest real part, else start again */
            if (creal(c->lam) + c->err >= lower && c->err > md->pole_tolerance) {
                if (creal(c->lam) < lower - md->undecided_margin)
                    continue;
                return -1;
            }
        }
        if (creal(c->lam) + c->err >= lower && creal(c->lam) > best)
            best = creal(c->lam);
    }
    *mr = best;
    return 0;
}

int wsn_poles(const wsn_model *md, wsn_work *w)
{
    if (w->poles_valid)
        return 0;
    double mr;
    if (!w->tracked) {
        if (track_from_scratch(md, w) != 0)
            return -1;
        mr = w->max_real;
    } else if (tracked_maximum(md, w, &mr) != 0) {
        if (track_from_scratch(md, w) != 0)
            return -1;
        mr = w->max_real;
    }
    /* stable: no pole beyond the tolerance of eq 32's check; the band between 0 and the
     * threshold needs the spectral radius at this point */
    if (mr > 0.0 && mr <= 2.0 * stability_threshold(md, w->radius) && w->full_serial != w->serial) {
        if (full_solution(md, w) != 0)
            return -1;
        mr = w->max_real;
    }
    w->max_real = mr;
    w->stable = mr <= stability_threshold(md, w->radius);
    w->poles_valid = 1;
    return 0;
}
