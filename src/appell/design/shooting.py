"""Direct multiple shooting with appell's own integrator: one shooting interval as a :class:`casadi.Function`.

:func:`shooting_step` returns ``F(x0, u) -> x1``: the state at the end of an interval of length ``h``
that starts at ``x0`` with the generalised forces ``u`` on the actuated free coordinates (``inputs``,
by default every one of ``model.q_names``) held constant and the others unforced, integrated by the C ``dopri5`` (or ``radau5``) of :func:`appell.simulate` at the
tolerances given. Its Jacobian ``[dx1/dx0, dx1/du]`` is a second function that integrates the forward
sensitivities with the state (``simulate(..., sensitivities=["x0", "u:<coordinate>", ...])``, the
variational equations from the compiled ``d x_dot / d x`` and ``d x_dot / d u``), so IPOPT gets the
derivatives of the very map it constrains, to the integrator's tolerance, with no finite differences.
Second derivatives are left to IPOPT's quasi-Newton approximation
(``hessian_approximation = "limited-memory"``).

The pattern with :class:`casadi.Opti` (as ``examples/design_rest_to_rest.py`` runs it)::

    F = shooting_step(model, T / N, inputs=["arm.q", "arm.eta"])
    opti = casadi.Opti()
    X = opti.variable(nx, N + 1)          # the state at the N + 1 nodes
    U = opti.variable(2, N)               # the held inputs of the N intervals
    opti.subject_to(X[:, 0] == x_start)
    for k in range(N):                    # the shooting gaps closed
        opti.subject_to(X[:, k + 1] == F(X[:, k], U[:, k]))
    opti.subject_to(...)                  # goal, input bounds
    opti.minimize(cost(X[:, N]))
    opti.solver("ipopt", {"ipopt.hessian_approximation": "limited-memory"})

The optimal inputs replay through :func:`appell.simulate` with :func:`piecewise_constant`.

``parameters=[...]`` (names of ``model.param_names``) adds their values as a third argument,
``F(x0, u, p) -> x1``, with the Jacobian's ``dx1/dp`` from the parameter sensitivities of the same
run, so that a design variable shared by every interval (``examples/design_load_capacity.py``: the
payload mass) joins the NLP as ``F(X[:, k], U[:, k], m)``.

A run with ``h`` starting at ``t0`` serves every interval of a model with no prescribed coordinates
(the equations do not depend on time then); with prescribed coordinates make one function per
interval (``t0 = k h``). The spec's input profiles are replaced by ``u``; controllers are left out
(open loop), as the sensitivities require.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ..errors import AppellError
from ..simulate import simulate
from .casadi_bridge import _casadi, built_parameters, dense_callback


#: evaluations a shooting function keeps (by point), for the Jacobian after the value at the same point
CACHE_SIZE = 256


def piecewise_constant(model, t_grid, U):
    """``inputs`` for :func:`appell.simulate`: the generalised forces ``U`` (nq x N, over
    ``model.q_names``) held on the N intervals of ``t_grid`` (N + 1 ascending times) and the last
    value after the end."""
    t_grid = np.asarray(t_grid, dtype=float)
    U = np.atleast_2d(np.asarray(U, dtype=float))
    nq = len(model.q_names)
    if U.shape != (nq, len(t_grid) - 1):
        raise AppellError(f"U: expected shape ({nq}, {len(t_grid) - 1}) (model.q_names x the intervals of "
                          f"t_grid), got {U.shape}")
    if np.any(np.diff(t_grid) <= 0):
        raise AppellError("t_grid: expected strictly ascending times")

    def held(row):
        def u(t):
            k = int(np.searchsorted(t_grid, t, side="right")) - 1
            return float(row[min(max(k, 0), len(row) - 1)])
        return u

    return {name: held(U[i]) for i, name in enumerate(model.q_names)}


def shooting_step(model, h, *, inputs=None, parameters=None, t0=0.0, method="dopri5", rtol=1e-10, atol=1e-12,
                  p=None, name=None):
    """``casadi.Function`` ``F(x0, u) -> x1`` of one shooting interval of ``model`` (see the module
    docstring): ``h`` the interval (s); ``inputs`` the actuated coordinates, the entries of ``u``
    (names of ``model.q_names``; default all of them), the others unforced; ``t0`` the interval's
    start, ``method``/``rtol``/``atol`` those of :func:`appell.simulate`, ``p`` parameter overrides
    (a dict or the full vector, as :func:`appell.simulate` takes them).

    ``parameters`` (names of ``model.param_names``) makes them decision variables too:
    ``F(x0, u, p) -> x1`` with ``p`` their values (in the units of the parameters, in this order; the
    others as ``p`` above), the Jacobian's ``dx1/dp`` columns from the parameter sensitivities of the
    same run (``simulate(..., sensitivities=[...names])``; the library with their derivatives is built
    on first use, once). A payload mass, a stiffness or a link length then goes into the NLP as a
    variable shared by all the intervals."""
    _casadi()  # a clear error without the casadi extra, before anything is built
    h, t0 = float(h), float(t0)
    if not (np.isfinite(h) and h > 0):
        raise AppellError(f"h: expected an interval > 0 s, got {h!r}")
    if method not in ("dopri5", "radau5"):
        raise AppellError(f"method: the shooting step integrates its sensitivities in C; pass 'dopri5' or "
                          f"'radau5', not {method!r}")
    if not model.q_names:
        raise AppellError("shooting_step: the model has no free coordinates, so nothing to shoot: every "
                          "coordinate is prescribed or locked")
    actuated = list(model.q_names) if inputs is None else ([inputs] if isinstance(inputs, str) else list(inputs))
    unknown = [n for n in actuated if n not in model.q_names]
    if unknown or len(set(actuated)) != len(actuated) or not actuated:
        raise AppellError(f"inputs: expected distinct free coordinates of model.q_names {model.q_names}, got "
                          f"{actuated}" + (f" ({unknown} are not free coordinates)" if unknown else ""))
    names = [] if parameters is None else ([parameters] if isinstance(parameters, str) else list(parameters))
    if len(set(names)) != len(names) or (parameters is not None and not names):
        raise AppellError(f"parameters: expected distinct names of model.param_names, got {names}")
    names = built_parameters(model, names)  # checked against model.param_names; [] builds the tangent functions
    base = model.params(p)  # the overrides checked once; F's p then replaces the entries of `names`
    index = [model.param_names.index(n) for n in names]
    nx, nq, npar = len(model.x_names), len(actuated), len(names)
    forces = [f"u:{n}" for n in actuated]
    span = (t0, t0 + h)
    # the last evaluations by point: one function serves every interval, and CasADi evaluates x1 at a
    # point before its Jacobian there (IPOPT: the constraints at a trial point, then their Jacobian)
    cache = OrderedDict()
    stats = {"runs": 0, "sensitivity_runs": 0}

    def run(x0, u, pv, sensitivities):
        held = {n: 0.0 for n in model.q_names}
        held.update({n: float(u[i]) for i, n in enumerate(actuated)})
        full = base.copy()
        full[index] = pv
        return simulate(model, span, x0=x0, p=full, inputs=held, controllers=[], method=method, rtol=rtol,
                        atol=atol, t_eval=np.array(span), sensitivities=sensitivities,
                        sensitivity_errcon=False)

    def unpack(args):
        x0 = np.asarray(args[0], dtype=float).reshape(-1)
        u = np.asarray(args[1], dtype=float).reshape(-1)
        pv = np.asarray(args[2], dtype=float).reshape(-1) if npar else np.zeros(0)
        return x0, u, pv, x0.tobytes() + u.tobytes() + pv.tobytes()

    def remember(key, entry):
        cache[key] = entry
        cache.move_to_end(key)
        while len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
        return entry

    def with_sensitivities(x0, u, pv, key):
        entry = cache.get(key)
        if entry is None or "jx" not in entry:
            r = run(x0, u, pv, ["x0", *forces, *names])
            entry = remember(key, {"x1": r.x[-1].copy(), "jx": r.sensitivity("x0")[-1],
                                   "ju": np.column_stack([r.sensitivity(f)[-1] for f in forces]),
                                   "jp": np.column_stack([r.sensitivity(n)[-1] for n in names]) if npar
                                   else np.zeros((nx, 0))})
            stats["sensitivity_runs"] += 1
        return entry

    def step(args):
        x0, u, pv, key = unpack(args)
        entry = cache.get(key)
        if entry is None:
            entry = remember(key, {"x1": run(x0, u, pv, None).x[-1].copy()})
            stats["runs"] += 1
        return [entry["x1"]]

    def jacobian(args):
        c = with_sensitivities(*unpack(args))
        return [c["jx"], c["ju"], c["jp"]] if npar else [c["jx"], c["ju"]]

    ins = [("x0", (nx, 1)), ("u", (nq, 1))] + ([("p", (npar, 1))] if npar else [])
    outs = [("jac_x1_x0", (nx, nx)), ("jac_x1_u", (nx, nq))] + ([("jac_x1_p", (nx, npar))] if npar else [])

    def jac_function(fname, opts):
        return dense_callback(fname, ins + [("out_x1", (nx, 1))], outs, jacobian, opts=opts)

    return dense_callback(name or f"{model.name}_step", ins, [("x1", (nx, 1))], step,
                          jacobian=jac_function, attributes={"stats": stats, "parameters": tuple(names)})
