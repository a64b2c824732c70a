/* One tracked pole of the quadratic eigenproblem (wheelset_poles.c tracks them all): the
 * products of the model's pieces with its vectors, its two-sided Rayleigh functional and
 * residual bound at a new operating point, and its refinement by inverse iteration.  The
 * deflated Q~(l) and the notation: wheelset_poles.c; docs/fmu.md, "The native FMU". */
#include "wheelset_core.h"

#include <complex.h>
#include <math.h>
#include <string.h>

typedef double complex cplx;

/* |z|^2: the comparisons of distances below without a hypot each */
static double abs2(cplx z) { return creal(z) * creal(z) + cimag(z) * cimag(z); }

#define NB 5 /* B pieces: B0, b11, 1/v, mu0, omega0 */
#define NK 3 /* K pieces: K0, mu0, omega0^2 */

void wsn_coefficients(const wsn_model *md, const wsn_work *w, double tb[5], double tk[3])
{
    double omega0 = md->spin_per_speed * w->v;
    tb[0] = 1.0;
    tb[1] = w->b11;
    tb[2] = 1.0 / w->v;
    tb[3] = w->mu0;
    tb[4] = omega0;
    tk[0] = 1.0;
    tk[1] = w->mu0;
    tk[2] = omega0 * omega0;
}

WSN_INLINE const double *piece(const wsn_model *md, int j)
{
    const double *p[NB + NK] = {md->B0, md->B_b11, md->B_lat, md->B_N, md->B_G,
                                md->K0, md->K_N, md->K_spin};
    return p[j];
}

/* y = X v for a real column-major m x m X and complex v */
WSN_INLINE void cmatvec(const double *X, const cplx *v, cplx *y, size_t m)
{
    for (size_t i = 0; i < m; i++)
        y[i] = 0.0;
    for (size_t j = 0; j < m; j++) {
        const double *c = X + j * m;
        cplx vj = v[j];
        for (size_t i = 0; i < m; i++)
            y[i] += c[i] * vj;
    }
}

cplx wsn_cdot(const cplx *a, const cplx *b, size_t m) /* a^H b */
{
    cplx s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += conj(a[i]) * b[i];
    return s;
}

double wsn_cnorm(const cplx *a, size_t m)
{
    double s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += creal(a[i]) * creal(a[i]) + cimag(a[i]) * cimag(a[i]);
    return sqrt(s);
}

/* ---- one candidate ----------------------------------------------------------------------------- */

/* Pv[j] = X_j v for every piece (a piece of zeros: zeros) */
WSN_CLONES static void piece_products(const wsn_model *md, const unsigned char *zero,
                                      const cplx *v, cplx *Pv)
{
    size_t m = (size_t)md->m;
    for (int j = 0; j < NB + NK; j++) {
        cplx *y = Pv + (size_t)j * m;
        if (zero[j])
            for (size_t i = 0; i < m; i++)
                y[i] = 0.0;
        else
            cmatvec(piece(md, j), v, y, m);
    }
}

/* Products of every piece with the candidate's vectors: Pv[j] = X_j v, s[j] = w^H X_j v. */
void wsn_candidate_products(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    piece_products(md, w->zero_piece, c->v, c->Pv);
    for (int j = 0; j < NB + NK; j++) {
        c->s[j] = wsn_cdot(c->w, c->Pv + (size_t)j * m, m);
        c->pnorm[j] = wsn_cnorm(c->Pv + (size_t)j * m, m);
    }
    c->a_res = INFINITY; /* no anchor for these products yet */
    c->sI = wsn_cdot(c->w, c->v, m);
    c->zv = 0.0;
    c->wz = 0.0;
    for (size_t i = 0; i < m; i++) {
        c->zv += md->z0[i] * c->v[i];
        c->wz += conj(c->w[i]) * md->z0[i];
    }
    for (int j = 0; j < NB; j++) {
        const double *bz = md->Bz0 + (size_t)j * m;
        c->wBz[j] = 0.0;
        for (size_t i = 0; i < m; i++)
            c->wBz[j] += conj(c->w[i]) * bz[i];
    }
    c->vnorm = wsn_cnorm(c->v, m);
    c->wnorm = wsn_cnorm(c->w, m);
    (void)w;
}

/* Rayleigh functional of Q~ at the current point (root of a l^2 + b l + c nearest the last
 * value) and the residual bound kappa |Q~(rho) v| / |v|. */
