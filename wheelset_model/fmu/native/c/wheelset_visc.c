/* Viscoelastic shaft (A > 0) in the native runtime: the realisation of the frozen complex
 * modulus that the Python model makes (rail.linear_model, "Viscoelastic shaft"):
 *
 *     A_visc = A' + sum_k 2 Re[(l*_k - l'_k) V_k Y_k^H / (Y_k^H V_k)]
 *
 * A' is the system with the storage modulus Re(E*) (the shaft's parts of B and K scaled by
 * er = 1 + A Re(visc_factor)), (l'_k, V_k, Y_k) its oscillating eigen-triplets (Im l' > 0 and
 * the conjugates), l*_k the matching physical root of the frozen complex system (factor
 * conj(E* / E)).  The quadratic eigenproblem Q(l) = l^2 I + l B + K carries the vectors:
 * V = [l v; v], Y^H = [y^H, y^H (l + B)] with Q(l) v = 0, y^H Q(l) = 0, Y^H V = y^H (2 l + B) v.
 * l*_k is found by two-sided Rayleigh-quotient iteration on the complex system from (l'_k, v,
 * y) (the root the storage mode moves to as the loss modulus is switched on); two modes that
 * end at one root are refused, where the Python model's assignment would have to choose. */
#include "wheelset_core.h"

#include <complex.h>
#include <math.h>
#include <string.h>

typedef double complex cplx;

/* w->pq <- Q(l) = l^2 I + l (B + i bi Bv) + (K + i bi Kv), B and K the storage system in w->BK */
static void form_q(const wsn_model *md, wsn_work *w, double bi, cplx l)
{
    size_t m = (size_t)md->m;
    double *ar = w->pq, *ai = w->pq + m * m, lr = creal(l), li = cimag(l);
    const double *B = w->BK, *K = w->BK + m * m, *Bv = md->B_visc, *Kv = md->K_visc;
    for (size_t i = 0; i < m * m; i++) {
        ar[i] = lr * B[i] - li * bi * Bv[i] + K[i];
        ai[i] = li * B[i] + lr * bi * Bv[i] + bi * Kv[i];
    }
    for (size_t i = 0; i < m; i++) {
        ar[i * m + i] += lr * lr - li * li;
        ai[i * m + i] += 2.0 * lr * li;
    }
}

static void normalise(cplx *x, size_t m)
{
    double s = wsn_cnorm(x, m);
    for (size_t i = 0; i < m; i++)
        x[i] /= s;
}

/* bv <- (B + i bi Bv) v, kv <- (K + i bi Kv) v */
static void apply_bk(const wsn_model *md, const wsn_work *w, double bi, const cplx *v, cplx *bv,
                     cplx *kv)
{
    size_t m = (size_t)md->m;
    const double *B = w->BK, *K = w->BK + m * m, *Bv = md->B_visc, *Kv = md->K_visc;
    for (size_t i = 0; i < m; i++)
        bv[i] = kv[i] = 0.0;
    for (size_t j = 0; j < m; j++)
        for (size_t i = 0; i < m; i++) {
            bv[i] += (B[j * m + i] + I * bi * Bv[j * m + i]) * v[j];
            kv[i] += (K[j * m + i] + I * bi * Kv[j * m + i]) * v[j];
        }
}

#define CLUSTER 4 /* largest multiplicity of a storage eigenvalue handled */
#if 4 * CLUSTER + 4 > WSN_VISC_SCRATCH
#error "wheelset_visc.c needs 4 CLUSTER + 4 vectors of scratch"
#endif

/* r orthonormal right (trans = 0) or left (trans = 1) null vectors of the factorised Q(l) into
 * X (m x r): two steps of block inverse iteration from fixed, distinct starts. */
static void null_space(const wsn_model *md, wsn_work *w, cplx *X, int r, int trans)
{
    size_t m = (size_t)md->m;
    for (int c = 0; c < r; c++)
        for (size_t i = 0; i < m; i++)
            X[c * m + i] = 1.0 + (double)((i * (size_t)(2 * c + 3)) % 11) / 11.0
                           + 0.5 * I * (double)((i + (size_t)c) % 7) / 7.0;
    for (int it = 0; it < 2; it++)
        for (int c = 0; c < r; c++) {
            cplx *x = X + c * m;
            wsn_q_solve(md, w, x, trans);
            for (int d = 0; d < c; d++) { /* Gram-Schmidt against the earlier vectors */
                cplx p = wsn_cdot(X + d * m, x, m);
                for (size_t i = 0; i < m; i++)
                    x[i] -= p * X[d * m + i];
            }
            normalise(x, m);
        }
}

/* Y <- Y S^-H with S = Y^H (2 l + B) V (r x r; Gauss-Jordan with partial pivoting), so that the
 * cluster's projector is V Y^H in the first-order form; -1 when S is singular. */
