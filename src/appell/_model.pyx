# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""One Python entry point for every compiled model: the model's plain C library, called through its table.

A model is compiled into a shared library of plain C (no Python headers, no
Cython of its own) that exports one ``appell_model`` table (see any generated
header): its sizes, its metadata as JSON and pointers to its functions.
:class:`Compiled` opens such a library with ``dlopen``, reads the table and
calls the functions with checked numpy arrays, so this module is compiled
once, at install, and a new model compiles only its own C.
"""
import json

cimport numpy as cnp
from cpython.pycapsule cimport PyCapsule_New
from posix.dlfcn cimport RTLD_LOCAL, RTLD_NOW, dlerror, dlopen, dlsym

cnp.import_array()

ctypedef void (*state_fn)(double, const double *, const double *, const double *, double *) noexcept nogil
ctypedef void (*input_fn)(double, const double *, const double *, const double *, const double *,
                          double *) noexcept nogil
ctypedef int (*rhs_fn)(double, const double *, const double *, const double *, const double *,
                       double *) noexcept nogil
ctypedef int (*jac_fn)(double, const double *, const double *, const double *, const double *, const double *,
                       double *, double *) noexcept nogil
ctypedef int (*sens_fn)(double, const double *, const double *, const double *, const double *, int,
                        const double *, const double *, const double *, double *, double *) noexcept nogil
ctypedef void (*ptan_fn)(double, const double *, const double *, const double *, const double *, const double *,
                         double *) noexcept nogil

cdef extern from *:
    """
    typedef struct appell_model_view {
        int abi;
        int nq, npr, np, npoints, ndeflections, neffort, njoint, nlinks;
        const char *metadata;
        void *mass_matrix, *forcing, *rhs, *inverse_dynamics, *energy, *points, *reactions, *joint_forces;
        void *frames;
        void *id_jacobian, *jacobian, *points_jacobian;
    } appell_model_view;
    """
    ctypedef struct appell_model_view:
        int abi
        int nq, npr, np, npoints, ndeflections, neffort, njoint, nlinks
        const char *metadata
        void *mass_matrix
        void *forcing
        void *rhs
        void *inverse_dynamics
        void *energy
        void *points
        void *reactions
        void *joint_forces
        void *frames
        void *id_jacobian
        void *jacobian
        void *points_jacobian

#: the table layout this module reads (APPELL_MODEL_ABI of the generated headers)
ABI = 3

cdef double _dummy = 0.0


cdef inline const double *_in(object a, Py_ssize_t n, str what) except NULL:
    """The data of a 1-d C-contiguous float64 array of ``n`` values (checked, not copied)."""
    if not cnp.PyArray_Check(a):
        raise TypeError(f"{what}: expected a numpy float64 array, got {type(a).__name__}")
    cdef cnp.ndarray arr = <cnp.ndarray>a
    if cnp.PyArray_TYPE(arr) != cnp.NPY_DOUBLE or cnp.PyArray_NDIM(arr) != 1 or not cnp.PyArray_IS_C_CONTIGUOUS(arr):
        raise TypeError(f"{what}: expected a 1-d contiguous float64 array")
    if cnp.PyArray_DIM(arr, 0) != n:
        raise ValueError(f"{what}: expected {n} values, got {cnp.PyArray_DIM(arr, 0)}")
    return <const double *>cnp.PyArray_DATA(arr) if n else &_dummy


cdef inline cnp.ndarray _out(Py_ssize_t n0, Py_ssize_t n1=-1):
    cdef cnp.npy_intp dims[2]
    dims[0] = n0
    dims[1] = n1
    return cnp.PyArray_EMPTY(1 if n1 < 0 else 2, dims, cnp.NPY_DOUBLE, 0)


cdef inline double *_data(cnp.ndarray a):
    return <double *>cnp.PyArray_DATA(a) if cnp.PyArray_SIZE(a) else &_dummy


cdef class Compiled:
    """A model's shared library, opened: sizes, names and its functions on numpy arrays.

    ``Compiled(path, name)`` loads ``path`` and its table ``<name>_model``. The
    functions take ``pr`` (prescribed values), ``p`` (parameters) and ``u``
    (inputs) as float64 arrays of the model's sizes; ``None`` for ``pr``, ``p``
    or ``u`` takes the vector set with :meth:`set_defaults` (zeros at first).
    """

    cdef const appell_model_view *m
    cdef void *handle
    cdef readonly str path, name
    cdef readonly int NQ, NPR, NP, NPOINTS, NDEFLECTIONS, NEFFORT, NJOINT, NLINKS
    cdef readonly object metadata
    cdef object _pr, _p, _u
    cdef const double *ppr0
    cdef const double *pp0
    cdef const double *pu0
    cdef void *sens
    cdef void *ptan

    def __init__(self, str path, str name):
        cdef bytes bpath = path.encode()
        cdef bytes symbol = (name + "_model").encode()
        self.handle = dlopen(bpath, RTLD_NOW | RTLD_LOCAL)
        if self.handle == NULL:
            raise ImportError(f"cannot load the compiled model {path}: {(<bytes>dlerror()).decode(errors='replace')}")
        self.m = <const appell_model_view *>dlsym(self.handle, symbol)
        if self.m == NULL:
            raise ImportError(f"{path} holds no model table {name}_model; rebuild it")
        if self.m.abi != ABI:
            raise ImportError(f"{path} has model table version {self.m.abi}, this appell reads {ABI}; rebuild it")
        self.path, self.name = path, name
        self.NQ, self.NPR, self.NP = self.m.nq, self.m.npr, self.m.np
        self.NPOINTS, self.NDEFLECTIONS = self.m.npoints, self.m.ndeflections
        self.NEFFORT, self.NJOINT, self.NLINKS = self.m.neffort, self.m.njoint, self.m.nlinks
        self.metadata = json.loads((<bytes>self.m.metadata).decode())
        # the parameter derivatives are exported by name (not in the table: its layout stays ABI 3)
        self.sens = self.ptan = NULL
        if "sensitivity_params" in self.metadata:
            self.sens = dlsym(self.handle, (name + "_sensitivity").encode())
            self.ptan = dlsym(self.handle, (name + "_points_tangent").encode())
            if self.sens == NULL or self.ptan == NULL:
                raise ImportError(f"{path} names parameter derivatives but does not export them; rebuild it")
        import numpy as np
        self.set_defaults(np.zeros(3 * self.NPR), np.zeros(self.NP), np.zeros(self.NQ))

    # the attributes appell.Model reads
    @property
    def PARAM_NAMES(self): return tuple(self.metadata["param_names"])
    @property
    def Q_NAMES(self): return tuple(self.metadata["q_names"])
    @property
    def PRESCRIBED_NAMES(self): return tuple(self.metadata["prescribed_names"])
    @property
    def POINT_NAMES(self): return tuple(self.metadata["point_names"])
    @property
    def DEFLECTION_NAMES(self): return tuple(self.metadata["deflection_names"])
    @property
    def JOINT_FORCE_NAMES(self): return tuple(self.metadata["joint_force_names"])
    @property
    def OPS(self): return self.metadata["ops"]
    @property
    def MODEL_ID(self): return self.metadata["model_id"]
    @property
    def FORMULATION(self): return self.metadata["formulation"]
    @property
    def SPEC_HASH(self): return self.metadata["spec_hash"]
    @property
    def HAS_JACOBIAN(self):
        return self.m.jacobian != NULL and self.m.id_jacobian != NULL and self.m.points_jacobian != NULL

    @property
    def SENSITIVITY_PARAMS(self):
        """The runtime parameters the library differentiates along (``build(..., parameters=...)``), or
        None without parameter derivatives."""
        sp = self.metadata.get("sensitivity_params")
        return None if sp is None else tuple(sp)

    def __repr__(self):
        return f"<appell._model.Compiled {self.name} from {self.path}>"

    def set_defaults(self, pr, p, u):
        """The vectors that ``None`` stands for (kept, not copied: later changes to them show).
        All three are checked before any is kept, so a rejected call changes nothing."""
        cdef const double *a = _in(pr, 3 * self.NPR, "prescribed")
        cdef const double *b = _in(p, self.NP, "p")
        cdef const double *c = _in(u, self.NQ, "u")
        self._pr, self._p, self._u = pr, p, u
        self.ppr0, self.pp0, self.pu0 = a, b, c

    cdef inline const double *_pr_of(self, pr) except NULL:
        return self.ppr0 if pr is None else _in(pr, 3 * self.NPR, "prescribed")

    cdef inline const double *_p_of(self, p) except NULL:
        return self.pp0 if p is None else _in(p, self.NP, "p")

    cdef inline const double *_u_of(self, u) except NULL:
        return self.pu0 if u is None else _in(u, self.NQ, "u")

    def mass_matrix(self, double t, x, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(self.NQ, self.NQ)
        (<state_fn>self.m.mass_matrix)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def forcing(self, double t, x, pr=None, p=None, u=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(self.NQ)
        (<input_fn>self.m.forcing)(t, px, self._pr_of(pr), self._p_of(p), self._u_of(u), _data(out))
        return out

    def rhs(self, double t, x, pr=None, p=None, u=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(2 * self.NQ)
        cdef int rc = (<rhs_fn>self.m.rhs)(t, px, self._pr_of(pr), self._p_of(p), self._u_of(u), _data(out))
        if rc:
            raise FloatingPointError(f"mass matrix is not positive definite (pivot {rc}) at t={t}; if this "
                                     "happens during a simulation, the integration has most likely diverged: "
                                     "use a stiff method (radau5, Radau, LSODA) or tighter tolerances")
        return out

    def inverse_dynamics(self, double t, x, qdd, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef const double *pa = _in(qdd, self.NQ, "qdd")
        cdef cnp.ndarray out = _out(self.NEFFORT)
        (<input_fn>self.m.inverse_dynamics)(t, px, pa, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def inverse_dynamics_split(self, double t, q, qd, qdd, pr=None, p=None):
        """:meth:`inverse_dynamics` with ``q`` and ``qd`` apart (no concatenation in Python)."""
        cdef Py_ssize_t nq = self.NQ, k
        cdef const double *pq = _in(q, nq, "q")
        cdef const double *pqd = _in(qd, nq, "qd")
        cdef const double *pa = _in(qdd, nq, "qdd")
        cdef cnp.ndarray x = _out(2 * nq)
        cdef double *px = _data(x)
        for k in range(nq):
            px[k] = pq[k]
            px[nq + k] = pqd[k]
        cdef cnp.ndarray out = _out(self.NEFFORT)
        (<input_fn>self.m.inverse_dynamics)(t, px, pa, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def energy(self, double t, x, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(2)
        (<state_fn>self.m.energy)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def points(self, double t, x, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(3 * self.NPOINTS + self.NDEFLECTIONS)
        (<state_fn>self.m.points)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def reactions(self, double t, x, qdd, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef const double *pa = _in(qdd, self.NQ, "qdd")
        cdef cnp.ndarray out = _out(self.NLINKS, 6)
        (<input_fn>self.m.reactions)(t, px, pa, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def joint_forces(self, double t, x, pr=None, p=None):
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(self.NJOINT)
        (<state_fn>self.m.joint_forces)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def frames(self, double t, x, pr=None, p=None):
        """Per link the collar origin and rotation (rows) in the base frame: (nlinks, 12)."""
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(self.NLINKS, 12)
        (<state_fn>self.m.frames)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    cdef int _need_jacobian(self) except -1:
        if not self.HAS_JACOBIAN:
            raise AttributeError(f"{self.path} was built without the analytic Jacobian "
                                 "(appell.build(spec, jacobian=True) builds it)")
        return 0

    def id_jacobian(self, double t, x, qdd, pr=None, p=None):
        """``d tau / d [q, q_dot]`` (nq x 2 nq) of the free coordinates' inverse dynamics at fixed ``qdd``."""
        self._need_jacobian()
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef const double *pa = _in(qdd, self.NQ, "qdd")
        cdef cnp.ndarray out = _out(self.NQ, 2 * self.NQ)
        (<input_fn>self.m.id_jacobian)(t, px, pa, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def points_jacobian(self, double t, x, pr=None, p=None):
        """``d points / d q`` ((3 npoints + ndeflections) x nq) of :meth:`points`."""
        self._need_jacobian()
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef cnp.ndarray out = _out(3 * self.NPOINTS + self.NDEFLECTIONS, self.NQ)
        (<state_fn>self.m.points_jacobian)(t, px, self._pr_of(pr), self._p_of(p), _data(out))
        return out

    def jacobian(self, double t, x, pr=None, p=None, u=None, dudx=None, bint minv=False):
        """``d xdot / d x`` (2 nq x 2 nq) of :meth:`rhs` at fixed inputs, or with the inputs changing with
        the state as ``dudx`` (nq x 2 nq); with ``minv`` also ``M^-1`` (the derivative of qdd by u):
        returns ``(jac, minv)``."""
        self._need_jacobian()
        cdef Py_ssize_t nq = self.NQ
        cdef const double *px = _in(x, 2 * nq, "x")
        cdef const double *pd = NULL
        cdef cnp.ndarray d
        if dudx is not None:
            d = cnp.PyArray_FROMANY(dudx, cnp.NPY_DOUBLE, 2, 2, cnp.NPY_ARRAY_C_CONTIGUOUS)
            if cnp.PyArray_DIM(d, 0) != nq or cnp.PyArray_DIM(d, 1) != 2 * nq:
                raise ValueError(f"dudx: expected shape ({nq}, {2 * nq}), got {np_shape(d)}")
            pd = _data(d)
        cdef cnp.ndarray out = _out(2 * nq, 2 * nq)
        cdef cnp.ndarray mi = _out(nq, nq) if minv else None
        cdef int rc = (<jac_fn>self.m.jacobian)(t, px, self._pr_of(pr), self._p_of(p), self._u_of(u), pd,
                                                _data(out), _data(mi) if minv else NULL)
        if rc:
            raise FloatingPointError(f"mass matrix is not positive definite (pivot {rc}) at t={t}")
        return (out, mi) if minv else out

    cdef int _need_sensitivity(self) except -1:
        if self.sens == NULL:
            raise AttributeError(f"{self.path} was built without parameter derivatives "
                                 "(appell.build(spec, parameters=[...]) builds them)")
        return 0

    def sensitivity(self, double t, x, pr, p, u, dx, dp, du=None):
        """``(xdot, dxdot)``: :meth:`rhs` and its tangents along the rows of ``dx`` (ncol x 2 nq), ``dp``
        (ncol x len(SENSITIVITY_PARAMS)) and ``du`` (ncol x nq, or None: zero), one row of ``dxdot``
        (ncol x 2 nq) each."""
        self._need_sensitivity()
        cdef Py_ssize_t nq = self.NQ, ns = len(self.SENSITIVITY_PARAMS)
        cdef const double *px = _in(x, 2 * nq, "x")
        cdef cnp.ndarray ddx = cnp.PyArray_FROMANY(dx, cnp.NPY_DOUBLE, 2, 2, cnp.NPY_ARRAY_C_CONTIGUOUS)
        cdef Py_ssize_t ncol = cnp.PyArray_DIM(ddx, 0)
        if cnp.PyArray_DIM(ddx, 1) != 2 * nq:
            raise ValueError(f"dx: expected shape (ncol, {2 * nq}), got {np_shape(ddx)}")
        cdef cnp.ndarray ddp = cnp.PyArray_FROMANY(dp, cnp.NPY_DOUBLE, 2, 2, cnp.NPY_ARRAY_C_CONTIGUOUS)
        if cnp.PyArray_DIM(ddp, 0) != ncol or cnp.PyArray_DIM(ddp, 1) != ns:
            raise ValueError(f"dp: expected shape ({ncol}, {ns}), got {np_shape(ddp)}")
        cdef const double *pdu = NULL
        cdef cnp.ndarray ddu
        if du is not None:
            ddu = cnp.PyArray_FROMANY(du, cnp.NPY_DOUBLE, 2, 2, cnp.NPY_ARRAY_C_CONTIGUOUS)
            if cnp.PyArray_DIM(ddu, 0) != ncol or cnp.PyArray_DIM(ddu, 1) != nq:
                raise ValueError(f"du: expected shape ({ncol}, {nq}), got {np_shape(ddu)}")
            pdu = _data(ddu)
        cdef cnp.ndarray xdot = _out(2 * nq)
        cdef cnp.ndarray out = _out(ncol, 2 * nq)
        cdef int rc = (<sens_fn>self.sens)(t, px, self._pr_of(pr), self._p_of(p), self._u_of(u), <int>ncol,
                                           _data(ddx), _data(ddp), pdu, _data(xdot), _data(out))
        if rc:
            raise FloatingPointError(f"mass matrix is not positive definite (pivot {rc}) at t={t}")
        return xdot, out

    def points_tangent(self, double t, x, pr, p, dx, dp):
        """The tangent of :meth:`points` along ``dx`` (2 nq; only q enters) and ``dp``
        (len(SENSITIVITY_PARAMS))."""
        self._need_sensitivity()
        cdef Py_ssize_t ns = len(self.SENSITIVITY_PARAMS)
        cdef const double *px = _in(x, 2 * self.NQ, "x")
        cdef const double *pdx = _in(dx, 2 * self.NQ, "dx")
        cdef const double *pdp = _in(dp, ns, "dp")
        cdef cnp.ndarray out = _out(3 * self.NPOINTS + self.NDEFLECTIONS)
        (<ptan_fn>self.ptan)(t, px, self._pr_of(pr), self._p_of(p), pdx, pdp, _data(out))
        return out

    def capsules(self):
        """The C rhs, inverse dynamics, mass matrix and (where built) Jacobians as PyCapsules, for
        appell's closed-loop drive."""
        caps = {
            "rhs": PyCapsule_New(self.m.rhs, b"appell.rhs", NULL),
            "inverse_dynamics": PyCapsule_New(self.m.inverse_dynamics, b"appell.inverse_dynamics", NULL),
            "mass_matrix": PyCapsule_New(self.m.mass_matrix, b"appell.mass_matrix", NULL),
            "owner": self,
        }
        if self.HAS_JACOBIAN:
            caps["id_jacobian"] = PyCapsule_New(self.m.id_jacobian, b"appell.id_jacobian", NULL)
            caps["jacobian"] = PyCapsule_New(self.m.jacobian, b"appell.jacobian", NULL)
        if self.sens != NULL:
            caps["sensitivity"] = PyCapsule_New(self.sens, b"appell.sensitivity", NULL)
        return caps


def np_shape(a):
    return tuple(a.shape)
