/* appell_runtime.c -- profiles and the explicit integrators of appell (see appell_runtime.h). Plain C99. */
#include <math.h>
#include <stddef.h>

#include "appell_runtime.h"

static const double APPELL_PI = 3.14159265358979323846;

void appell_profile(int kind, const double *c, double t, double out[3])
{
    out[0] = out[1] = out[2] = 0.0;
    if (kind == 1) {
        out[0] = c[0];
    } else if (kind == 2 || kind == 3) { /* cycloidal (Yuksel & Gurgoze eq. 28) or quintic, held after T */
        double T = c[2];
        if (t <= 0.0) {
            out[0] = c[0];
        } else if (t >= T) {
            out[0] = c[0] + c[1];
        } else if (kind == 2) {
            double w = 2.0 * APPELL_PI / T, s = sin(w * t), co = cos(w * t), rate = c[1] / T;
            out[0] = c[0] + rate * (t - s / w);
            out[1] = rate * (1.0 - co);
            out[2] = rate * w * s;
        } else {
            double x = t / T;
            out[0] = c[0] + c[1] * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
            out[1] = c[1] * 30.0 * x * x * (1.0 - x) * (1.0 - x) / T;
            out[2] = c[1] * 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (T * T);
        }
    } else if (kind == 4) { /* amplitude, frequency (Hz), phase, offset */
        double w = 2.0 * APPELL_PI * c[1], s = sin(w * t + c[2]), co = cos(w * t + c[2]);
        out[0] = c[3] + c[0] * s;
        out[1] = c[0] * w * co;
        out[2] = -c[0] * w * w * s;
    } else if (kind == 5) { /* n, breakpoints c[1..n+1], then the cubic coefficients c0[n] .. c3[n] */
        int n = (int)c[0], lo = 0, hi = n - 1, i;
        double x;
        if (t < c[1]) {
            out[0] = c[4 * n + 2];
            return;
        }
        if (t > c[n + 1]) {
            i = n - 1;
            x = c[n + 1] - c[1 + i];
            out[0] = ((c[n + 2 + i] * x + c[2 * n + 2 + i]) * x + c[3 * n + 2 + i]) * x + c[4 * n + 2 + i];
            return;
        }
        while (lo < hi) {
            int mid = (lo + hi + 1) / 2;
            if (c[1 + mid] <= t)
                lo = mid;
            else
                hi = mid - 1;
        }
        i = lo;
        x = t - c[1 + i];
        out[0] = ((c[n + 2 + i] * x + c[2 * n + 2 + i]) * x + c[3 * n + 2 + i]) * x + c[4 * n + 2 + i];
        out[1] = (3.0 * c[n + 2 + i] * x + 2.0 * c[2 * n + 2 + i]) * x + c[3 * n + 2 + i];
        out[2] = 6.0 * c[n + 2 + i] * x + 2.0 * c[2 * n + 2 + i];
    }
}

static int check(const appell_system *sys, appell_check_fn fn, double t, const double *s)
{
    return fn ? fn(sys->ctx, t, s) : 0;
}

static int fail(appell_counts *counts, int code, double t, double v)
{
    counts->t_fail = t;
    counts->v_fail = v;
    return code;
}

