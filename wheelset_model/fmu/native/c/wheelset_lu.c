/* The iteration matrix's factorisation for the time step (wheelset_core.c): P S = L U with
 * partial pivoting, the coordinates in two blocks (h = the first, a whole number of vectors):
 *
 *     L = [L11 0; L21 L22],  U = [U11 U12; 0 U22],
 *
 * with the four diagonal blocks' triangles inverted, so that a solve is six products in whole
 * vectors and no substitution:  y1 = L11^-1 b1,  y2 = L22^-1 (b2 - L21 y1),  x2 = U22^-1 y2,
 * x1 = U11^-1 (y1 - U12 x2).  The factorisation costs m^3/3 multiply-adds and the four
 * triangles' inverses m^3/24, against m^3 for the Gauss-Jordan inverse (wheelset_dense.c), and
 * a solve the m^2 of a product with the inverse.  Measured: docs/fmu.md, "The native FMU".
 * Columns of ld rows, ld a multiple of WSN_VEC with the rows past m zero (wsn_padded). */
#include "wheelset_core.h"

#include <math.h>
#include <string.h>

/* the few vectors product() zeroes are stored in the loop, not by a call to memset (GCC turns
 * the loop into one) */
#if defined(__GNUC__) && !defined(__clang__)
#define WSN_NO_MEMSET __attribute__((optimize("no-tree-loop-distribute-patterns")))
#else
#define WSN_NO_MEMSET
#endif

#if defined(__GNUC__)
typedef double wsn_v4 __attribute__((vector_size(WSN_VEC * sizeof(double)), aligned(8)));
#define VLOOP(q, rows) for (; q + WSN_VEC <= (rows); q += WSN_VEC)
#define V(p) (*(wsn_v4 *)((p) + q))
#define CV(p) (*(const wsn_v4 *)((p) + q))
#else
#define VLOOP(q, rows) for (; q + 1 <= (rows); q++)
#define V(p) ((p)[q])
#define CV(p) ((p)[q])
#endif

/* the first block: half the coordinates, rounded up to whole vectors (m when that is all) */
static size_t split(size_t m)
{
    size_t h = wsn_padded((m + 1) / 2);
    return h < m ? h : m;
}

/* Pivot of column k from row k on; rows k and p interchanged in every column; -1: zero pivot */
WSN_INLINE int lu_pivot(double *a, int *piv, size_t m, size_t ld, size_t k)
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
        for (size_t j = 0; j < m; j++) {
            double *cj = a + j * ld, t = cj[k];
            cj[k] = cj[p];
            cj[p] = t;
        }
    return 0;
}

/* Steps k and k+1 of the elimination on the columns past k+1, in one pass over them: c <- (c -
 * x r) - y s with x, y the multipliers of the two steps copied into xm, ym with zeros in the
 * rows above them, so that every column is updated in whole vectors from an aligned row q0
 * (the zeros leave the rows of U as they are, exactly). */
WSN_INLINE void lu_update(double *a, size_t m, size_t ld, size_t k, const double *restrict xm,
                          const double *restrict ym)
{
    size_t k1 = k + 1, q0 = k & ~(size_t)(WSN_VEC - 1), j = k1 + 1;
    double g = a[k * ld + k1];
    for (; j + 4 <= m; j += 4) {
        double *c0 = a + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
        double r0 = c0[k], r1 = c1[k], r2 = c2[k], r3 = c3[k];
        double s0 = c0[k1] - g * r0, s1 = c1[k1] - g * r1, s2 = c2[k1] - g * r2,
               s3 = c3[k1] - g * r3;
        size_t q = q0;
        VLOOP(q, ld) {
            V(c0) = (V(c0) - CV(xm) * r0) - CV(ym) * s0;
            V(c1) = (V(c1) - CV(xm) * r1) - CV(ym) * s1;
            V(c2) = (V(c2) - CV(xm) * r2) - CV(ym) * s2;
            V(c3) = (V(c3) - CV(xm) * r3) - CV(ym) * s3;
        }
    }
    for (; j < m; j++) {
        double *c0 = a + j * ld;
        double r0 = c0[k], s0 = c0[k1] - g * r0;
        size_t q = q0;
        VLOOP(q, ld) V(c0) = (V(c0) - CV(xm) * r0) - CV(ym) * s0;
    }
}

