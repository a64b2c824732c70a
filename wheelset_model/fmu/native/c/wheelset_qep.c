/* The deflated quadratic eigenproblem of wheelset_poles.c: LU of
 * Q~(l) = l^2 I + l B + K + (1 - l) (B z0) z0^T + l (1 - l) z0 z0^T at a complex l, and solves
 * with it and with its conjugate transpose (inverse iteration for right and left vectors). */
#include "wheelset_core.h"

#include <complex.h>
#include <math.h>
#include <string.h>

typedef double complex cplx;

#define NB 5
#define NK 3

/* ---- complex LU of Q(l) = l^2 I + l B + K (column-major; real and imaginary parts apart, so
 * the updates are plain real loops) ------------------------------------------------------------------ */

/* LU with partial pivoting of the complex m x m matrix in w->pq, in place. */
WSN_CLONES static int pq_lu(wsn_work *w, size_t m)
{
    double *ar = w->pq, *ai = w->pq + m * m;
    for (size_t k = 0; k < m; k++) {
        double *kr = ar + k * m, *ki = ai + k * m;
        size_t p = k;
        for (size_t i = k + 1; i < m; i++)
            if (fabs(kr[i]) + fabs(ki[i]) > fabs(kr[p]) + fabs(ki[p]))
                p = i;
        w->pq_piv[k] = (int)p;
        if (p != k)
            for (size_t j = 0; j < m; j++) {
                double t = ar[j * m + k];
                ar[j * m + k] = ar[j * m + p];
                ar[j * m + p] = t;
                t = ai[j * m + k];
                ai[j * m + k] = ai[j * m + p];
                ai[j * m + p] = t;
            }
        if (kr[k] == 0.0 && ki[k] == 0.0) /* singular at an exact eigenvalue: nudge the pivot */
            kr[k] = 1e-300;
        double d = kr[k] * kr[k] + ki[k] * ki[k], ir = kr[k] / d, ii = -ki[k] / d;
        for (size_t i = k + 1; i < m; i++) {
            double xr = kr[i], xi = ki[i];
            kr[i] = xr * ir - xi * ii;
            ki[i] = xr * ii + xi * ir;
        }
        for (size_t j = k + 1; j < m; j++) {
            double *jr = ar + j * m, *ji = ai + j * m, fr = jr[k], fi = ji[k];
            if (fr != 0.0 || fi != 0.0)
                for (size_t i = k + 1; i < m; i++) {
                    double xr = kr[i], xi = ki[i];
                    jr[i] -= xr * fr - xi * fi;
                    ji[i] -= xr * fi + xi * fr;
                }
        }
    }
    return 0;
}

WSN_CLONES static int factor(const wsn_model *md, wsn_work *w, cplx l)
{
    size_t m = (size_t)md->m;
    double *ar = w->pq, *ai = w->pq + m * m, lr = creal(l), li = cimag(l);
    const double *B = w->BK, *K = w->BK + m * m;
    for (size_t i = 0; i < m * m; i++) {
        ar[i] = lr * B[i] + K[i];
        ai[i] = li * B[i];
    }
    for (size_t i = 0; i < m; i++) {
        ar[i * m + i] += lr * lr - li * li;
        ai[i * m + i] += 2.0 * lr * li;
    }
    /* + (1 - l) (B z0) z0^T + l (1 - l) z0 z0^T (the deflated zero pole) */
    double tb[NB], tk[NK];
    wsn_coefficients(md, w, tb, tk);
    cplx f1 = 1.0 - l, f2 = l * (1.0 - l);
    (void)tk;
    for (size_t j = 0; j < m; j++) {
        double zj = md->z0[j];
        if (zj == 0.0)
            continue;
        for (size_t i = 0; i < m; i++) {
            cplx add = (f1 * w->Bz[i] + f2 * md->z0[i]) * zj;
            ar[j * m + i] += creal(add);
            ai[j * m + i] += cimag(add);
        }
    }
    return pq_lu(w, m);
}

