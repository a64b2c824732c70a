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

/* |z|^2: the comparisons of distances below without a hypot each */
static double abs2(cplx z) { return creal(z) * creal(z) + cimag(z) * cimag(z); }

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

WSN_INLINE const double *piece(const wsn_model *md, int j)
{
    const double *p[NB + NK] = {md->B0, md->B_b11, md->B_lat, md->B_N, md->B_G,
                                md->K0, md->K_N, md->K_spin};
    return p[j];
}

/* y = X v for a real column-major m x m X and complex v */
WSN_INLINE void cmatvec(const double *X, const cplx *v, cplx *y, size_t m)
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

cplx wsn_cdot(const cplx *a, const cplx *b, size_t m) /* a^H b */
{
    cplx s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += conj(a[i]) * b[i];
    return s;
}

double wsn_cnorm(const cplx *a, size_t m)
{
    double s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += creal(a[i]) * creal(a[i]) + cimag(a[i]) * cimag(a[i]);
    return sqrt(s);
}

/* ---- one candidate ----------------------------------------------------------------------------- */

/* Pv[j] = X_j v for every piece (a piece of zeros: zeros) */
WSN_CLONES static void piece_products(const wsn_model *md, const unsigned char *zero,
                                      const cplx *v, cplx *Pv)
{
    size_t m = (size_t)md->m;
    for (int j = 0; j < NB + NK; j++) {
        cplx *y = Pv + (size_t)j * m;
        if (zero[j])
            for (size_t i = 0; i < m; i++)
                y[i] = 0.0;
        else
            cmatvec(piece(md, j), v, y, m);
    }
}

/* Products of every piece with the candidate's vectors: Pv[j] = X_j v, s[j] = w^H X_j v. */
void wsn_candidate_products(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    piece_products(md, w->zero_piece, c->v, c->Pv);
    for (int j = 0; j < NB + NK; j++)
        c->s[j] = wsn_cdot(c->w, c->Pv + (size_t)j * m, m);
    c->sI = wsn_cdot(c->w, c->v, m);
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
    c->vnorm = wsn_cnorm(c->v, m);
    c->wnorm = wsn_cnorm(c->w, m);
    (void)w;
}

/* Rayleigh functional of Q~ at the current point (root of a l^2 + b l + c nearest the last
 * value) and the residual bound kappa |Q~(rho) v| / |v|. */
/* |Q~(rho) v|^2 from the piece products (real arithmetic on the complex numbers' parts: the
 * same operations as complex products without their NaN handling, which the compiler cannot
 * vectorise, on the path of every step). */
WSN_CLONES static double residual_norm2(size_t m, cplx rho2, cplx f1, cplx f2, const cplx *rt,
                             const double *tk, const cplx *v, const cplx *Pv, const double *Bz,
                             const double *z0)
{
    const double *vv = (const double *)v, *pv = (const double *)Pv;
    double ar = creal(rho2), ai = cimag(rho2), br = creal(f1), bi = cimag(f1), cr = creal(f2),
           ci = cimag(f2), res = 0.0;
    for (size_t i = 0; i < m; i++) {
        double vr = vv[2 * i], vi = vv[2 * i + 1];
        double re = (ar * vr - ai * vi) + br * Bz[i] + cr * z0[i];
        double im = (ar * vi + ai * vr) + bi * Bz[i] + ci * z0[i];
        for (int j = 0; j < NB; j++) {
            const double *p = pv + 2 * ((size_t)j * m + i);
            re += creal(rt[j]) * p[0] - cimag(rt[j]) * p[1];
            im += creal(rt[j]) * p[1] + cimag(rt[j]) * p[0];
        }
        for (int j = 0; j < NK; j++) {
            const double *p = pv + 2 * ((size_t)(NB + j) * m + i);
            re += tk[j] * p[0];
            im += tk[j] * p[1];
        }
        res += re * re + im * im;
    }
    return res;
}

