/* The native runtime's core: adhesion law, the model at an operating point, the time step,
 * the outputs and the poles.  Method: docs/fmu.md, "The native FMU". */
#include "wheelset_core.h"

#include <math.h>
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
    size_t doubles = 3 * m * m + WSN_OUTPUTS * n + 6 * n + n * n + 2 * n;
    return doubles * sizeof(double) + m * sizeof(int);
}

void wsn_work_init(const wsn_model *md, wsn_work *w, void *memory)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *p = (double *)memory;
    memset(w, 0, sizeof *w);
    w->B = p; p += m * m;
    w->K = p; p += m * m;
    w->S = p; p += m * m;
    w->C = p; p += WSN_OUTPUTS * n;
    w->t1 = p; p += n;
    w->t2 = p; p += n;
    w->t3 = p; p += n;
    w->t4 = p; p += n;
    w->acc = p; p += n;
    w->y = p; p += n;
    w->A = p; p += n * n;
    w->wr = p; p += n;
    w->wi = p; p += n;
    w->piv = (int *)p;
}

/* ---- the model at an operating point ---------------------------------------------------------- */

static void affine(double *out, size_t len, const double *base, int k, const double *const *pieces,
                   const double *coef)
{
    for (size_t i = 0; i < len; i++) {
        double s = base[i];
        for (int j = 0; j < k; j++)
            s += coef[j] * pieces[j][i];
        out[i] = s;
    }
}

void wsn_prepare(const wsn_model *md, wsn_work *w, double s0, double v, double rho)
{
    size_t m = (size_t)md->m, n = 2 * m;
    wsn_law law = md->law;
    law.rho = rho;
    wsn_adhesion(&law, s0, v, &w->mu0, &w->slope);
    w->b11 = md->normal_load * w->slope / v;
    double omega0 = md->spin_per_speed * v;
    const double *bp[4] = {md->B_b11, md->B_lat, md->B_N, md->B_G};
    double bc[4] = {w->b11, 1.0 / v, w->mu0, omega0};
    affine(w->B, m * m, md->B0, 4, bp, bc);
    const double *kp[2] = {md->K_N, md->K_spin};
    double kc[2] = {w->mu0, omega0 * omega0};
    affine(w->K, m * m, md->K0, 2, kp, kc);
    double *C = w->C;
    memcpy(C, md->C_fixed, n * sizeof(double));
    for (size_t j = 0; j < 2 * n; j++) {
        C[n + j] = md->C_kin[j] / v;
        C[3 * n + j] = w->b11 * md->C_creep[j] + w->mu0 * md->C_normal[j];
    }
    memcpy(C + 5 * n, md->C_fixed + n, 4 * n * sizeof(double));
    double F0 = w->mu0 * md->normal_load;
    double y0[WSN_OUTPUTS] = {0.0, s0, s0, F0, F0, 0.0, 0.0, 0.0, 0.0};
    memcpy(w->y0, y0, sizeof y0);
    w->s0 = s0;
    w->v = v;
    w->rho = rho;
    w->valid = 1;
    w->h_lu = 0.0;
    w->poles_valid = 0;
}

/* ---- dense kernels (m x m, row-major) ----------------------------------------------------------- */

static void matvec(const double *A, const double *x, double *y, size_t m)
{
    for (size_t i = 0; i < m; i++) {
        const double *row = A + i * m;
        double s = 0.0;
        for (size_t j = 0; j < m; j++)
            s += row[j] * x[j];
        y[i] = s;
    }
}

static int lu_factor(double *a, int *piv, size_t m)
{
    for (size_t k = 0; k < m; k++) {
        size_t p = k;
        double big = fabs(a[k * m + k]);
        for (size_t i = k + 1; i < m; i++)
            if (fabs(a[i * m + k]) > big) {
                big = fabs(a[i * m + k]);
                p = i;
            }
        piv[k] = (int)p;
        if (!(big > 0.0))
            return -1;
        if (p != k)
            for (size_t j = 0; j < m; j++) {
                double t = a[k * m + j];
                a[k * m + j] = a[p * m + j];
                a[p * m + j] = t;
            }
        double inv = 1.0 / a[k * m + k];
        for (size_t i = k + 1; i < m; i++) {
            double l = a[i * m + k] * inv;
            a[i * m + k] = l;
            if (l != 0.0)
                for (size_t j = k + 1; j < m; j++)
                    a[i * m + j] -= l * a[k * m + j];
        }
    }
    return 0;
}

static void lu_solve(const double *a, const int *piv, double *b, size_t m)
{
    for (size_t k = 0; k < m; k++) {
        size_t p = (size_t)piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
    }
    for (size_t i = 1; i < m; i++) {
        double s = b[i];
        for (size_t j = 0; j < i; j++)
            s -= a[i * m + j] * b[j];
        b[i] = s;
    }
    for (size_t i = m; i-- > 0;) {
        double s = b[i];
        for (size_t j = i + 1; j < m; j++)
            s -= a[i * m + j] * b[j];
        b[i] = s / a[i * m + i];
    }
}

/* ---- the time step -------------------------------------------------------------------------------
 * x = [q'; q] advances over h with u held by N equal substeps of the L-stable rational
 * approximation R(z) = P(z) / (1 - gamma z)^k of exp(z) (order k), applied to the system
 * augmented by the constant input.  Every solve with (I - c A), c = gamma hs, reduces to one
 * with S = M + c B + c^2 K (m x m), factorised once per step. */

