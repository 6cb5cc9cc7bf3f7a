/* appell_driver.c -- see appell_driver.h. The same inputs and controllers as appell's Python drive
 * (appell/_drive.pyx) for the laws a standalone program can have: profiles and PD/PID. */
#include <math.h>
#include <stddef.h>

#include "appell_model.h"
#include "appell_driver.h"

/* prescribed values into pr, inputs plus PD/PID efforts into u, the tracking errors into err */
static int inputs(appell_drive *d, double t, const double *s)
{
    const appell_model *m = d->model;
    const int nq = m->nq, npr = m->npr;
    double ref[3];
    for (int k = 0; k < npr; ++k) {
        appell_profile(d->kind[k], d->data + d->offset[k], t, ref);
        d->pr[k] = ref[0];
        d->pr[npr + k] = ref[1];
        d->pr[2 * npr + k] = ref[2];
    }
    for (int k = 0; k < nq; ++k) {
        appell_profile(d->kind[npr + k], d->data + d->offset[npr + k], t, ref);
        d->u[k] = ref[0] + (d->u_extra ? d->u_extra[k] : 0.0);
    }
    for (int k = 0; k < d->nc; ++k) {
        int j = d->measure[k];
        appell_profile(d->kind[npr + nq + k], d->data + d->offset[npr + nq + k], t, ref);
        double e = ref[0] - s[j], v = d->kp[k] * e + d->kd[k] * (ref[1] - s[nq + j]);
        d->err[k] = e;
        if (d->zslot[k] >= 0)
            v += d->ki[k] * s[2 * nq + d->zslot[k]];
        d->u[d->act[k]] += v;
    }
    for (int k = 0; k < nq; ++k)
        if (!isfinite(d->u[k]))
            return APPELL_E_INPUT;
    return 0;
}

int appell_drive_deriv(void *ctx, double t, const double *s, double *s_dot)
{
    appell_drive *d = (appell_drive *)ctx;
    const appell_model *m = d->model;
    const int nq = m->nq;
    int rc = inputs(d, t, s);
    if (rc)
        return rc;
    rc = m->rhs(t, s, d->pr, d->p, d->u, s_dot);
    d->nfev += 1;
    if (rc)
        return APPELL_E_NOT_PD;
    for (int k = 0; k < d->nc; ++k)
        if (d->zslot[k] >= 0)
            s_dot[2 * nq + d->zslot[k]] = d->err[k];
    return 0;
}

appell_system appell_drive_system(appell_drive *drive, int nz)
{
    appell_system sys = {2 * drive->model->nq + nz, appell_drive_deriv, NULL, NULL, drive};
    return sys;
}

int appell_drive_jacobian(void *ctx, double t, const double *s, double *J)
{
    appell_drive *d = (appell_drive *)ctx;
    const appell_model *m = d->model;
    const int nq = m->nq, nx = 2 * nq;
    int nz = 0, rc;
    for (int k = 0; k < d->nc; ++k)
        if (d->zslot[k] + 1 > nz)
            nz = d->zslot[k] + 1;
    const int n = nx + nz;
    if (!m->jacobian || !d->jwork)
        return APPELL_E_NO_JACOBIAN;
    double *dudx = d->jwork, *dudz = dudx + nq * nx, *jx = dudz + nq * nz, *minv = jx + nx * nx;
    if ((rc = inputs(d, t, s)))
        return rc;
    for (int i = 0; i < nq * nx; ++i) dudx[i] = 0.0;
    for (int i = 0; i < nq * nz; ++i) dudz[i] = 0.0;
    for (int k = 0; k < d->nc; ++k) { /* PD/PID: u[act] += kp (r - x_m) + kd (r' - x_m') + ki z */
        int a = d->act[k], j = d->measure[k];
        dudx[a * nx + j] -= d->kp[k];
        dudx[a * nx + nq + j] -= d->kd[k];
        if (d->zslot[k] >= 0)
            dudz[a * nz + d->zslot[k]] += d->ki[k];
    }
    if (m->jacobian(t, s, d->pr, d->p, d->u, dudx, jx, minv))
        return APPELL_E_NOT_PD;
    for (int i = 0; i < n * n; ++i) J[i] = 0.0;
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < nx; ++j) J[i * n + j] = jx[i * nx + j];
    for (int i = 0; i < nq; ++i) /* d qdd / d z = M^-1 du/dz */
        for (int j = 0; j < nz; ++j) {
            double v = 0.0;
            for (int k = 0; k < nq; ++k) v += minv[i * nq + k] * dudz[k * nz + j];
            J[(nq + i) * n + nx + j] = v;
        }
    for (int k = 0; k < d->nc; ++k) /* z_dot = reference - measured */
        if (d->zslot[k] >= 0)
            J[(nx + d->zslot[k]) * n + d->measure[k]] = -1.0;
    return 0;
}
