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
int wsn_q_factor(const wsn_model *md, wsn_work *w, cplx l) { return factor(md, w, l); }
int wsn_pq_factor(const wsn_model *md, wsn_work *w) { return pq_lu(w, (size_t)md->m); }

static cplx q_at(const wsn_work *w, size_t m, size_t i, size_t j)
{
    return w->pq[j * m + i] + I * w->pq[m * m + j * m + i];
}

/* b <- Q^{-1} b (trans = 0) or Q^{-H} b (trans = 1) with the factors of q_factor */
void wsn_q_solve(const wsn_model *md, const wsn_work *w, cplx *b, int trans)
{
    size_t m = (size_t)md->m;
    const int *piv = w->pq_piv;
    if (!trans) {
        for (size_t k = 0; k < m; k++) {
            size_t p = (size_t)piv[k];
            cplx t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (size_t j = 0; j < m; j++)
            for (size_t i = j + 1; i < m; i++)
                b[i] -= q_at(w, m, i, j) * b[j];
        for (size_t j = m; j-- > 0;) {
            b[j] /= q_at(w, m, j, j);
            for (size_t i = 0; i < j; i++)
                b[i] -= q_at(w, m, i, j) * b[j];
        }
        return;
    }
    /* Q^H = U^H L^H P: solve U^H y = b, L^H z = y, then undo the row exchanges */
    for (size_t i = 0; i < m; i++) {
        cplx s = b[i];
        for (size_t k = 0; k < i; k++)
            s -= conj(q_at(w, m, k, i)) * b[k];
        b[i] = s / conj(q_at(w, m, i, i));
    }
    for (size_t i = m; i-- > 0;) {
        cplx s = b[i];
        for (size_t k = i + 1; k < m; k++)
            s -= conj(q_at(w, m, k, i)) * b[k];
        b[i] = s;
    }
    for (size_t k = m; k-- > 0;) {
        size_t p = (size_t)piv[k];
        cplx t = b[k];
        b[k] = b[p];
        b[p] = t;
    }
}

