/* Eigenvalues of a real square matrix: balancing, reduction to Hessenberg form by stabilised
 * elementary similarity transformations, and the Francis double-shift QR algorithm (the
 * EISPACK balanc/elmhes/hqr sequence).  Only the eigenvalues are needed (max_pole_real,
 * stable).  a (n x n, row-major) is overwritten. */
#include "wheelset_core.h"

#include <float.h>
#include <math.h>

#define A_(i, j) a[(size_t)(i) * (size_t)n + (size_t)(j)]

static void balance(double *a, int n)
{
    const double radix = 2.0, sqrdx = radix * radix;
    int done = 0;
    while (!done) {
        done = 1;
        for (int i = 0; i < n; i++) {
            double r = 0.0, c = 0.0;
            for (int j = 0; j < n; j++)
                if (j != i) {
                    c += fabs(A_(j, i));
                    r += fabs(A_(i, j));
                }
            if (c != 0.0 && r != 0.0) {
                double g = r / radix, f = 1.0, s = c + r;
                while (c < g) {
                    f *= radix;
                    c *= sqrdx;
                }
                g = r * radix;
                while (c > g) {
                    f /= radix;
                    c /= sqrdx;
                }
                if ((c + r) / f < 0.95 * s) {
                    done = 0;
                    g = 1.0 / f;
                    for (int j = 0; j < n; j++)
                        A_(i, j) *= g;
                    for (int j = 0; j < n; j++)
                        A_(j, i) *= f;
                }
            }
        }
    }
}

static void hessenberg(double *a, int n)
{
    for (int m = 1; m < n - 1; m++) {
        double x = 0.0;
        int i = m;
        for (int j = m; j < n; j++)
            if (fabs(A_(j, m - 1)) > fabs(x)) {
                x = A_(j, m - 1);
                i = j;
            }
        if (i != m) {
            for (int j = m - 1; j < n; j++) {
                double t = A_(i, j);
                A_(i, j) = A_(m, j);
                A_(m, j) = t;
            }
            for (int j = 0; j < n; j++) {
                double t = A_(j, i);
                A_(j, i) = A_(j, m);
                A_(j, m) = t;
            }
        }
        if (x != 0.0)
            for (i = m + 1; i < n; i++) {
                double y = A_(i, m - 1);
                if (y != 0.0) {
                    y /= x;
                    A_(i, m - 1) = y;
                    for (int j = m; j < n; j++)
                        A_(i, j) -= y * A_(m, j);
                    for (int j = 0; j < n; j++)
                        A_(j, m) += y * A_(j, i);
                }
            }
    }
    for (int i = 2; i < n; i++) /* the multipliers are not part of the Hessenberg matrix */
        for (int j = 0; j < i - 1; j++)
            A_(i, j) = 0.0;
}

static double sign(double a, double b) { return b >= 0.0 ? fabs(a) : -fabs(a); }

/* Francis QR on the Hessenberg matrix (1-based indices below, as in EISPACK). */
#define H(i, j) A_((i) - 1, (j) - 1)
static int hqr(double *a, int n, double *wr, double *wi)
{
    int nn, m, l, k, j, its, i, mmin;
    double z = 0.0, y, x, w, v, u, t, s, r = 0.0, q = 0.0, p = 0.0, anorm = 0.0;
    for (i = 1; i <= n; i++)
        for (j = (i - 1 > 1 ? i - 1 : 1); j <= n; j++)
            anorm += fabs(H(i, j));
    nn = n;
    t = 0.0;
    while (nn >= 1) {
        its = 0;
        do {
            for (l = nn; l >= 2; l--) {
                s = fabs(H(l - 1, l - 1)) + fabs(H(l, l));
                if (s == 0.0)
                    s = anorm;
                if (fabs(H(l, l - 1)) <= DBL_EPSILON * s) {
                    H(l, l - 1) = 0.0;
                    break;
                }
            }
            x = H(nn, nn);
            if (l == nn) {
                wr[nn - 1] = x + t;
                wi[nn - 1] = 0.0;
                nn--;
            } else {
                y = H(nn - 1, nn - 1);
                w = H(nn, nn - 1) * H(nn - 1, nn);
                if (l == nn - 1) {
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + sign(z, p);
                        wr[nn - 2] = wr[nn - 1] = x + z;
                        if (z != 0.0)
                            wr[nn - 1] = x - w / z;
                        wi[nn - 2] = wi[nn - 1] = 0.0;
                    } else {
                        wr[nn - 2] = wr[nn - 1] = x + p;
                        wi[nn - 1] = z;
                        wi[nn - 2] = -z;
                    }
                    nn -= 2;
                } else {
                    if (its == 60)
                        return -1;
                    if (its == 10 || its == 20 || its == 40) { /* exceptional shift */
                        t += x;
                        for (i = 1; i <= nn; i++)
                            H(i, i) -= x;
                        s = fabs(H(nn, nn - 1)) + fabs(H(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    for (m = nn - 2; m >= l; m--) {
                        z = H(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / H(m + 1, m) + H(m, m + 1);
                        q = H(m + 1, m + 1) - z - r - s;
                        r = H(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s;
                        q /= s;
                        r /= s;
                        if (m == l)
                            break;
                        u = fabs(H(m, m - 1)) * (fabs(q) + fabs(r));
                        v = fabs(p) * (fabs(H(m - 1, m - 1)) + fabs(z) + fabs(H(m + 1, m + 1)));
                        if (u <= DBL_EPSILON * v)
                            break;
                    }
                    for (i = m + 2; i <= nn; i++) {
                        H(i, i - 2) = 0.0;
                        if (i != m + 2)
                            H(i, i - 3) = 0.0;
                    }
                    for (k = m; k <= nn - 1; k++) {
                        if (k != m) {
                            p = H(k, k - 1);
                            q = H(k + 1, k - 1);
                            r = 0.0;
                            if (k != nn - 1)
                                r = H(k + 2, k - 1);
                            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        if ((s = sign(sqrt(p * p + q * q + r * r), p)) != 0.0) {
                            if (k == m) {
                                if (l != m)
                                    H(k, k - 1) = -H(k, k - 1);
                            } else
                                H(k, k - 1) = -s * x;
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for (j = k; j <= nn; j++) {
                                p = H(k, j) + q * H(k + 1, j);
                                if (k != nn - 1) {
                                    p += r * H(k + 2, j);
                                    H(k + 2, j) -= p * z;
                                }
                                H(k + 1, j) -= p * y;
                                H(k, j) -= p * x;
                            }
                            mmin = nn < k + 3 ? nn : k + 3;
                            for (i = l; i <= mmin; i++) {
                                p = x * H(i, k) + y * H(i, k + 1);
                                if (k != nn - 1) {
                                    p += z * H(i, k + 2);
                                    H(i, k + 2) -= p * r;
                                }
                                H(i, k + 1) -= p * q;
                                H(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (l < nn - 1);
    }
    return 0;
}

int wsn_eigenvalues(double *a, int n, double *wr, double *wi)
{
    for (int i = 0; i < n * n; i++)
        if (!isfinite(a[i]))
            return -1;
    balance(a, n);
    hessenberg(a, n);
    return hqr(a, n, wr, wi);
}
