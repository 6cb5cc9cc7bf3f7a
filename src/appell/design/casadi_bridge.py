"""A built model as a :class:`casadi.Function`, backed by its compiled C, with exact first derivatives.

:func:`to_casadi` returns ``f(x, u, p) -> x_dot`` over the model's state ``x`` (``model.x_names``),
the generalised forces ``u`` on the free coordinates (``model.q_names``; they replace the spec's
input profiles) and the runtime parameters ``p`` named at creation (the others keep the model's
values). Evaluations call the compiled ``rhs``; its Jacobian is a second function calling the
compiled derivatives: ``d x_dot / d x`` (``model.jacobian``), ``d x_dot / d u = [0; M^-1]`` and
``d x_dot / d p`` (``model.param_jacobian``, compiled with ``build(spec, parameters=...)``), so
IPOPT gets exact first derivatives and CasADi re-derives nothing. Second derivatives are left to
IPOPT's quasi-Newton approximation (``hessian_approximation = "limited-memory"``).

The functions are CasADi callbacks (:class:`casadi.Callback`): they run in Python around the C
calls, serially; prescribed coordinates are taken at the time ``t`` given at creation.
"""

from __future__ import annotations

import numpy as np

from ..errors import AppellError


def _casadi():
    try:
        import casadi
    except ImportError:  # pragma: no cover - the extra is part of the test extra
        raise AppellError("to_casadi needs CasADi: pip install 'appell[casadi]'") from None
    return casadi


def to_casadi(model, parameters=(), *, t=0.0, name=None):
    """``casadi.Function`` ``f(x, u, p) -> x_dot`` of ``model`` (see the module docstring).

    ``parameters``: names of runtime parameters that form ``p`` (compiled in with their derivatives
    on first use, once; cached); ``t``: the time of the prescribed coordinates (s).
    """
    ca = _casadi()
    names = [parameters] if isinstance(parameters, str) else list(parameters)
    unknown = [n for n in names if n not in model.param_names]
    if unknown:
        raise AppellError(f"parameters: {unknown} are not runtime parameters of {model.name!r}; see "
                          "model.param_names")
    model.build_sensitivities(names)
    nx, nq, npar = len(model.x_names), len(model.q_names), len(names)
    seeds = model._param_seeds(names)  # the names' directions among the library's built parameters
    dp = np.vstack([np.zeros((nq, seeds.shape[1])), seeds])
    du = np.vstack([np.eye(nq), np.zeros((npar, nq))])
    index = [model.param_names.index(n) for n in names]
    base = model.params().copy()
    t = float(t)
    pr = model.prescribed(t)

    def pvec(p):
        out = base.copy()
        out[index] = p
        return out

    def unpack(args):
        x = np.ascontiguousarray(np.asarray(args[0], dtype=float).reshape(-1))
        u = np.ascontiguousarray(np.asarray(args[1], dtype=float).reshape(-1))
        p = np.asarray(args[2], dtype=float).reshape(-1)
        return x, u, pvec(p)

    sizes = (nx, nq, npar)

    class _Jac(ca.Callback):
        def __init__(self, fname, opts):
            ca.Callback.__init__(self)
            self.construct(fname, opts)

        def get_n_in(self):
            return 4

        def get_n_out(self):
            return 3

        def get_name_in(self, i):
            return ("x", "u", "p", "out_xdot")[i]

        def get_name_out(self, i):
            return ("jac_xdot_x", "jac_xdot_u", "jac_xdot_p")[i]

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(nx, 1) if i == 3 else ca.Sparsity.dense(sizes[i], 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(nx, sizes[i])

        def eval(self, args):
            x, u, p = unpack(args)
            jx = model._c.jacobian(t, x, pr, p, u)
            _, d = model._c.sensitivity(t, x, pr, p, u, np.zeros((nq + npar, nx)), dp, du)
            return [ca.DM(jx), ca.DM(d[:nq].T.reshape(nx, nq)), ca.DM(d[nq:].T.reshape(nx, npar))]

    class _Rhs(ca.Callback):
        def __init__(self, fname, opts):
            ca.Callback.__init__(self)
            self.construct(fname, opts)

        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ("x", "u", "p")[i]

        def get_name_out(self, i):
            return "xdot"

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(sizes[i], 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(nx, 1)

        def eval(self, args):
            x, u, p = unpack(args)
            return [ca.DM(model._c.rhs(t, x, pr, p, u))]

        def has_jacobian(self):
            return True

        def get_jacobian(self, fname, inames, onames, opts):
            self._jac = _Jac(fname, opts)  # kept: CasADi holds callbacks by reference
            return self._jac

    # a Callback is a casadi.Function: hand it out itself (wrapping it in an MX Function would let the
    # Python object, which CasADi holds by reference only, be collected)
    return _Rhs(name or f"{model.name}_rhs", {"enable_fd": False})