void wsn_candidate_update(const wsn_model *md, wsn_work *w, wsn_pole *c)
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
    cplx rho = abs2(r1 - c->lam) <= abs2(r2 - c->lam) ? r1 : r2;
    cplx f1 = (1.0 - rho) * c->zv, f2 = rho * (1.0 - rho) * c->zv, rho2 = rho * rho, rt[NB];
    for (int j = 0; j < NB; j++)
        rt[j] = rho * tb[j];
    double res = residual_norm2(m, rho2, f1, f2, rt, tk, c->v, c->Pv, w->Bz, md->z0);
    cplx d = 2.0 * rho * a + b; /* w^H Q~'(rho) v */
    c->lam = rho;
    double ad = cabs(d);
    c->err = md->pole_safety * c->wnorm * sqrt(res) / (ad > 0 ? ad : 1e-300);
    if (!isfinite(c->err) || !isfinite(creal(rho)) || !isfinite(cimag(rho)))
        c->err = INFINITY;
}

/* Inverse iteration at the current point from the candidate's vectors and value. */
/* Rayleigh functional and residual bound of c from the assembled B(p), K(p) (without the piece
 * products: inside the inverse iteration only the vectors change). */
void wsn_direct_update(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    cplx *Bv = c->Pv, *Kv = c->Pv + m; /* scratch: the products are formed again after */
    const double *B = w->BK, *K = w->BK + m * m, *z = md->z0;
    for (size_t i = 0; i < m; i++)
        Bv[i] = Kv[i] = 0.0;
    for (size_t j = 0; j < m; j++)
        for (size_t i = 0; i < m; i++) {
            Bv[i] += B[j * m + i] * c->v[j];
            Kv[i] += K[j * m + i] * c->v[j];
        }
    cplx zv = 0.0, wz = 0.0, wBz = 0.0;
    for (size_t i = 0; i < m; i++) {
        zv += z[i] * c->v[i];
        wz += conj(c->w[i]) * z[i];
        wBz += conj(c->w[i]) * w->Bz[i];
    }
    cplx zz = wz * zv, a = wsn_cdot(c->w, c->v, m) - zz;
    cplx b = wsn_cdot(c->w, Bv, m) - wBz * zv + zz, q = wsn_cdot(c->w, Kv, m) + wBz * zv;
    cplx disc = csqrt(b * b - 4.0 * a * q);
    cplx r1 = (-b + disc) / (2.0 * a), r2 = (-b - disc) / (2.0 * a);
    cplx rho = abs2(r1 - c->lam) <= abs2(r2 - c->lam) ? r1 : r2;
    double res = 0.0;
    for (size_t i = 0; i < m; i++) {
        cplx r = rho * rho * c->v[i] + rho * Bv[i] + Kv[i] + (1.0 - rho) * zv * w->Bz[i] +
                 rho * (1.0 - rho) * zv * z[i];
        res += creal(r) * creal(r) + cimag(r) * cimag(r);
    }
    cplx d = 2.0 * rho * a + b;
    c->lam = rho;
    c->err = md->pole_safety * wsn_cnorm(c->w, m) * sqrt(res) / (cabs(d) > 0 ? cabs(d) : 1e-300);
    if (!isfinite(c->err) || !isfinite(creal(rho)) || !isfinite(cimag(rho)))
        c->err = INFINITY;
}

/* One step of inverse iteration with the factors of wsn_q_factor: v <- Q~^-1 v, w <- Q~^-H w,
 * both normalised. */
void wsn_inverse_step(const wsn_model *md, const wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    wsn_q_solve(md, w, c->v, 0);
    wsn_q_solve(md, w, c->w, 1);
    double nv = wsn_cnorm(c->v, m), nw = wsn_cnorm(c->w, m);
    for (size_t i = 0; i < m; i++) {
        c->v[i] /= nv;
        c->w[i] /= nw;
    }
}

/* Inverse iteration at the current point from the candidate's vectors and value: one
 * factorisation at the value (refactorised once if that is not enough), then the piece
 * products for the following steps.  Q~ is quadratic in l: at a fixed shift the vectors
 * converge to those of the linear problem Q~(shift), within O(|shift - pole|) of the pole's,
 * and the bound stops falling there (measured: the same to three digits from the second
 * iteration on); so a round ends as soon as an iteration no longer halves the bound, and only
 * the next factorisation, at the new value, improves it.  The refinement also ends once the
 * pole's real part plus its bound lies below `lower` (the pole cannot be the largest real part:
 * tracked_maximum; -INFINITY: refine to the tolerance). */
