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

int appell_first_step(const appell_system *sys, double t0, double t1, const double *y, const double *f0,
                      double *f1, double *tmp, const double *atol, double rtol, double max_step, int order,
                      double *h_abs)
{
    const int n = sys->n;
    double d0 = 0.0, d1 = 0.0, d2 = 0.0, h0, h1;
    int rc;
    for (int i = 0; i < n; ++i) {
        double sc = atol[i] + fabs(y[i]) * rtol;
        d0 += (y[i] / sc) * (y[i] / sc);
        d1 += (f0[i] / sc) * (f0[i] / sc);
    }
    d0 = sqrt(d0 / n);
    d1 = sqrt(d1 / n);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, fabs(t1 - t0));
    for (int i = 0; i < n; ++i) tmp[i] = y[i] + h0 * f0[i];
    if ((rc = sys->deriv(sys->ctx, t0 + h0, tmp, f1)))
        return rc;
    for (int i = 0; i < n; ++i) {
        double sc = atol[i] + fabs(y[i]) * rtol, d = (f1[i] - f0[i]) / sc;
        d2 += d * d;
    }
    d2 = sqrt(d2 / n) / h0;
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
    const int n = sys->n;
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
            err = sqrt(err / n);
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