/* (a cloned function must be static: its resolver would be exported otherwise) */
int wsn_q_factor(const wsn_model *md, wsn_work *w, cplx l)
{
    wsn_ensure_bk(md, w); /* B(p), K(p): assembled when first read at a point */
    return factor(md, w, l);
}
int wsn_pq_factor(const wsn_model *md, wsn_work *w) { return pq_lu(w, (size_t)md->m); }

/* b <- Q^{-1} b (trans = 0) or Q^{-H} b (trans = 1) with the factors of q_factor (real and
 * imaginary parts apart: w->pq holds the real parts, then the imaginary ones; b is complex, as
 * an array of (re, im) pairs). */
void wsn_q_solve(const wsn_model *md, const wsn_work *w, cplx *b, int trans)
{
    size_t m = (size_t)md->m;
    const int *piv = w->pq_piv;
    const double *ar = w->pq, *ai = w->pq + m * m;
    double *x = (double *)b;
    if (!trans) {
        for (size_t k = 0; k < m; k++) {
            size_t p = (size_t)piv[k];
            cplx t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (size_t j = 0; j < m; j++) { /* L (unit diagonal), column by column */
            const double *lr = ar + j * m, *li = ai + j * m;
            double xr = x[2 * j], xi = x[2 * j + 1];
            for (size_t i = j + 1; i < m; i++) {
                x[2 * i] -= lr[i] * xr - li[i] * xi;
                x[2 * i + 1] -= lr[i] * xi + li[i] * xr;
            }
        }
        for (size_t j = m; j-- > 0;) { /* U */
            const double *ur = ar + j * m, *ui = ai + j * m;
            double dr = ur[j], di = ui[j], d = dr * dr + di * di;
            double xr = (x[2 * j] * dr + x[2 * j + 1] * di) / d;
            double xi = (x[2 * j + 1] * dr - x[2 * j] * di) / d;
            x[2 * j] = xr;
            x[2 * j + 1] = xi;
            for (size_t i = 0; i < j; i++) {
                x[2 * i] -= ur[i] * xr - ui[i] * xi;
                x[2 * i + 1] -= ur[i] * xi + ui[i] * xr;
            }
        }
        return;
    }
    /* Q^H = U^H L^H P: solve U^H y = b, L^H z = y, then undo the row exchanges */
    for (size_t i = 0; i < m; i++) {
        const double *ur = ar + i * m, *ui = ai + i * m; /* column i of U: U(k, i), k <= i */
        double sr = x[2 * i], si = x[2 * i + 1];
        for (size_t k = 0; k < i; k++) { /* s -= conj(U(k, i)) y_k */
            sr -= ur[k] * x[2 * k] + ui[k] * x[2 * k + 1];
            si -= ur[k] * x[2 * k + 1] - ui[k] * x[2 * k];
        }
        double dr = ur[i], di = -ui[i], d = dr * dr + di * di; /* conj(U(i, i)) */
        x[2 * i] = (sr * dr + si * di) / d;
        x[2 * i + 1] = (si * dr - sr * di) / d;
    }
    for (size_t i = m; i-- > 0;) {
        const double *lr = ar + i * m, *li = ai + i * m; /* column i of L: L(k, i), k > i */
        double sr = x[2 * i], si = x[2 * i + 1];
        for (size_t k = i + 1; k < m; k++) { /* s -= conj(L(k, i)) z_k */
            sr -= lr[k] * x[2 * k] + li[k] * x[2 * k + 1];
            si -= lr[k] * x[2 * k + 1] - li[k] * x[2 * k];
        }
        x[2 * i] = sr;
        x[2 * i + 1] = si;
    }
    for (size_t k = m; k-- > 0;) {
        size_t p = (size_t)piv[k];
        cplx t = b[k];
        b[k] = b[p];
        b[p] = t;
    }
}