/* P a = L U in place (unit L below the diagonal, U on and above); piv: the interchanges */
WSN_INLINE int lu(double *a, int *piv, size_t m, size_t ld, double *restrict xm,
                  double *restrict ym)
{
    size_t k = 0;
    for (; k + 2 <= m; k += 2) {
        size_t k1 = k + 1, q0 = k & ~(size_t)(WSN_VEC - 1);
        double *x = a + k * ld, *y = a + k1 * ld;
        if (lu_pivot(a, piv, m, ld, k) != 0)
            return -1;
        double inv = 1.0 / x[k], r = y[k];
        for (size_t i = k1; i < m; i++)
            x[i] *= inv;
        for (size_t i = k1; i < m; i++) /* step k on column k+1, for its pivot */
            y[i] -= x[i] * r;
        if (lu_pivot(a, piv, m, ld, k1) != 0) /* (x interchanged with the rest) */
            return -1;
        double inv1 = 1.0 / y[k1];
        for (size_t i = k1 + 1; i < m; i++)
            y[i] *= inv1;
        for (size_t i = q0; i < ld; i++) {
            xm[i] = i >= k1 && i < m ? x[i] : 0.0;
            ym[i] = i > k1 && i < m ? y[i] : 0.0;
        }
        lu_update(a, m, ld, k, xm, ym);
    }
    return k < m ? lu_pivot(a, piv, m, ld, k) : 0; /* odd m: the last pivot alone */
}

/* o1 = sum_{k in [k0, k1)} cols[q.., k] x1[k] and o2 the same with x2, over the WSN_VEC rows
 * from q: each column loaded once for both, the sums in registers (two chains each) */
WSN_INLINE void row_sums(const double *cols, size_t ld, const double *x1, const double *x2,
                         size_t k0, size_t k1, size_t q, double *restrict o1, double *restrict o2)
{
#if defined(__GNUC__)
    wsn_v4 a0 = {0.0}, a1 = {0.0}, b0 = {0.0}, b1 = {0.0};
    size_t k = k0;
    for (; k + 2 <= k1; k += 2) {
        wsn_v4 c = *(const wsn_v4 *)(cols + k * ld + q);
        wsn_v4 d = *(const wsn_v4 *)(cols + (k + 1) * ld + q);
        a0 += c * x1[k];
        b0 += c * x2[k];
        a1 += d * x1[k + 1];
        b1 += d * x2[k + 1];
    }
    if (k < k1) {
        wsn_v4 c = *(const wsn_v4 *)(cols + k * ld + q);
        a0 += c * x1[k];
        b0 += c * x2[k];
    }
    *(wsn_v4 *)(o1 + q) = a0 + a1;
    *(wsn_v4 *)(o2 + q) = b0 + b1;
#else
    for (size_t i = q; i < q + WSN_VEC; i++) {
        double s = 0.0, t = 0.0;
        for (size_t k = k0; k < k1; k++) {
            s += cols[k * ld + i] * x1[k];
            t += cols[k * ld + i] * x2[k];
        }
        o1[i] = s;
        o2[i] = t;
    }
#endif
}

/* Y's diagonal block [o, o+s) = that block of L^-1 (unit lower, zeros above the diagonal;
 * Y zero there before): Y[:, j] = e_j - sum_{k > j} Y[:, k] L[k, j], two columns j and
 * i = j - 1 at a time (the sums over k > j shared, then Y[:, j] L[j, i] added), row vector
 * by row vector (only the k that reach the vector's rows). */