/* y <- hs (A y_in + Bin u t); y_in = [ya; yb] */
static void apply_a(const wsn_model *md, const wsn_work *w, const double *yin, const double *Fu,
                    double t, double hs, double *yout, double *tmp)
{
    size_t m = (size_t)md->m;
    const double *ya = yin, *yb = yin + m;
    double *r = tmp, *r2 = tmp + m;
    matvec(w->B, ya, r, m);
    matvec(w->K, yb, r2, m);
    for (size_t i = 0; i < m; i++)
        r[i] = Fu[i] * t - r[i] - r2[i];
    matvec(md->Minv, r, yout, m);
    for (size_t i = 0; i < m; i++) {
        yout[i] *= hs;
        yout[m + i] = hs * ya[i];
    }
}

/* r <- (I - c A)^{-1} (r + c Bin u tau) */
static void solve_stage(const wsn_model *md, wsn_work *w, double *r, const double *Fu, double tau,
                        double c, double *tmp)
{
    size_t m = (size_t)md->m;
    double *r1 = r, *r2 = r + m, *a = tmp, *k2 = tmp + m;
    matvec(md->M, r1, a, m);
    matvec(w->K, r2, k2, m);
    for (size_t i = 0; i < m; i++)
        a[i] += c * (Fu[i] * tau - k2[i]);
    lu_solve(w->S, w->piv, a, m);
    for (size_t i = 0; i < m; i++) {
        r1[i] = a[i];
        r2[i] += c * a[i];
    }
}

int wsn_step(const wsn_model *md, wsn_work *w, double *x, const double *u, double h)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double Nf = ceil(h / md->max_substep * (1.0 - 1e-12));
    int N = Nf < 1.0 ? 1 : (int)Nf;
    double hs = h / N, c = md->gamma * hs;
    if (w->h_lu != hs) {
        for (size_t i = 0; i < m * m; i++)
            w->S[i] = md->M[i] + c * w->B[i] + c * c * w->K[i];
        if (lu_factor(w->S, w->piv, m) != 0)
            return -1;
        w->h_lu = hs;
    }
    double *fu = w->t4; /* generalised input force F u (m entries) */
    for (size_t i = 0; i < m; i++) {
        double s = 0.0;
        for (int j = 0; j < WSN_INPUTS; j++)
            s += md->F[i * WSN_INPUTS + j] * u[j];
        fu[i] = s;
    }
    double *acc = w->acc, *y = w->y, *ynew = w->t1, *tmp = w->t2;
    memcpy(y, x, n * sizeof(double));
    for (int sub = 0; sub < N; sub++) {
        const double *p = md->numerator;
        for (size_t i = 0; i < n; i++)
            acc[i] = p[0] * y[i];
        double t = 1.0;
        for (int j = 1; j < md->order; j++) {
            apply_a(md, w, y, fu, t, hs, ynew, tmp);
            memcpy(y, ynew, n * sizeof(double));
            t = 0.0;
            for (size_t i = 0; i < n; i++)
                acc[i] += p[j] * y[i];
        }
        for (int j = 0; j < md->order; j++)
            solve_stage(md, w, acc, fu, p[0], c, tmp);
        memcpy(y, acc, n * sizeof(double));
    }
    double norm = 0.0;
    for (size_t i = 0; i < n; i++)
        norm += y[i] * y[i];
    if (!isfinite(norm))
        return -2;
    memcpy(w->t3, y, n * sizeof(double)); /* the new state, taken by the caller */
    return 0;
}

void wsn_outputs(const wsn_model *md, const wsn_work *w, const double *x, double *y)
{
    size_t n = 2 * (size_t)md->m;
    for (int k = 0; k < WSN_OUTPUTS; k++) {
        const double *row = w->C + k * n;
        double s = 0.0;
        for (size_t i = 0; i < n; i++)
            s += row[i] * x[i];
        y[k] = s + w->y0[k];
    }
}

/* ---- poles: eigenvalues of A = [[-M^-1 B, -M^-1 K], [I, 0]] ------------------------------------ */

int wsn_poles(const wsn_model *md, wsn_work *w)
{
    if (w->poles_valid)
        return 0;
    size_t m = (size_t)md->m, n = 2 * m;
    double *A = w->A;
    memset(A, 0, n * n * sizeof(double));
    for (size_t i = 0; i < m; i++)
        for (size_t j = 0; j < m; j++) {
            double sb = 0.0, sk = 0.0;
            for (size_t l = 0; l < m; l++) {
                sb += md->Minv[i * m + l] * w->B[l * m + j];
                sk += md->Minv[i * m + l] * w->K[l * m + j];
            }
            A[i * n + j] = -sb;
            A[i * n + m + j] = -sk;
        }
    for (size_t i = 0; i < m; i++)
        A[(m + i) * n + i] = 1.0;
    if (wsn_eigenvalues(A, (int)n, w->wr, w->wi) != 0)
        return -1;
    double mr = -INFINITY, big = 0.0;
    for (size_t i = 0; i < n; i++) {
        if (w->wr[i] > mr)
            mr = w->wr[i];
        double a = hypot(w->wr[i], w->wi[i]);
        if (a > big)
            big = a;
    }
    w->max_real = mr;
    w->stable = mr <= md->stability_tolerance * (big > 1.0 ? big : 1.0);
    w->poles_valid = 1;
    return 0;
}
