/* The native wheelset-rail runtime: one small core (no global state, no allocation on the
 * step path) under a thin FMI API layer.  Every model number comes from wheelset_data.c,
 * generated from the Python library at build time. */
#ifndef WHEELSET_CORE_H
#define WHEELSET_CORE_H

#include <stddef.h>

#define WSN_INPUTS 3   /* torque_excitation, vertical_force_left, vertical_force_right */
#define WSN_OUTPUTS 9   /* wheel_twist ... wheel_longitudinal_right (rail.linear_model.OUTPUTS) */
#define WSN_CACHE_COLUMNS 4 /* columns of the held-input step map formed per step */
#define WSN_LU_SOLVES 25  /* solves per factorisation from which the inverse pays (docs/fmu.md) */

/* Adhesion law of eqs 20-21 in SI: f = a exp(-b v |s|) + c, b per m/s of slip velocity. */
typedef struct {
    double a, b, c, rho;
} wsn_law;

/* The dense kernels also run as AVX2 clones where the processor has them (GCC on x86-64 Linux:
 * chosen once, when the library is loaded); the results agree to round-off. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define WSN_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define WSN_CLONES
#endif
/* The helpers of a cloned function are inlined into each clone: a helper left out of line is
 * compiled once, for the default target, and runs as SSE code inside the AVX2 clone (measured:
 * a pivot search out of line cost a third of the inversion). */
#if defined(__GNUC__)
#define WSN_INLINE static inline __attribute__((always_inline))
#else
#define WSN_INLINE static inline
#endif

/* The inverted matrices' columns are padded to whole vectors of WSN_VEC doubles (zero rows):
 * the Gauss-Jordan updates are then loops of whole, aligned vectors. */
#define WSN_VEC 4
#define wsn_padded(rows) (((rows) + WSN_VEC - 1) / WSN_VEC * WSN_VEC)

/* The reduced model q'' + B(p) q' + K(p) q = F u (docs/fmu.md, "The native FMU").
 * Coordinates with M = I; the B and K pieces column-major (m x m), the rest row-major. */
typedef struct {
    int m;
    const double *B0, *B_b11, *B_lat, *B_N, *B_G, *K0, *K_N, *K_spin;
    const double *F;        /* m x WSN_INPUTS */
    const double *C_fixed;  /* 5 x 2m: twist, vertical L/R, longitudinal L/R */
    const double *C_kin;    /* 2 x 2m, times 1/v */
    const double *C_creep;  /* 2 x 2m, times b11 */
    const double *C_normal; /* 2 x 2m, times mu0 */
    wsn_law law;
    double normal_load;     /* N0 [N] */
    double spin_per_speed;  /* omega0 / v [1/m] */
    double min_speed;       /* lowest v [m/s] */
    double max_substep;     /* [s] */
    int order;              /* k of the restricted rational approximation */
    double gamma;           /* its pole 1/gamma */
    const double *fractions;/* c_1..c_k: R(z) = sum_j c_j (1 - gamma z)^-j */
    int nl_order;           /* the same three for the nonlinear contact's substeps */
    double nl_gamma;
    const double *nl_fractions;
    double stability_tolerance;
    double track_radius;    /* poles within this |lambda| are tracked [1/s] */
    int has_zero;           /* the model has a zero pole (free rotation) at every point */
    double zero_separation; /* another pole nearer 0 than this is tracked with it [1/s] */
    double duplicate_tolerance; /* two candidates this close (relative) are one pole */
    double undecided_margin; /* a pole whose bound does not converge is this far left [1/s] */
    const double *z0;       /* unit null vector of K(p) (m; zeros without a zero pole) */
    const double *Bz0;      /* B-pieces times z0 (5 x m, the order of the B pieces) */
    double pole_tolerance;  /* bound on a tracked pole's error where it matters [1/s] */
    double pole_safety;     /* factor on the first-order residual bound */
    /* nonlinear contact (rail.nonlinear): f_c,i = N_i mu(s_i, v) - N0 mu0 acts through Fc */
    const double *Fc;       /* m x 2: generalised forces of the two wheel-force deviations */
    int contact_active;     /* the longitudinal contact term is on */
    int loads;              /* N_i = N0 + C_normal_i x (the normal-load coupling) */
    double coupling_norm;   /* ||C_c B_c||_2 [1/kg] */
    double nl_max_substep;  /* largest ETD2RK substep [s] */
    double nl_rate_step;    /* bound on hs kappa [1] */
    /* viscoelastic shaft (linear_model, "Viscoelastic shaft"): E* / E = 1 + A visc_factor at the
     * build's freezing frequency; the shaft's parts of B and K scale with it */
    double visc_re, visc_im; /* visc_factor */
    const double *B_visc, *K_visc; /* m x m, column-major */
    double freezing_frequency;     /* [rad/s] (messages) */
    double oscillating;            /* a mode oscillates where Im l > this |l| (rail.linear_model) */
} wsn_model;