WSN_INLINE void lower_inverse(const double *a, size_t ld, size_t o, size_t s, double *Y)
{
    size_t e = o + s, rows = wsn_padded(e);
    for (size_t j = e; j-- > o;) {
        size_t i = j > o ? j - 1 : j; /* j = o alone: i = j, computed twice */
        double *y = Y + j * ld, *z = Y + i * ld;
        const double *l = a + j * ld, *li = a + i * ld;
        size_t q0 = i & ~(size_t)(WSN_VEC - 1);
        for (size_t q = q0; q < rows; q += WSN_VEC)
            row_sums(Y, ld, l, li, j + 1, q + WSN_VEC < e ? q + WSN_VEC : e, q, y, z);
        for (size_t r = q0; r <= j; r++)
            y[r] = 0.0;
        for (size_t r = j + 1; r < e; r++)
            y[r] = -y[r];
        y[j] = 1.0;
        if (i != j) {
            double lj = li[j];
            for (size_t r = q0; r <= i; r++)
                z[r] = 0.0;
            for (size_t r = j; r < e; r++)
                z[r] = -(z[r] + y[r] * lj);
            z[i] = 1.0;
            j = i;
        }
    }
}

/* a's diagonal block [o, o+s) of U replaced by its inverse (zeros below its diagonal already):
 * X[o:j, j] = -(X[o:j, o:j] U[o:j, j]) / U[j, j], two columns j and i = j + 1 at a time (the
 * sums over k < j shared, then X[:, j] U[j, i] added).  t, t2: ld of scratch each. */
WSN_INLINE void upper_inverse(double *a, size_t ld, size_t o, size_t s, double *restrict t,
                              double *restrict t2)
{
    size_t e = o + s;
    for (size_t j = o; j < e; j++) {
        size_t i = j + 1 < e ? j + 1 : j;
        double *u = a + j * ld, *ui = a + i * ld, d = 1.0 / u[j];
        for (size_t q = o; q < wsn_padded(j + 1); q += WSN_VEC) /* (row j: 0) */
            row_sums(a, ld, u, ui, q, j, q, t, t2);
        for (size_t r = o; r < j; r++)
            u[r] = -t[r] * d;
        u[j] = d;
        if (i != j) {
            double uj = ui[j], di = 1.0 / ui[i];
            for (size_t r = o; r <= j; r++)
                ui[r] = -(t2[r] + u[r] * uj) * di;
            ui[i] = di;
            j = i;
        }
    }
}

/* y[lo, hi) = sum_{j in [j0, j1)} Z[:, j] x[j]; shape 0: a full block, 1: a lower triangle (a
 * group of columns from j reaches the rows from j on), 2: an upper one (up to j + 1) */
WSN_INLINE void product(const double *Z, size_t ld, const double *x, size_t j0, size_t j1,
                        int shape, size_t lo, size_t hi, double *restrict y)
{
    { /* (a few whole vectors: lo and hi are multiples of WSN_VEC; stored here, no call) */
        size_t q = lo;
        VLOOP(q, hi) V(y) = (wsn_v4){0.0};
    }
    size_t j = j0;
    for (; j + 8 <= j1; j += 8) {
        size_t a = shape == 1 ? j : lo, b = shape == 2 ? wsn_padded(j + 8) : hi, q = a;
        const double *c0 = Z + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld,
                     *c4 = c3 + ld, *c5 = c4 + ld, *c6 = c5 + ld, *c7 = c6 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3], x4 = x[j + 4],
                     x5 = x[j + 5], x6 = x[j + 6], x7 = x[j + 7];
        VLOOP(q, b < hi ? b : hi)
            V(y) += ((CV(c0) * x0 + CV(c1) * x1) + (CV(c2) * x2 + CV(c3) * x3)) +
                    ((CV(c4) * x4 + CV(c5) * x5) + (CV(c6) * x6 + CV(c7) * x7));
    }
    for (; j + 4 <= j1; j += 4) {
        size_t a = shape == 1 ? j : lo, b = shape == 2 ? wsn_padded(j + 4) : hi, q = a;
        const double *c0 = Z + j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
        VLOOP(q, b < hi ? b : hi)
            V(y) += (CV(c0) * x0 + CV(c1) * x1) + (CV(c2) * x2 + CV(c3) * x3);
    }
    for (; j < j1; j++) {
        size_t a = shape == 1 ? j & ~(size_t)(WSN_VEC - 1) : lo;
        size_t b = shape == 2 ? wsn_padded(j + 1) : hi, q = a;
        const double *c0 = Z + j * ld, x0 = x[j];
        VLOOP(q, b < hi ? b : hi) V(y) += CV(c0) * x0;
    }
}