/* |Q~(rho) v|^2 from the piece products (real arithmetic on the complex numbers' parts: the
 * same operations as complex products without their NaN handling, which the compiler cannot
 * vectorise, on the path of every step). */
WSN_INLINE double residual_sum(int skip, size_t m, cplx rho2, cplx f1, cplx f2, const cplx *rt,
                             const double *tk, const cplx *v, const cplx *Pv, const double *Bz,
                             const double *z0)
{
    /* skip: B_N (j = 3) and K_spin (NB + 2) are zeros, left out (their products add zeros) */
    const double *vv = (const double *)v, *pv = (const double *)Pv;
    double ar = creal(rho2), ai = cimag(rho2), br = creal(f1), bi = cimag(f1), cr = creal(f2),
           ci = cimag(f2), res = 0.0;
    for (size_t i = 0; i < m; i++) {
        double vr = vv[2 * i], vi = vv[2 * i + 1];
        double re = (ar * vr - ai * vi) + br * Bz[i] + cr * z0[i];
        double im = (ar * vi + ai * vr) + bi * Bz[i] + ci * z0[i];
        for (int j = 0; j < NB; j++) {
            if (skip && j == 3)
                continue;
            const double *p = pv + 2 * ((size_t)j * m + i);
            re += creal(rt[j]) * p[0] - cimag(rt[j]) * p[1];
            im += creal(rt[j]) * p[1] + cimag(rt[j]) * p[0];
        }
        for (int j = 0; j < NK; j++) {
            if (skip && j == 2)
                continue;
            const double *p = pv + 2 * ((size_t)(NB + j) * m + i);
            re += tk[j] * p[0];
            im += tk[j] * p[1];
        }
        res += re * re + im * im;
    }
    return res;
}

/* The sum above, specialised for a model whose B_N and K_spin are zeros (no normal-load terms
 * in B, no spin stiffness; the full preset's): the same bits, fewer terms. */
WSN_CLONES static double residual_norm2(size_t m, cplx rho2, cplx f1, cplx f2, const cplx *rt,
                                        const double *tk, const cplx *v, const cplx *Pv,
                                        const double *Bz, const double *z0,
                                        const unsigned char *zero)
{
    if (zero[3] && zero[NB + 2])
        return residual_sum(1, m, rho2, f1, f2, rt, tk, v, Pv, Bz, z0);
    return residual_sum(0, m, rho2, f1, f2, rt, tk, v, Pv, Bz, z0);
}

/* The two-sided Rayleigh functional at the current point (the root nearest the last value) and
 * the coefficients its residual is formed from */
typedef struct {
    cplx rho, d, rho2, f1, f2, rt[NB];
    double tb[NB], tk[NK];
} functional;

/* sqrt(z), principal branch, in real square roots (the hot path's libm csqrt handles the
 * special values this one never sees; the same to a few units in the last place) */
static cplx principal_sqrt(cplx z)
{
    double x = creal(z), y = cimag(z), r = sqrt(x * x + y * y);
    if (r == 0.0)
        return 0.0;
    double t = sqrt(0.5 * (r + fabs(x)));
    return x >= 0.0 ? t + I * (y / (2.0 * t)) : fabs(y) / (2.0 * t) + I * copysign(t, y);
}

/* a, b, q of w^H Q~(l) v = a l^2 + b l + q at the current point, and the pieces' coefficients */
static void quadratic(const wsn_model *md, const wsn_work *w, const wsn_pole *c, functional *f,
                      cplx *a, cplx *b, cplx *q)
{
    wsn_coefficients(md, w, f->tb, f->tk);
    cplx wBv = 0.0, wKv = 0.0, wBz = 0.0, zz = c->wz * c->zv;
    for (int j = 0; j < NB; j++) {
        wBv += f->tb[j] * c->s[j];
        wBz += f->tb[j] * c->wBz[j];
    }
    for (int j = 0; j < NK; j++)
        wKv += f->tk[j] * c->s[NB + j];
    *a = c->sI - zz;
    *b = wBv - wBz * c->zv + zz;
    *q = wKv + wBz * c->zv;
}

/* the functional's value rho and what its residual is formed from */
static void at_value(const wsn_pole *c, functional *f, cplx rho, cplx a, cplx b)
{
    f->rho = rho;
    f->f1 = (1.0 - rho) * c->zv;
    f->f2 = rho * (1.0 - rho) * c->zv;
    f->rho2 = rho * rho;
    for (int j = 0; j < NB; j++)
        f->rt[j] = rho * f->tb[j];
    f->d = 2.0 * rho * a + b; /* w^H Q~'(rho) v */
}