int appell_rk4(const appell_system *sys, double t0, double t1, double dt, long nsteps, const double *te, long m,
               double *x, double *work, double *out, appell_counts *counts)
{
    const int n = sys->n;
    double *k1 = work, *k2 = work + n, *k3 = work + 2 * n, *k4 = work + 3 * n, *tmp = work + 4 * n,
           *fn = work + 5 * n, *xn = work + 6 * n;
    long j = 0;
    int rc;
    counts->outputs = counts->steps = counts->rejected = 0;
    if ((rc = check(sys, sys->check, t0, x)) || (rc = sys->deriv(sys->ctx, t0, x, k1)))
        return rc;
    for (long k = 0; k < nsteps; ++k) {
        if (!te) {
            for (int i = 0; i < n; ++i) out[k * n + i] = x[i];
            counts->outputs = k + 1;
        }
        double t = fmin(t0 + dt * k, t1);
        double tn = k == nsteps - 1 ? t1 : fmin(t0 + dt * (k + 1), t1); /* the last step ends at t1 */
        double h = tn - t;
        for (int i = 0; i < n; ++i) tmp[i] = x[i] + h / 2 * k1[i];
        if ((rc = sys->deriv(sys->ctx, t + h / 2, tmp, k2)))
            return rc;
        for (int i = 0; i < n; ++i) tmp[i] = x[i] + h / 2 * k2[i];
        if ((rc = sys->deriv(sys->ctx, t + h / 2, tmp, k3)))
            return rc;
        for (int i = 0; i < n; ++i) tmp[i] = x[i] + h * k3[i];
        if ((rc = sys->deriv(sys->ctx, t + h, tmp, k4)))
            return rc;
        for (int i = 0; i < n; ++i) {
            xn[i] = x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
            if (!isfinite(xn[i]))
                return fail(counts, APPELL_E_DIVERGED, t, dt);
        }
        if ((rc = check(sys, sys->check, tn, xn)) || (rc = sys->deriv(sys->ctx, tn, xn, fn)))
            return rc;
        counts->steps = k + 1;
        if (te) { /* cubic Hermite interpolation of the step */
            for (; j < m && te[j] <= tn; ++j) {
                double sx = (te[j] - t) / h;
                double h00 = (2 * sx - 3) * sx * sx + 1, h10 = ((sx - 2) * sx + 1) * sx;
                double h01 = (3 - 2 * sx) * sx * sx, h11 = (sx - 1) * sx * sx;
                for (int i = 0; i < n; ++i)
                    out[j * n + i] = h00 * x[i] + h10 * h * k1[i] + h01 * xn[i] + h11 * h * fn[i];
                counts->outputs = j + 1;
            }
        }
        for (int i = 0; i < n; ++i) {
            x[i] = xn[i];
            k1[i] = fn[i];
        }
        if ((rc = check(sys, sys->report, tn, x)))
            return rc;
    }
    if (!te) {
        for (int i = 0; i < n; ++i) out[nsteps * n + i] = x[i];
        counts->outputs = nsteps + 1;
    }
    return 0;
}

/* Dormand-Prince 5(4): the coefficients of scipy's RK45, dense output with Shampine's c_6 */
static const double DP_C[6] = {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0};
static const double DP_A[6][5] = {
    {0.0, 0.0, 0.0, 0.0, 0.0},
    {1.0 / 5.0, 0.0, 0.0, 0.0, 0.0},
    {3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0},
    {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0},
    {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0},
    {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0},
};
static const double DP_B[6] = {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0};
static const double DP_E[7] = {-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0,
                               -22.0 / 525.0, 1.0 / 40.0};
static const double DP_P[7][4] = {
    {1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0},
    {0.0, 0.0, 0.0, 0.0},
    {0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0},
    {0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0},
    {0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0, 701980252875.0 / 199316789632.0},
    {0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0},
    {0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0},
};

/* The components the error norms count: those with a finite atol (a component given atol = +inf, such as a
 * forward sensitivity left out of the error control, is integrated but not counted; at least one). */
static int counted(int n, const double *atol)
{
    int c = 0;
    for (int i = 0; i < n; ++i) c += isfinite(atol[i]) ? 1 : 0;
    return c > 0 ? c : 1;
}

int appell_first_step(const appell_system *sys, double t0, double t1, const double *y, const double *f0,
                      double *f1, double *tmp, const double *atol, double rtol, double max_step, int order,
                      double *h_abs)
{
    const int n = sys->n, nerr = counted(n, atol);
    double d0 = 0.0, d1 = 0.0, d2 = 0.0, h0, h1;
    int rc;
    for (int i = 0; i < n; ++i) {
        double sc = atol[i] + fabs(y[i]) * rtol;
        d0 += (y[i] / sc) * (y[i] / sc);
        d1 += (f0[i] / sc) * (f0[i] / sc);
    }
    d0 = sqrt(d0 / nerr);
    d1 = sqrt(d1 / nerr);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, fabs(t1 - t0));
    for (int i = 0; i < n; ++i) tmp[i] = y[i] + h0 * f0[i];
    if ((rc = sys->deriv(sys->ctx, t0 + h0, tmp, f1)))
        return rc;
    for (int i = 0; i < n; ++i) {
        double sc = atol[i] + fabs(y[i]) * rtol, d = (f1[i] - f0[i]) / sc;
        d2 += d * d;
    }
    d2 = sqrt(d2 / nerr) / h0;
    if (d1 <= 1e-15 && d2 <= 1e-15)
        h1 = fmax(1e-6, h0 * 1e-3);
    else
        h1 = pow(0.01 / fmax(d1, d2), 1.0 / (order + 1));
    *h_abs = fmin(fmin(100 * h0, h1), fmin(fabs(t1 - t0), max_step));
    return 0;
}

