"""Time integration of a built model: integrators in C (``"rk4"``, ``"dopri5"``, ``"radau5"``) or
scipy's ``solve_ivp``. Without a method, a run takes ``"dopri5"`` (C), or scipy's ``RK45`` (the
same algorithm in Python) where C cannot serve: a Python input ``u(t, x)``, or options only
``solve_ivp`` takes.

The C integrators (:meth:`appell._drive.Drive.rk4`, :meth:`~appell._drive.Drive.dopri5`,
:meth:`~appell._drive.Drive.radau5`) step the C drive (prescribed motions, inputs, controllers
and the model's rhs) with no Python between steps; ``"dopri5"`` is scipy's ``RK45`` algorithm
and ``"radau5"`` scipy's ``Radau`` (with the model's analytic Jacobian), so each gives the
trajectory of its scipy twin, faster. scipy's implicit methods (``Radau``, ``BDF``, ``LSODA``)
get the same analytic Jacobian as ``jac``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .errors import AppellError, IntegrationError
from .limits import MotionLimitError, check_prescribed, free_limits
from .results import Result

SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
C_METHODS = ("rk4", "dopri5", "radau5")
#: scipy methods that use a Jacobian (given the model's analytic one unless ``jac`` is passed)
IMPLICIT = ("Radau", "BDF", "LSODA")
#: explicit methods, whose failures on a stiff model suggest ``radau5``
EXPLICIT = ("RK45", "RK23", "DOP853", "dopri5", "rk4", "RK4")
#: the options the C adaptive integrators take (``max_steps`` is :func:`simulate`'s own)
C_OPTIONS = ("max_step", "first_step")


def default_method(inputs=None, options=()) -> str:
    """The method of a run that names none: ``"dopri5"`` in C, or its scipy twin ``"RK45"`` when the
    inputs are a Python callable ``u(t, x)`` or ``options`` hold one only ``solve_ivp`` takes."""
    if callable(inputs) and not isinstance(inputs, dict):
        return "RK45"
    return "RK45" if set(options) - set(C_OPTIONS) else "dopri5"


STIFF_HINT = ("; if the model is stiff (flexible links, stiff transmissions or contacts), use "
              "method='radau5' (implicit, in C, with the analytic Jacobian)")


def _with_stiff_hint(method, message: str) -> str:
    """``message`` of a failed explicit run, with the advice to try ``radau5`` unless it gives it."""
    if method not in EXPLICIT or "radau5" in message:
        return message
    return message + STIFF_HINT


def _second_order_hint(model, message: str, partial=None, start=None) -> str:
    """What else a lost positive definiteness can mean on a model with second-order stiffening: the
    beams that carry it, and the deflection their tips had reached at the last output before (or at
    ``start = (t0, x0)`` when the run stopped at its first evaluation)."""
    links = [link for link in model.spec.links if link.beam != "rigid" and link.stiffening == "second-order"]
    if not links or ("not positive definite" not in message and "mass matrix is singular" not in message):
        return ""
    reached = ""
    at = (float(partial.t[-1]), partial.x[-1]) if partial is not None and len(partial.t) else start
    if at is not None:
        t, x = at
        x = np.asarray(x, float)[: len(model.x_names)]
        pts, pr = model.points(t, x), model.prescribed(t)
        from .drawing import _coordinate

        parts = []
        for link in links:
            eta = _coordinate(model, f"{link.name}.eta", x, pr) if link.has_prismatic else 0.0
            l = link.front_length + eta
            tip = max(abs(pts[f"{link.name}.tip_v"]), abs(pts[f"{link.name}.tip_w"]))
            parts.append(f"{link.name} {100 * tip / l:.2g} %")
        reached = f" (tip deflections at t = {t:.4g} s, in % of the front length: {', '.join(parts)})"
    names = ", ".join(link.name for link in links)
    return (f"; or a beam with stiffening = \"second-order\" ({names}) deflected beyond the range where its "
            f"mass matrix stays positive definite{reached}, which can be a fraction of a per cent where a joint "
            "has little inertia of its own (README: Geometric stiffening): there use stiffening = true "
            "(\"consistent\", positive definite at every deflection)")


def _rhs_function(model, p, inputs, controllers):
    """``(f(t, s), drive)`` for the integrator, parameters resolved once; ``drive`` is None for a
    Python input callable ``u(t, x)``, else the C drive (``s = [x, z]``, z the PID integrals)."""
    if callable(inputs) and not isinstance(inputs, dict):
        if controllers:
            raise AppellError("inputs: a callable u(t, x) replaces the controllers; pass controllers=[] "
                              "or give the feedback in the callable")
        pvec = model.params(p)
        return (lambda t, x: model.rhs(t, x, pvec, inputs(t, x))), None
    drive = model.drive(p, inputs or None, controllers)
    return drive, drive


def rk4(f, t_span, x0, dt, t_eval=None):
    """Classical fixed-step Runge–Kutta of order 4; the last step is shortened to end at ``t_span[1]``.

    Returns ``(t, x)`` at every step, or interpolated (cubic Hermite) at ``t_eval``.
    """
    t0, t1 = map(float, t_span)
    n = max(int(np.ceil((t1 - t0) / dt - 1e-9)), 1)
    ts = np.minimum(t0 + dt * np.arange(n + 1), t1)
    xs = np.empty((n + 1, len(x0)))
    ds = np.empty_like(xs)
    x = np.array(x0, dtype=float)
    for k in range(n):
        t, h = ts[k], ts[k + 1] - ts[k]
        k1 = f(t, x)
        xs[k], ds[k] = x, k1
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise AppellError(f"RK4 diverged at t={ts[k + 1]:.6g}; take a smaller dt (now {dt:g} s)")
    xs[n], ds[n] = x, f(ts[n], x)
    if t_eval is None:
        return ts, xs
    from scipy.interpolate import CubicHermiteSpline

    return np.asarray(t_eval, float), CubicHermiteSpline(ts, xs, ds, axis=0)(t_eval)


#: seconds between two progress messages of a C integrator
PROGRESS_SECONDS = 0.25
#: steps a run may take before it is taken for a runaway (``max_steps`` of :func:`simulate`)
MAX_STEPS = 1_000_000


def simulate(model, t_span, x0=None, p=None, inputs=None, method=None, *, controllers=None, t_eval=None,
             dt=None, rtol=1e-8, atol=1e-10, samples=None, progress=None, max_steps=MAX_STEPS, sensitivities=None,
             sensitivity_errcon=True, **options) -> Result:
    """Integrate ``model`` over ``t_span = (t0, t1)`` (s) from ``x0`` (default: the spec's initial state).

    ``p`` overrides parameters (dict) or gives the full vector; ``inputs`` replaces
    the spec's inputs: a dict of coordinate name -> profile, number or ``f(t)``, or a
    callable ``u(t, x)`` returning the generalised forces of every free coordinate (then in
    Python, without controllers). ``controllers`` replaces the spec's ``[[controller]]``
    tables (a list of :class:`appell.Controller`, ``[]`` for open loop); prescribed
    motions, input profiles and controllers are evaluated in C (:mod:`appell._drive`).
    ``method`` is ``"rk4"`` (fixed step ``dt``, s; also spelled ``"RK4"``), ``"dopri5"`` (the default)
    (explicit, adaptive, ``rtol``/``atol`` as in ``solve_ivp``, options ``max_step`` and
    ``first_step``) or ``"radau5"`` (implicit, for stiff models, with the analytic Jacobian; the
    same options), all in C, or any ``solve_ivp`` method; ``Radau``, ``BDF`` and ``LSODA`` get the
    analytic Jacobian unless ``jac`` is given (``jac=None``: scipy's finite differences). With no
    ``method``, the run takes ``"dopri5"``, or scipy's ``"RK45"`` (the same algorithm) when ``inputs``
    is a Python callable ``u(t, x)`` or ``options`` hold one that only ``solve_ivp`` takes. A model
    built without derivatives builds them on first need (once; cached). Output at ``t_eval``, or
    ``samples`` evenly spaced times (default 501, or every RK4 step when ``dt`` is given and
    neither is). Other ``options`` go to ``solve_ivp``. ``progress`` receives one-line messages:
    the simulated time at most four times a second during a C integration, and a summary.
    ``result.stats`` has ``nfev``, ``njev`` and ``seconds`` (and ``steps``, ``rejected`` for the C
    integrators, ``nlu`` for the implicit ones). A run that needs more than ``max_steps`` steps
    (for scipy's methods: 13 rhs evaluations a step) stops with an :class:`~appell.AppellError`
    instead of running on (``None``: no limit); a run that cannot go on (NaN, step size below its
    floor, mass matrix no longer positive definite) raises :class:`~appell.IntegrationError`
    naming the time, with the result up to then in its ``.result`` (C integrators).

    ``sensitivities`` (names of runtime parameters, ``"x0"`` for the initial state, and
    ``"u:<coordinate>"`` for a constant generalised force added to the input of a free coordinate of
    ``model.q_names`` over the run, as a multiple-shooting interval with a held input needs) integrates
    the forward sensitivities ``S = dx/dp`` with the state, in ``dopri5`` or ``radau5``, open loop:
    the variational equations ``S' = (df/dx) S + df/dp`` from the model's compiled derivatives
    (:meth:`~appell.Model.build_sensitivities` compiles them on first use, once), stepped together
    with the state by the same method (the simultaneous corrector, as CVODES's
    ``CV_SIMULTANEOUS``; ``radau5``'s Newton matrix is block diagonal, CVODES's approximation).
    ``sensitivity_errcon`` is CVODES's ``errconS``: True (the default) counts the sensitivities in
    the error control, with the run's ``rtol`` and ``atol / |p|`` (``atol`` for ``x0``); False
    leaves them out (the steps are those of the plain run, the sensitivities as accurate as those
    steps make them). ``result.sensitivity(name)`` then gives them, ``result.output_sensitivity``
    those of points and deflections.
    """
    if method is None:
        method = default_method(inputs, options)
    try:
        t_span = tuple(float(t) for t in t_span)
    except (TypeError, ValueError):
        raise AppellError(f"t_span: expected (t0, t1), got {t_span!r}") from None
    if len(t_span) != 2 or not np.all(np.isfinite(t_span)) or not t_span[1] > t_span[0]:
        raise AppellError(f"t_span: expected finite (t0, t1) with t1 > t0, got {t_span}")
    if samples is not None and (int(samples) != samples or samples < 2):
        raise AppellError(f"samples: expected a whole number of at least 2 (the start and the end), got {samples!r}")
    rk4_method = isinstance(method, str) and method.lower() == "rk4"
    if rk4_method and dt is not None and not (np.isfinite(dt) and 0 < dt <= t_span[1] - t_span[0]):
        raise AppellError(f"dt: expected a step with 0 < dt <= t1 - t0 = {t_span[1] - t_span[0]:g} s, got {dt!r}")
    every_step = rk4_method and dt is not None and samples is None  # output at every step of a given dt
    dt = (dt or 1e-3) if rk4_method else dt
    rk4_steps = max(int(np.ceil((t_span[1] - t_span[0]) / dt - 1e-9)), 1) if rk4_method else 0
    if max_steps is not None and not (int(max_steps) == max_steps and max_steps >= 1):
        raise AppellError(f"max_steps: expected a whole number >= 1 or None, got {max_steps!r}")
    if max_steps is not None and rk4_steps > max_steps:
        raise AppellError(f"dt = {dt:g} s takes {rk4_steps} RK4 steps, more than max_steps = {max_steps}; "
                          "take a larger dt or raise max_steps")
    if x0 is None:
        x0 = model.x0.copy()
    else:
        raw = np.asarray(x0)
        if np.iscomplexobj(raw) or raw.dtype.kind not in "biuf":
            raise AppellError(f"x0: expected real numbers over model.x_names, got {raw.dtype} values")
        x0 = raw.astype(float)
    if x0.shape != (len(model.x_names),):
        raise AppellError(f"x0: expected {len(model.x_names)} values over model.x_names, got shape {x0.shape}")
    if not np.all(np.isfinite(x0)):
        bad = model.x_names[int(np.argmax(~np.isfinite(x0)))]
        raise AppellError(f"x0: {bad} is {x0[model.x_names.index(bad)]}; give finite initial values")
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not np.all(np.isfinite(value)) or np.any(np.asarray(value) <= 0):
            raise AppellError(f"{name}: expected a finite tolerance > 0, got {value!r}")
    pvec = model.params(p)  # overrides are checked like the spec's values before anything runs
    check_prescribed(model, pvec, t_span)  # a prescribed slide may not leave its collar
    # free slides are watched: a run whose beam leaves its collar stops there
    watch, lower, upper, strict, limits = free_limits(model, pvec)
    for k, i in enumerate(watch):
        if limits[k].violated(x0[i]):
            raise AppellError(f"x0: {limits[k].describe(x0[i])}; start inside the collar")
    if t_eval is None and not every_step:
        t_eval = np.linspace(*t_span, int(samples or 501))
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or not len(t_eval) or np.any(np.diff(t_eval) < 0) \
                or t_eval[0] < t_span[0] or t_eval[-1] > t_span[1]:
            raise AppellError(f"t_eval: expected ascending times within t_span {t_span}")
    sens = None
    if sensitivities is not None:
        sens = _sensitivity_setup(model, sensitivities, method, inputs, controllers, pvec, progress)
    wants_jacobian = method == "radau5" or (method in IMPLICIT and "jac" not in options)
    if wants_jacobian and not (callable(inputs) and not isinstance(inputs, dict)):
        model.build_jacobian(progress=progress)  # before the drive, which takes the library's functions
    f, drive = _rhs_function(model, p, inputs, controllers)
    nz = drive.nz if drive is not None else 0
    x0 = np.concatenate([x0, np.zeros(nz)])
    nplain = len(x0)
    if sens is not None:
        try:
            drive.set_sensitivities(sens["seeds"], sens["input_seeds"])
        except ValueError as exc:
            raise AppellError(f"sensitivities: {exc}") from None
        x0 = np.concatenate([x0, sens["S0"].ravel()])
        atol = np.concatenate([np.broadcast_to(np.asarray(atol, dtype=float), (nplain,)),
                               sens["atol"](np.asarray(atol, dtype=float), sensitivity_errcon)])
    events = [_limit_event(i, bound, side) for i, lo, hi in zip(watch, lower, upper)
              for bound, side in ((lo, 1.0), (hi, -1.0))]
    from ._drive import TooManySteps

    start = time.perf_counter()
    try:
        if drive is not None:
            drive.set_limits(watch, lower, upper, strict)
            drive.reset_count()
            drive.max_nfev = 0 if max_steps is None or rk4_method or method in C_METHODS else 13 * int(max_steps)
            drive.partial = None
        report = _reporter(progress, t_span[1]) if progress and drive is not None \
            and method in C_METHODS + ("RK4",) else None
        t, x, stats = _integrate(model, f, drive, method, rk4_method, rk4_steps, t_span, x0, t_eval, dt, rtol,
                                 atol, dict(options, max_steps=max_steps), events, watch, limits, pvec, nz, inputs,
                                 report)
    except TooManySteps as exc:
        count, at = exc.args
        what = "steps" if method in C_METHODS else "rhs evaluations"
        stiff = "" if method in ("radau5", "Radau", "BDF", "LSODA") else \
            "the model is stiff for this method (use method='radau5' or 'LSODA'), or "
        raise IntegrationError(f"the run gave up at t = {at:.6g} s after {count} {what} (max_steps = {max_steps}): "
                               f"{stiff}the run diverges; check the parameters, or raise max_steps",
                               _partial(model, drive, pvec, nz), at) from None
    except FloatingPointError as exc:
        partial = _partial(model, drive, pvec, nz)
        message = _with_stiff_hint(method, str(exc)) + _second_order_hint(model, str(exc), partial, (t_span[0], x0))
        if drive is None or drive.partial is None:
            if message == str(exc) and isinstance(exc, IntegrationError):
                raise
            raise IntegrationError(message, None, getattr(exc, "t", None)) from None
        raise IntegrationError(message, partial, _end_of(drive)) from None
    finally:
        if drive is not None:  # the drive may be the model's cached one: leave it unwatched and unlimited
            drive.max_nfev = 0
            drive.unwatch()
            if sens is not None:
                drive.set_sensitivities(None)
    stats["seconds"] = time.perf_counter() - start
    if progress:
        progress(f"integrated {t_span[1] - t_span[0]:g} s in {stats['seconds']:.2f} s ({stats['nfev']} rhs calls)")
    u = inputs if drive is None else None
    S = None
    if sens is not None:
        x, S = x[:, :nplain], x[:, nplain:].reshape(len(t), len(sens["seeds"]), nplain)
        x0 = x0[:nplain]
    result = Result(model, t, x[:, : len(x0) - nz], pvec, stats, drive=drive, z=x[:, len(x0) - nz :], u=u)
    if S is not None:
        result._set_sensitivities(sens["columns"], S, sens["seeds"])
    if drive is not None and drive.left_which >= 0:  # a C integrator stopped at a limit
        k = drive.left_which
        raise MotionLimitError(f"{limits[k].describe(drive.left_value)} by t = {drive.left_t:.6g} s (the end of "
                               "the first step outside); the run stopped there (the error's .result holds it up "
                               "to then)", result, drive.left_t, limits[k].name)
    return result


def _sensitivity_setup(model, sensitivities, method, inputs, controllers, pvec, progress):
    """What a run with forward sensitivities needs: the columns (name -> rows of S), the seeds in the
    library's parameters, S0 and the sensitivities' atol; checks the request and builds the library."""
    if method not in ("dopri5", "radau5"):
        raise AppellError(f"sensitivities: integrated by the C integrators; pass method='dopri5' or 'radau5', "
                          f"not {method!r}")
    if callable(inputs) and not isinstance(inputs, dict):
        raise AppellError("sensitivities: integrated open loop in C; a Python input u(t, x) cannot be "
                          "differentiated: give the inputs as profiles")
    if isinstance(sensitivities, str):
        sensitivities = [sensitivities]
    names = list(sensitivities)
    if len(set(names)) != len(names):
        raise AppellError(f"sensitivities: {names} names one twice; name each once")
    forces = [n for n in names if n.startswith("u:")]
    params = [n for n in names if n != "x0" and n not in forces]
    unknown = [n for n in params if n not in model.param_names]
    if unknown:
        raise AppellError(f"sensitivities: {unknown} are not runtime parameters of {model.name!r} (see "
                          "model.param_names) nor 'x0' (the initial state) nor 'u:<coordinate>' (a constant "
                          "extra generalised force on a free coordinate)")
    bad = [n for n in forces if n[2:] not in model.q_names]
    if bad:
        raise AppellError(f"sensitivities: {bad} name no free coordinate; 'u:' takes one of model.q_names "
                          f"{model.q_names}")
    model.build_sensitivities(params, progress=progress)
    nx, nq = len(model.x_names), len(model.q_names)
    built = list(model.sensitivity_params)
    columns, seeds, s0, scale, useeds = {}, [], [], [], []
    for n in names:
        row = np.zeros(len(built))
        urow = np.zeros(nq)
        if n in forces:  # d x / d (a constant force added to the coordinate's input over the run)
            columns[n] = len(seeds)
            urow[model.q_names.index(n[2:])] = 1.0
            seeds.append(row)
            useeds.append(urow)
            s0.append(np.zeros(nx))
            scale.append(1.0)
            continue
        if n == "x0":
            useeds += [urow] * nx
            columns[n] = slice(len(seeds), len(seeds) + nx)
            seeds += [row] * nx
            s0 += list(np.eye(nx))
            scale += [1.0] * nx
        else:
            columns[n] = len(seeds)
            row[built.index(n)] = 1.0
            seeds.append(row)
            useeds.append(urow)
            s0.append(np.zeros(nx))
            value = abs(pvec[model.param_names.index(n)])
            scale.append(value if value > 0 else 1.0)
    scale = np.array(scale)

    def atol(base, errcon):
        if not errcon:
            return np.full(len(scale) * nx, np.inf)
        return (np.broadcast_to(base, (nx,))[None, :] / scale[:, None]).ravel()

    return {"columns": columns, "seeds": np.array(seeds).reshape(len(seeds), len(built)),
            "input_seeds": np.array(useeds).reshape(len(seeds), nq) if forces else None,
            "S0": np.array(s0).reshape(len(seeds), nx), "atol": atol}


def _reporter(progress, end):
    """The C integrators' progress callback: the simulated time as a message."""
    def report(t):
        progress(f"t = {t:.6g} of {end:g} s")

    return report


def _partial(model, drive, pvec, nz):
    """The Result of what a C integrator computed before it failed, or None."""
    if drive is None or drive.partial is None or not len(drive.partial[0]):
        return None
    t, s = drive.partial
    nx = len(model.x_names)  # a run with sensitivities has them after [x, z]
    return Result(model, t, s[:, :nx], pvec, {"nfev": int(drive.nfev)}, drive=drive, z=s[:, nx:nx + nz])


def _end_of(drive):
    t = drive.partial[0] if drive is not None and drive.partial is not None else ()
    return float(t[-1]) if len(t) else None


def _integrate(model, f, drive, method, rk4_method, rk4_steps, t_span, x0, t_eval, dt, rtol, atol, options, events,
               watch, limits, pvec, nz, inputs, report=None):
    """``(t, s, stats)`` of one run by ``method``; raises MotionLimitError when a watched slide leaves."""
    if not model.q_names:  # everything prescribed: the motion is known, nothing to integrate
        if t_eval is None:  # rk4 with dt and no output times: its step grid
            t_eval = np.minimum(t_span[0] + dt * np.arange(rk4_steps + 1), t_span[1])
            t_eval[-1] = t_span[1]
        return np.asarray(t_eval, float), np.zeros((len(t_eval), nz)), {"nfev": 0}
    if rk4_method and drive is not None:
        t, x = drive.rk4(*t_span, x0, dt, t_eval, report, PROGRESS_SECONDS)
        stats = {"nfev": int(drive.nfev), "njev": 0, "steps": rk4_steps, "rejected": 0}
    elif rk4_method:  # a Python u(t, x): the same steps in Python
        try:
            t, x = rk4(f, t_span, x0, dt, t_eval)
        except AppellError as exc:
            raise AppellError(_with_stiff_hint("rk4", str(exc))) from None
        stats = {"nfev": 4 * rk4_steps + 1, "njev": 0, "steps": rk4_steps, "rejected": 0}
    elif method in ("dopri5", "radau5"):
        if drive is None:
            twin = "RK45" if method == "dopri5" else "Radau"
            raise AppellError(f"method {method!r} runs in C on the spec's profiles and controllers; with a Python "
                              f"u(t, x) use method={twin!r} (the same algorithm in scipy)")
        unknown = sorted(set(options) - {"max_step", "first_step", "max_steps"})
        if unknown:
            raise AppellError(f"method {method!r} takes the options max_step and first_step, not {unknown}")
        max_step = options.get("max_step", np.inf)
        first_step = options.get("first_step")
        if not max_step > 0:
            raise AppellError(f"max_step: expected a step > 0 s, got {max_step!r}")
        if first_step is not None and not 0 < first_step <= t_span[1] - t_span[0]:
            raise AppellError(f"first_step: expected 0 < first_step <= t1 - t0, got {first_step!r}")
        if np.any(np.asarray(rtol) < 100 * np.finfo(float).eps):  # as scipy's RK45 does, and says
            warnings.warn(f"rtol {rtol!r} is below 100 * machine epsilon; {100 * np.finfo(float).eps:g} is used",
                          stacklevel=3)
            rtol = np.maximum(rtol, 100 * np.finfo(float).eps)
        integrator = drive.dopri5 if method == "dopri5" else drive.radau5
        t, x, counts = integrator(*t_span, x0, float(rtol), atol, t_eval, max_step=max_step,
                                  first_step=first_step or 0.0, max_steps=options["max_steps"] or 0, progress=report,
                                  progress_every=PROGRESS_SECONDS)
        stats = {"nfev": int(drive.nfev), "njev": int(drive.njev), **counts}
    elif method in SCIPY_METHODS or isinstance(method, type):
        options = {k: v for k, v in options.items() if k != "max_steps"}
        if method in IMPLICIT and "jac" not in options and drive is not None:
            options["jac"] = _Watched(drive.jacobian, method, "Jacobian")
        f = _Watched(f, method, "state", t_span)
        if events:
            options = dict(options, events=events + list(np.atleast_1d(options.get("events", []))))
        from scipy.integrate import solve_ivp  # here: importing appell does not pay for scipy.integrate

        try:
            sol = solve_ivp(f, t_span, x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, **options)
        except Exception as exc:
            if drive is not None and drive.left_which >= 0:  # the rhs failed because a slide left its collar
                k = drive.left_which
                raise MotionLimitError(f"{limits[k].describe(drive.left_value)} at t = {drive.left_t:.6g} s; "
                                       "the run stopped there", None, drive.left_t, limits[k].name) from exc
            if isinstance(exc, (ValueError, ArithmeticError)) and not isinstance(exc, FloatingPointError) \
                    and f.last_t is not None:  # inside the solver, once running (a step that underflowed)
                raise f.diverged(f.last_t, f" ({type(exc).__name__} in scipy: {exc})") from None
            raise
        if not sol.success:
            at = f.last_t if f.last_t is not None else t_span[0]
            if "step size" in str(sol.message):  # the C integrators' message for a step below its floor
                raise f.too_small(at)
            raise AppellError(_with_stiff_hint(method, f"integration failed at t={at:.6g}: {sol.message}"))
        t, x = sol.t, sol.y.T
        stats = {"nfev": int(sol.nfev), "njev": int(sol.njev), "nlu": int(sol.nlu), "message": sol.message}
        hit = next((k for k, te in enumerate(sol.t_events[: len(events)]) if len(te)), None) \
            if sol.status == 1 and events else None
        if hit is not None:  # a limit event ended the run
            t_hit = float(sol.t_events[hit][0])
            value = float(sol.y_events[hit][0][watch[hit // 2]])
            result = Result(model, t, x[:, : len(x0) - nz], pvec, stats, drive=drive, z=x[:, len(x0) - nz:],
                            u=inputs if drive is None else None)
            raise MotionLimitError(f"{limits[hit // 2].describe(value)} at t = {t_hit:.6g} s; the run stopped "
                                   "there (the error's .result holds it up to then)", result, t_hit,
                                   limits[hit // 2].name)
    else:
        raise AppellError(f"method {method!r} is not known; use 'rk4', 'dopri5' or 'radau5' (in C) or one of "
                          f"{', '.join(SCIPY_METHODS)} (scipy)")
    return t, x, stats


#: scipy's methods stop when the time advanced less than this fraction of the run's span over WINDOW calls
STEP_FLOOR, WINDOW = 1e-12, 2000


class _Watched:
    """``fn(t, s)`` for scipy's methods, stopped with the C integrators' messages at the first infinite or NaN
    value and when the steps stay below a floor relative to the run's span (``STEP_FLOOR`` of it, on
    average over ``WINDOW`` calls): scipy's methods otherwise shrink the step for minutes, or fail inside with
    an IndexError or a ValueError. ``last_t`` is the latest time it was called at."""

    def __init__(self, fn, method, what, t_span=None):
        self.fn, self.what, self.last_t = fn, what, None
        self.name = method if isinstance(method, str) else getattr(method, "__name__", str(method))
        self.floor = None if t_span is None else STEP_FLOOR * (t_span[1] - t_span[0]) * WINDOW
        self.calls, self.mark = 0, None

    def diverged(self, t, detail=""):
        return IntegrationError(f"{self.name}: the {self.what} became infinite or NaN after t={t:.6g}{detail}; "
                                "the integration has diverged", None, t)

    def too_small(self, t):
        return IntegrationError(f"{self.name}: the step size became too small at t={t:.6g}; the model is stiff "
                                "or has diverged: use method='radau5' or 'LSODA'", None, t)

    def __call__(self, t, s):
        self.last_t = t
        out = self.fn(t, s)
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(s))):
            raise self.diverged(t)
        if self.floor is not None:
            self.calls += 1
            if self.calls % WINDOW == 1:
                if self.mark is not None and t - self.mark < self.floor:
                    raise self.too_small(t)
                self.mark = t
        return out


def _limit_event(index: int, bound: float, side: float):
    """A terminal event when state ``index`` crosses ``bound`` (``side`` +1: from above, -1: from below)."""
    def event(t, s):
        return side * (s[index] - bound)

    event.terminal = True
    event.direction = -1.0
    return event
