# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True
"""The closed loop in C: profiles, inputs and controllers around a compiled model's rhs.

One :class:`Drive` per simulation. It evaluates, at every call from the
integrator and without Python in between,

* the profiles of the prescribed coordinates (value, rate, acceleration),
* the input profiles of the free coordinates,
* the controllers: PD/PID on a joint or motor coordinate tracking a profile,
  and computed torque through the model's own inverse dynamics taken in the
  rigid limit (modal coordinates and their rates zero, every motor moving with
  its joint),

then the model's C ``rhs``. The model's functions come as PyCapsules from its
extension (``capsules()``), so this module is compiled once, at install.
A profile given as a Python function is called back (with the GIL).

The state the integrator sees is ``[x, z]``: the model's ``x = [q, q_dot]``
and one integral of the tracking error per PID controller.

Profile codes and their data (``appell.drive.pack_profile`` writes them):
0 none (zero), 1 constant (value), 2 cycloidal (start, travel, duration),
3 quintic (start, travel, duration), 4 sine (amplitude, frequency, phase,
offset), 5 table (n, t[n+1], then the cubic coefficients c0[n] .. c3[n] of
``sum c_k (t - t_i)^(3-k)``), 6 Python callable.
"""
from libc.math cimport ceil, fabs, isfinite, INFINITY
from posix.time cimport clock_gettime, timespec, CLOCK_MONOTONIC
from cpython.pycapsule cimport PyCapsule_GetPointer
cimport numpy as cnp
import numpy as np

cnp.import_array()

#: tangents per call of a model's compiled id_tangent (codegen.emit.SENSITIVITY_BLOCK)
DEF_BLOCK = 4

ctypedef int (*rhs_fn)(double, const double *, const double *, const double *, const double *, double *) noexcept nogil
ctypedef void (*inv_fn)(double, const double *, const double *, const double *, const double *, double *) noexcept nogil
ctypedef void (*mass_fn)(double, const double *, const double *, const double *, double *) noexcept nogil
ctypedef int (*jac_fn)(double, const double *, const double *, const double *, const double *, const double *,
                       double *, double *) noexcept nogil
ctypedef int (*sens_fn)(double, const double *, const double *, const double *, const double *, int,
                        const double *, const double *, const double *, double *, double *) noexcept nogil

cdef extern from "appell_runtime.h" nogil:
    ctypedef int (*appell_deriv_fn)(void *ctx, double t, const double *s, double *s_dot) noexcept nogil
    ctypedef int (*appell_check_fn)(void *ctx, double t, const double *s) noexcept nogil
    ctypedef struct appell_system:
        int n
        appell_deriv_fn deriv
        appell_check_fn check
        appell_check_fn report
        void *ctx
        int block
    ctypedef struct appell_counts:
        long outputs, steps, rejected
        double t_fail, v_fail
    int APPELL_E_MAXSTEPS, APPELL_E_STEP, APPELL_E_DIVERGED
    void appell_profile(int kind, const double *data, double t, double *out)
    int appell_rk4(const appell_system *sys, double t0, double t1, double dt, long nsteps, const double *te,
                   long m, double *x, double *work, double *out, appell_counts *counts)
    int appell_dopri5(const appell_system *sys, double t0, double t1, double *y, double rtol, const double *atol,
                      const double *te, long m, double max_step, double first_step, long max_steps, double *work,
                      double *out, appell_counts *counts)
    int appell_first_step(const appell_system *sys, double t0, double t1, const double *y, const double *f0,
                          double *f1, double *tmp, const double *atol, double rtol, double max_step, int order,
                          double *h_abs)
    ctypedef int (*appell_jac_fn)(void *ctx, double t, const double *s, double *J) noexcept nogil
    ctypedef struct appell_implicit_counts:
        long njev, nlu
    int APPELL_E_SINGULAR
    int appell_radau5(const appell_system *sys, appell_jac_fn jac, double t0, double t1, double *y, double rtol,
                      const double *atol, const double *te, long m, double max_step, double first_step,
                      long max_steps, double *work, double *cwork, int *iwork, double *out, appell_counts *counts,
                      appell_implicit_counts *icounts)

DEF LAW_PID = 0
DEF LAW_COMPUTED_TORQUE = 1

# status codes of the nogil evaluations and integrators (Drive._raise turns them into exceptions)
DEF E_INPUT = 1          # a non-finite input (err_k: the coordinate)
DEF E_PRESCRIBED = 2     # a non-finite prescribed value
DEF E_STATE = 3          # a non-finite state
DEF E_SINGULAR_FIRST = 4 # the mass matrix not positive definite at the first evaluation (err_k: pivot)
DEF E_NOT_PD = 5         # ... later in the run
DEF E_LEFT = 6           # a watched slide left its collar (left_*)
DEF E_MAXFEV = 7         # more rhs evaluations than max_nfev
DEF E_MAXSTEPS = 8       # more steps than max_steps (err_k: steps)
DEF E_PYTHON = 9         # a Python profile raised (pyexc)
DEF E_STEP = 10          # the step size fell below its floor
DEF E_DIVERGED = 11      # the error estimate or the state became NaN or infinite
DEF E_SINGULAR = 12      # radau5's Newton matrix is singular


class LeftCollar(Exception):
    """A watched prismatic coordinate left its bounds (see :meth:`Drive.set_limits`)."""


class TooManySteps(Exception):
    """A run reached its step (or rhs-evaluation) limit: ``args = (steps or evaluations, t)``."""


def evaluate(int kind, data, double t):
    """One packed profile at ``t``: ``(value, rate, acceleration)`` (for tests)."""
    cdef double[::1] d = np.ascontiguousarray(np.append(np.asarray(data, dtype=float), np.zeros(4)))
    cdef double out[3]
    appell_profile(kind, &d[0], t, out)  # padded: a profile given too few values reads zeros, never past the end
    return out[0], out[1], out[2]