int appell_dopri5(const appell_system *sys, double t0, double t1, double *y, double rtol, const double *atol,
                  const double *te, long m, double max_step, double first_step, long max_steps, double *work,
                  double *out, appell_counts *counts)
{
    const int n = sys->n, nerr = counted(n, atol);
    double *K = work, *y_new = work + 7 * n, *tmp = work + 8 * n; /* K: the 7 stages, row by row */
    double t = t0, h_abs;
    long j = 0;
    int rc;
    counts->outputs = counts->steps = counts->rejected = 0;
    if ((rc = check(sys, sys->check, t, y)) || (rc = sys->deriv(sys->ctx, t, y, K)))
        return rc;
    if (first_step > 0)
        h_abs = first_step;
    else if ((rc = appell_first_step(sys, t0, t1, y, K, K + n, tmp, atol, rtol, max_step, 4, &h_abs)))
        return rc;
    for (; j < m && te[j] <= t0; ++j) /* output at the start */
        for (int i = 0; i < n; ++i) out[j * n + i] = y[i];
    counts->outputs = j;
    while (t < t1) {
        double min_step = 10 * fabs(nextafter(t, INFINITY) - t), t_new = t, h = 0.0;
        int accepted = 0, rejected = 0;
        if (h_abs > max_step)
            h_abs = max_step;
        else if (h_abs < min_step)
            h_abs = min_step;
        while (!accepted) {
            double err = 0.0;
            if (h_abs < min_step)
                return fail(counts, APPELL_E_STEP, t, h_abs);
            t_new = t + h_abs;
            if (t_new > t1)
                t_new = t1;
            h = t_new - t;
            h_abs = fabs(h);
            for (int st = 1; st < 6; ++st) {
                for (int i = 0; i < n; ++i) {
                    double xx = 0.0;
                    for (int k = 0; k < st; ++k) xx += K[k * n + i] * DP_A[st][k];
                    tmp[i] = y[i] + xx * h;
                }
                if ((rc = sys->deriv(sys->ctx, t + DP_C[st] * h, tmp, K + st * n)))
                    return rc;
            }
            for (int i = 0; i < n; ++i) {
                double xx = 0.0;
                for (int k = 0; k < 6; ++k) xx += K[k * n + i] * DP_B[k];
                y_new[i] = y[i] + h * xx;
            }
            if ((rc = sys->deriv(sys->ctx, t + h, y_new, K + 6 * n)))
                return rc;
            for (int i = 0; i < n; ++i) {
                double xx = 0.0;
                for (int k = 0; k < 7; ++k) xx += K[k * n + i] * DP_E[k];
                double sc = atol[i] + fmax(fabs(y[i]), fabs(y_new[i])) * rtol;
                err += (xx * h / sc) * (xx * h / sc);
            }
            err = sqrt(err / nerr);
            if (err < 1) {
                double factor = err == 0 ? 10.0 : fmin(10.0, 0.9 * pow(err, -0.2));
                if (rejected)
                    factor = fmin(1.0, factor);
                h_abs *= factor;
                accepted = 1;
            } else {
                if (!isfinite(err))
                    return fail(counts, APPELL_E_DIVERGED, t, 0.0);
                h_abs *= fmax(0.2, 0.9 * pow(err, -0.2));
                rejected = 1;
                counts->rejected += 1;
            }
        }
        counts->steps += 1;
        if (max_steps && counts->steps >= max_steps && t_new < t1)
            return fail(counts, APPELL_E_MAXSTEPS, t_new, (double)counts->steps);
        if ((rc = check(sys, sys->check, t_new, y_new)))
            return rc;
        for (; j < m && te[j] <= t_new; ++j) { /* the dense output of this step */
            double px = (te[j] - t) / h, px2 = px * px, px3 = px2 * px, px4 = px3 * px;
            for (int i = 0; i < n; ++i) {
                double xx = 0.0;
                for (int k = 0; k < 7; ++k)
                    xx += K[k * n + i] * (DP_P[k][0] * px + DP_P[k][1] * px2 + DP_P[k][2] * px3 + DP_P[k][3] * px4);
                out[j * n + i] = y[i] + h * xx;
            }
        }
        counts->outputs = j;
        t = t_new;
        for (int i = 0; i < n; ++i) {
            y[i] = y_new[i];
            K[i] = K[6 * n + i];
        }
        if ((rc = check(sys, sys->report, t, y)))
            return rc;
    }
    return 0;
}