static int biorthogonalise(const wsn_model *md, wsn_work *w, cplx l, const cplx *V, cplx *Y,
                           int r)
{
    size_t m = (size_t)md->m;
    cplx S[CLUSTER][2 * CLUSTER], *bv = w->cv + (4 * CLUSTER + 2) * m, *kv = bv + m;
    for (int c = 0; c < r; c++) {
        apply_bk(md, w, 0.0, V + c * m, bv, kv);
        for (size_t i = 0; i < m; i++)
            bv[i] += 2.0 * l * V[c * m + i];
        for (int d = 0; d < r; d++) /* S^H(c, d) = conj(S(d, c)) = (2 l + B) v_c . conj(y_d) */
            S[c][d] = conj(wsn_cdot(Y + d * m, bv, m));
        for (int d = 0; d < r; d++)
            S[c][r + d] = c == d;
    }
    for (int k = 0; k < r; k++) { /* [S^H | I] -> [I | S^-H] */
        int p = k;
        for (int i = k + 1; i < r; i++)
            if (cabs(S[i][k]) > cabs(S[p][k]))
                p = i;
        if (!(cabs(S[p][k]) > 0.0))
            return -1;
        for (int j = 0; j < 2 * r; j++) {
            cplx t = S[k][j];
            S[k][j] = S[p][j];
            S[p][j] = t;
        }
        cplx inv = 1.0 / S[k][k];
        for (int j = 0; j < 2 * r; j++)
            S[k][j] *= inv;
        for (int i = 0; i < r; i++)
            if (i != k) {
                cplx f = S[i][k];
                for (int j = 0; j < 2 * r; j++)
                    S[i][j] -= f * S[k][j];
            }
    }
    cplx *T = w->cv + 4 * CLUSTER * m; /* Y S^-H, one row (of m) at a time */
    for (size_t i = 0; i < m; i++) {
        for (int c = 0; c < r; c++) {
            cplx acc = 0.0;
            for (int d = 0; d < r; d++)
                acc += Y[d * m + i] * S[d][r + c];
            T[c] = acc;
        }
        for (int c = 0; c < r; c++)
            Y[c * m + i] = T[c];
    }
    return 0;
}

/* The root of the complex system (loss factor bi) reached from l with the vectors v, y. */
static int frozen_root(const wsn_model *md, wsn_work *w, double bi, cplx *l, cplx *v, cplx *y)
{
    size_t m = (size_t)md->m;
    cplx *bv = w->cv + (4 * CLUSTER + 2) * m, *kv = bv + m;
    double last = INFINITY;
    for (int it = 0; it < 40; it++) {
        form_q(md, w, bi, *l);
        if (wsn_pq_factor(md, w) != 0)
            return -1;
        wsn_q_solve(md, w, v, 0);
        wsn_q_solve(md, w, y, 1);
        double sv = wsn_cnorm(v, m), sy = wsn_cnorm(y, m);
        if (!(isfinite(sv) && isfinite(sy) && sv > 0.0 && sy > 0.0))
            return 0; /* Q(l) singular to working precision: l is the root (a mode the loss
                       * modulus hardly moves, e.g. one of the track's) */
        normalise(v, m);
        normalise(y, m);
        apply_bk(md, w, bi, v, bv, kv);
        cplx num = 0.0, den = 0.0;
        for (size_t i = 0; i < m; i++) {
            num += conj(y[i]) * ((*l) * (*l) * v[i] + (*l) * bv[i] + kv[i]);
            den += conj(y[i]) * (2.0 * (*l) * v[i] + bv[i]);
        }
        if (!(cabs(den) > 0.0))
            return -1;
        cplx d = num / den;
        *l -= d;
        double r = cabs(d) / cabs(*l);
        if (!isfinite(r))
            return -1;
        if (r <= 1e-14 || (it >= 3 && r >= last && r <= 1e-10)) /* converged, or at round-off */
            return 0;
        last = r;
    }
    return -1;
}

/* Ag += 2 Re[a V Y^H] with V = [l v; v], Y^H = [y^H, yt^H], yt = conj(l) y + B^T y. */
static void add_projector(const wsn_model *md, wsn_work *w, cplx a, cplx l, const cplx *v,
                          const cplx *y, cplx *yt)
{
    size_t m = (size_t)md->m, n = 2 * m;
    const double *B = w->BK;
    for (size_t j = 0; j < m; j++) { /* yt_j = conj(l) y_j + sum_i B(i, j) y_i */
        cplx s = conj(l) * y[j];
        for (size_t i = 0; i < m; i++)
            s += B[j * m + i] * y[i];
        yt[j] = s;
    }
    for (size_t j = 0; j < n; j++) {
        cplx yj = conj(j < m ? y[j] : yt[j - m]);
        double *col = w->Ag + j * n;
        for (size_t i = 0; i < m; i++) {
            col[i] += 2.0 * creal(a * l * v[i] * yj);
            col[m + i] += 2.0 * creal(a * v[i] * yj);
        }
    }
}

