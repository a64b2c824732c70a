/* The model's matrices at an operating point (wsn_prepare, wheelset_core.c): B(p) and K(p),
 * affine in the model's pieces, and the iteration matrix I + c B + c^2 K of the time step
 * and its factorisation (wsn_factorise).  Split from wheelset_core.c; docs/fmu.md, "The native
 * FMU". */
#include "wheelset_core.h"

#include <string.h>

/* out = from + c0 p0 (+ c1 p1): in place when from is out */
WSN_INLINE void add_pieces(double *out, const double *from, size_t len, int two,
                              const double *restrict p0, double c0, const double *restrict p1,
                              double c1)
{
    if (from != out) {
        double *restrict o = out;
        const double *restrict f = from;
        if (two)
            for (size_t i = 0; i < len; i++)
                o[i] = (f[i] + c0 * p0[i]) + c1 * p1[i];
        else
            for (size_t i = 0; i < len; i++)
                o[i] = f[i] + c0 * p0[i];
    } else {
        double *restrict o = out;
        if (two)
            for (size_t i = 0; i < len; i++)
                o[i] = (o[i] + c0 * p0[i]) + c1 * p1[i];
        else
            for (size_t i = 0; i < len; i++)
                o[i] = o[i] + c0 * p0[i];
    }
}

/* out = base + sum_j coef[j] pieces[j] (each element summed in the order of the pieces), two
 * pieces per pass; a piece of zeros (none = 1: K_spin of a model without spin stiffness) adds
 * nothing and is left out. */
WSN_CLONES static void affine(double *out, size_t len, const double *base, int k,
                              const double *const *pieces, const double *coef,
                              const unsigned char *none)
{
    const double *p[8];
    double c[8];
    int n = 0;
    for (int j = 0; j < k && j < 8; j++)
        if (!none[j]) {
            p[n] = pieces[j];
            c[n++] = coef[j];
        }
    if (n == 0)
        memcpy(out, base, len * sizeof(double));
    for (int j = 0; j < n; j += 2)
        add_pieces(out, j ? out : base, len, j + 1 < n, p[j], c[j], j + 1 < n ? p[j + 1] : p[j],
                   j + 1 < n ? c[j + 1] : 0.0);
}

/* s = c B + c^2 K and kp = K, in columns of ld (zero rows past m) */
WSN_CLONES static void iteration_matrix(double *restrict s, double *restrict kp,
                                        const double *restrict B, const double *restrict K,
                                        double c, size_t m, size_t ld)
{
    for (size_t j = 0; j < m; j++) {
        for (size_t i = 0; i < m; i++) {
            double kij = K[j * m + i];
            s[j * ld + i] = c * B[j * m + i] + c * c * kij;
            kp[j * ld + i] = kij;
        }
        for (size_t i = m; i < ld; i++)
            s[j * ld + i] = kp[j * ld + i] = 0.0;
    }
}

/* s = s0 + sum_p cb[p] B_p + sum_p ck[p] K_p and kp = K0 + sum_p kk[p] K_p in one pass (s0
 * and the results in columns of ld, rows past m zero; the pieces m x m): four B and two K
 * slots, a slot not in use pointing at a piece in use with a zero coefficient (loaded from
 * the first level cache again, it adds zeros) */
WSN_CLONES static void direct(double *restrict s, double *restrict kp, const double *restrict s0,
                              const double *restrict k0, const double *const *bp,
                              const double *cb, const double *const *kq, const double *ck,
                              const double *kk, size_t m, size_t ld)
{
    const double f0 = cb[0], f1 = cb[1], f2 = cb[2], f3 = cb[3], c0 = ck[0], c1 = ck[1],
                 g0 = kk[0], g1 = kk[1];
    for (size_t j = 0; j < m; j++) {
        double *restrict sc = s + j * ld, *restrict kc = kp + j * ld;
        const double *s0c = s0 + j * ld, *k0c = k0 + j * m, *b0 = bp[0] + j * m,
                     *b1 = bp[1] + j * m, *b2 = bp[2] + j * m, *b3 = bp[3] + j * m,
                     *q0 = kq[0] + j * m, *q1 = kq[1] + j * m;
        for (size_t i = 0; i < m; i++) {
            double a0 = q0[i], a1 = q1[i];
            sc[i] = (((s0c[i] + f0 * b0[i]) + f1 * b1[i]) + (f2 * b2[i] + f3 * b3[i])) +
                    (c0 * a0 + c1 * a1);
            kc[i] = (k0c[i] + g0 * a0) + g1 * a1;
        }
        for (size_t i = m; i < ld; i++)
            sc[i] = kc[i] = 0.0;
    }
}