/* ---- Radau IIA of order 5 (scipy.integrate._ivp.radau, in C) ------------------------------------------------ */
#include <complex.h>

#define NEWTON_MAXITER 6
static const double RT[3][3] = {{0.09443876248897524, -0.14125529502095421, 0.03002919410514742},
                                {0.25021312296533332, 0.20412935229379994, -0.38294211275726192},
                                {1.0, 1.0, 0.0}};
static const double RTI[3][3] = {{4.17871859155190428, 0.32768282076106237, 0.52337644549944951},
                                 {-4.17871859155190428, -0.32768282076106237, 0.47662355450055044},
                                 {0.50287263494578682, -2.57192694985560522, 0.59603920482822492}};

/* LU with partial pivoting in place (row-major n x n); 1 if singular */
static int lu_real(int n, double *A, int *piv)
{
    for (int k = 0; k < n; ++k) {
        int p = k;
        double big = fabs(A[k * n + k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(A[i * n + k]) > big) {
                big = fabs(A[i * n + k]);
                p = i;
            }
        if (big == 0.0)
            return 1;
        piv[k] = p;
        if (p != k)
            for (int j = 0; j < n; ++j) {
                double v = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = v;
            }
        for (int i = k + 1; i < n; ++i) {
            double v = A[i * n + k] /= A[k * n + k];
            if (v != 0.0)
                for (int j = k + 1; j < n; ++j) A[i * n + j] -= v * A[k * n + j];
        }
    }
    return 0;
}

static void solve_real(int n, const double *A, const int *piv, double *b)
{
    for (int k = 0; k < n; ++k)
        if (piv[k] != k) {
            double v = b[k];
            b[k] = b[piv[k]];
            b[piv[k]] = v;
        }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < i; ++k) b[i] -= A[i * n + k] * b[k];
    for (int i = n - 1; i >= 0; --i) {
        for (int k = i + 1; k < n; ++k) b[i] -= A[i * n + k] * b[k];
        b[i] /= A[i * n + i];
    }
}

static double cabs1(double complex z) { return fabs(creal(z)) + fabs(cimag(z)); }

/* the solves of a block-diagonal matrix with identical blocks of size b (A: one b x b factor) */
static void solve_real_blocks(int n, int b, const double *A, const int *piv, double *x)
{
    for (int c = 0; c < n; c += b) solve_real(b, A, piv, x + c);
}

static int lu_complex(int n, double complex *A, int *piv)
{
    for (int k = 0; k < n; ++k) {
        int p = k;
        double big = cabs1(A[k * n + k]);
        for (int i = k + 1; i < n; ++i)
            if (cabs1(A[i * n + k]) > big) {
                big = cabs1(A[i * n + k]);
                p = i;
            }
        if (big == 0.0)
            return 1;
        piv[k] = p;
        if (p != k)
            for (int j = 0; j < n; ++j) {
                double complex v = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = v;
            }
        for (int i = k + 1; i < n; ++i) {
            double complex v = A[i * n + k] /= A[k * n + k];
            if (v != 0.0)
                for (int j = k + 1; j < n; ++j) A[i * n + j] -= v * A[k * n + j];
        }
    }
    return 0;
}

static void solve_complex(int n, const double complex *A, const int *piv, double complex *b)
{
    for (int k = 0; k < n; ++k)
        if (piv[k] != k) {
            double complex v = b[k];
            b[k] = b[piv[k]];
            b[piv[k]] = v;
        }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < i; ++k) b[i] -= A[i * n + k] * b[k];
    for (int i = n - 1; i >= 0; --i) {
        for (int k = i + 1; k < n; ++k) b[i] -= A[i * n + k] * b[k];
        b[i] /= A[i * n + i];
    }
}

/* scipy's predict_factor; -1 stands for None */
static double predict(double h_abs, double h_abs_old, double err, double err_old)
{
    double mult = 1.0;
    if (!(err_old < 0 || h_abs_old < 0 || err == 0))
        mult = h_abs / h_abs_old * pow(err_old / err, 0.25);
    if (err == 0)
        return INFINITY;
    return fmin(1.0, mult) * pow(err, -0.25);
}

