/* appell_runtime.h -- the integrators and profiles of appell, in plain C99.
 *
 * One implementation serves two callers: appell's Python drive (appell._drive, which supplies the
 * right-hand side with its controllers and Python profiles) and the standalone C library that
 * `appell export --c` writes (appell_driver.c). The integrators step any system given as callbacks;
 * they allocate nothing and return 0 or one of the status codes below.
 */
#ifndef APPELL_RUNTIME_H
#define APPELL_RUNTIME_H

#ifdef __cplusplus
extern "C" {
#endif

/* status codes; the callbacks may return their own (any other nonzero value is passed through) */
#define APPELL_E_MAXSTEPS 8  /* more steps than max_steps (counts.steps) */
#define APPELL_E_STEP 10     /* the step size fell below its floor */
#define APPELL_E_DIVERGED 11 /* the state or the error estimate became NaN or infinite */
#define APPELL_E_SINGULAR 12 /* radau5: the Newton matrix is singular */

/* s_dot = f(t, s); returns 0 or a status code */
typedef int (*appell_deriv_fn)(void *ctx, double t, const double *s, double *s_dot);
/* after every accepted step (and at the start): 0, or a status code that ends the run there */
typedef int (*appell_check_fn)(void *ctx, double t, const double *s);

typedef struct appell_system {
    int n;                  /* states */
    appell_deriv_fn deriv;
    appell_check_fn check;  /* may be NULL */
    appell_check_fn report; /* progress, may be NULL: called after every step */
    void *ctx;
    int block;              /* radau5: > 0 and dividing n when the Jacobian is block diagonal with identical
                               blocks of this size (forward sensitivities): the LUs are of one block; 0: dense */
} appell_system;

typedef struct appell_counts {
    long outputs;  /* rows of out written (valid also when a run stops early) */
    long steps, rejected;
    double t_fail, v_fail; /* where a run stopped, and a value for its message (rk4: its dt) */
} appell_counts;

/* Value, rate and acceleration of profile `kind` with `data` at t (codes: 0 zero, 1 constant, 2 cycloidal,
 * 3 quintic, 4 sine, 5 cubic table; see appell.drive.pack_profile). */
void appell_profile(int kind, const double *data, double t, double out[3]);

/* Classical RK4 with step dt (nsteps steps, the last one ending at t1). With te (m ascending times) the
 * output is the cubic Hermite interpolant at te, else every step (nsteps + 1 rows). work: 7 n doubles. */
int appell_rk4(const appell_system *sys, double t0, double t1, double dt, long nsteps, const double *te, long m,
               double *x, double *work, double *out, appell_counts *counts);

/* Dormand-Prince 5(4), the algorithm of scipy's RK45 (tableau, error norm, step control, first step, quartic
 * dense output at te). first_step <= 0 selects it; max_steps 0: no limit. work: 9 n doubles. */
int appell_dopri5(const appell_system *sys, double t0, double t1, double *y, double rtol, const double *atol,
                  const double *te, long m, double max_step, double first_step, long max_steps, double *work,
                  double *out, appell_counts *counts);

/* d f / d s at (t, s) into J (n x n, row-major); 0 or a status code */
typedef int (*appell_jac_fn)(void *ctx, double t, const double *s, double *J);

/* Radau IIA of order 5, the algorithm of scipy's Radau (Hairer & Wanner IV.8: simplified Newton on the
 * eigen-decomposed collocation system with one real and one complex LU, the same error estimate, step
 * control, Jacobian reuse and cubic dense output at te). work: 2 n^2 + 23 n doubles, cwork: n^2 + n complex
 * values (2 (n^2 + n) doubles), iwork: 2 n ints. counts: njev and nlu are kept in steps' neighbours below. */
typedef struct appell_implicit_counts {
    long njev, nlu;
} appell_implicit_counts;
int appell_radau5(const appell_system *sys, appell_jac_fn jac, double t0, double t1, double *y, double rtol,
                  const double *atol, const double *te, long m, double max_step, double first_step, long max_steps,
                  double *work, double *cwork, int *iwork, double *out, appell_counts *counts,
                  appell_implicit_counts *icounts);

/* scipy's select_initial_step for an error estimator of `order`: f0 = f(t0, y); f1 and tmp are scratch. */
int appell_first_step(const appell_system *sys, double t0, double t1, const double *y, const double *f0,
                      double *f1, double *tmp, const double *atol, double rtol, double max_step, int order,
                      double *h_abs);

#ifdef __cplusplus
}
#endif
#endif