static void refine_below(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations,
                         double lower)
{
    for (int round = 0; round < 2; round++) {
        /* the shift just off the value: at an exact (double) pole Q~ would be singular */
        wsn_q_factor(md, w, c->lam + 1e-9 * (1.0 + cabs(c->lam)) * (1.0 + 0.5 * I));
        double last = INFINITY;
        for (int it = 0; it < iterations; it++) {
            wsn_inverse_step(md, w, c);
            wsn_direct_update(md, w, c);
            if (c->err <= md->pole_tolerance || creal(c->lam) + c->err < lower ||
                !(c->err < 0.5 * last))
                break;
            last = c->err;
        }
        if (c->err <= md->pole_tolerance || creal(c->lam) + c->err < lower)
            break;
    }
    wsn_candidate_products(md, w, c);
    wsn_candidate_update(md, w, c);
}

void wsn_candidate_refine(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations)
{
    refine_below(md, w, c, iterations, -INFINITY);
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
        wsn_candidate_refine(md, w, c, 4);
        /* the other pole of a pair (the eigen-solution gives the two as exact conjugates): the
         * conjugate of this one, so that the two are tracked as twins (tracked_maximum) */
        if (cimag(l) != 0.0 && i + 1 < n && i + 1 != zero && w->wr[i + 1] == w->wr[i] &&
            w->wi[i + 1] == -w->wi[i] && w->ncand < WSN_MAX_CANDIDATES) {
            wsn_conjugate_candidate(md, c, &w->cand[w->ncand++]);
            i++;
        }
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
        wsn_candidate_update(md, w, &w->cand[i]);
    for (int i = 0; i < w->ncand; i++) { /* a pole lost: not finite, or two on one */
        cplx li = w->cand[i].lam;
        if (!isfinite(creal(li)) || !isfinite(cimag(li)))
            return -1;
        double near = md->duplicate_tolerance * (1.0 + cabs(li));
        for (int j = i + 1; j < w->ncand; j++)
            if (abs2(li - w->cand[j].lam) <= near * near &&
                wsn_reseed_candidate(md, w, &w->cand[i], &w->cand[j]) != 0)
                return -1;
    }
    double floor = md->has_zero ? 0.0 : -INFINITY, lower = floor;
    for (int i = 0; i < w->ncand; i++)
        if (creal(w->cand[i].lam) - w->cand[i].err > lower)
            lower = creal(w->cand[i].lam) - w->cand[i].err;
    /* The candidates' values before any refinement of this step: a candidate that is the exact
     * conjugate of one refined already (the two poles of a pair tracked since their last
     * refinement: every update is symmetric under conjugation, bit for bit) is that one's
     * conjugate, taken instead of refined again. */
    cplx before[WSN_MAX_CANDIDATES];
    unsigned char refined[WSN_MAX_CANDIDATES];
    for (int i = 0; i < w->ncand; i++) {
        before[i] = w->cand[i].lam;
        refined[i] = 0;
    }
    double best = floor;
    for (int i = 0; i < w->ncand; i++) {
        wsn_pole *c = &w->cand[i];
        if (creal(c->lam) + c->err >= lower && c->err > md->pole_tolerance) {
            int twin = -1;
            for (int j = 0; j < i && twin < 0 && cimag(before[i]) != 0.0; j++)
                if (refined[j] && creal(before[j]) == creal(before[i]) &&
                    cimag(before[j]) == -cimag(before[i]))
                    twin = j;
            if (twin >= 0)
                wsn_conjugate_candidate(md, &w->cand[twin], c);
            else
                refine_below(md, w, c, 3, lower);
            refined[i] = 1;
            /* still not known well enough: near a double pole the first-order bound is far
             * larger than the error of the converged value; such a pole decides nothing while
             * it lies a margin left of the largest real part, else start again */
            if (!isfinite(creal(c->lam)) || !isfinite(cimag(c->lam)))
                return -1; /* the refinement broke down: start again from a full solution */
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
