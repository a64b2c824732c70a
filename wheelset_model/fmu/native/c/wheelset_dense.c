/* The native runtime's dense kernels (column-major, the few dozen rows of the reduced model):
 * column sums and the in-place Gauss-Jordan inverse the time step solves with.  Split from
 * wheelset_core.c, which calls them; docs/fmu.md, "The native FMU". */
#include "wheelset_core.h"

#include <math.h>
#include <string.h>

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
 * interchanges.  Every update is a whole column, and a solve with the inverse is one colsum: for
 * the few dozen coordinates here several times faster than the two triangular solves of an LU
 * factorisation, whose short dependent loops cannot be vectorised.  The inverse costs three times
 * the factorisation's multiply-adds, so a step of few solves per factorisation takes the LU
 * factors in blocks instead (wheelset_lu.c; wsn_factorise chooses).  Two pivots are eliminated per
 * pass over the matrix (the second pivot's column brought up to date first, so the pivots, and
 * every rounding, are those of one pivot at a time): half the loads and stores of the matrix;
 * their multipliers stay in their own columns until the end of the pass.  The step's matrices have
 * ld a multiple of WSN_VEC (rows past m zero, columns aligned to a vector): whole vectors then,
 * without a remainder. */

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
    if (ncols < 8)
        memset(y, 0, ld * sizeof(double));
    for (; j + 8 <= ncols; j += 8) { /* two groups of four per pass: y loaded and stored once */
        const double *c0 = cols + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld,
                     *c4 = c3 + ld, *c5 = c4 + ld, *c6 = c5 + ld, *c7 = c6 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3], x4 = x[j + 4],
                     x5 = x[j + 5], x6 = x[j + 6], x7 = x[j + 7];
        size_t q = 0;
        if (j == 0) /* the first pass sets y (0 + the sum: the same bits) */
            VLOOP(q, ld) {
                V(y) = (CV(c0) * x0 + CV(c1) * x1) + (CV(c2) * x2 + CV(c3) * x3);
                V(y) += (CV(c4) * x4 + CV(c5) * x5) + (CV(c6) * x6 + CV(c7) * x7);
            }
        else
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

/* The entry points: plain functions, so that the clones' dispatchers stay inside the library
 * (hidden like every non-FMI symbol; a cloned function's own symbol would be exported). */
void wsn_dense_colsum(const double *cols, size_t ld, const double *x, size_t ncols,
                      double *restrict y, size_t m)
{
    colsum(cols, ld, x, ncols, y, m);
}

void wsn_dense_colsum_padded(const double *cols, size_t ld, const double *x, size_t ncols,
                             double *restrict y)
{
    colsum_padded(cols, ld, x, ncols, y);
}

int wsn_dense_invert(double *a, int *piv, size_t m, size_t ld)
{
    return invert(a, piv, m, ld);
}

int wsn_invert(double *a, int *piv, size_t m, double *col)
{
    (void)col;
    return invert(a, piv, m, m);
}

void wsn_colsum(const double *cols, const double *x, size_t ncols, double *y, size_t m)
{
    colsum(cols, m, x, ncols, y, m);
}