static void rayleigh(const wsn_model *md, const wsn_work *w, const wsn_pole *c, functional *f)
{
    cplx a, b, q;
    quadratic(md, w, c, f, &a, &b, &q);
    cplx disc = principal_sqrt(b * b - 4.0 * a * q);
    cplx inv2a = conj(a) / (2.0 * abs2(a)); /* 1/(2a) without a complex division */
    cplx r1 = (-b + disc) * inv2a, r2 = (-b - disc) * inv2a;
    at_value(c, f, abs2(r1 - c->lam) <= abs2(r2 - c->lam) ? r1 : r2, a, b);
}

/* c->lam and c->err from the functional and a residual norm |Q~(rho) v| */
static void set_bound(const wsn_model *md, wsn_pole *c, const functional *f, double residual)
{
    c->lam = f->rho;
    double ad = sqrt(abs2(f->d)); /* (no hypot on the path of every step: |d| is far from overflow) */
    c->err = md->pole_safety * c->wnorm * residual / (ad > 0 ? ad : 1e-300);
    if (!isfinite(c->err) || !isfinite(creal(f->rho)) || !isfinite(cimag(f->rho)))
        c->err = INFINITY;
}

static void exact_bound(const wsn_model *md, const wsn_work *w, wsn_pole *c, const functional *f)
{
    size_t m = (size_t)md->m;
    double res = residual_norm2(m, f->rho2, f->f1, f->f2, f->rt, f->tk, c->v, c->Pv, w->Bz,
                                md->z0, w->zero_piece);
    set_bound(md, c, f, sqrt(res));
    c->exact = 1;
    c->a_res = sqrt(res); /* the anchor of the bounds that follow */
    c->a_rho2 = f->rho2;
    c->a_f2 = f->f2;
    for (int j = 0; j < NB; j++) {
        c->a_rt[j] = f->rt[j];
        c->a_f1[j] = f->f1 * f->tb[j];
    }
    for (int j = 0; j < NK; j++)
        c->a_tk[j] = f->tk[j];
}

void wsn_candidate_update(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    functional f;
    rayleigh(md, w, c, &f);
    exact_bound(md, w, c, &f);
}

void wsn_candidate_exact(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    functional f; /* at the functional of this point, c->lam (wsn_candidate_estimate) */
    cplx a, b, q;
    quadratic(md, w, c, &f, &a, &b, &q);
    at_value(c, &f, c->lam, a, b);
    exact_bound(md, w, c, &f);
}

/* Q~(rho) v - Q~_anchor(rho_a) v is a sum of the products X_j v, v, B-pieces z0 and z0 with the
 * differences of their coefficients: its norm is at most the sum of |difference| times the
 * vector's norm (the triangle inequality), and |Q~(rho) v| at most a_res plus that. */
void wsn_candidate_estimate(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    functional f;
    rayleigh(md, w, c, &f);
    if (!isfinite(c->a_res)) {
        exact_bound(md, w, c, &f);
        return;
    }
    double delta = sqrt(abs2(f.rho2 - c->a_rho2)) * c->vnorm + sqrt(abs2(f.f2 - c->a_f2));
    for (int j = 0; j < NB; j++)
        delta += sqrt(abs2(f.rt[j] - c->a_rt[j])) * c->pnorm[j] +
                 sqrt(abs2(f.f1 * f.tb[j] - c->a_f1[j])) * w->bz0norm[j];
    for (int j = 0; j < NK; j++)
        delta += fabs(f.tk[j] - c->a_tk[j]) * c->pnorm[NB + j];
    set_bound(md, c, &f, c->a_res + delta);
    c->exact = 0;
}

/* Inverse iteration at the current point from the candidate's vectors and value. */
/* Rayleigh functional and residual bound of c from the assembled B(p), K(p) (without the piece
 * products: inside the inverse iteration only the vectors change). */
