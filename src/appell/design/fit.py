"""Identification: runtime parameters (and the initial state) from measured motion, by least squares.

:func:`fit` minimises ``sum_k w_k^2 |y_k(t; p) - y_k^data(t)|^2`` over the named parameters with
scipy's ``least_squares`` (trust-region reflective, bounds allowed), and gives it the exact
Jacobian of the residuals: the forward sensitivities that ``simulate(..., sensitivities=...)``
integrates with the state (one run per iteration instead of ``1 + n_p`` for forward differences),
carried to the outputs (points, tip deflections) by the compiled derivatives of the points.

The estimates come with the Gauss-Newton covariance at the optimum,
``sigma^2 (J^T J)^-1`` with ``sigma^2 = |r|^2 / (m - n)`` (the residual variance; exact weights
``w = 1 / sigma_noise`` make ``sigma^2 ~ 1``), and the confidence intervals of Student's t.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AppellError, NameNotFound
from ..models import param_lower_bound
from ..simulate import simulate


@dataclass
class FitResult:
    """What :func:`fit` found.

    ``names`` the fitted quantities (parameters, then ``"x0.<state>"`` with ``x0_free``),
    ``estimates`` name -> value, ``covariance`` (n x n over ``names``), ``stderr`` name -> standard
    error, ``confidence`` name -> ``(low, high)`` at ``level``, ``residuals`` output -> weighted
    residual over the data times (model minus data), ``result`` the :class:`appell.Result` of the
    fitted parameters (with its sensitivities), ``cost`` half the sum of squared weighted residuals,
    ``nfev`` / ``njev`` the evaluations of scipy, ``runs`` the simulations made, ``seconds`` the time.
    """

    names: list
    estimates: dict
    covariance: np.ndarray
    stderr: dict
    confidence: dict
    level: float
    residuals: dict
    result: object
    cost: float
    sigma2: float
    nfev: int
    njev: int
    runs: int
    seconds: float
    success: bool
    message: str
    start: dict = field(default_factory=dict)

    def summary(self) -> str:
        """One line per fitted quantity: start, estimate, standard error and interval."""
        rows = [f"{'name':<34} {'start':>13} {'estimate':>13} {'stderr':>11}   {int(self.level * 100)} % interval"]
        for n in self.names:
            lo, hi = self.confidence[n]
            rows.append(f"{n:<34} {self.start.get(n, float('nan')):>13.6g} {self.estimates[n]:>13.6g} "
                        f"{self.stderr[n]:>11.3g}   [{lo:.6g}, {hi:.6g}]")
        rows.append(f"cost {self.cost:.6g}, sigma^2 {self.sigma2:.4g}, {self.runs} runs, {self.seconds:.2f} s: "
                    f"{self.message}")
        return "\n".join(rows)


def read_data(data, outputs=None):
    """``(t, {output: values})`` from ``data``: a dict (``"t"`` or ``"time"`` and output columns), a
    pandas DataFrame (the same columns, or the time as its index), an xarray Dataset (coordinate
    ``"t"`` or ``"time"``) or the path of a CSV file with a header row. ``outputs`` (names) must all
    be there; a missing one is an error naming it and the columns there are."""
    if isinstance(data, (str, Path)):
        with open(data, newline="") as fh:
            rows = list(csv.reader(fh))
        if len(rows) < 2:
            raise AppellError(f"{data}: expected a header row and data rows")
        header = [h.strip() for h in rows[0]]
        try:
            values = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise AppellError(f"{data}: not a table of numbers under its header ({exc})") from None
        table = {h: values[:, k] for k, h in enumerate(header)}
    elif hasattr(data, "data_vars") and hasattr(data, "coords"):  # xarray Dataset
        table = {str(k): np.asarray(v) for k, v in data.data_vars.items()}
        table.update({str(k): np.asarray(v) for k, v in data.coords.items()})
    elif hasattr(data, "columns") and hasattr(data, "index"):  # pandas DataFrame
        table = {str(c): np.asarray(data[c]) for c in data.columns}
        if "t" not in table and "time" not in table:
            table["t"] = np.asarray(data.index)
    elif isinstance(data, dict):
        table = {str(k): np.asarray(v) for k, v in data.items()}
    else:
        raise AppellError(f"data: expected a dict, a pandas DataFrame, an xarray Dataset or a CSV path, got "
                          f"{type(data).__name__}")
    tkey = "t" if "t" in table else "time" if "time" in table else None
    if tkey is None:
        raise AppellError(f"data: no time column 't' (or 'time'); the columns are {sorted(table)}")
    t = np.asarray(table.pop(tkey), dtype=float).ravel()
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise AppellError("data: the time column must hold at least two finite, strictly increasing times")
    columns = {}
    for name in outputs if outputs is not None else sorted(table):
        if name not in table:
            raise NameNotFound(f"data: no column {name!r} for the output {name!r}; the data has "
                               f"{sorted(table)} besides {tkey!r}")
        v = np.asarray(table[name], dtype=float).ravel()
        if v.shape != t.shape:
            raise AppellError(f"data[{name!r}]: {v.size} values for {t.size} times")
        columns[name] = v
    return t, columns


class _Outputs:
    """Values and sensitivities of scalar outputs of a model along a run: states (``"arm.q"``),
    point coordinates (``"arm.tip.z"``) and tip deflections (``"arm.tip_v"``)."""

    def __init__(self, model, names):
        self.model, self.names = model, list(names)
        for n in self.names:
            if n in model.x_names or n in model.deflection_names:
                continue
            if n[-2:] in (".x", ".y", ".z") and n[:-2] in model.point_names:
                continue
            hint = f" (one coordinate: {n}.x, {n}.y or {n}.z)" if n in model.point_names else ""
            raise NameNotFound(f"outputs: {n!r} is not a state, a point coordinate or a tip deflection of "
                               f"{model.name!r}{hint}; see model.x_names, model.point_names, "
                               "model.deflection_names")

    def values(self, result, name):
        m = self.model
        if name in m.x_names:
            return result[name]
        pts = result.points()
        if name in m.deflection_names:
            return pts[name]
        return pts[name[:-2]][:, "xyz".index(name[-1])]

    def sensitivity(self, result, name, wrt):
        out = result.output_sensitivity(wrt, name)
        return out


def _default_bounds(names, start):
    lo, hi = [], []
    for n in names:
        b = param_lower_bound(n) if not n.startswith("x0.") else None
        lo.append(-np.inf if b is None else b[0])
        hi.append(np.inf)
    return np.array(lo), np.array(hi)


def fit(model, data, params, *, outputs, weights=None, bounds=None, x0_free=False, p=None, method="dopri5",
        rtol=1e-8, atol=1e-10, jac="sensitivities", errcon=False, level=0.95, max_nfev=100, x_scale=None,
        log=False, progress=None, **least_squares_options):
    """Estimate the runtime parameters ``params`` of ``model`` from the measured ``data``.

    ``data``: time series (see :func:`read_data`) with a column per name in ``outputs`` (states such as
    ``"arm.q"``, point coordinates such as ``"arm.tip.z"``, tip deflections such as ``"arm.tip_v"``);
    the model is simulated from the first data time (or from its own start, the spec's ``x0``)
    over the data times. ``params``: names (started from the model's values) or a dict name ->
    start (None: the model's value). ``weights``: output -> weight (``1 / sigma`` of its noise; a number for all), default 1.
    ``bounds``: name -> ``(low, high)``; by default the spec's own bounds (masses, moduli,
    damping ... not negative). ``x0_free`` also fits the initial state (every entry of ``x0``,
    named ``"x0.<state>"``). ``p``: the other parameters' values (overrides of the spec's).
    ``method``, ``rtol``, ``atol`` are the runs' (``"dopri5"`` or ``"radau5"``); ``jac``
    ``"sensitivities"`` (the forward sensitivities, one run per Jacobian) or a ``least_squares``
    finite-difference scheme (``"2-point"``, ``"3-point"``: one run per parameter and more, for
    comparison); ``errcon`` whether the sensitivities count in the runs' error control (default not:
    the runs take the steps of the plain run, and the Jacobian is as accurate as those steps make
    it, which is plenty for Gauss-Newton). Unknowns are scaled by their starting values (``x_scale`` overrides).
    ``log`` (True, or a list of names) fits those unknowns by their logarithm (they must start above
    zero; their bounds are taken to log scale): a modulus, a damping or a mass then moves by factors,
    as it enters the frequencies and decay rates. The covariance and intervals are of the parameters
    themselves. Returns a :class:`FitResult`.
    """
    started = time.perf_counter()
    from scipy.optimize import least_squares
    from scipy.stats import t as student

    if isinstance(params, str):
        params = [params]
    start = {k: float(v) for k, v in params.items() if v is not None} if isinstance(params, dict) else {}
    names = list(params)
    if not names and not x0_free:
        raise AppellError("params: name at least one parameter to fit (or x0_free=True)")
    unknown = [n for n in names if n not in model.param_names]
    if unknown:
        raise NameNotFound(f"params: {unknown} are not runtime parameters of {model.name!r}; see "
                           "model.param_names")
    if isinstance(outputs, str):
        outputs = [outputs]
    if not outputs:
        raise AppellError("outputs: name the measured outputs to fit (columns of data)")
    outs = _Outputs(model, outputs)
    t_data, y_data = read_data(data, outputs)
    base = model.params(p).copy()
    for n in names:
        start.setdefault(n, float(base[model.param_names.index(n)]))
    x0_base = model.x0.copy()
    xnames = [f"x0.{n}" for n in model.x_names] if x0_free else []
    all_names = names + xnames
    theta0 = np.array([start[n] for n in names] + list(x0_base))[: len(all_names)]
    scale = np.asarray(x_scale, dtype=float) if x_scale is not None else \
        np.where(np.abs(theta0) > 0, np.abs(theta0), 1.0)
    for n, v in zip(all_names, theta0):
        start.setdefault(n, float(v))
    if weights is None:
        w = {n: 1.0 for n in outputs}
    elif np.isscalar(weights):
        w = {n: float(weights) for n in outputs}
    else:
        extra = sorted(set(weights) - set(outputs))
        if extra:
            raise NameNotFound(f"weights: {extra} are not among the outputs {list(outputs)}")
        w = {n: float(weights.get(n, 1.0)) for n in outputs}
    lo, hi = _default_bounds(all_names, theta0)
    for n, (a, b) in (bounds or {}).items():
        if n not in all_names:
            raise NameNotFound(f"bounds: {n!r} is not among the fitted names {all_names}")
        k = all_names.index(n)
        lo[k], hi[k] = (-np.inf if a is None else a), (np.inf if b is None else b)
    if np.any(theta0 < lo) or np.any(theta0 > hi):
        k = int(np.argmax((theta0 < lo) | (theta0 > hi)))
        raise AppellError(f"params: the start of {all_names[k]!r} ({theta0[k]:g}) is outside its bounds "
                          f"[{lo[k]:g}, {hi[k]:g}]")
    logged = all_names if log is True else ([] if log is False or log is None else
                                            ([log] if isinstance(log, str) else list(log)))
    stray = sorted(set(logged) - set(all_names))
    if stray:
        raise NameNotFound(f"log: {stray} are not among the fitted names {all_names}")
    in_log = np.array([n in logged for n in all_names], dtype=bool)
    if np.any(in_log & (theta0 <= 0)):
        k = int(np.argmax(in_log & (theta0 <= 0)))
        raise AppellError(f"log: {all_names[k]!r} starts at {theta0[k]:g}; a parameter fitted by its logarithm "
                          "must start above zero (give a positive start, or leave it out of log)")

    # the unknowns least_squares sees: theta / scale, or log(theta / theta0) for those in log space (zero at
    # the start, so that the trust region starts at the size it has in the linear case)
    ref = np.where(in_log, theta0, 1.0)

    def theta_of(z):
        return np.where(in_log, ref * np.exp(np.where(in_log, z, 0.0)), z * scale)

    def dtheta_dz(z):
        return np.where(in_log, theta_of(z), scale)

    z_lo = np.where(in_log, np.log(np.where(in_log & (lo > 0), lo, ref) / ref), lo / scale)
    z_lo = np.where(in_log & ~(lo > 0), -np.inf, z_lo)
    z_hi = np.where(in_log, np.log(np.where(in_log & np.isfinite(hi), hi, ref) / ref), hi / scale)
    z_hi = np.where(in_log & ~np.isfinite(hi), np.inf, z_hi)
    z0 = np.where(in_log, 0.0, theta0 / scale)
    t_span = (float(t_data[0]), float(t_data[-1]))
    sens = names + (["x0"] if x0_free else [])
    use_sens = jac == "sensitivities"
    state = {"key": None, "result": None, "runs": 0}

    def run(z):
        theta = theta_of(z)
        key = theta.tobytes()
        if state["key"] == key:
            return state["result"]
        pv = base.copy()
        for k, n in enumerate(names):
            pv[model.param_names.index(n)] = theta[k]
        x0 = theta[len(names):] if x0_free else x0_base
        res = simulate(model, t_span, x0=x0, p=pv, method=method, rtol=rtol, atol=atol, t_eval=t_data,
                       sensitivities=sens if use_sens else None, sensitivity_errcon=errcon)
        state.update(key=key, result=res, runs=state["runs"] + 1)
        if progress is not None:
            progress(f"run {state['runs']}: " + ", ".join(f"{n}={v:.6g}" for n, v in zip(all_names, theta)))
        return res

    def residuals(z):
        res = run(z)
        return np.concatenate([w[n] * (outs.values(res, n) - y_data[n]) for n in outputs])

    def jacobian(z):
        res = run(z)
        blocks = []
        for n in outputs:
            cols = [outs.sensitivity(res, n, q) for q in names]
            if x0_free:
                cols += list(np.asarray(outs.sensitivity(res, n, "x0")).T)
            blocks.append(w[n] * np.column_stack(cols))
        return np.vstack(blocks) * dtheta_dz(z)[None, :]

    try:
        sol = least_squares(residuals, z0, jac=jacobian if use_sens else jac,
                            bounds=(z_lo, z_hi), max_nfev=max_nfev, **least_squares_options)
    except (ValueError, FloatingPointError) as exc:
        raise AppellError(f"fit: the least-squares iteration failed ({exc}); check the start values and "
                          "bounds") from exc
    theta = theta_of(sol.x)
    J = sol.jac / dtheta_dz(sol.x)[None, :]
    m, n = J.shape
    dof = max(m - n, 1)
    sigma2 = float(2 * sol.cost / dof)
    try:
        cov = np.linalg.inv(J.T @ J) * sigma2
    except np.linalg.LinAlgError:
        cov = np.linalg.pinv(J.T @ J) * sigma2
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    q = float(student.ppf(0.5 + level / 2, dof))
    final = run(sol.x)
    r = np.concatenate([w[o] * (outs.values(final, o) - y_data[o]) for o in outputs])
    split = np.cumsum([len(t_data)] * len(outputs))[:-1]
    return FitResult(
        names=all_names, estimates=dict(zip(all_names, theta.tolist())), covariance=cov,
        stderr=dict(zip(all_names, sd.tolist())),
        confidence={k: (v - q * s, v + q * s) for k, v, s in zip(all_names, theta.tolist(), sd.tolist())},
        level=level, residuals=dict(zip(outputs, np.split(r, split))), result=final, cost=float(sol.cost),
        sigma2=sigma2, nfev=int(sol.nfev), njev=int(sol.njev or 0), runs=state["runs"],
        seconds=time.perf_counter() - started, success=bool(sol.success), message=str(sol.message), start=start)