#define WSN_MAX_CANDIDATES 64 /* poles tracked for max_pole_real */
#define WSN_VISC_SCRATCH 20    /* complex m-vectors of scratch for wheelset_visc.c */

/* A tracked pole: value, right and left vectors of the quadratic eigenproblem, and the
 * products of the model's pieces with them (wheelset_poles.c). */
typedef struct {
    double _Complex lam;
    double _Complex *v, *w, *Pv; /* m, m, 8m */
    double _Complex s[8], sI, zv, wz, wBz[5];
    double vnorm, wnorm, err;
    /* err is the first-order bound at this point (exact = 1) or an upper bound of it from the
     * anchor, the last point where it was formed: there the residual |Q~(rho) v| was a_res,
     * with rho^2, the B pieces' coefficients rho tb_j, the K pieces' tk_j and the deflation's
     * (1 - rho) zv tb_j and rho (1 - rho) zv; pnorm: |X_j v| (wheelset_candidate.c) */
    int exact;
    double _Complex a_rho2, a_rt[5], a_f1[5], a_f2;
    double a_tk[3], a_res, pnorm[8];
} wsn_pole;

/* Per-instance workspace, sized for the model once (wsn_work_size). */
typedef struct {
    double s0, v, rho;      /* operating point the matrices below belong to */
    double scale;           /* adhesion_scale: mu(s, v) of the law times this factor [1] */
    int valid, nonlinear;   /* nonlinear: the step integrates the full adhesion law */
    double visc;            /* viscosity A [1]; > 0: the step integrates the general matrix Ag */
    double *Ag;             /* 2m x 2m column-major: the realised system (A > 0) */
    double *Gi;             /* 2m x 2m: inverse of I - gamma hs Ag (columns of ld2) */
    size_t ld, ld2;         /* padded column lengths of S and Gi (wsn_padded(m), (2m)) */
    int *gpiv;              /* 2m */
    double _Complex *cv;    /* WSN_VISC_SCRATCH m complex scratch of the realisation */
    double mu0, slope, b11;
    double *BK;             /* columns of [B K] (m x 2m, column-major): the linearisation */
    double *BK0;            /* the same without the contact force (the nonlinear step's A0) */
    const double *BKs;      /* what the step integrates: BK, or BK0 with nonlinear contact */
    int bk_ready;           /* BK is assembled (wsn_ensure_bk: the linear step does not read it) */
    double *S0;             /* I + c B0 + c^2 K0 in columns of ld, for c = s0_c (0: none) */
    double s0_c;
    double *P2c;            /* 2 x 2m: h phi2(h A0) B_c of the substep p2_h (nonlinear) */
    double p2_h;
    double f[2];            /* wheel-force deviations at the state of the last step [N] */
    unsigned serial;        /* counts wsn_prepare calls */
    double *C;              /* WSN_OUTPUTS x 2m, column-major */
    double y0[WSN_OUTPUTS];
    double h_lu;            /* c = gamma hs of the factorisation below (0: none) */
    int lu;                 /* its form: 1 LU factors (S, Li, perm), 0 the inverse in S */
    double *S;              /* m x m: the inverse of M + c B + c^2 K, or its U blocks (lu) */
    double *Li;             /* m x m: the L blocks of the LU form (wheelset_lu.c) */
    double *Kp;             /* the K of that factorisation, in columns of ld (the solves') */
    double *lu_x, *lu_y;    /* ld each: the factorisation's scratch, and the solves' */
    int *perm;              /* m: row i of P S is row perm[i] of S */
    unsigned char zero_piece[8]; /* the model's B0..B_G, K0..K_spin pieces that are all zero */
    int *piv;
    double *t1, *t2, *t3, *t4, *t5, *acc, *y; /* 2m + WSN_INPUTS each */
    double *phi;            /* the step map [Phi Gamma] while the inputs are held (column-major) */
    unsigned cache_serial;  /* model (serial) and step the columns of phi belong to */
    double cache_h;
    size_t cache_cols;      /* columns formed so far */
    int poles_valid, tracked, ncand;
    double max_real, radius;  /* largest real part, spectral radius (at full_serial) */
    unsigned full_serial;
    size_t zero_index;        /* the zero pole in the last full solution (2m: none) */
    int stable;
    wsn_pole cand[WSN_MAX_CANDIDATES];
    double bz0norm[5];        /* |Bz0_k| of the model's B pieces times z0 */
    double *pq;               /* m x m complex LU: real parts, then imaginary parts */
    double *Bz;               /* B(p) z0 (m) */
    int *pq_piv;
    double *A;              /* 2m x 2m for the eigenvalues */
    double *wr, *wi;        /* 2m */
} wsn_work;