void wsn_direct_update(const wsn_model *md, wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    cplx *Bv = c->Pv, *Kv = c->Pv + m; /* scratch: the products are formed again after */
    wsn_ensure_bk(md, w);
    const double *B = w->BK, *K = w->BK + m * m, *z = md->z0;
    for (size_t i = 0; i < m; i++)
        Bv[i] = Kv[i] = 0.0;
    for (size_t j = 0; j < m; j++)
        for (size_t i = 0; i < m; i++) {
            Bv[i] += B[j * m + i] * c->v[j];
            Kv[i] += K[j * m + i] * c->v[j];
        }
    cplx zv = 0.0, wz = 0.0, wBz = 0.0;
    for (size_t i = 0; i < m; i++) {
        zv += z[i] * c->v[i];
        wz += conj(c->w[i]) * z[i];
        wBz += conj(c->w[i]) * w->Bz[i];
    }
    cplx zz = wz * zv, a = wsn_cdot(c->w, c->v, m) - zz;
    cplx b = wsn_cdot(c->w, Bv, m) - wBz * zv + zz, q = wsn_cdot(c->w, Kv, m) + wBz * zv;
    cplx disc = csqrt(b * b - 4.0 * a * q);
    cplx inv2a = conj(a) / (2.0 * abs2(a)); /* 1/(2a) without a complex division */
    cplx r1 = (-b + disc) * inv2a, r2 = (-b - disc) * inv2a;
    cplx rho = abs2(r1 - c->lam) <= abs2(r2 - c->lam) ? r1 : r2;
    double res = 0.0;
    for (size_t i = 0; i < m; i++) {
        cplx r = rho * rho * c->v[i] + rho * Bv[i] + Kv[i] + (1.0 - rho) * zv * w->Bz[i] +
                 rho * (1.0 - rho) * zv * z[i];
        res += creal(r) * creal(r) + cimag(r) * cimag(r);
    }
    cplx d = 2.0 * rho * a + b;
    c->lam = rho;
    c->err = md->pole_safety * wsn_cnorm(c->w, m) * sqrt(res) / (cabs(d) > 0 ? cabs(d) : 1e-300);
    if (!isfinite(c->err) || !isfinite(creal(rho)) || !isfinite(cimag(rho)))
        c->err = INFINITY;
    c->exact = 1;
    c->a_res = INFINITY; /* the piece products are gone (scratch): formed again after */
}

/* One step of inverse iteration with the factors of wsn_q_factor: v <- Q~^-1 v, w <- Q~^-H w,
 * both normalised. */
void wsn_inverse_step(const wsn_model *md, const wsn_work *w, wsn_pole *c)
{
    size_t m = (size_t)md->m;
    wsn_q_solve(md, w, c->v, 0);
    wsn_q_solve(md, w, c->w, 1);
    double nv = wsn_cnorm(c->v, m), nw = wsn_cnorm(c->w, m);
    for (size_t i = 0; i < m; i++) {
        c->v[i] /= nv;
        c->w[i] /= nw;
    }
}

/* Inverse iteration at the current point from the candidate's vectors and value: one
 * factorisation at the value (refactorised once if that is not enough), then the piece
 * products for the following steps.  Q~ is quadratic in l: at a fixed shift the vectors
 * converge to those of the linear problem Q~(shift), within O(|shift - pole|) of the pole's,
 * and the bound stops falling there (measured: the same to three digits from the second
 * iteration on); so a round ends as soon as an iteration no longer halves the bound, and only
 * the next factorisation, at the new value, improves it.  The refinement also ends once the
 * pole's real part plus its bound lies below `lower` (the pole cannot be the largest real part:
 * tracked_maximum; -INFINITY: refine to the tolerance). */
void wsn_candidate_refine_below(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations,
                                double lower)
{
    for (int round = 0; round < 2; round++) {
        /* the shift just off the value: at an exact (double) pole Q~ would be singular */
        wsn_q_factor(md, w, c->lam + 1e-9 * (1.0 + cabs(c->lam)) * (1.0 + 0.5 * I));
        double last = INFINITY;
        for (int it = 0; it < iterations; it++) {
            wsn_inverse_step(md, w, c);
            wsn_direct_update(md, w, c);
            if (c->err <= md->pole_tolerance || creal(c->lam) + c->err < lower ||
                !(c->err < 0.5 * last))
                break;
            last = c->err;
        }
        if (c->err <= md->pole_tolerance || creal(c->lam) + c->err < lower)
            break;
    }
    wsn_candidate_products(md, w, c);
    wsn_candidate_update(md, w, c);
}

void wsn_candidate_refine(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations)
{
    wsn_candidate_refine_below(md, w, c, iterations, -INFINITY);
}

