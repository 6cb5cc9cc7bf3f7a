/* appell_driver.h -- a model's motion in plain C: prescribed profiles, input profiles, PD/PID controllers
 * around the model's rhs, integrated by appell_runtime (rk4, dopri5). Written by `appell export --c`. */
#ifndef APPELL_DRIVER_H
#define APPELL_DRIVER_H

#include "appell_runtime.h"

#ifndef APPELL_MODEL_ABI
struct appell_model;
typedef struct appell_model appell_model;
#endif

/* Everything the driver needs besides the model; the arrays belong to the caller. */
typedef struct appell_drive {
    const appell_model *model;
    const double *p;      /* parameters (model->np) */
    /* profiles: prescribed coordinates (npr), then inputs of the free coordinates (nq), then the references
     * of the controllers (nc); kind[k] 0..5 (appell_profile), data at data + offset[k] */
    const int *kind, *offset;
    const double *data;
    /* PD/PID controllers: measured coordinate, coordinate acted on, integral slot (-1: none), gains */
    int nc;
    const int *measure, *act, *zslot;
    const double *kp, *ki, *kd;
    /* work, sized by the model: pr (3 npr), u (nq), err (nc) */
    double *pr, *u, *err;
    long nfev;
    const double *u_extra; /* generalised forces added to the inputs (nq), or NULL (an FMU's inputs) */
    double *jwork; /* for appell_drive_jacobian: nq (2 nq + nz) + 4 nq^2 + nq^2 doubles, or NULL */
} appell_drive;

/* d/ds of appell_drive_deriv (n x n, row-major, n = 2 nq + nz): the model's analytic Jacobian (a model
 * exported with its derivatives) with the PD/PID terms and the PID integrals; for radau5 (ctx: a drive). */
int appell_drive_jacobian(void *ctx, double t, const double *s, double *J);

/* work doubles appell_drive_jacobian needs for a model of nq free coordinates and nz PID integrals */
#define APPELL_DRIVE_JWORK(nq, nz) ((nq) * (2 * (nq) + (nz)) + 5 * (nq) * (nq) + 1)

/* status codes of the driver (beside those of appell_runtime.h) */
#define APPELL_E_NOT_PD 5 /* the mass matrix is not positive definite */
#define APPELL_E_INPUT 1  /* a profile or controller gave a non-finite value */
#define APPELL_E_NO_JACOBIAN 13 /* the model was exported without its derivatives */

/* d/dt [x, z] at (t, s) for appell_runtime's integrators (ctx: an appell_drive) */
int appell_drive_deriv(void *ctx, double t, const double *s, double *s_dot);

/* The system of a drive: 2 nq + (number of PID integrals) states. */
appell_system appell_drive_system(appell_drive *drive, int nz);

#endif
