/* Nonlinear longitudinal contact in the native runtime: the full adhesion law at the actual
 * slips, integrated by the ETD2RK recursion of the Python runtime (rail.nonlinear,
 * stepping.nonlinear_integrator, docs/nonlinear.md) with the same substep rule:
 *
 *     x' = A0 x + B u + B_c f_c(x),   f_c,i = N_i mu(s_i, v) - N0 mu0 (mu times adhesion_scale),   s_i = s0 + C_c,i x / v
 *     a       = e^{hs A0} x + hs phi1(hs A0) (B u + B_c f_c(x))          (predictor)
 *     x_new   = a + hs phi2(hs A0) B_c (f_c(a) - f_c(x))                  (corrector)
 *
 * The Python runtime forms e^{hs A0}, phi1 and phi2 by a matrix exponential; here the same maps
 * are the rational approximation of the core applied to the system augmented by the held
 * forcing (predictor) and by the forcing rising linearly over the substep (corrector), which
 * the partial-fraction form does exactly for the polynomial part (wsn_substep). */
#include "wheelset_core.h"

#include <math.h>
#include <string.h>

/* Creeps [m/s] and load deviations [N] of state x: C_c x and C_normal x. */
static void observe(const wsn_model *md, const double *x, double o[4])
{
    size_t n = 2 * (size_t)md->m;
    for (int k = 0; k < 2; k++) {
        double c = 0.0, l = 0.0;
        for (size_t j = 0; j < n; j++) {
            c += md->C_creep[k * n + j] * x[j];
            l += md->C_normal[k * n + j] * x[j];
        }
        o[k] = c;
        o[2 + k] = l;
    }
}

/* f_c of the observations o (stepping.etd_kernels.wheel_forces) and the slips; 0 when a slip
 * is outside |s| < 1 or not finite (f is still the law's value there). */
static int forces_of(const wsn_model *md, const wsn_work *w, const double o[4], double f[2],
                     double slips[2])
{
    wsn_law law = wsn_law_at(md, w->rho, w->scale);
    double s[2] = {w->s0 + o[0] / w->v, w->s0 + o[1] / w->v};
    slips[0] = s[0];
    slips[1] = s[1];
    for (int i = 0; i < 2; i++) {
        double mu, slope;
        if (!md->contact_active) {
            f[i] = 0.0;
            continue;
        }
        wsn_adhesion(&law, s[i], w->v, &mu, &slope);
        f[i] = md->loads ? (md->normal_load + o[2 + i]) * mu - md->normal_load * w->mu0
                         : md->normal_load * (mu - w->mu0);
    }
    return fabs(s[0]) < 1.0 && fabs(s[1]) < 1.0;
}

int wsn_wheel_forces(const wsn_model *md, const wsn_work *w, const double *x, double f[2],
                     double slips[2])
{
    double o[4];
    observe(md, x, o);
    return forces_of(md, w, o, f, slips);
}

/* Substeps of a step h from x: the smallest nmin 2^k >= rate max|dmu/ds| over s0 and the slips
 * of x (stepping.etd_kernels.substep_count), nmin = ceil(h / nl_max_substep). */
static int substep_count(const wsn_model *md, const wsn_work *w, const double *x, double h)
{
    double nf = ceil(h / md->nl_max_substep - 1e-9);
    int n = nf < 1.0 ? 1 : (int)nf;
    if (!md->contact_active)
        return n;
    double rate = h * md->normal_load * md->coupling_norm / (w->v * md->nl_rate_step);
    wsn_law law = wsn_law_at(md, w->rho, w->scale);
    double mu, slope, o[4];
    wsn_adhesion(&law, w->s0, w->v, &mu, &slope);
    double d = fabs(slope);
    observe(md, x, o);
    for (int i = 0; i < 2; i++) {
        wsn_adhesion(&law, w->s0 + o[i] / w->v, w->v, &mu, &slope);
        d = fmax(d, fabs(slope));
    }
    double need = rate * d;
    while (n < need && n < (1 << 24))
        n *= 2;
    return n;
}

/* The corrector's columns hs phi2(hs A0) B_c for substep hs, kept per model and substep. */
static void corrector_columns(const wsn_model *md, wsn_work *w, double hs)
{
    size_t m = (size_t)md->m, n = 2 * m;
    double *fu = w->t4;
    for (int k = 0; k < 2; k++) {
        double *col = w->P2c + k * n;
        memset(col, 0, n * sizeof(double));
        for (size_t i = 0; i < m; i++)
            fu[i] = md->Fc[i * 2 + k];
        wsn_substep(md, w, col, fu, hs, 1, 1);
    }
    w->p2_h = hs;
}

/* One communication step h from x (inputs u held) at time t: the new state into w->t3 and its
 * wheel-force deviations into w->f.  0 done; -1 singular iteration matrix; 1 slip run-away or
 * a non-finite state in a substep (fail filled); -2 the new state is not finite. */
int wsn_step_nonlinear(const wsn_model *md, wsn_work *w, const double *x, const double *u,
                       double h, double t, wsn_runaway *fail)
{
    size_t m = (size_t)md->m, n = 2 * m;
    int N = substep_count(md, w, x, h);
    double hs = h / N, *xs = w->t3, *a = w->t1, *fu = w->t4, f[2], fa[2], s[2];
    if (wsn_factorise(md, w, md->nl_gamma * hs, md->nl_order * N) != 0)
        return -1;
    if (w->p2_h != hs)
        corrector_columns(md, w, hs);
    memcpy(xs, x, n * sizeof(double));
    fail->time = t;
    if (!wsn_wheel_forces(md, w, xs, f, s))
        goto runaway;
    for (int k = 0; k < N; k++) {
        fail->time = t + (k + 1) * hs;
        for (size_t i = 0; i < m; i++) {
            double g = md->Fc[i * 2] * f[0] + md->Fc[i * 2 + 1] * f[1];
            for (int j = 0; j < WSN_INPUTS; j++)
                g += md->F[i * WSN_INPUTS + j] * u[j];
            fu[i] = g;
        }
        memcpy(a, xs, n * sizeof(double));
        wsn_substep(md, w, a, fu, hs, 0, 1);
        if (!wsn_wheel_forces(md, w, a, fa, s))
            goto runaway;
        double d0 = fa[0] - f[0], d1 = fa[1] - f[1];
        for (size_t i = 0; i < n; i++)
            xs[i] = a[i] + w->P2c[i] * d0 + w->P2c[n + i] * d1;
        if (!wsn_wheel_forces(md, w, xs, f, s))
            goto runaway;
    }
    double norm = 0.0;
    for (size_t i = 0; i < n; i++)
        norm += xs[i] * xs[i];
    if (!isfinite(norm))
        return -2;
    w->f[0] = f[0];
    w->f[1] = f[1];
    return 0;
runaway:
    fail->slip_left = s[0];
    fail->slip_right = s[1];
    return 1;
}