cdef double _now() noexcept nogil:
    cdef timespec ts
    clock_gettime(CLOCK_MONOTONIC, &ts)
    return ts.tv_sec + 1e-9 * ts.tv_nsec


cdef int _sys_deriv(void *ctx, double t, const double *s, double *o) noexcept nogil:
    return (<Drive>ctx)._deriv_c(t, <double *>s, o)


cdef int _sys_check(void *ctx, double t, const double *s) noexcept nogil:
    return (<Drive>ctx)._limits_c(t, s)


cdef int _sys_jac(void *ctx, double t, const double *s, double *J) noexcept nogil:
    return (<Drive>ctx)._jacobian_c(t, s, J)


cdef int _sys_sens_deriv(void *ctx, double t, const double *s, double *o) noexcept nogil:
    return (<Drive>ctx)._sens_deriv_c(t, <double *>s, o)


cdef int _sys_sens_jac(void *ctx, double t, const double *s, double *J) noexcept nogil:
    return (<Drive>ctx)._sens_jacobian_c(t, s, J)


cdef int _sys_report(void *ctx, double t, const double *s) noexcept nogil:
    return (<Drive>ctx)._report(t)


cdef class Drive:
    """``drive(t, s) -> s_dot`` for an integrator, ``s = [x, z]`` (see the module docstring).

    Built by :func:`appell.drive.make_drive`; the arrays are checked there.
    """

    cdef rhs_fn rhs
    cdef inv_fn inv
    cdef mass_fn mass
    cdef inv_fn idj  # NULL without the analytic Jacobian
    cdef jac_fn jac
    cdef sens_fn sens  # NULL without parameter derivatives
    cdef readonly int ns  # forward sensitivities integrated with the state (0: none)
    cdef int nsp
    cdef bint has_sdu  # the sensitivities have directions in the inputs u as well (sdu)
    cdef double[::1] sdp, sdu, sjx
    # columns without a parameter direction (x0, inputs) stepped through d f / d x when there are more than
    # a tangent block of them: their indices (xcol), the others' (pcol) with their packed seeds and buffers
    cdef int nxcol, npcol
    cdef int[::1] xcol, pcol
    cdef double[::1] pdp, pdu, pbuf, pout
    cdef double[::1] dudx, dudz, jx, minv, gid, mr
    cdef readonly long njev  # Jacobian evaluations so far
    cdef public object partial  # (t, s) computed before a C integrator failed
    cdef readonly int nq, npr, nz
    cdef double[::1] p, pr, u, x, xr, qdd, tau, err
    # profiles: kind, offset into data, for prescribed (npr), inputs (nq), references (nc)
    cdef int[::1] kind, offset
    cdef double[::1] data
    cdef list callables
    # controllers
    cdef int nc
    cdef int[::1] law, measure, act, zslot, joint_of_motor, rigid_zero, ct_motor
    cdef double[::1] kp, ki, kd
    cdef readonly object capsule_owner
    cdef readonly tuple names, pnames
    cdef readonly long nfev  # rhs evaluations so far
    cdef public long max_nfev  # raise TooManySteps past this many evaluations (0: no limit)
    # watched prismatic coordinates: state index, bounds, strict lower bound
    cdef int nlim
    cdef int[::1] lim_index, lim_strict
    cdef double[::1] lim_lower, lim_upper
    cdef readonly int left_which  # the watched coordinate that left, or -1
    cdef readonly double left_t, left_value
    # what the last failing status code refers to (see _raise)
    cdef int err_k
    cdef double err_t, err_v
    cdef object pyexc
    cdef str err_method
    # the C integrators' progress callback and counts
    cdef bint has_progress
    cdef object progress
    cdef double progress_every, last_report

    def __init__(self, capsules, int nq, int npr, p, kind, offset, data, list callables,
                 law, measure, act, zslot, kp, ki, kd, joint_of_motor, rigid_zero, ct_motor):
        self.capsule_owner = capsules
        self.rhs = <rhs_fn>PyCapsule_GetPointer(capsules["rhs"], b"appell.rhs")
        self.inv = <inv_fn>PyCapsule_GetPointer(capsules["inverse_dynamics"], b"appell.inverse_dynamics")
        self.mass = <mass_fn>PyCapsule_GetPointer(capsules["mass_matrix"], b"appell.mass_matrix")
        if "jacobian" in capsules:
            self.idj = <inv_fn>PyCapsule_GetPointer(capsules["id_jacobian"], b"appell.id_jacobian")
            self.jac = <jac_fn>PyCapsule_GetPointer(capsules["jacobian"], b"appell.jacobian")
        if "sensitivity" in capsules:
            self.sens = <sens_fn>PyCapsule_GetPointer(capsules["sensitivity"], b"appell.sensitivity")
        self.ns, self.nsp = 0, 0
        self.sdp = np.zeros(1)
        self.sdu = np.zeros(1)
        self.has_sdu = False
        self.nxcol, self.npcol = 0, 0
        self.sjx = np.zeros(1)
        self.nq, self.npr = nq, npr
        self.p = np.ascontiguousarray(p, dtype=float)
        self.pr = np.zeros(3 * npr + 1)
        self.u = np.zeros(nq + 1)
        self.x = np.zeros(2 * nq + 1)
        self.xr = np.zeros(2 * nq + 1)
        self.qdd = np.zeros(nq + 1)
        self.tau = np.zeros(nq + npr + 1)
        self.err = np.zeros(len(law) + 1)  # each controller's tracking error at the last evaluation
        self.kind = np.ascontiguousarray(kind, dtype=np.intc)
        self.offset = np.ascontiguousarray(offset, dtype=np.intc)
        self.data = np.ascontiguousarray(np.append(data, 0.0), dtype=float)
        self.callables = callables
        self.law = np.ascontiguousarray(np.append(law, -1), dtype=np.intc)
        self.nc = len(law)
        self.measure = np.ascontiguousarray(np.append(measure, 0), dtype=np.intc)
        self.act = np.ascontiguousarray(np.append(act, 0), dtype=np.intc)
        self.zslot = np.ascontiguousarray(np.append(zslot, -1), dtype=np.intc)
        self.nz = int(np.max(zslot)) + 1 if len(zslot) else 0  # zslot is -1 for controllers without one
        self.kp = np.ascontiguousarray(np.append(kp, 0.0), dtype=float)
        self.ki = np.ascontiguousarray(np.append(ki, 0.0), dtype=float)
        self.kd = np.ascontiguousarray(np.append(kd, 0.0), dtype=float)
        self.joint_of_motor = np.ascontiguousarray(np.append(joint_of_motor, -1), dtype=np.intc)
        self.rigid_zero = np.ascontiguousarray(np.append(rigid_zero, 0), dtype=np.intc)
        self.ct_motor = np.ascontiguousarray(np.append(ct_motor, -1), dtype=np.intc)
        self.dudx = np.zeros(2 * nq * nq + 1)
        self.dudz = np.zeros(nq * self.nz + 1)
        self.jx = np.zeros(4 * nq * nq + 1)
        self.minv = np.zeros(nq * nq + 1)
        self.gid = np.zeros(2 * nq * nq + 1)
        self.mr = np.zeros(nq * nq + 1)
        self.set_limits([], [], [], [])
        self.names, self.pnames = (), ()

    @property
    def has_jacobian(self):
        return self.jac != NULL

    def set_limits(self, index, lower, upper, strict):
        """Watch the states ``index``: ``lower < s <= upper`` (``lower <= s`` where ``strict`` is 0).
        The integrators stop when a watched state leaves its bounds (see ``left_which``)."""
        self.nlim = len(index)
        self.lim_index = np.ascontiguousarray(np.append(index, 0), dtype=np.intc)
        self.lim_strict = np.ascontiguousarray(np.append(strict, 0), dtype=np.intc)
        self.lim_lower = np.ascontiguousarray(np.append(lower, 0.0), dtype=float)
        self.lim_upper = np.ascontiguousarray(np.append(upper, 0.0), dtype=float)
        self.left_which = -1

    def unwatch(self):
        """Stop watching (what left, if anything, stays in ``left_which``, ``left_t``, ``left_value``)."""
        self.nlim = 0

    cdef int _outside(self, const double *s) noexcept nogil:
        """The first watched coordinate outside its bounds at ``s``, or -1."""
        cdef int k
        cdef double v
        for k in range(self.nlim):
            v = s[self.lim_index[k]]  # a NaN is a divergence, not a slide out of the collar
            if v > self.lim_upper[k] or (v <= self.lim_lower[k] if self.lim_strict[k] else v < self.lim_lower[k]):
                return k
        return -1

    cdef int _limits_c(self, double t, const double *s) noexcept nogil:
        """``E_LEFT`` (with ``left_*`` set) if a watched coordinate left its bounds, else 0."""
        cdef int k = self._outside(s)
        if k >= 0:
            self.left_which, self.left_t, self.left_value = k, t, s[self.lim_index[k]]
            return E_LEFT
        return 0

    cdef int _check_limits(self, double t, const double *s) except -1:
        if self._limits_c(t, s):
            raise LeftCollar(self.left_which)
        return 0

    cdef int _profile(self, int k, double t, double *out) noexcept nogil:
        """A profile's value, rate and acceleration at ``t``; a Python one is called with the GIL (its error
        is kept in ``pyexc``: returns ``E_PYTHON``)."""
        cdef int kd = self.kind[k]
        if kd == 6:  # no Python objects of its own here: that would take the GIL on every call
            with gil:
                return self._call_profile(k, t, out)
        appell_profile(kd, &self.data[self.offset[k]], t, out)
        return 0

    cdef int _call_profile(self, int k, double t, double *out) noexcept:
        try:
            v = self.callables[self.offset[k]](t)
            out[0], out[1], out[2] = v
        except BaseException as exc:
            self.pyexc = exc
            return E_PYTHON
        return 0

    cdef int _inputs_c(self, double t, const double *x, const double *z) noexcept nogil:
        """Prescribed values into pr, inputs plus control efforts into u; a status code (``err_*`` say more)."""
        cdef int nq = self.nq, npr = self.npr, k, j, m, any_ct = 0
        cdef double ref[3]
        cdef double e, ed, v
        for k in range(npr):
            if self._profile(k, t, ref):
                return E_PYTHON
            self.pr[k] = ref[0]
            self.pr[npr + k] = ref[1]
            self.pr[2 * npr + k] = ref[2]
        for k in range(nq):
            if self.kind[npr + k] == 0:
                self.u[k] = 0.0
            else:
                if self._profile(npr + k, t, ref):
                    return E_PYTHON
                self.u[k] = ref[0]
        for k in range(self.nc):
            if self.law[k] == LAW_PID:
                if self._profile(npr + nq + k, t, ref):
                    return E_PYTHON
                m = self.measure[k]
                e = ref[0] - x[m]
                self.err[k] = e
                ed = ref[1] - x[nq + m]
                v = self.kp[k] * e + self.kd[k] * ed
                if self.zslot[k] >= 0:
                    v += self.ki[k] * z[self.zslot[k]]
                self.u[self.act[k]] += v
            else:
                any_ct = 1
        if any_ct:
            # the rigid limit of the state: modal coordinates at rest, motors with their joints
            for j in range(2 * nq):
                self.xr[j] = 0.0 if self.rigid_zero[j % nq] else x[j]
            for j in range(nq):
                self.qdd[j] = 0.0
                m = self.joint_of_motor[j]
                if m >= 0:
                    self.xr[j] = x[m]
                    self.xr[nq + j] = x[nq + m]
            for k in range(self.nc):
                if self.law[k] == LAW_COMPUTED_TORQUE:
                    if self._profile(npr + nq + k, t, ref):
                        return E_PYTHON
                    m = self.measure[k]
                    self.qdd[m] = ref[2] + self.kd[k] * (ref[1] - x[nq + m]) + self.kp[k] * (ref[0] - x[m])
            for j in range(nq):
                m = self.joint_of_motor[j]
                if m >= 0:
                    self.qdd[j] = self.qdd[m]
            self.inv(t, &self.xr[0], &self.qdd[0], &self.pr[0], &self.p[0], &self.tau[0])
            for k in range(self.nc):
                if self.law[k] == LAW_COMPUTED_TORQUE:
                    m = self.measure[k]
                    v = self.tau[m]
                    if self.ct_motor[k] >= 0:
                        v += self.tau[self.ct_motor[k]]
                    self.u[self.act[k]] += v
        for k in range(nq):
            if not isfinite(self.u[k]):
                return self._fail(E_INPUT, k, t, self.u[k])
        for k in range(3 * npr):
            if not isfinite(self.pr[k]):
                return self._fail(E_PRESCRIBED, k % npr, t, self.pr[k])
        return 0

    cdef int _inputs(self, double t, const double *x, const double *z) except -1:
        cdef int rc = self._inputs_c(t, x, z)
        if rc:
            self._raise(rc)
        return 0

    cdef inline int _fail(self, int code, int k, double t, double v) noexcept nogil:
        self.err_k, self.err_t, self.err_v = k, t, v
        return code

    def set_names(self, q_names, prescribed_names):
        """Coordinate names for the messages."""
        self.names = tuple(q_names)
        self.pnames = tuple(prescribed_names)

    def _name(self, int k):
        return self.names[k] if k < len(self.names) else f"coordinate {k}"

    def _pname(self, int k):
        return self.pnames[k] if k < len(self.pnames) else f"prescribed coordinate {k}"

    cdef int _deriv_c(self, double t, double *s, double *o) noexcept nogil:
        """``o = d/dt [x, z]`` at ``(t, s)``: inputs and controllers, the model's rhs, the PID errors.
        Returns 0 or a status code (:meth:`_raise` turns it into the exception)."""
        cdef int nq = self.nq, k, rc
        cdef double big = 0.0
        rc = self._inputs_c(t, s, s + 2 * nq)
        if rc:
            return rc
        rc = self.rhs(t, s, &self.pr[0], &self.p[0], &self.u[0], o)
        self.nfev += 1
        if self.max_nfev and self.nfev > self.max_nfev:
            return self._fail(E_MAXFEV, 0, t, <double>self.nfev)
        if rc:
            for k in range(2 * nq + self.nz):
                if not isfinite(s[k]):
                    return self._fail(E_STATE, k, t, s[k])
                big = max(big, fabs(s[k]))
            if self._limits_c(t, s):
                return E_LEFT
            return self._fail(E_SINGULAR_FIRST if self.nfev == 1 else E_NOT_PD, rc, t, big)
        for k in range(self.nc):
            if self.zslot[k] >= 0:
                o[2 * nq + self.zslot[k]] = self.err[k]
        return 0

    cdef int _deriv(self, double t, double *s, double *o) except -1:
        cdef int rc = self._deriv_c(t, s, o)
        if rc:
            self._raise(rc)
        return 0

    cdef int _raise(self, int code) except -1:
        """The exception of a status code of the nogil evaluations and integrators."""
        cdef int nq = self.nq, k = self.err_k
        cdef double t = self.err_t, v = self.err_v
        if code == E_PYTHON:
            exc, self.pyexc = self.pyexc, None
            raise exc
        if code == E_LEFT:
            raise LeftCollar(self.left_which)
        if code == E_MAXFEV:
            raise TooManySteps(<long>v, t)
        if code == E_MAXSTEPS:
            raise TooManySteps(k, t)
        if code == E_INPUT:
            raise FloatingPointError(f"the input on {self._name(k)} is {v} at t={t:.6g}: an input profile, a "
                                     "Python input function or a controller gave a non-finite value")
        if code == E_PRESCRIBED:
            raise FloatingPointError(f"the prescribed motion of {self._pname(k)} is {v} at t={t:.6g}: its profile "
                                     "gave a non-finite value")
        if code == E_STATE:
            raise FloatingPointError(
                f"the state is not finite at t={t:.6g} ({self._name(k % nq) if k < 2 * nq else 'a PID integral'}"
                f" = {v}): the integration has diverged; use a stiff method (radau5, LSODA) or tighter tolerances")
        if code == E_SINGULAR_FIRST:
            raise FloatingPointError(
                f"the mass matrix is singular at t={t:.6g}, the first evaluation (at {self._name(k - 1)}): that "
                "coordinate moves no mass or inertia with these parameters; give its link mass "
                "(or a payload), or make the coordinate prescribed or locked")
        if code == E_NOT_PD:
            raise FloatingPointError(
                f"mass matrix is not positive definite (pivot {k}, {self._name(k - 1)}) at t={t}, largest "
                f"|state| {v:.3g}: the integration has most likely diverged; use a stiff "
                "method (radau5, Radau, LSODA) or tighter tolerances")
        if code == E_STEP:
            advice = ("the model has most likely diverged or left its valid range there" if self.err_method == "radau5"
                      else "the model is stiff or has diverged: use method='radau5' or 'LSODA'")
            raise FloatingPointError(f"{self.err_method}: the step size became too small at t={t:.6g}; {advice}")
        if code == E_SINGULAR:
            raise FloatingPointError(f"{self.err_method}: the Newton matrix is singular at t={t:.6g}; the model has "
                                     "most likely diverged there")
        if code == E_DIVERGED:
            raise FloatingPointError(f"{self.err_method}: the state became infinite or NaN after t={t:.6g}; the "
                                     "integration has diverged" + (f"; take a smaller dt (now {v:g} s)" if v > 0 else ""))
        raise RuntimeError(f"drive status {code}")

    cdef int _need_jacobian(self) except -1:
        if self.jac == NULL:
            raise AttributeError("this drive's model library has no analytic Jacobian; call "
                                 "model.build_jacobian() (once; cached) and make the drive again")
        return 0

    cdef int _jacobian(self, double t, const double *s, double *J) except -1:
        self._need_jacobian()
        cdef int rc = self._jacobian_c(t, s, J)
        if rc:
            self._raise(rc)
        return 0

    cdef int _jacobian_c(self, double t, const double *s, double *J) noexcept nogil:
        """``J = d/ds [x_dot, z_dot]`` (n x n, row-major, n = 2 nq + nz) at ``(t, s)``: the model's analytic
        Jacobian with the controllers' dependence on the state (PD/PID gains, the PID integrals, and
        computed torque through the inverse dynamics' own derivatives in its rigid limit). 0 or a status
        code; the model must have the Jacobian (``_need_jacobian``)."""
        cdef int nq = self.nq, nx = 2 * self.nq, nz = self.nz, n = 2 * self.nq + self.nz
        cdef int k, i, j, c, m, a, r, ri, src, rc, any_ct = 0
        cdef int rows[2]
        cdef double v
        rc = self._inputs_c(t, s, s + nx)
        if rc:
            return rc
        for i in range(nq * nx):
            self.dudx[i] = 0.0
        for i in range(nq * nz):
            self.dudz[i] = 0.0
        for k in range(self.nc):
            m, a = self.measure[k], self.act[k]
            if self.law[k] == LAW_PID:
                self.dudx[a * nx + m] -= self.kp[k]
                self.dudx[a * nx + nq + m] -= self.kd[k]
                if self.zslot[k] >= 0:
                    self.dudz[a * nz + self.zslot[k]] += self.ki[k]
            else:
                any_ct = 1
        if any_ct:  # tau = ID(xr(x), qdd_ref(x)): d tau = dID/dxr dxr/dx + M(xr) dqdd_ref/dx
            self.idj(t, &self.xr[0], &self.qdd[0], &self.pr[0], &self.p[0], &self.gid[0])
            self.mass(t, &self.xr[0], &self.pr[0], &self.p[0], &self.mr[0])
            for k in range(self.nc):
                if self.law[k] != LAW_COMPUTED_TORQUE:
                    continue
                m, a = self.measure[k], self.act[k]
                rows[0], rows[1] = m, self.ct_motor[k]
                for ri in range(2):
                    r = rows[ri]
                    if r < 0:
                        continue
                    for j in range(nx):  # through xr: each xr[j] copies one state entry, or is zero
                        src = j
                        if self.rigid_zero[j % nq]:
                            src = -1
                        c = self.joint_of_motor[j % nq]
                        if c >= 0:
                            src = c + (nq if j >= nq else 0)
                        if src >= 0:
                            self.dudx[a * nx + src] += self.gid[r * nx + j]
                    for i in range(nq):  # through qdd_ref: -kp, -kd on each measured coordinate (a motor moves
                        v = self.mr[r * nq + i]  # with its joint)
                        c = self.joint_of_motor[i]
                        for j in range(self.nc):
                            src = self.measure[j]
                            if self.law[j] == LAW_COMPUTED_TORQUE and (src == i or (c >= 0 and src == c)):
                                self.dudx[a * nx + src] -= v * self.kp[j]
                                self.dudx[a * nx + nq + src] -= v * self.kd[j]
        rc = self.jac(t, s, &self.pr[0], &self.p[0], &self.u[0], &self.dudx[0], &self.jx[0], &self.minv[0])
        self.njev += 1
        if rc:
            return self._fail(E_NOT_PD, rc, t, 0.0)
        for i in range(n * n):
            J[i] = 0.0
        for i in range(nx):
            for j in range(nx):
                J[i * n + j] = self.jx[i * nx + j]
        for i in range(nq):  # d qdd / d z = M^-1 du/dz
            for j in range(nz):
                v = 0.0
                for k in range(nq):
                    v += self.minv[i * nq + k] * self.dudz[k * nz + j]
                J[(nq + i) * n + nx + j] = v
        for k in range(self.nc):  # z_dot = reference - measured
            if self.zslot[k] >= 0:
                J[(nx + self.zslot[k]) * n + self.measure[k]] = -1.0
        return 0

    def set_sensitivities(self, seeds, input_seeds=None):
        """Integrate ``ns`` forward sensitivities with the state from now on: ``seeds`` (ns x n_built) are
        the directions in the model's built parameters (rows of zeros for sensitivities to the initial
        state); the integrators then step ``[x, S]`` with ``S`` (ns rows of 2 nq) and
        ``S' = (d f / d x) S + (d f / d p) seed + (d f / d u) input_seed``. ``input_seeds`` (ns x nq, or
        None for none) are directions in the generalised forces on the free coordinates, added to the
        inputs: the sensitivity to a constant extra force. ``None`` turns them off."""
        if seeds is None:
            self.ns, self.nsp, self.has_sdu = 0, 0, False
            return
        if self.sens == NULL:
            raise AttributeError("this drive's model library has no parameter derivatives; call "
                                 "model.build_sensitivities([...]) and make the drive again")
        if self.nc:
            raise ValueError("forward sensitivities are integrated open loop (prescribed motions and input "
                             "profiles); this drive has controllers: pass controllers=[]")
        a = np.ascontiguousarray(seeds, dtype=float)
        if a.ndim != 2:
            raise ValueError(f"seeds: expected a 2-d array, got shape {a.shape}")
        if input_seeds is not None:
            b = np.ascontiguousarray(input_seeds, dtype=float)
            if b.shape != (a.shape[0], self.nq):
                raise ValueError(f"input_seeds: expected shape ({a.shape[0]}, {self.nq}) (one row per seed, "
                                 f"over the free coordinates), got {b.shape}")
            self.sdu = np.append(b.ravel(), 0.0)
        self.has_sdu = input_seeds is not None
        self.sdp = np.append(a.ravel(), 0.0)
        self.ns, self.nsp = a.shape[0], a.shape[1]
        self.sjx = np.zeros(4 * self.nq * self.nq + 1)
        # a column with no parameter direction (x0, an input) is S' = (d f / d x) S + [0; M^-1 du]: with more
        # than SENSITIVITY_BLOCK of them one analytic Jacobian costs less than their tangent blocks
        free = np.flatnonzero(~np.any(a != 0.0, axis=1))
        self.nxcol = len(free) if len(free) > DEF_BLOCK and self.jac != NULL else 0
        xcol = free if self.nxcol else np.zeros(0, dtype=np.intp)
        pcol = np.setdiff1d(np.arange(a.shape[0]), xcol)
        self.npcol = len(pcol)
        self.xcol = np.append(xcol, 0).astype(np.intc)
        self.pcol = np.append(pcol, 0).astype(np.intc)
        self.pdp = np.append(a[pcol].ravel(), 0.0)
        self.pdu = np.append(np.asarray(input_seeds, dtype=float)[pcol].ravel(), 0.0) if self.has_sdu \
            else np.zeros(1)
        self.pbuf = np.zeros(self.npcol * 2 * self.nq + 1)
        self.pout = np.zeros(self.npcol * 2 * self.nq + 1)

    cdef int _sens_deriv_c(self, double t, double *s, double *o) noexcept nogil:
        """``o = d/dt [x, S]``: the rhs and the variational equations, one factorisation of M."""
        cdef int nq = self.nq, k, rc
        cdef double big = 0.0
        rc = self._inputs_c(t, s, s + 2 * nq)
        if rc:
            return rc
        if self.nxcol:
            rc = self._sens_split_c(t, s, o)
        else:
            rc = self.sens(t, s, &self.pr[0], &self.p[0], &self.u[0], self.ns, s + 2 * nq, &self.sdp[0],
                           &self.sdu[0] if self.has_sdu else NULL, o, o + 2 * nq)
        self.nfev += 1
        if self.max_nfev and self.nfev > self.max_nfev:
            return self._fail(E_MAXFEV, 0, t, <double>self.nfev)
        if rc:
            for k in range(2 * nq):
                if not isfinite(s[k]):
                    return self._fail(E_STATE, k, t, s[k])
                big = max(big, fabs(s[k]))
            if self._limits_c(t, s):
                return E_LEFT
            return self._fail(E_SINGULAR_FIRST if self.nfev == 1 else E_NOT_PD, rc, t, big)
        return 0

    cdef int _sens_split_c(self, double t, double *s, double *o) noexcept nogil:
        """``o = d/dt [x, S]`` with the columns without a parameter direction through the analytic
        ``d f / d x`` (and ``M^-1`` for their input directions), the others through the tangents."""
        cdef int nq = self.nq, nx = 2 * self.nq, c, i, j, k, col, rc
        cdef double v
        cdef double *S = s + nx
        cdef double *oS = o + nx
        if self.npcol:
            for c in range(self.npcol):
                col = self.pcol[c]
                for i in range(nx):
                    self.pbuf[c * nx + i] = S[col * nx + i]
            rc = self.sens(t, s, &self.pr[0], &self.p[0], &self.u[0], self.npcol, &self.pbuf[0], &self.pdp[0],
                           &self.pdu[0] if self.has_sdu else NULL, o, &self.pout[0])
            if rc:
                return rc
            for c in range(self.npcol):
                col = self.pcol[c]
                for i in range(nx):
                    oS[col * nx + i] = self.pout[c * nx + i]
        else:
            rc = self.rhs(t, s, &self.pr[0], &self.p[0], &self.u[0], o)
            if rc:
                return rc
        for i in range(nq * nx):  # open loop: the inputs do not depend on the state
            self.dudx[i] = 0.0
        rc = self.jac(t, s, &self.pr[0], &self.p[0], &self.u[0], &self.dudx[0], &self.jx[0], &self.minv[0])
        if rc:
            return rc
        for c in range(self.nxcol):
            col = self.xcol[c]
            for i in range(nx):
                v = 0.0
                for j in range(nx):
                    v += self.jx[i * nx + j] * S[col * nx + j]
                oS[col * nx + i] = v
            if self.has_sdu:
                for i in range(nq):
                    v = 0.0
                    for k in range(nq):
                        v += self.minv[i * nq + k] * self.sdu[col * nq + k]
                    oS[col * nx + nq + i] += v
        return 0

    cdef int _sens_jacobian_c(self, double t, const double *s, double *J) noexcept nogil:
        """The Newton matrix of ``[x, S]`` for radau5: ``d f / d x`` on every diagonal block (the
        simultaneous corrector with the block-diagonal approximation CVODES uses: the coupling
        ``d/dx ((d f / d x) S)`` is left out of the iteration matrix, not of the equations)."""
        cdef int nx = 2 * self.nq, n = (1 + self.ns) * 2 * self.nq, b, i, j, rc
        rc = self._jacobian_c(t, s, &self.sjx[0])
        if rc:
            return rc
        for i in range(n * n):
            J[i] = 0.0
        for b in range(self.ns + 1):
            for i in range(nx):
                for j in range(nx):
                    J[(b * nx + i) * n + b * nx + j] = self.sjx[i * nx + j]
        return 0

    def jacobian(self, double t, s):
        """``d/ds`` of :meth:`__call__` at ``(t, s)``: an (n, n) array (see ``_jacobian``)."""
        cdef Py_ssize_t n = 2 * self.nq + self.nz
        cdef double[::1] sv = np.ascontiguousarray(s, dtype=float)
        if sv.shape[0] != n:
            raise ValueError(f"state: expected {n} values, got shape {np.shape(s)}")
        out = np.empty((n, n))
        cdef double[:, ::1] o = out
        if n:
            self._jacobian(t, &sv[0], &o[0, 0])
        return out

    def __call__(self, double t, s):
        cdef int nq = self.nq
        cdef Py_ssize_t n = 2 * nq + self.nz
        cdef cnp.ndarray arr
        if cnp.PyArray_Check(s) and cnp.PyArray_TYPE(<cnp.ndarray>s) == cnp.NPY_DOUBLE \
                and cnp.PyArray_NDIM(<cnp.ndarray>s) == 1 and cnp.PyArray_IS_C_CONTIGUOUS(<cnp.ndarray>s):
            arr = <cnp.ndarray>s
        else:
            arr = np.ascontiguousarray(s, dtype=float)
        if cnp.PyArray_NDIM(arr) != 1 or cnp.PyArray_DIM(arr, 0) != n:
            raise ValueError(f"state: expected {n} values, got shape {np.shape(s)}")
        cdef cnp.npy_intp dims[1]
        dims[0] = n
        cdef cnp.ndarray out = cnp.PyArray_EMPTY(1, dims, cnp.NPY_DOUBLE, 0)
        cdef double *sv = <double *>cnp.PyArray_DATA(arr) if n else &self.x[0]
        cdef double *o = <double *>cnp.PyArray_DATA(out) if n else &self.x[0]
        self._deriv(t, sv, o)
        return out

    # -- integrators in C ---------------------------------------------------------
    cdef int _report(self, double t) noexcept nogil:
        """The progress callback with the simulated time, at most every ``progress_every`` seconds."""
        if self.has_progress and _now() - self.last_report >= self.progress_every:
            self.last_report = _now()
            with gil:
                return self._call_progress(t)
        return 0

    cdef int _call_progress(self, double t) noexcept:
        try:
            self.progress(t)
        except BaseException as exc:
            self.pyexc = exc
            return E_PYTHON
        return 0

    cdef appell_system _system(self) noexcept:
        """This drive as a system of the C integrators (appell_runtime.c)."""
        cdef appell_system sys
        sys.n = 2 * self.nq + self.nz + self.ns * 2 * self.nq
        sys.deriv = _sys_sens_deriv if self.ns else _sys_deriv
        sys.check = _sys_check
        sys.report = _sys_report
        sys.ctx = <void *>self
        sys.block = 2 * self.nq if self.ns else 0  # [x, S]: d f / d x on every diagonal block (radau5)
        return sys

    cdef int _counted(self, int rc, appell_counts *c) noexcept:
        """A C integrator's status, with what its counts say kept for the message (see _raise)."""
        if rc == APPELL_E_MAXSTEPS:
            return self._fail(E_MAXSTEPS, <int>c.v_fail, c.t_fail, 0.0)
        if rc == APPELL_E_STEP or rc == APPELL_E_DIVERGED or rc == APPELL_E_SINGULAR:
            return self._fail(rc, 0, c.t_fail, c.v_fail)
        return rc

    def _finish(self, int rc, te, result, Py_ssize_t keep):
        """``(t, s)`` of a C integration up to output ``keep``: returned when a watched slide left its
        collar, kept in :attr:`partial` and raised as its exception otherwise."""
        self.has_progress, self.progress = False, None
        if rc == 0:
            return np.asarray(te).copy(), result
        if rc == E_LEFT:
            return np.asarray(te)[:keep].copy(), result[:keep]
        self.partial = (np.asarray(te)[:keep].copy(), result[:keep].copy())
        self._raise(rc)

    def _start(self, str method, progress, double progress_every):
        self.err_method, self.left_which = method, -1
        self.has_progress, self.progress, self.progress_every = progress is not None, progress, progress_every
        self.last_report = _now()

    def rk4(self, double t0, double t1, s0, double dt, t_eval=None, progress=None, double progress_every=0.25):
        """Classical Runge–Kutta of order 4 with fixed step ``dt``, the last step shortened to end at
        ``t1``, in C (``appell_rk4``, without the GIL unless a profile is a Python function). Returns
        ``(t, s)``: at every step, or at ``t_eval`` (ascending, within ``[t0, t1]``) by cubic Hermite
        interpolation of the steps. ``nfev`` counts the calls."""
        cdef Py_ssize_t n = 2 * self.nq + self.nz + self.ns * 2 * self.nq
        cdef long nsteps = max(<long>ceil((t1 - t0) / dt - 1e-9), 1)
        cdef int rc
        cdef appell_counts c
        cdef appell_system sys = self._system()
        if np.shape(s0) != (n,) or n == 0:
            raise ValueError(f"state: expected {n} values (at least one), got shape {np.shape(s0)}")
        cdef double[::1] x = np.array(s0, dtype=float)
        cdef double[:, ::1] work = np.empty((7, n))
        cdef double[::1] te
        cdef bint dense = t_eval is not None
        if dense:
            te = np.ascontiguousarray(t_eval, dtype=float)
        else:
            te = np.minimum(t0 + dt * np.arange(nsteps + 1), t1)
            te[nsteps] = t1
        result = np.empty((max(te.shape[0], 1), n))
        cdef double[:, ::1] out = result
        cdef double dummy = 0.0
        cdef const double *pte = (&te[0] if te.shape[0] else &dummy) if dense else NULL
        self._start("rk4", progress, progress_every)
        with nogil:
            rc = appell_rk4(&sys, t0, t1, dt, nsteps, pte, te.shape[0] if dense else 0, &x[0], &work[0, 0],
                            &out[0, 0], &c)
        return self._finish(self._counted(rc, &c), te, result[: te.shape[0]], c.outputs)

    def dopri5(self, double t0, double t1, s0, double rtol, atol, t_eval, double max_step=INFINITY,
               double first_step=0.0, long max_steps=0, progress=None, double progress_every=0.25):
        """Dormand–Prince 5(4) with adaptive steps and its quartic dense output, in C (``appell_dopri5``,
        without the GIL unless a profile is a Python function): the algorithm of scipy's ``RK45`` (same
        tableau, error norm, step control and first step), so the two agree to round-off. Returns
        ``(t_eval, s, stats)`` with ``steps`` and ``rejected`` in ``stats``."""
        cdef Py_ssize_t n = 2 * self.nq + self.nz + self.ns * 2 * self.nq
        cdef int rc
        cdef appell_counts c
        cdef appell_system sys = self._system()
        if np.shape(s0) != (n,) or n == 0:
            raise ValueError(f"state: expected {n} values (at least one), got shape {np.shape(s0)}")
        cdef double[::1] y = np.array(s0, dtype=float)
        cdef double[::1] at = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
        cdef double[:, ::1] work = np.zeros((9, n))
        cdef double[::1] te = np.ascontiguousarray(t_eval, dtype=float)
        result = np.empty((max(te.shape[0], 1), n))
        cdef double[:, ::1] out = result
        cdef double dummy = 0.0
        cdef const double *pte = &te[0] if te.shape[0] else &dummy
        self._start("dopri5", progress, progress_every)
        with nogil:
            rc = appell_dopri5(&sys, t0, t1, &y[0], rtol, &at[0], pte, te.shape[0], max_step, first_step, max_steps,
                               &work[0, 0], &out[0, 0], &c)
        stats = {"steps": c.steps, "rejected": c.rejected}
        t, x = self._finish(self._counted(rc, &c), te, result[: te.shape[0]], c.outputs)
        return t, x, stats

    def radau5(self, double t0, double t1, s0, double rtol, atol, t_eval, double max_step=INFINITY,
               double first_step=0.0, long max_steps=0, progress=None, double progress_every=0.25):
        """Radau IIA of order 5 (three stages, implicit) with the analytic Jacobian, in C (``appell_radau5``,
        without the GIL unless a profile is a Python function): the algorithm of scipy's ``Radau`` (Hairer
        & Wanner, Sec. IV.8: simplified Newton on the eigen-decomposed collocation system, a real and a
        complex LU, the same error estimate, step control, Jacobian reuse and cubic dense output), so the
        two agree to round-off when scipy is given the same Jacobian. Returns ``(t_eval, s, stats)`` with
        ``steps``, ``rejected``, ``njev``, ``nlu``. With sensitivities (:meth:`set_sensitivities`)
        ``s`` is ``[x, S]`` and the Newton matrix is block diagonal (:meth:`_sens_jacobian_c`)."""
        cdef Py_ssize_t n = 2 * self.nq + self.nz + self.ns * 2 * self.nq
        cdef int rc
        cdef appell_counts c
        cdef appell_implicit_counts ic
        cdef appell_system sys = self._system()
        if np.shape(s0) != (n,) or n == 0:
            raise ValueError(f"state: expected {n} values (at least one), got shape {np.shape(s0)}")
        self._need_jacobian()
        cdef double[::1] y = np.array(s0, dtype=float)
        cdef double[::1] at = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
        cdef double[::1] work = np.zeros(2 * n * n + 23 * n)
        cdef double[::1] cwork = np.zeros(2 * (n * n + n))
        cdef int[::1] iwork = np.zeros(2 * n, dtype=np.intc)
        cdef double[::1] te = np.ascontiguousarray(t_eval, dtype=float)
        result = np.empty((max(te.shape[0], 1), n))
        cdef double[:, ::1] out = result
        cdef double dummy = 0.0
        cdef const double *pte = &te[0] if te.shape[0] else &dummy
        self._start("radau5", progress, progress_every)
        with nogil:
            rc = appell_radau5(&sys, _sys_sens_jac if self.ns else _sys_jac, t0, t1, &y[0], rtol, &at[0], pte, te.shape[0], max_step, first_step,
                               max_steps, &work[0], &cwork[0], &iwork[0], &out[0, 0], &c, &ic)
        stats = {"steps": c.steps, "rejected": c.rejected, "njev": ic.njev, "nlu": ic.nlu}
        t, x = self._finish(self._counted(rc, &c), te, result[: te.shape[0]], c.outputs)
        return t, x, stats

    def reset_count(self):
        """Set :attr:`nfev` and :attr:`njev` to zero."""
        self.nfev = 0
        self.njev = 0

    def inputs(self, double t, s):
        """``(pr, u)``: prescribed values and the generalised forces the drive applies at ``(t, s)``."""
        cdef double[::1] sv = np.ascontiguousarray(s, dtype=float)
        self._inputs(t, &sv[0] if self.nq else &self.x[0], &sv[2 * self.nq] if self.nz else &self.x[0])
        return np.asarray(self.pr[: 3 * self.npr]).copy(), np.asarray(self.u[: self.nq]).copy()