/* a (m x m, columns of ld) -> [U11^-1 U12; 0 U22^-1] in place, Y = [L11^-1 0; L21 L11^-1
 * L22^-1],
 * perm: row i of P a is row perm[i] of a.  piv: m; xm, ym: ld each.  0, or -1 (singular). */
WSN_CLONES WSN_NO_MEMSET static int factor(double *a, double *Y, int *perm, int *piv, size_t m, size_t ld,
                             double *restrict xm, double *restrict ym)
{
    if (lu(a, piv, m, ld, xm, ym) != 0)
        return -1;
    for (size_t i = 0; i < m; i++)
        perm[i] = (int)i;
    for (size_t i = 0; i < m; i++) {
        int t = perm[i];
        perm[i] = perm[piv[i]];
        perm[piv[i]] = t;
    }
    size_t h = split(m);
    memset(Y, 0, ld * m * sizeof(double));
    lower_inverse(a, ld, 0, h, Y);
    lower_inverse(a, ld, h, m - h, Y);
    for (size_t j = 0; j < h; j++) { /* L21 L11^-1, column j: sum_{k >= j} L21[:, k] Y[k, j] */
        memcpy(xm, Y + j * ld, h * sizeof(double));
        product(a, ld, xm, j, h, 0, h, ld, Y + j * ld);
    }
    for (size_t j = 0; j < m; j++) /* U alone in a */
        for (size_t i = j + 1; i < m; i++)
            a[j * ld + i] = 0.0;
    upper_inverse(a, ld, 0, h, xm, ym);
    upper_inverse(a, ld, h, m - h, xm, ym);
    return 0;
}

/* x = U^-1 L^-1 b (b = P rhs, m entries) with the factors of `factor`; t: ld of scratch */
WSN_CLONES WSN_NO_MEMSET static void apply(const double *X, const double *Y, size_t m, size_t ld,
                             const double *b, double *restrict t, double *restrict x)
{
    size_t h = split(m);
    product(Y, ld, b, 0, h, 1, 0, ld, x); /* [y1; L21 y1] */
    if (h == m) { /* one block */
        product(X, ld, x, 0, m, 2, 0, ld, t);
        memcpy(x, t, ld * sizeof(double));
        return;
    }
    for (size_t i = h; i < m; i++)
        x[i] = b[i] - x[i];
    product(Y, ld, x, h, m, 1, h, ld, t);  /* y2 */
    product(X, ld, t, h, m, 2, h, ld, x);  /* x2 */
    product(X, ld, x, h, m, 0, 0, h, t);   /* U12 x2 */
    for (size_t i = 0; i < h; i++)
        t[i] = x[i] - t[i];
    product(X, ld, t, 0, h, 2, 0, h, x);   /* x1 */
}
#undef VLOOP
#undef V
#undef CV

int wsn_lu_factor(double *a, double *Y, int *perm, int *piv, size_t m, size_t ld, double *xm,
                  double *ym)
{
    return factor(a, Y, perm, piv, m, ld, xm, ym);
}

void wsn_lu_apply(const double *X, const double *Y, size_t m, size_t ld, const double *b,
                  double *t, double *out)
{
    apply(X, Y, m, ld, b, t, out);
}
