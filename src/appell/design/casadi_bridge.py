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


def built_parameters(model, parameters) -> list:
    """The names ``parameters`` (one or a list) checked against ``model.param_names``, with the
    model's library holding their derivatives (built on first use, once)."""
    names = [parameters] if isinstance(parameters, str) else list(parameters)
    unknown = [n for n in names if n not in model.param_names]
    if unknown:
        raise AppellError(f"parameters: {unknown} are not runtime parameters of {model.name!r}; see "
                          "model.param_names")
    model.build_sensitivities(names)
    return names


def to_casadi(model, parameters=(), *, t=0.0, name=None):
    """``casadi.Function`` ``f(x, u, p) -> x_dot`` of ``model`` (see the module docstring).

    ``parameters``: names of runtime parameters that form ``p`` (compiled in with their derivatives
    on first use, once; cached); ``t``: the time of the prescribed coordinates (s).
    """
    _casadi()
    names = built_parameters(model, parameters)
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

    def rhs(x, u, p):
        return [model._c.rhs(t, x, pr, p, u)]

    def jacobian(x, u, p):
        jx = model._c.jacobian(t, x, pr, p, u)
        _, d = model._c.sensitivity(t, x, pr, p, u, np.zeros((nq + npar, nx)), dp, du)
        return [jx, d[:nq].T.reshape(nx, nq), d[nq:].T.reshape(nx, npar)]

    def jac_function(fname, opts):
        return dense_callback(fname, [("x", (nx, 1)), ("u", (nq, 1)), ("p", (npar, 1)), ("out_xdot", (nx, 1))],
                              [("jac_xdot_x", (nx, nx)), ("jac_xdot_u", (nx, nq)), ("jac_xdot_p", (nx, npar))],
                              lambda args: jacobian(*unpack(args)), opts=opts)

    return dense_callback(name or f"{model.name}_rhs", [("x", (nx, 1)), ("u", (nq, 1)), ("p", (npar, 1))],
                          [("xdot", (nx, 1))], lambda args: rhs(*unpack(args)), jacobian=jac_function)


def dense_callback(name, inputs, outputs, evaluate, *, jacobian=None, opts=None, attributes=None):
    """A :class:`casadi.Callback` of dense ``inputs`` and ``outputs`` (``[(name, (rows, cols)), ...]``):
    ``evaluate(args)`` gives the outputs (arrays) of the inputs (CasADi matrices), ``jacobian(fname,
    opts)`` (optional) the callback of its Jacobian, ``attributes`` are set on it (``F.stats``). A
    Callback is itself a ``casadi.Function``: it is handed out as it is (wrapped in an MX Function the
    Python object, which CasADi holds by reference only, could be collected), and it keeps its
    Jacobian's callback for the same reason. Finite differences are off: every derivative is exact."""
    ca = _casadi()

    class _Dense(ca.Callback):
        def __init__(self, fname, fopts):
            ca.Callback.__init__(self)
            for key, value in (attributes or {}).items():
                setattr(self, key, value)
            self.construct(fname, fopts)

        def get_n_in(self):
            return len(inputs)

        def get_n_out(self):
            return len(outputs)

        def get_name_in(self, i):
            return inputs[i][0]

        def get_name_out(self, i):
            return outputs[i][0]

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(*inputs[i][1])

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(*outputs[i][1])

        def eval(self, args):
            return [ca.DM(v) for v in evaluate(args)]

        def has_jacobian(self):
            return jacobian is not None

        def get_jacobian(self, fname, inames, onames, fopts):
            self._jac = jacobian(fname, fopts)
            return self._jac

    return _Dense(name, {"enable_fd": False, **(opts or {})})