static void solve_complex_blocks(int n, int b, const double complex *A, const int *piv, double complex *x)
{
    for (int c = 0; c < n; c += b) solve_complex(b, A, piv, x + c);
}

int appell_radau5(const appell_system *sys, appell_jac_fn jac, double t0, double t1, double *y, double rtol,
                  const double *atol, const double *te, long m, double max_step, double first_step, long max_steps,
                  double *work, double *cwork, int *iwork, double *out, appell_counts *counts,
                  appell_implicit_counts *icounts)
{
    const int n = sys->n, nerr = counted(n, atol);
    /* a block-diagonal Jacobian with identical blocks (its first block is used): LUs of one block */
    const int nb = sys->block > 0 && sys->block < n && n % sys->block == 0 ? sys->block : n;
    const double s6 = sqrt(6.0);
    const double C0 = (4.0 - s6) / 10.0, C1 = (4.0 + s6) / 10.0;
    const double E0 = (-13.0 - 7.0 * s6) / 3.0, E1 = (-13.0 + 7.0 * s6) / 3.0, E2 = -1.0 / 3.0;
    const double MU_REAL = 3.0 + pow(3.0, 2.0 / 3.0) - pow(3.0, 1.0 / 3.0);
    const double complex MU_COMPLEX = (3.0 + 0.5 * (pow(3.0, 1.0 / 3.0) - pow(3.0, 2.0 / 3.0)))
                                      - 0.5 * (pow(3.0, 5.0 / 6.0) + pow(3.0, 7.0 / 6.0)) * I;
    const double P[3][3] = {{13.0 / 3.0 + 7.0 * s6 / 3.0, -23.0 / 3.0 - 22.0 * s6 / 3.0, 10.0 / 3.0 + 5.0 * s6},
                            {13.0 / 3.0 - 7.0 * s6 / 3.0, -23.0 / 3.0 + 22.0 * s6 / 3.0, 10.0 / 3.0 - 5.0 * s6},
                            {1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0}};
    double *J = work, *LR = J + n * n, *y_new = LR + n * n, *f = y_new + n, *fn = f + n, *tmp = fn + n,
           *sc = tmp + n, *ze = sc + n, *er = ze + n, *y_prev = er + n, *Z = y_prev + n, *W = Z + 3 * n,
           *F = W + 3 * n, *Q = F + 3 * n, *dW = Q + 3 * n;
    double complex *LC = (double complex *)cwork, *fc = LC + n * n;
    int *piv_r = iwork, *piv_c = iwork + n;
    double t = t0, h_abs, h_abs_old = -1.0, err_old = -1.0, err_norm = 0.0, rate = -1.0, t_prev = t0, h_prev = 1.0;
    double newton_tol = fmax(10 * 2.220446049250313e-16 / rtol, fmin(0.03, sqrt(rtol)));
    int lu_ok = 0, have_sol = 0, current_jac, n_iter = 0, rc, failure = 0;
    long j = 0;
    counts->outputs = counts->steps = counts->rejected = 0;
    icounts->njev = icounts->nlu = 0;
    if ((rc = check(sys, sys->check, t, y)) || (rc = sys->deriv(sys->ctx, t, y, f)))
        return rc;
    if (first_step > 0)
        h_abs = first_step;
    else if ((rc = appell_first_step(sys, t0, t1, y, f, fn, tmp, atol, rtol, max_step, 3, &h_abs)))
        return rc;
    if ((rc = jac(sys->ctx, t, y, J)))
        return rc;
    icounts->njev += 1;
    current_jac = 1;
    for (; j < m && te[j] <= t0; ++j)
        for (int i = 0; i < n; ++i) out[j * n + i] = y[i];
    counts->outputs = j;
    while (t < t1) {
        double min_step = 10 * fabs(nextafter(t, INFINITY) - t), h_abs_start = h_abs, t_new = t, h = 0.0;
        double safety = 1.0;
        int accepted = 0, rejected = 0;
        if (h_abs > max_step) {
            h_abs = max_step;
            h_abs_old = err_old = -1.0;
        } else if (h_abs < min_step) {
            h_abs = min_step;
            h_abs_old = err_old = -1.0;
        }
        while (!accepted) {
            double ch[3], mu_r;
            double complex mu_c;
            int converged = 0;
            if (h_abs < min_step) /* the last failure of a stage evaluation says more than the step size */
                return failure ? failure : fail(counts, APPELL_E_STEP, t, h_abs);
            t_new = t + h_abs;
            if (t_new > t1)
                t_new = t1;
            h = t_new - t;
            h_abs = fabs(h);
            ch[0] = h * C0;
            ch[1] = h * C1;
            ch[2] = h;
            for (int k = 0; k < 3; ++k) /* the starting guess: last step's collocation polynomial, extrapolated */
                for (int i = 0; i < n; ++i) {
                    double px = (t + ch[k] - t_prev) / h_prev;
                    Z[k * n + i] = have_sol ? y_prev[i] + px * (Q[i * 3] + px * (Q[i * 3 + 1] + px * Q[i * 3 + 2])) - y[i]
                                            : 0.0;
                }
            for (int i = 0; i < n; ++i) sc[i] = atol[i] + fabs(y[i]) * rtol;
            mu_r = MU_REAL / h;
            mu_c = MU_COMPLEX / h;
            while (!converged) {
                double dW_old = -1.0;
                if (!lu_ok) {
                    for (int i = 0; i < nb; ++i)
                        for (int k = 0; k < nb; ++k) {
                            LR[i * nb + k] = -J[i * n + k] + (i == k ? mu_r : 0.0);
                            LC[i * nb + k] = -J[i * n + k] + (i == k ? mu_c : 0.0);
                        }
                    if (lu_real(nb, LR, piv_r) || lu_complex(nb, LC, piv_c))
                        return fail(counts, APPELL_E_SINGULAR, t, h);
                    icounts->nlu += 2;
                    lu_ok = 1;
                }
                /* simplified Newton on the transformed collocation system (scipy's solve_collocation_system) */
                for (int k = 0; k < 3; ++k)
                    for (int i = 0; i < n; ++i)
                        W[k * n + i] = RTI[k][0] * Z[i] + RTI[k][1] * Z[n + i] + RTI[k][2] * Z[2 * n + i];
                rate = -1.0;
                for (n_iter = 1; n_iter <= NEWTON_MAXITER; ++n_iter) {
                    int bad = 0;
                    double dnorm = 0.0;
                    for (int k = 0; k < 3 && !bad; ++k) {
                        for (int i = 0; i < n; ++i) tmp[i] = y[i] + Z[k * n + i];
                        if ((rc = sys->deriv(sys->ctx, t + ch[k], tmp, F + k * n))) {
                            failure = rc; /* a wild iterate: not converged, try a smaller step */
                            bad = 1;
                        }
                    }
                    for (int i = 0; i < 3 * n && !bad; ++i)
                        if (!isfinite(F[i]))
                            bad = 1;
                    if (bad)
                        break;
                    for (int i = 0; i < n; ++i) {
                        dW[i] = F[i] * RTI[0][0] + F[n + i] * RTI[0][1] + F[2 * n + i] * RTI[0][2] - mu_r * W[i];
                        fc[i] = F[i] * (RTI[1][0] + RTI[2][0] * I) + F[n + i] * (RTI[1][1] + RTI[2][1] * I)
                                + F[2 * n + i] * (RTI[1][2] + RTI[2][2] * I) - mu_c * (W[n + i] + W[2 * n + i] * I);
                    }
                    solve_real_blocks(n, nb, LR, piv_r, dW);
                    solve_complex_blocks(n, nb, LC, piv_c, fc);
                    for (int i = 0; i < n; ++i) {
                        dW[n + i] = creal(fc[i]);
                        dW[2 * n + i] = cimag(fc[i]);
                        for (int k = 0; k < 3; ++k) dnorm += (dW[k * n + i] / sc[i]) * (dW[k * n + i] / sc[i]);
                    }
                    dnorm = sqrt(dnorm / (3 * nerr));
                    if (dW_old >= 0)
                        rate = dnorm / dW_old;
                    if (rate >= 0 && (rate >= 1 || pow(rate, NEWTON_MAXITER - n_iter + 1) / (1 - rate) * dnorm > newton_tol))
                        break;
                    for (int i = 0; i < 3 * n; ++i) W[i] += dW[i];
                    for (int k = 0; k < 3; ++k)
                        for (int i = 0; i < n; ++i)
                            Z[k * n + i] = RT[k][0] * W[i] + RT[k][1] * W[n + i] + RT[k][2] * W[2 * n + i];
                    if (dnorm == 0 || (rate >= 0 && rate / (1 - rate) * dnorm < newton_tol)) {
                        converged = 1;
                        break;
                    }
                    dW_old = dnorm;
                }
                if (n_iter > NEWTON_MAXITER)
                    n_iter = NEWTON_MAXITER;
                if (!converged) {
                    if (current_jac)
                        break;
                    if ((rc = jac(sys->ctx, t, y, J)))
                        return rc;
                    icounts->njev += 1;
                    current_jac = 1;
                    lu_ok = 0;
                }
            }
            if (!converged) {
                h_abs *= 0.5;
                lu_ok = 0;
                continue;
            }
            err_norm = 0.0;
            for (int i = 0; i < n; ++i) {
                y_new[i] = y[i] + Z[2 * n + i];
                ze[i] = (Z[i] * E0 + Z[n + i] * E1 + Z[2 * n + i] * E2) / h;
                er[i] = f[i] + ze[i];
            }
            solve_real_blocks(n, nb, LR, piv_r, er);
            for (int i = 0; i < n; ++i) {
                sc[i] = atol[i] + fmax(fabs(y[i]), fabs(y_new[i])) * rtol;
                err_norm += (er[i] / sc[i]) * (er[i] / sc[i]);
            }
            err_norm = sqrt(err_norm / nerr);
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter);
            if (rejected && err_norm > 1) {
                for (int i = 0; i < n; ++i) tmp[i] = y[i] + er[i];
                if ((rc = sys->deriv(sys->ctx, t, tmp, fn)))
                    return rc;
                for (int i = 0; i < n; ++i) er[i] = fn[i] + ze[i];
                solve_real_blocks(n, nb, LR, piv_r, er);
                err_norm = 0.0;
                for (int i = 0; i < n; ++i) err_norm += (er[i] / sc[i]) * (er[i] / sc[i]);
                err_norm = sqrt(err_norm / nerr);
            }
            if (!isfinite(err_norm))
                return fail(counts, APPELL_E_DIVERGED, t, 0.0);
            if (err_norm > 1) {
                h_abs *= fmax(0.2, safety * predict(h_abs, h_abs_old, err_norm, err_old));
                lu_ok = 0;
                rejected = 1;
                counts->rejected += 1;
            } else {
                accepted = 1;
            }
        }
        int recompute = n_iter > 2 && rate > 1e-3;
        double factor = fmin(10.0, safety * predict(h_abs, h_abs_old, err_norm, err_old));
        if (!recompute && factor < 1.2)
            factor = 1.0;
        else
            lu_ok = 0;
        if ((rc = sys->deriv(sys->ctx, t_new, y_new, fn)))
            return rc;
        counts->steps += 1;
        if (max_steps && counts->steps >= max_steps && t_new < t1)
            return fail(counts, APPELL_E_MAXSTEPS, t_new, (double)counts->steps);
        if ((rc = check(sys, sys->check, t_new, y_new)))
            return rc;
        if (recompute) {
            if ((rc = jac(sys->ctx, t_new, y_new, J)))
                return rc;
            icounts->njev += 1;
            current_jac = 1;
        } else {
            current_jac = 0;
        }
        h_abs_old = h_abs_start;
        err_old = err_norm;
        h_abs *= factor;
        for (int i = 0; i < n; ++i) /* the dense output of this step: y + Q [x, x^2, x^3] */
            for (int k = 0; k < 3; ++k) Q[i * 3 + k] = Z[i] * P[0][k] + Z[n + i] * P[1][k] + Z[2 * n + i] * P[2][k];
        for (; j < m && te[j] <= t_new; ++j) {
            double px = (te[j] - t) / h;
            for (int i = 0; i < n; ++i)
                out[j * n + i] = y[i] + px * (Q[i * 3] + px * (Q[i * 3 + 1] + px * Q[i * 3 + 2]));
        }
        counts->outputs = j;
        for (int i = 0; i < n; ++i) {
            y_prev[i] = y[i];
            y[i] = y_new[i];
            f[i] = fn[i];
        }
        t_prev = t;
        h_prev = h;
        have_sol = 1;
        t = t_new;
        if ((rc = check(sys, sys->report, t, y)))
            return rc;
    }
    return 0;
}
