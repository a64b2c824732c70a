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
    doubles += 2 * ld * m + ld2 * n + 3 * WSN_VEC;
    return doubles * sizeof(double) + complexes * sizeof(double _Complex) + 4 * m * sizeof(int);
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
    w->Gi = aligned(p); p = w->Gi + w->ld2 * n;

    const double *pieces[8] = {md->B0, md->B_b11, md->B_lat, md->B_N, md->B_G,
                               md->K0, md->K_N, md->K_spin};
    for (int j = 0; j < 8; j++) {
        size_t i = 0;
        while (i < m * m && pieces[j][i] == 0.0)
            i++;
        w->zero_piece[j] = i == m * m;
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
}

/* ---- the model at an operating point ----------------------------------------------------------
 * Coordinates with M = I.  B and K are kept column by column (w->BK: the 2m columns of
 * [B K], each m long), so every product below is a sum of contiguous columns. */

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

int wsn_prepare(const wsn_model *md, wsn_work *w, double s0, double v, double rho, double A,
                int nonlinear)
{
    size_t m = (size_t)md->m, n = 2 * m;
    wsn_law law = md->law;
    law.rho = rho;
    wsn_adhesion(&law, s0, v, &w->mu0, &w->slope);
    w->b11 = md->normal_load * w->slope / v;
    double omega0 = md->spin_per_speed * v;
    const double *bp[4] = {md->B_b11, md->B_lat, md->B_N, md->B_G};
    double bc[4] = {w->b11, 1.0 / v, w->mu0, omega0};
    affine(w->BK, m * m, md->B0, 4, bp, bc, w->zero_piece + 1);
    const double *kp[2] = {md->K_N, md->K_spin};
    double kc[2] = {w->mu0, omega0 * omega0};
    affine(w->BK + m * m, m * m, md->K0, 2, kp, kc, w->zero_piece + 6);
    w->nonlinear = nonlinear;
    w->BKs = w->BK;
    if (nonlinear) { /* A0: without b11 and the mu0 normal-load terms, both in f_c (checked) */
        double bc0[4] = {0.0, 1.0 / v, 0.0, omega0}, kc0[2] = {0.0, omega0 * omega0};
        affine(w->BK0, m * m, md->B0, 4, bp, bc0, w->zero_piece + 1);
        affine(w->BK0 + m * m, m * m, md->K0, 2, kp, kc0, w->zero_piece + 6);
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
            s += (k ? bc[k - 1] : 1.0) * md->Bz0[(size_t)k * m + i];
        w->Bz[i] = s;
    }
    double F0 = w->mu0 * md->normal_load;
    double y0[WSN_OUTPUTS] = {0.0, s0, s0, F0, F0, 0.0, 0.0, 0.0, 0.0};
    memcpy(w->y0, y0, sizeof y0);
    w->s0 = s0;
    w->v = v;
    w->rho = rho;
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

/* ---- dense kernels (column-major, m rows) --------------------------------------------------------- */

/* y = sum_j cols[:, j] x[j], j < ncols (columns of ld >= m, the first m rows; four at a time,
 * so y is loaded and stored once per four columns). */
WSN_CLONES static void colsum(const double *cols, size_t ld, const double *x, size_t ncols,
                              double *restrict y, size_t m)
{
    size_t j = 0;
    memset(y, 0, m * sizeof(double));
    for (; j + 4 <= ncols; j += 4) {
        const double *c0 = cols + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
        for (size_t i = 0; i < m; i++)
            y[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
    }
    for (; j < ncols; j++) {
        const double xj = x[j], *c = cols + j * ld;
        for (size_t i = 0; i < m; i++)
            y[i] += c[i] * xj;
    }
}

/* ---- in-place Gauss-Jordan inverse ---------------------------------------------------------
 * Of an m x m matrix in columns of ld >= m rows, with partial pivoting; piv (m) records the row
 * interchanges.  Every update is a whole column, and a solve with the inverse is one colsum:
 * for the few dozen coordinates here that is several times faster than the two triangular
 * solves of an LU factorisation, whose short dependent loops cannot be vectorised; the step
 * makes five to fifty solves per factorisation.  Two pivots are eliminated per pass over the
 * matrix (the second pivot's column brought up to date first, so the pivots, and every
 * rounding, are those of one pivot at a time): half the loads and stores of the matrix; their
 * multipliers stay in their own columns until the end of the pass.  The step's matrices have ld a multiple of WSN_VEC (rows
 * past m zero, columns aligned to a vector): whole vectors then, without a remainder. */

#if defined(__GNUC__)
/* GCC's vector extension (also in mingw-w64 and clang): one AVX register, or two SSE2 ones */
typedef double wsn_v4 __attribute__((vector_size(WSN_VEC * sizeof(double)), aligned(8)));
#define VLOOP(q, rows) for (; q + WSN_VEC <= (rows); q += WSN_VEC)
#define V(p) (*(wsn_v4 *)((p) + q))
#define CV(p) (*(const wsn_v4 *)((p) + q))
#else
#define VLOOP(q, rows) for (; q + 1 <= (rows); q++)
#define V(p) ((p)[q])
#define CV(p) ((p)[q])
#endif

/* interchange rows i and p of column c */
WSN_INLINE void gj_swap(double *c, size_t i, size_t p)
{
    double t = c[i];
    c[i] = c[p];
    c[p] = t;
}

/* c -= x r (rows entries; row k of the multipliers x is not zeroed: the caller sets row k of
 * c after) */
WSN_INLINE void gj_one(double *restrict c, const double *restrict x, double r, size_t rows)
{
    size_t q = 0;
    VLOOP(q, rows) V(c) -= CV(x) * r;
    for (; q < rows; q++)
        c[q] -= x[q] * r;
}

/* c <- (c - x r) - y s */
WSN_INLINE void gj_two_rows(double *restrict c, const double *restrict x,
                               const double *restrict y, double r, double s, size_t rows)
{
    size_t q = 0;
    VLOOP(q, rows) V(c) = (V(c) - CV(x) * r) - CV(y) * s;
    for (; q < rows; q++)
        c[q] = (c[q] - x[q] * r) - y[q] * s;
}

/* Column c through steps k and k+1: multipliers x (step k, 1/pivot inv) and y (step k+1,
 * inv1), g = x[k+1].  Rows k and k+1 are set after the vector loop (what it leaves there is
 * not used: x[k] and y[k+1] are not zeroed), so no short store precedes its loads: (r - x[k] r)
 * with x[k] = 0 is r exactly. */
WSN_INLINE void gj_two(double *restrict c, const double *restrict x,
                          const double *restrict y, size_t k, double g, double inv,
                          double inv1, size_t rows)
{
    double r = c[k] * inv, s = (c[k + 1] - g * r) * inv1;
    gj_two_rows(c, x, y, r, s, rows);
    c[k] = r - y[k] * s;
    c[k + 1] = s;
}

/* four columns at once (x and y loaded once) */
WSN_INLINE void gj_two4(double *restrict c0, size_t ld, const double *restrict x,
                           const double *restrict y, size_t k, double g, double inv,
                           double inv1, size_t rows)
{
    double *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
    double r0 = c0[k] * inv, r1 = c1[k] * inv, r2 = c2[k] * inv, r3 = c3[k] * inv;
    double s0 = (c0[k + 1] - g * r0) * inv1, s1 = (c1[k + 1] - g * r1) * inv1,
           s2 = (c2[k + 1] - g * r2) * inv1, s3 = (c3[k + 1] - g * r3) * inv1;
    size_t q = 0;
    VLOOP(q, rows) {
        V(c0) = (V(c0) - CV(x) * r0) - CV(y) * s0;
        V(c1) = (V(c1) - CV(x) * r1) - CV(y) * s1;
        V(c2) = (V(c2) - CV(x) * r2) - CV(y) * s2;
        V(c3) = (V(c3) - CV(x) * r3) - CV(y) * s3;
    }
    for (; q < rows; q++) {
        c0[q] = (c0[q] - x[q] * r0) - y[q] * s0;
        c1[q] = (c1[q] - x[q] * r1) - y[q] * s1;
        c2[q] = (c2[q] - x[q] * r2) - y[q] * s2;
        c3[q] = (c3[q] - x[q] * r3) - y[q] * s3;
    }
    c0[k] = r0 - y[k] * s0;
    c1[k] = r1 - y[k] * s1;
    c2[k] = r2 - y[k] * s2;
    c3[k] = r3 - y[k] * s3;
    c0[k + 1] = s0;
    c1[k + 1] = s1;
    c2[k + 1] = s2;
    c3[k + 1] = s3;
}

/* Pivot row of column k from row k on (partial pivoting), rows k and p interchanged in every
 * column (a separate pass: interchanged inside the elimination pass, the short stores just
 * before the vector loads of their column would stall them), piv[k] set; -1 when the pivot
 * is zero (singular). */
WSN_INLINE int gj_pivot(double *a, int *piv, size_t m, size_t ld, size_t k)
{
    const double *c = a + k * ld;
    size_t p = k;
    for (size_t i = k + 1; i < m; i++)
        if (fabs(c[i]) > fabs(c[p]))
            p = i;
    piv[k] = (int)p;
    if (!(fabs(c[p]) > 0.0))
        return -1;
    if (p != k)
        for (size_t j = 0; j < m; j++)
            gj_swap(a + j * ld, k, p);
    return 0;
}

/* y = sum_j cols[:, j] x[j], j < ncols, for columns of ld rows (a multiple of WSN_VEC): all
 * ld rows of y, whole vectors (the arithmetic of colsum, row by row) */
WSN_CLONES static void colsum_padded(const double *cols, size_t ld, const double *x,
                                     size_t ncols, double *restrict y)
{
    size_t j = 0;
    memset(y, 0, ld * sizeof(double));
    for (; j + 8 <= ncols; j += 8) { /* two groups of four per pass: y loaded and stored once */
        const double *c0 = cols + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld,
                     *c4 = c3 + ld, *c5 = c4 + ld, *c6 = c5 + ld, *c7 = c6 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3], x4 = x[j + 4],
                     x5 = x[j + 5], x6 = x[j + 6], x7 = x[j + 7];
        size_t q = 0;
        VLOOP(q, ld) {
            V(y) += (CV(c0) * x0 + CV(c1) * x1) + (CV(c2) * x2 + CV(c3) * x3);
            V(y) += (CV(c4) * x4 + CV(c5) * x5) + (CV(c6) * x6 + CV(c7) * x7);
        }
    }
    for (; j + 4 <= ncols; j += 4) {
        const double *c0 = cols + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
        size_t q = 0;
        VLOOP(q, ld) V(y) += (CV(c0) * x0 + CV(c1) * x1) + (CV(c2) * x2 + CV(c3) * x3);
    }
    for (; j < ncols; j++) {
        const double xj = x[j], *c = cols + j * ld;
        size_t q = 0;
        VLOOP(q, ld) V(y) += CV(c) * xj;
    }
}

/* rows: ld where that is a multiple of WSN_VEC (the padding rows are zero and stay so), else
 * m.  The result is that of eliminating one pivot at a time, bit for bit. */
WSN_CLONES static int invert(double *a, int *piv, size_t m, size_t ld)
{
    size_t rows = ld % WSN_VEC ? m : ld, k = 0;
    for (; k + 2 <= m; k += 2) {
        size_t k1 = k + 1;
        double *x = a + k * ld, *y = a + k1 * ld; /* columns k and k+1: their multipliers */
        if (gj_pivot(a, piv, m, ld, k) != 0)
            return -1;
        double inv = 1.0 / x[k];
        double r = y[k] * inv; /* step k on column k+1, for its pivot */
        gj_one(y, x, r, rows);
        y[k] = r;
        if (gj_pivot(a, piv, m, ld, k1) != 0) /* (x interchanged with the rest) */
            return -1;
        double inv1 = 1.0 / y[k1], g = x[k1];
        size_t j = 0;
        for (; j + 4 <= m; j += 4)
            if (j <= k1 && k1 < j + 4) { /* (k is even: column k is in this block too) */
                for (size_t i = j; i < j + 4; i++)
                    if (i != k && i != k1)
                        gj_two(a + i * ld, x, y, k, g, inv, inv1, rows);
            } else
                gj_two4(a + j * ld, ld, x, y, k, g, inv, inv1, rows);
        for (; j < m; j++)
            if (j != k && j != k1)
                gj_two(a + j * ld, x, y, k, g, inv, inv1, rows);
        /* columns k and k+1: those of the identity through both steps (1 inv = inv exactly) */
        double s = (0.0 - g * inv) * inv1;
        for (size_t i = 0; i < rows; i++)
            x[i] = (0.0 - x[i] * inv) - y[i] * s;
        x[k] = inv - y[k] * s;
        x[k1] = s;
        for (size_t i = 0; i < rows; i++)
            y[i] = 0.0 - y[i] * inv1;
        y[k1] = inv1;
    }
    if (k < m) { /* odd m: the last pivot alone */
        double *x = a + k * ld;
        if (gj_pivot(a, piv, m, ld, k) != 0)
            return -1;
        double inv = 1.0 / x[k];
        for (size_t j = 0; j < m; j++) {
            if (j == k)
                continue;
            double *cj = a + j * ld;
            double r = cj[k] * inv;
            gj_one(cj, x, r, rows);
            cj[k] = r;
        }
        for (size_t i = 0; i < rows; i++)
            x[i] = 0.0 - x[i] * inv;
        x[k] = inv;
    }
    for (k = m; k-- > 0;) { /* undo the interchanges on the columns of the inverse */
        size_t p = (size_t)piv[k];
        if (p != k)
            for (size_t i = 0; i < m; i++) {
                double t = a[k * ld + i];
                a[k * ld + i] = a[p * ld + i];
                a[p * ld + i] = t;
            }
    }
    return 0;
}
#undef VLOOP
#undef V
#undef CV

/* (the clones' dispatchers stay inside the library: hidden like every non-FMI symbol) */
int wsn_invert(double *a, int *piv, size_t m, double *col)
{
    (void)col;
    return invert(a, piv, m, m);
}

void wsn_colsum(const double *cols, const double *x, size_t ncols, double *y, size_t m)
{
    colsum(cols, m, x, ncols, y, m);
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
        colsum(w->Gi, w->ld2, rhs, n, r, n);
        return;
    }
    colsum_padded(w->Kp, w->ld, r2, m, tmp);
    for (size_t i = 0; i < m; i++)
        rhs[i] = r1[i] + c * (fu[i] * tau - tmp[i]);
    colsum_padded(w->S, w->ld, rhs, m, tmp);
    for (size_t i = 0; i < m; i++) {
        r1[i] = tmp[i];
        r2[i] += c * tmp[i];
    }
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

int wsn_factorise(const wsn_model *md, wsn_work *w, double hs)
{
    size_t m = (size_t)md->m, k = m, ld = w->ld;
    double c = md->gamma * hs, *a = w->S;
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
    } else { /* the second-order form: I + c B + c^2 K (m x m) */
        iteration_matrix(a, w->Kp, w->BKs, w->BKs + m * m, c, m, ld);
    }
    for (size_t i = 0; i < k; i++)
        a[i * ld + i] += 1.0;
    if (invert(a, piv, k, ld) != 0)
        return -1;
    w->h_lu = hs;
    return 0;
}

