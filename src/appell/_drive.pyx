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
from libc.math cimport sin, cos
from cpython.pycapsule cimport PyCapsule_GetPointer
cimport numpy as cnp
import numpy as np

cnp.import_array()

ctypedef int (*rhs_fn)(double, const double *, const double *, const double *, const double *, double *) noexcept nogil
ctypedef void (*inv_fn)(double, const double *, const double *, const double *, const double *, double *) noexcept nogil

cdef double PI = 3.14159265358979323846

LAW_PID = 0
LAW_COMPUTED_TORQUE = 1


cdef void _eval(int kind, const double *c, double t, double *out) noexcept nogil:
    """Value, first and second derivative of one profile at ``t`` into ``out[0..2]``."""
    cdef double T, w, s, co, rate, x, amp
    cdef int n, lo, hi, mid, i
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if kind == 1:
        out[0] = c[0]
    elif kind == 2 or kind == 3:
        T = c[2]
        if t <= 0.0:
            out[0] = c[0]
        elif t >= T:
            out[0] = c[0] + c[1]
        elif kind == 2:
            w = 2.0 * PI / T
            s = sin(w * t)
            co = cos(w * t)
            rate = c[1] / T
            out[0] = c[0] + rate * (t - s / w)
            out[1] = rate * (1.0 - co)
            out[2] = rate * w * s
        else:
            x = t / T
            out[0] = c[0] + c[1] * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
            out[1] = c[1] * 30.0 * x * x * (1.0 - x) * (1.0 - x) / T
            out[2] = c[1] * 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (T * T)
    elif kind == 4:
        w = 2.0 * PI * c[1]
        amp = c[0]
        s = sin(w * t + c[2])
        co = cos(w * t + c[2])
        out[0] = c[3] + amp * s
        out[1] = amp * w * co
        out[2] = -amp * w * w * s
    elif kind == 5:
        n = <int>c[0]
        # breakpoints c[1 .. n+1], coefficients c0 at c[n+2], c1 at c[2n+2], ...
        if t < c[1]:
            out[0] = c[4 * n + 2]
            return
        if t > c[n + 1]:
            i = n - 1
            x = c[n + 1] - c[1 + i]
            out[0] = ((c[n + 2 + i] * x + c[2 * n + 2 + i]) * x + c[3 * n + 2 + i]) * x + c[4 * n + 2 + i]
            return
        lo = 0
        hi = n - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if c[1 + mid] <= t:
                lo = mid
            else:
                hi = mid - 1
        i = lo
        x = t - c[1 + i]
        out[0] = ((c[n + 2 + i] * x + c[2 * n + 2 + i]) * x + c[3 * n + 2 + i]) * x + c[4 * n + 2 + i]
        out[1] = (3.0 * c[n + 2 + i] * x + 2.0 * c[2 * n + 2 + i]) * x + c[3 * n + 2 + i]
        out[2] = 6.0 * c[n + 2 + i] * x + 2.0 * c[2 * n + 2 + i]


def evaluate(int kind, data, double t):
    """One packed profile at ``t``: ``(value, rate, acceleration)`` (for tests)."""
    cdef double[::1] d = np.ascontiguousarray(data, dtype=float)
    cdef double out[3]
    _eval(kind, &d[0] if d.shape[0] else NULL, t, out)
    return out[0], out[1], out[2]


cdef class Drive:
    """``drive(t, s) -> s_dot`` for an integrator, ``s = [x, z]`` (see the module docstring).

    Built by :func:`appell.drive.make_drive`; the arrays are checked there.
    """

    cdef rhs_fn rhs
    cdef inv_fn inv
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

    def __init__(self, capsules, int nq, int npr, p, kind, offset, data, list callables,
                 law, measure, act, zslot, kp, ki, kd, joint_of_motor, rigid_zero, ct_motor):
        self.capsule_owner = capsules
        self.rhs = <rhs_fn>PyCapsule_GetPointer(capsules["rhs"], b"appell.rhs")
        self.inv = <inv_fn>PyCapsule_GetPointer(capsules["inverse_dynamics"], b"appell.inverse_dynamics")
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

    cdef int _profile(self, int k, double t, double *out) except -1:
        cdef int kd = self.kind[k]
        if kd == 6:
            v = self.callables[self.offset[k]](t)
            out[0], out[1], out[2] = v
        else:
            _eval(kd, &self.data[self.offset[k]], t, out)
        return 0

    cdef int _inputs(self, double t, const double *x, const double *z) except -1:
        """Prescribed values into pr, inputs plus control efforts into u."""
        cdef int nq = self.nq, npr = self.npr, k, j, m, a, any_ct = 0
        cdef double ref[3]
        cdef double e, ed, v
        for k in range(npr):
            self._profile(k, t, ref)
            self.pr[k] = ref[0]
            self.pr[npr + k] = ref[1]
            self.pr[2 * npr + k] = ref[2]
        for k in range(nq):
            if self.kind[npr + k] == 0:
                self.u[k] = 0.0
            else:
                self._profile(npr + k, t, ref)
                self.u[k] = ref[0]
        for k in range(self.nc):
            if self.law[k] == LAW_PID:
                self._profile(npr + nq + k, t, ref)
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
                    self._profile(npr + nq + k, t, ref)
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
        return 0

    def __call__(self, double t, s):
        cdef int nq = self.nq, k, rc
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
        self._inputs(t, sv, sv + 2 * nq)
        rc = self.rhs(t, sv, &self.pr[0], &self.p[0], &self.u[0], o)
        if rc:
            raise FloatingPointError(
                f"mass matrix is not positive definite (pivot {rc}) at t={t}, largest |state| "
                f"{np.max(np.abs(arr)):.3g}: the integration has most likely diverged; use a stiff "
                "method (Radau, BDF, LSODA) or tighter tolerances")
        for k in range(self.nc):
            if self.zslot[k] >= 0:
                o[2 * nq + self.zslot[k]] = self.err[k]
        return out

    def inputs(self, double t, s):
        """``(pr, u)``: prescribed values and the generalised forces the drive applies at ``(t, s)``."""
        cdef double[::1] sv = np.ascontiguousarray(s, dtype=float)
        self._inputs(t, &sv[0] if self.nq else &self.x[0], &sv[2 * self.nq] if self.nz else &self.x[0])
        return np.asarray(self.pr[: 3 * self.npr]).copy(), np.asarray(self.u[: self.nq]).copy()
