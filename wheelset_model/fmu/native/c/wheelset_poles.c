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
 * iteration at the current point (one candidate's products, functional, bound and refinement:
 * wheelset_candidate.c).  docs/fmu.md, "The native FMU".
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
    wsn_ensure_bk(md, w);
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

/* a == b exactly (both components: a conjugate's -0.0 and 0.0 are equal) */
static int same(cplx a, cplx b) { return creal(a) == creal(b) && cimag(a) == cimag(b); }

/* b's products with the pieces are the exact conjugates of a's (what its update reads besides
 * the vectors, which these products come from) */
static int conjugates(const wsn_pole *a, const wsn_pole *b)
{
    int ok = same(b->sI, conj(a->sI)) && same(b->zv, conj(a->zv)) &&
             same(b->wz, conj(a->wz)) && b->wnorm == a->wnorm;
    for (int j = 0; j < 8 && ok; j++)
        ok = same(b->s[j], conj(a->s[j]));
    for (int j = 0; j < 5 && ok; j++)
        ok = same(b->wBz[j], conj(a->wBz[j]));
    return ok;
}

/* Candidate i's bound formed exactly (the twin's, conjugated, where it is one: the same bits),
 * and every twin of the same pole given it. */
static void make_exact(const wsn_model *md, wsn_work *w, const int *twin, int i)
{
    int src = twin[i] >= 0 ? twin[i] : i;
    if (!w->cand[src].exact)
        wsn_candidate_exact(md, w, &w->cand[src]);
    for (int j = 0; j < w->ncand; j++)
        if (j != src && (twin[j] == src || j == i)) {
            w->cand[j].err = w->cand[src].err;
            w->cand[j].exact = 1;
        }
}

/* The largest real part from the candidates, refining those that could be it. 0: done,
 * -1: a candidate did not converge (the caller falls back to the full solution).
 * Each candidate's bound is first the cheap one from its anchor (wsn_candidate_estimate); it
 * is formed exactly wherever it can decide something: for every candidate that could set
 * `lower` (real part above the largest real part minus bound of the exact ones) and every one
 * that could reach `lower`.  An upper bound that cannot reach it decides as the exact one
 * would, so the poles, their refinements and the outputs are those of exact bounds
 * throughout. */
static int tracked_maximum(const wsn_model *md, wsn_work *w, double *mr)
{
    /* The two poles of a pair tracked since their last refinement are exact conjugates, in
     * their values, vectors and products (every update, refinement and reseed is symmetric
     * under conjugation, bit for bit): the second one's update is the conjugate of the
     * first's, taken instead of formed again (the same bits, at half the work for a pair). */
    cplx start[WSN_MAX_CANDIDATES];
    int twin[WSN_MAX_CANDIDATES];
    for (int i = 0; i < w->ncand; i++) {
        wsn_pole *c = &w->cand[i];
        twin[i] = -1;
        start[i] = c->lam;
        for (int j = 0; j < i && twin[i] < 0 && cimag(start[i]) != 0.0; j++)
            if (creal(start[j]) == creal(start[i]) && cimag(start[j]) == -cimag(start[i]) &&
                conjugates(&w->cand[j], c))
                twin[i] = j;
        if (twin[i] >= 0) {
            c->lam = conj(w->cand[twin[i]].lam);
            c->err = w->cand[twin[i]].err;
            c->exact = w->cand[twin[i]].exact;
        } else
            wsn_candidate_estimate(md, w, c);
    }
    int reseeded = 0;
    for (int i = 0; i < w->ncand; i++) { /* a pole lost: not finite, or two on one */
        cplx li = w->cand[i].lam;
        if (!isfinite(creal(li)) || !isfinite(cimag(li)))
            return -1;
        double near = md->duplicate_tolerance * (1.0 + sqrt(abs2(li)));
        for (int j = i + 1; j < w->ncand; j++)
            if (abs2(li - w->cand[j].lam) <= near * near) {
                if (wsn_reseed_candidate(md, w, &w->cand[i], &w->cand[j]) != 0)
                    return -1;
                reseeded = 1;
            }
    }
    double floor = md->has_zero ? 0.0 : -INFINITY, lower = floor;
    if (reseeded) { /* the twins of this step are not known any more: each one itself */
        for (int i = 0; i < w->ncand; i++)
            twin[i] = -1;
        for (int i = 0; i < w->ncand; i++)
            if (!w->cand[i].exact)
                make_exact(md, w, twin, i);
    }
    for (;;) { /* lower as with exact bounds throughout */
        double L = floor;
        int k = -1;
        for (int i = 0; i < w->ncand; i++)
            if (w->cand[i].exact && creal(w->cand[i].lam) - w->cand[i].err > L)
                L = creal(w->cand[i].lam) - w->cand[i].err;
        for (int i = 0; i < w->ncand; i++)
            if (!w->cand[i].exact && creal(w->cand[i].lam) > L &&
                (k < 0 || creal(w->cand[i].lam) > creal(w->cand[k].lam)))
                k = i;
        if (k < 0)
            break;
        make_exact(md, w, twin, k);
    }
    for (int i = 0; i < w->ncand; i++)
        if (creal(w->cand[i].lam) - w->cand[i].err > lower)
            lower = creal(w->cand[i].lam) - w->cand[i].err;
    for (int i = 0; i < w->ncand; i++) /* every bound that could reach lower: exact */
        if (!w->cand[i].exact && creal(w->cand[i].lam) + w->cand[i].err >= lower)
            make_exact(md, w, twin, i);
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
                wsn_candidate_refine_below(md, w, c, 3, lower);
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
