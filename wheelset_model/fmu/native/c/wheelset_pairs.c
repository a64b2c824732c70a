/* A tracked pole lost where two poles meet (wheelset_poles.c): found again next to its partner. */
#include "wheelset_core.h"

#include <complex.h>
#include <math.h>
#include <string.h>

typedef double complex cplx;

/* ---- a pole lost where two meet -------------------------------------------------------------------
 * Two candidates on one value: where two real poles meet and become a pair, the second is the
 * conjugate of the first; where a pair meets the real axis and splits, the second is the other
 * real pole nearby, found by inverse iteration next to the first with the first deflated
 * (distinct eigenpairs of l^2 M + l B + K satisfy w_a^H ((l_a + l_b) M + B) v_b = 0). */

void wsn_conjugate_candidate(const wsn_model *md, const wsn_pole *src, wsn_pole *dst)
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
    dst->exact = src->exact;
    dst->a_res = src->a_res;
    dst->a_rho2 = conj(src->a_rho2);
    dst->a_f2 = conj(src->a_f2);
    for (int j = 0; j < 5; j++) {
        dst->a_rt[j] = conj(src->a_rt[j]);
        dst->a_f1[j] = conj(src->a_f1[j]);
    }
    for (int j = 0; j < 3; j++)
        dst->a_tk[j] = src->a_tk[j];
    for (int j = 0; j < 8; j++)
        dst->pnorm[j] = src->pnorm[j];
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

int wsn_reseed_candidate(const wsn_model *md, wsn_work *w, const wsn_pole *keep, wsn_pole *lost)
{
    size_t m = (size_t)md->m;
    if (cimag(keep->lam) != 0.0) {
        wsn_conjugate_candidate(md, keep, lost);
        return 0;
    }
    if (w->ncand >= WSN_MAX_CANDIDATES) /* the scratch below is the last slot */
        return -1;
    wsn_ensure_bk(md, w); /* (deflated_g reads B) */
    double off = 1e-3 * (1.0 + cabs(keep->lam));
    cplx sigma = keep->lam + off, *gk = lost->Pv, *hk = lost->Pv + m;
    deflated_g(md, w, keep->lam + sigma, keep->v, gk, 0);
    deflated_g(md, w, keep->lam + sigma, keep->w, hk, 1);
    cplx dv = wsn_cdot(hk, keep->v, m), dw = wsn_cdot(keep->w, gk, m);
    if (cabs(dv) == 0.0 || cabs(dw) == 0.0)
        return -1;
    for (size_t i = 0; i < m; i++) {
        lost->v[i] = 1.0 + 0.37 * (double)(i % 11);
        lost->w[i] = 1.0 - 0.29 * (double)(i % 7);
    }
    wsn_q_factor(md, w, sigma);
    for (int it = 0; it < 5; it++) {
        cplx a = wsn_cdot(hk, lost->v, m) / dv, b = conj(wsn_cdot(lost->w, gk, m) / dw);
        for (size_t i = 0; i < m; i++) {
            lost->v[i] -= a * keep->v[i];
            lost->w[i] -= b * keep->w[i];
        }
        wsn_inverse_step(md, w, lost);
    }
    lost->lam = sigma;
    wsn_direct_update(md, w, lost); /* the value of the vectors found, the partner's */
    wsn_candidate_refine(md, w, lost, 2);
    return cabs(lost->lam - keep->lam) <= md->duplicate_tolerance * (1.0 + cabs(keep->lam)) ? -1 : 0;
}