size_t wsn_work_bytes(const wsn_model *md);
void wsn_work_init(const wsn_model *md, wsn_work *w, void *memory);

void wsn_adhesion(const wsn_law *law, double s, double v, double *mu, double *slope);
/* The model's law with rho_ad = rho and mu(s, v) times scale (a and c of eq 21 scaled). */
wsn_law wsn_law_at(const wsn_model *md, double rho, double scale);
int wsn_prepare(const wsn_model *md, wsn_work *w, double s0, double v, double rho, double scale,
                double A, int nonlinear);
/* wheelset_visc.c: the realisation of the frozen complex modulus at the prepared point, its
 * poles into w->max_real, w->radius, w->stable.  0, or -1 when an iteration fails. */
int wsn_realise(const wsn_model *md, wsn_work *w);
int wsn_step(const wsn_model *md, wsn_work *w, double *x, const double *u, double h);
/* The held-input step map's progress (columns formed; *h its step [s], 0: none of this model),
 * and its restoration to that progress after a state restore (same numbers, same path). */
size_t wsn_cache_progress(const wsn_work *w, double *h);
int wsn_cache_restore(const wsn_model *md, wsn_work *w, double h, size_t cols);
/* Failure of a nonlinear step: slips and time of the substep where |s| >= 1 (or a non-finite
 * state) was met. */
typedef struct {
    double slip_left, slip_right, time;
} wsn_runaway;
int wsn_step_nonlinear(const wsn_model *md, wsn_work *w, const double *x, const double *u,
                       double h, double t, wsn_runaway *fail);
int wsn_wheel_forces(const wsn_model *md, const wsn_work *w, const double *x, double f[2],
                     double slips[2]);
void wsn_outputs(const wsn_model *md, const wsn_work *w, const double *x, double *y);
int wsn_poles(const wsn_model *md, wsn_work *w);
int wsn_eigenvalues(double *a, int n, double *wr, double *wi);
/* wheelset_core.c internals shared with wheelset_contact.c */
/* wheelset_assemble.c: out = base + sum_j coef[j] pieces[j] over k pieces (none[j]: a piece of
 * zeros, left out); s = c B + c^2 K and kp = K in columns of ld (zero rows past m) */
void wsn_affine(double *out, size_t len, const double *base, int k, const double *const *pieces,
                const double *coef, const unsigned char *none);
void wsn_iteration_matrix(double *s, double *kp, const double *B, const double *K, double c,
                          size_t m, size_t ld);
/* B(p), K(p) into w->BK unless they are there already (the poles' refinements read them) */
void wsn_ensure_bk(const wsn_model *md, wsn_work *w);
/* The linear step's iteration matrix S = I + c B(p) + c^2 K(p) into w->S and K(p) into w->Kp
 * straight from the pieces (I + c B0 + c^2 K0 kept for the last c) */
void wsn_direct_iteration(const wsn_model *md, wsn_work *w, double c);
/* The iteration matrix for c = gamma hs, factorised for `solves` solves (reused while c and
 * the form are those of the last): below WSN_LU_SOLVES the LU factors (wheelset_lu.c, cheaper
 * to form, dearer to solve with), else the Gauss-Jordan inverse.  0, or -1 when singular. */