/* The entry points: plain functions (the clones' dispatchers stay inside the library) */
void wsn_affine(double *out, size_t len, const double *base, int k, const double *const *pieces,
                const double *coef, const unsigned char *none)
{
    affine(out, len, base, k, pieces, coef, none);
}

void wsn_iteration_matrix(double *s, double *kp, const double *B, const double *K, double c,
                          size_t m, size_t ld)
{
    iteration_matrix(s, kp, B, K, c, m, ld);
}

void wsn_ensure_bk(const wsn_model *md, wsn_work *w)
{
    if (w->bk_ready)
        return;
    size_t m = (size_t)md->m;
    const double *bp[4] = {md->B_b11, md->B_lat, md->B_N, md->B_G};
    const double *kp[2] = {md->K_N, md->K_spin};
    double tb[5], tk[3]; /* 1 and the pieces' coefficients */
    wsn_coefficients(md, w, tb, tk);
    affine(w->BK, m * m, md->B0, 4, bp, tb + 1, w->zero_piece + 1);
    affine(w->BK + m * m, m * m, md->K0, 2, kp, tk + 1, w->zero_piece + 6);
    w->bk_ready = 1;
}

void wsn_direct_iteration(const wsn_model *md, wsn_work *w, double c)
{
    size_t m = (size_t)md->m, ld = w->ld;
    if (w->s0_c != c) { /* I + c B0 + c^2 K0 (kp: scratch, written again below) */
        iteration_matrix(w->S0, w->Kp, md->B0, md->K0, c, m, ld);
        for (size_t i = 0; i < m; i++)
            w->S0[i * ld + i] += 1.0;
        w->s0_c = c;
    }
    const double *all_b[4] = {md->B_b11, md->B_lat, md->B_N, md->B_G};
    const double *all_k[2] = {md->K_N, md->K_spin}, *bp[4], *kq[2];
    double cb[4] = {0.0}, ck[2] = {0.0}, kk[2] = {0.0}, tb[5], tk[3];
    int nb = 0, nk = 0;
    wsn_coefficients(md, w, tb, tk); /* 1 and the pieces' coefficients */
    for (int j = 0; j < 4; j++)
        if (!w->zero_piece[1 + j]) {
            bp[nb] = all_b[j];
            cb[nb++] = c * tb[1 + j];
        }
    for (int j = 0; j < 2; j++)
        if (!w->zero_piece[6 + j]) {
            kq[nk] = all_k[j];
            ck[nk] = c * c * tk[1 + j];
            kk[nk++] = tk[1 + j];
        }
    for (int j = nb; j < 4; j++) /* the slots not in use: zeros times a piece read already */
        bp[j] = nb ? bp[0] : md->B0;
    for (int j = nk; j < 2; j++)
        kq[j] = nk ? kq[0] : md->K0;
    direct(w->S, w->Kp, w->S0, md->K0, bp, cb, kq, ck, kk, m, ld);
}

int wsn_factorise(const wsn_model *md, wsn_work *w, double c, int solves)
{
    int lu = w->visc <= 0.0 && solves < WSN_LU_SOLVES;
    if (w->h_lu == c && w->lu == lu)
        return 0;
    size_t m = (size_t)md->m, k = m, ld = w->ld;
    double *a = w->S;
    int *piv = w->piv;
    if (w->visc > 0.0) { /* the general system: I - c Ag (2m x 2m) */
        k = 2 * m;
        ld = w->ld2;
        a = w->Gi;
        piv = w->gpiv;
        for (size_t j = 0; j < k; j++) {
            for (size_t i = 0; i < k; i++)
                a[j * ld + i] = -c * w->Ag[j * k + i];
            for (size_t i = k; i < ld; i++)
                a[j * ld + i] = 0.0;
        }
    } else if (!w->nonlinear) { /* the linear step: I + c B(p) + c^2 K(p) from the pieces */
        wsn_direct_iteration(md, w, c);
        k = 0; /* (the identity is in it) */
    } else { /* the second-order form: I + c B + c^2 K (m x m) */
        wsn_iteration_matrix(a, w->Kp, w->BKs, w->BKs + m * m, c, m, ld);
    }
    for (size_t i = 0; i < k; i++)
        a[i * ld + i] += 1.0;
    k = w->visc > 0.0 ? 2 * m : m;
    if (lu ? wsn_lu_factor(a, w->Li, w->perm, piv, m, ld, w->lu_x, w->lu_y)
           : wsn_dense_invert(a, piv, k, ld))
        return -1;
    w->lu = lu;
    w->h_lu = c;
    return 0;
}