/* The storage system into w->BK and A' = [[-B, -K], [I, 0]] into Ag (column-major) and w->A. */
static void storage_system(const wsn_model *md, wsn_work *w, double er)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *B = w->BK, *K = w->BK + m * m;
    for (size_t i = 0; i < m * m; i++) {
        B[i] += (er - 1.0) * md->B_visc[i];
        K[i] += (er - 1.0) * md->K_visc[i];
    }
    memset(w->Ag, 0, n * n * sizeof(double));
    for (size_t j = 0; j < m; j++)
        for (size_t i = 0; i < m; i++) {
            w->Ag[j * n + i] = -B[j * m + i];
            w->Ag[(m + j) * n + i] = -K[j * m + i];
        }
    for (size_t i = 0; i < m; i++)
        w->Ag[i * n + m + i] = 1.0;
    memcpy(w->A, w->Ag, n * n * sizeof(double));
}

/* The poles of the realisation (the storage system's real poles and the frozen roots in wr, wi)
 * into max_real, radius and stable; the free rotation's zero pole counts as exactly 0. */
static void realised_poles(const wsn_model *md, wsn_work *w)
{
    size_t n = 2 * (size_t)md->m, zero = n;
    double mr = -INFINITY, radius = 0.0;
    for (size_t k = 0; k < n && md->has_zero; k++)
        if (w->wi[k] == 0.0 && (zero == n || fabs(w->wr[k]) < fabs(w->wr[zero])))
            zero = k;
    for (size_t k = 0; k < n; k++) {
        double re = k == zero ? 0.0 : w->wr[k];
        mr = fmax(mr, re);
        radius = fmax(radius, hypot(re, w->wi[k]));
    }
    w->max_real = mr;
    w->radius = radius;
    w->stable = mr <= md->stability_tolerance * fmax(radius, 1.0);
}

/* The storage eigenvalues within this (relative) distance of each other are one cluster: a
 * multiple eigenvalue (the two bending planes of the axisymmetric axle) or one split by
 * round-off, whose individual eigenvectors are not determined. */
#define CLUSTER_TOLERANCE 1e-7

int wsn_realise(const wsn_model *md, wsn_work *w)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double er = 1.0 + w->visc * md->visc_re, bi = -w->visc * md->visc_im; /* conj(E* / E) */
    storage_system(md, w, er);
    if (wsn_eigenvalues(w->A, (int)n, w->wr, w->wi) != 0)
        return -1;
    double big = 1.0;
    for (size_t k = 0; k < n; k++)
        big = fmax(big, hypot(w->wr[k], w->wi[k]));
    double thr = fmax(1e-9 * big, 1e-6), *done = w->t1; /* done[k]: mode k is realised */
    cplx *V = w->cv, *Y = w->cv + CLUSTER * m, *v = w->cv + 2 * CLUSTER * m, *y = v + m;
    cplx *yt = w->cv + 4 * CLUSTER * m + m;
    int member[CLUSTER];
    double *root_re = w->t2, *root_im = w->t4; /* the root of each cluster */
    size_t clusters = 0;
    for (size_t k = 0; k < n; k++) /* oscillating modes only, as in the Python model */
        done[k] = !(w->wi[k] > thr && w->wi[k] > md->oscillating * hypot(w->wr[k], w->wi[k]));
    for (size_t k = 0; k < n; k++) {
        if (done[k])
            continue;
        cplx mean = 0.0;
        int r = 0;
        for (size_t j = k; j < n; j++) /* the cluster of mode k (upper half-plane members) */
            if (!done[j] && hypot(w->wr[j] - w->wr[k], w->wi[j] - w->wi[k])
                                <= CLUSTER_TOLERANCE * hypot(w->wr[k], w->wi[k])) {
                if (r == CLUSTER)
                    return -1;
                member[r++] = (int)j;
                mean += w->wr[j] + I * w->wi[j];
                done[j] = 1;
            }
        mean /= r;
        form_q(md, w, 0.0, mean);
        if (wsn_pq_factor(md, w) != 0)
            return -1;
        null_space(md, w, V, r, 0);
        null_space(md, w, Y, r, 1);
        cplx l = mean;
        memcpy(v, V, m * sizeof(cplx));
        memcpy(y, Y, m * sizeof(cplx));
        if (frozen_root(md, w, bi, &l, v, y) != 0 || biorthogonalise(md, w, mean, V, Y, r) != 0)
            return -1;
        for (int c = 0; c < r; c++)
            add_projector(md, w, l - mean, mean, V + c * m, Y + c * m, yt);
        root_re[clusters] = creal(l);
        root_im[clusters++] = cimag(l);
        for (int c = 0; c < r; c++) { /* the members and their conjugates move by l - mean */
            size_t j = (size_t)member[c], partner = n;
            for (size_t q = 0; q < n; q++)
                if (w->wr[q] == w->wr[j] && w->wi[q] == -w->wi[j])
                    partner = q;
            if (partner == n)
                return -1;
            w->wr[j] += creal(l - mean);
            w->wi[j] += cimag(l - mean);
            w->wr[partner] = w->wr[j];
            w->wi[partner] = -w->wi[j];
        }
    }
    for (size_t k = 0; k < clusters; k++) /* two clusters reached one root: no assignment */
        for (size_t j = k + 1; j < clusters; j++)
            if (hypot(root_re[k] - root_re[j], root_im[k] - root_im[j])
                <= CLUSTER_TOLERANCE * hypot(root_re[k], root_im[k]))
                return -1;
    realised_poles(md, w);
    return 0;
}
