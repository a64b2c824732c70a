/* The model's matrices at an operating point (wsn_prepare, wheelset_core.c): B(p) and K(p),
 * affine in the model's pieces, and the iteration matrix I + c B + c^2 K of the time step
 * (wsn_factorise).  Split from wheelset_core.c; docs/fmu.md, "The native FMU". */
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