int wsn_factorise(const wsn_model *md, wsn_work *w, double c, int solves);
/* In-place inverse of the column-major m x m a (the step's Gauss-Jordan elimination); piv: m;
 * col: unused (the multipliers stay in their columns).  0, or -1 when a is singular. */
/* Dense kernels (wheelset_dense.c), column-major with columns of ld >= m rows:
 * y = sum_j cols[:, j] x[j] over ncols columns (the first m rows); the same on columns padded
 * to whole vectors (ld a multiple of WSN_VEC); a's in-place inverse, -1 where a pivot is 0. */
void wsn_dense_colsum(const double *cols, size_t ld, const double *x, size_t ncols,
                      double *restrict y, size_t m);
void wsn_dense_colsum_padded(const double *cols, size_t ld, const double *x, size_t ncols,
                             double *restrict y);
int wsn_dense_invert(double *a, int *piv, size_t m, size_t ld);
int wsn_invert(double *a, int *piv, size_t m, double *col);
/* wheelset_lu.c: P a = L U in two blocks of coordinates, a -> the U blocks and Li the L blocks
 * with their diagonal triangles inverted (perm, piv: m; xm, ym: ld of scratch), 0 or -1
 * (singular); out = a^-1 rhs for b = P rhs, b[i] = rhs[perm[i]] (t: ld of scratch) */
int wsn_lu_factor(double *a, double *Li, int *perm, int *piv, size_t m, size_t ld, double *xm,
                  double *ym);
void wsn_lu_apply(const double *X, const double *Li, size_t m, size_t ld, const double *b,
                  double *t, double *out);
/* y = sum_j cols[:, j] x[j] (column-major, m rows, ncols columns) */
void wsn_colsum(const double *cols, const double *x, size_t ncols, double *y, size_t m);
void wsn_substep(const wsn_model *md, wsn_work *w, double *y, const double *fu, double hs,
                 int ramp, int nl);
/* gamma of the linear step's approximation (nl = 0) or of the nonlinear contact's (nl = 1) */
static inline double wsn_gamma(const wsn_model *md, int nl) { return nl ? md->nl_gamma : md->gamma; }
/* wheelset_poles.c / wheelset_qep.c internals */
void wsn_coefficients(const wsn_model *md, const wsn_work *w, double tb[5], double tk[3]);
int wsn_q_factor(const wsn_model *md, wsn_work *w, double _Complex l);
int wsn_pq_factor(const wsn_model *md, wsn_work *w);
void wsn_q_solve(const wsn_model *md, const wsn_work *w, double _Complex *b, int trans);
double _Complex wsn_cdot(const double _Complex *a, const double _Complex *b, size_t m);
double wsn_cnorm(const double _Complex *a, size_t m);
void wsn_candidate_products(const wsn_model *md, wsn_work *w, wsn_pole *c);
void wsn_candidate_update(const wsn_model *md, wsn_work *w, wsn_pole *c);
/* The same functional with the bound from the anchor (O(pieces), exact = 0), or formed anew
 * (exact = 1) where there is no anchor; and the bound formed exactly at the candidate's value
 * (the functional of this point, set by the estimate). */
void wsn_candidate_estimate(const wsn_model *md, wsn_work *w, wsn_pole *c);
void wsn_candidate_exact(const wsn_model *md, wsn_work *w, wsn_pole *c);
void wsn_direct_update(const wsn_model *md, wsn_work *w, wsn_pole *c);
void wsn_inverse_step(const wsn_model *md, const wsn_work *w, wsn_pole *c);
void wsn_candidate_refine(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations);
/* the same, ending early once the pole cannot be the largest real part (re + bound < lower) */
void wsn_candidate_refine_below(const wsn_model *md, wsn_work *w, wsn_pole *c, int iterations,
                                double lower);
int wsn_reseed_candidate(const wsn_model *md, wsn_work *w, const wsn_pole *keep, wsn_pole *lost);
/* dst <- the conjugate of src: value, vectors, products (Q has real coefficients) */
void wsn_conjugate_candidate(const wsn_model *md, const wsn_pole *src, wsn_pole *dst);

#endif