/* One substep hs of the rational approximation, in place:
 * R(hs A_aug) [y; tau; 1] = sum_j c_j (I - gamma hs A_aug)^-j [y; tau; 1] for the forcing
 * Bin fu held (ramp = 0: tau = 1 throughout) or rising as t/hs from 0 (ramp = 1: the j-th
 * solve sees tau_j = j gamma, the exact action of the nilpotent part). */
void wsn_substep(const wsn_model *md, wsn_work *w, double *y, const double *fu, double hs,
                 int ramp)
{
    size_t n = 2 * (size_t)md->m;
    double c = md->gamma * hs, *acc = w->acc, *tmp = w->t2;
    const double *cf = md->fractions;
    memset(acc, 0, n * sizeof(double));
    for (int j = 0; j < md->order; j++) {
        solve_stage(md, w, y, fu, ramp ? (j + 1) * md->gamma : 1.0, c, tmp);
        for (size_t i = 0; i < n; i++)
            acc[i] += cf[j] * y[i];
    }
    memcpy(y, acc, n * sizeof(double));
}

/* One application of the step map to y (u held), in place: N substeps. */
static void step_map(const wsn_model *md, wsn_work *w, double *y, const double *fu, int N, double hs)
{
    for (int sub = 0; sub < N; sub++)
        wsn_substep(md, w, y, fu, hs, 0);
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

int wsn_step(const wsn_model *md, wsn_work *w, double *x, const double *u, double h)
{
    size_t m = (size_t)md->m, n = 2 * m, cols = n + WSN_INPUTS;
    double Nf = ceil(h / md->max_substep * (1.0 - 1e-12));
    int N = Nf < 1.0 ? 1 : (int)Nf;
    double hs = h / N, *y = w->t3;
    int same = w->cache_serial == w->serial && w->cache_h == h;
    if (same && w->cache_cols == cols) { /* inputs held: x <- Phi x + Gamma u */
        memcpy(w->y, x, n * sizeof(double));
        memcpy(w->y + n, u, WSN_INPUTS * sizeof(double));
        colsum(w->phi, n, w->y, cols, y, n);
    } else {
        if (w->h_lu != hs && wsn_factorise(md, w, hs) != 0)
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
    colsum(w->C, WSN_OUTPUTS, x, 2 * (size_t)md->m, y, WSN_OUTPUTS);
    for (int k = 0; k < WSN_OUTPUTS; k++)
        y[k] += w->y0[k];
    double f[2], s[2];
    if (w->nonlinear) { /* the full law at the actual slips (eq 23), wherever the slips are */
        wsn_wheel_forces(md, w, x, f, s);
        y[3] = w->y0[3] + f[0];
        y[4] = w->y0[4] + f[1];
    }
}

