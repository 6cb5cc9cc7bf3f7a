"""Parameter sweeps and Monte Carlo: one compiled model, many runs, one labelled Dataset.

:func:`sweep` runs one :func:`appell.simulate` per row of a parameter table.
On one machine the rows go to threads: the C integrators (``"dopri5"``,
``"rk4"``) release the GIL for the whole run, so threads run in parallel with
no Python per step. With a ``dask.distributed.Client`` chunks of rows go to
the workers, each of which loads the model from its own cache (or builds it
from the spec: a :class:`~appell.Model` pickles as spec, formulation and
whether it has derivatives, never as a pointer). Results come back as an
``xarray.Dataset`` with dimensions ``run`` and ``time``; with ``out=`` they
stream to a Zarr store chunk by chunk, so memory stays flat in the number of
runs. A run that fails is recorded (``status``, ``message``; its values NaN
after the failure) and the others go on.

``xarray`` (and ``tqdm`` for the progress bar, ``zarr`` for ``out=``,
``dask[distributed]`` for ``client=``) are the ``sweep`` extra:
``pip install "appell[sweep]"``.
"""

from __future__ import annotations

import itertools
import os
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import numpy as np

from .errors import AppellError, NameNotFound

#: runs per chunk (the unit of work of a Dask task and of a Zarr write)
CHUNK = 64
#: the status of a run
OK, FAILED = "ok", "failed"


def _need(module: str, what: str):
    try:
        return __import__(module)
    except ImportError:
        raise AppellError(f"{what} needs {module}: pip install \"appell[sweep]\"") from None


def grid(axes: dict | None = None, **more) -> dict:
    """The full-factorial table of ``axes`` (name -> values): every combination, one row each, the
    last name varying fastest. Names with dots go in a dict: ``grid({"arm.payload_mass": [...]})`` or
    ``grid(**{"arm.payload_mass": [...]})``."""
    axes = dict(axes or {}, **more)
    if not axes:
        raise AppellError("grid: give at least one parameter and its values")
    values = []
    for name, v in axes.items():
        arr = np.atleast_1d(np.asarray(v, dtype=float))
        if arr.ndim != 1 or not arr.size:
            raise AppellError(f"grid: {name!r} needs a non-empty list of numbers")
        values.append(arr)
    combos = np.array(list(itertools.product(*values)), dtype=float).reshape(-1, len(values))
    return {name: combos[:, k] for k, name in enumerate(axes)}


def parameter_table(model, params) -> tuple[list, np.ndarray]:
    """``(names, values)`` of a table of parameter overrides (dict of equal-length arrays or a pandas
    DataFrame), checked against ``model.param_names``; ``values`` is runs x names."""
    if hasattr(params, "columns") and hasattr(params, "to_numpy"):  # a DataFrame
        params = {str(c): params[c].to_numpy() for c in params.columns}
    if not isinstance(params, dict) or not params:
        raise AppellError("params: expected a dict of equal-length arrays (one row per run), a pandas DataFrame "
                          "or appell.grid(...)")
    unknown = sorted(set(params) - set(model.param_names))
    if unknown:
        raise NameNotFound(f"params: unknown parameter(s) {unknown}; the model's parameters are model.param_names "
                           f"(e.g. {', '.join(n for n in model.param_names[:4])})")
    columns = {}
    for name, v in params.items():
        try:
            arr = np.asarray(v, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise AppellError(f"params[{name!r}]: expected numbers") from None
        columns[name] = arr
    lengths = {n: len(a) for n, a in columns.items()}
    if len(set(lengths.values())) != 1:
        raise AppellError(f"params: the columns have different lengths {lengths}; give one value per run in "
                          "every column (or use appell.grid for a full-factorial table)")
    if not next(iter(lengths.values())):
        raise AppellError("params: the table has no rows")
    names = list(columns)
    return names, np.column_stack([columns[n] for n in names])


def _output_layout(model, outputs, sensitivities=None):
    """``[(name, kind, index, axis?)]``: states ``("x", k)``, prescribed ``("pr", k)``, points ``("pt", k)``
    (3 components), deflections ``("def", k)``."""
    if outputs is None:
        outputs = list(model.q_names) + list(model.deflection_names)
    layout = []
    for name in outputs:
        if name in model.x_names:
            layout.append((name, "x", model.x_names.index(name)))
        elif name in model.prescribed_names:
            layout.append((name, "pr", model.prescribed_names.index(name)))
        elif name in model.point_names:
            layout.append((name, "pt", model.point_names.index(name)))
        elif name in model.deflection_names:
            layout.append((name, "def", model.deflection_names.index(name)))
        else:
            raise AppellError(f"outputs: {name!r} is not a state, prescribed coordinate, point or deflection of "
                              f"{model.name}; choose from model.x_names, model.prescribed_names, model.point_names, "
                              "model.deflection_names")
    for par in sensitivities or ():  # d(output)/d(parameter) of every output, with the output's shape
        if par == "x0":
            raise AppellError("sensitivities: a sweep stores the sensitivities to parameters; 'x0' (an nx x nx "
                              "matrix per sample) is for appell.simulate")
        if par not in model.param_names:
            raise AppellError(f"sensitivities: {par!r} is not a runtime parameter of {model.name}; see "
                              "model.param_names")
        for name, kind, _ in list(layout):
            if kind == "pr":
                continue  # a prescribed coordinate does not depend on the parameters
            layout.append((f"d({name})/d({par})", "spt" if kind == "pt" else "s", (name, par)))
    return layout


def _extract(model, result, layout, ntime):
    """The outputs of one result, NaN-padded to ``ntime`` samples."""
    n = 0 if result is None else len(result.t)
    out = {}
    need_points = any(kind in ("pt", "def") for _, kind, _ in layout)
    pts = result.points() if need_points and n else {}
    for name, kind, k in layout:
        shape = (ntime, 3) if kind in ("pt", "spt") else (ntime,)
        arr = np.full(shape, np.nan)
        if n:
            if kind in ("s", "spt"):
                arr[:n] = result.output_sensitivity(k[1], k[0]) if result.sensitivity_names else np.nan
            elif kind == "x":
                arr[:n] = result.x[:, k]
            elif kind == "pr":
                arr[:n] = result.prescribed()[:, k]
            else:
                arr[:n] = pts[name]
        out[name] = arr
    return out


def run_rows(model, names, rows, t_span, t_eval, method, options, layout):
    """Simulate each row (one parameter override per column of ``names``): a list of
    ``(status, message, outputs)``. A run that fails keeps what it computed up to then."""
    from .errors import SpecError
    from .limits import MotionLimitError
    from .simulate import simulate

    base = model.params()
    index = [model.param_names.index(n) for n in names]
    done = []
    for row in rows:
        p = base.copy()
        p[index] = row
        try:
            r = simulate(model, t_span, p=p, method=method, t_eval=t_eval, **options)
            outputs = _extract(model, r, layout, len(t_eval))
            outputs.update(seconds=r.stats["seconds"], nfev=r.stats["nfev"])
            done.append((OK, "", outputs))
        except (FloatingPointError, MotionLimitError, SpecError) as exc:
            # the run's own failure (it diverged, left its collar, or its parameters are out of bounds);
            # any other error is a mistake in the sweep's arguments and stops it
            partial = getattr(exc, "result", None)
            outputs = _extract(model, partial, layout, len(t_eval))
            outputs.update(seconds=np.nan, nfev=-1)
            done.append((FAILED, str(exc), outputs))
    return done


def _chunk_task(payload):
    """A chunk of rows on a Dask worker: the model from the worker's cache (or built from the spec)."""
    model, names, rows, t_span, t_eval, method, options, outputs = payload
    return run_rows(model, names, rows, t_span, t_eval, method, options,
                    _output_layout(model, outputs, options.get("sensitivities")))


def sweep(model, params, t_span, *, outputs=None, method="dopri5", n_jobs=None, client=None, t_eval=None,
          samples=None, out=None, progress=True, chunk=None, **options):
    """Simulate ``model`` once per row of ``params`` over ``t_span``; an ``xarray.Dataset``.

    ``params``: a table of parameter overrides, one row per run (a dict of equal-length arrays, a
    pandas DataFrame, or :func:`grid`). ``outputs``: names of states, prescribed coordinates,
    points (three components along ``axis``) or deflections (default: the free coordinates and
    the tip deflections). ``method`` and ``options`` (``rtol``, ``atol``, ``dt``, ...) go to
    :func:`appell.simulate`; output at ``t_eval`` or ``samples`` evenly spaced times (default 501).
    ``n_jobs`` threads (default: the cores available) run the rows on this machine; with
    ``client`` (a ``dask.distributed.Client``) chunks of ``chunk`` rows go to its workers instead.
    ``out`` (a path ending in ``.zarr``) streams finished chunks to a Zarr store and returns it
    opened lazily. ``progress`` shows a tqdm bar (runs, failures, rate). ``sensitivities`` (parameter
    names, passed to :func:`appell.simulate`) adds ``"d(<output>)/d(<parameter>)"`` for every output and
    named parameter, each run's forward sensitivities, shaped as its output.

    The Dataset has dimensions ``run`` and ``time`` (``axis`` for points), one variable per output,
    the parameter columns as coordinates along ``run``, and per run ``status`` (``"ok"`` or
    ``"failed"``), ``message``, ``seconds`` (of the integration) and ``nfev``.
    """
    xr = _need("xarray", "appell.sweep")
    names, values = parameter_table(model, params)
    layout = _output_layout(model, outputs, options.get("sensitivities"))
    if t_eval is None:
        if samples is not None and (int(samples) != samples or samples < 2):
            raise AppellError(f"samples: expected a whole number of at least 2, got {samples!r}")
        t_span = tuple(float(t) for t in t_span)
        t_eval = np.linspace(*t_span, int(samples or 501))
    t_eval = np.asarray(t_eval, dtype=float)
    if n_jobs is not None and not (int(n_jobs) == n_jobs and n_jobs >= 1):
        raise AppellError(f"n_jobs: expected a whole number >= 1, got {n_jobs!r}")
    if out is not None and not str(out).endswith(".zarr"):
        raise AppellError(f"out: {out}: a sweep streams to a Zarr store; give a path ending in .zarr")
    nrun = len(values)
    chunk = int(chunk or CHUNK)
    # the bar starts before the first row, which runs here: a mistake in the arguments is one clear error
    # before anything else runs, and the bar's rate counts that row's time
    bar = _bar(progress, nrun)
    try:
        first = run_rows(model, names, values[:1], t_span, t_eval, method, options, layout)[0]
        options = dict(options)
        sink = _Sink(xr, model, names, values, t_eval, layout, out, chunk, method)
    except BaseException:
        bar.close()
        raise
    sink.take(0, [first], bar)
    starts = list(range(1, nrun, chunk)) if client is not None else []
    try:
        if client is not None:
            _distributed(client, model, names, values, starts, chunk, t_span, t_eval, method, options, outputs,
                         sink, bar)
        else:
            _threads(model, names, values, t_span, t_eval, method, options, layout, sink, bar,
                     n_jobs or _cores())
    finally:
        bar.close()
    return sink.finish()


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _threads(model, names, values, t_span, t_eval, method, options, layout, sink, bar, n_jobs):
    """Rows 1.. in threads, a few rows per task; results go to the sink as they finish."""
    nrun = len(values)
    step = max(1, min(8, (nrun - 1) // (4 * n_jobs) or 1))
    with ThreadPoolExecutor(n_jobs) as pool:
        pending = {}
        starts = iter(range(1, nrun, step))

        def submit():
            for a in starts:
                b = min(a + step, nrun)
                pending[pool.submit(run_rows, model, names, values[a:b], t_span, t_eval, method, options,
                                    layout)] = a
                return True
            return False

        for _ in range(2 * n_jobs):
            submit()
        while pending:
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in finished:
                sink.take(pending.pop(fut), fut.result(), bar)
                submit()


def _distributed(client, model, names, values, starts, chunk, t_span, t_eval, method, options, outputs, sink, bar):
    from distributed import as_completed

    futures = {}
    for a in starts:
        b = min(a + chunk, len(values))
        payload = (model, names, values[a:b], t_span, t_eval, method, options, outputs)
        futures[client.submit(_chunk_task, payload, pure=False)] = a
    for fut in as_completed(list(futures)):
        sink.take(futures[fut], fut.result(), bar)


def _bar(progress, total):
    if progress:
        try:
            from tqdm.auto import tqdm

            return tqdm(total=total, unit="run", desc="sweep")
        except ImportError:
            pass
    return _NoBar()


class _NoBar:
    def update(self, n=1):
        pass

    def set_postfix(self, **kw):
        pass

    def close(self):
        pass


class _Sink:
    """Where finished runs go: arrays in memory, or chunks of a Zarr store written once complete."""

    def __init__(self, xr, model, names, values, t_eval, layout, out, chunk, method):
        self.xr, self.model, self.names, self.values, self.t_eval = xr, model, names, values, t_eval
        self.layout, self.out, self.chunk, self.method = layout, out, chunk, method
        self.failures = 0
        nrun, ntime = len(values), len(t_eval)
        self.started = time.perf_counter()
        self.status = np.empty(nrun, dtype=object)
        self.message = np.empty(nrun, dtype=object)
        self.scalars = {"seconds": np.full(nrun, np.nan), "nfev": np.full(nrun, -1, dtype=np.int64)}
        if out is None:
            self.data = {n: np.full((nrun, ntime, 3) if k in ("pt", "spt") else (nrun, ntime), np.nan)
                         for n, k, _ in layout}
        else:
            _need("zarr", "appell.sweep(out=...)")
            self.pending: dict = {}  # chunk index -> {row: result}
            self._template().to_zarr(out, mode="w", compute=False, zarr_format=2)

    def _coords(self, rows):
        coords = {"run": np.arange(rows.start, rows.stop), "time": self.t_eval}
        coords.update((n, ("run", self.values[rows, k])) for k, n in enumerate(self.names))
        return coords

    def _dims(self, kind):
        return ("run", "time", "axis") if kind in ("pt", "spt") else ("run", "time")

    def _template(self):
        import dask.array as da

        nrun, ntime = len(self.values), len(self.t_eval)
        data = {}
        for name, kind, _ in self.layout:
            shape = (nrun, ntime, 3) if kind in ("pt", "spt") else (nrun, ntime)
            chunks = (self.chunk,) + shape[1:]
            data[name] = (self._dims(kind), da.full(shape, np.nan, chunks=chunks))
        data["seconds"] = ("run", da.full(nrun, np.nan, chunks=self.chunk))
        data["nfev"] = ("run", da.full(nrun, -1, chunks=self.chunk, dtype=np.int64))
        data["status"] = ("run", da.full(nrun, "", chunks=self.chunk, dtype="<U16"))
        data["message"] = ("run", da.full(nrun, "", chunks=self.chunk, dtype="<U400"))
        ds = self.xr.Dataset(data, coords=self._coords(slice(0, nrun)))
        return self._attrs(ds)

    def _attrs(self, ds):
        ds.attrs.update(model=self.model.name, formulation=self.model.formulation, method=str(self.method),
                        parameters=", ".join(self.names))
        if any(k in ("pt", "spt") for _, k, _ in self.layout):
            ds = ds.assign_coords(axis=["x", "y", "z"])
        return ds

    def take(self, start, results, bar):
        """Runs ``start, start + 1, ...`` finished: stored, failures counted, the bar moved on."""
        for k, res in enumerate(results):
            self.put(start + k, res)
            self.failures += res[0] != OK
        bar.update(len(results))
        bar.set_postfix(failed=self.failures)

    def put(self, row, result):
        status, message, outputs = result
        if self.out is None:
            self.status[row], self.message[row] = status, message
            for name, value in outputs.items():
                (self.scalars if name in self.scalars else self.data)[name][row] = value
            return
        c = row // self.chunk
        block = self.pending.setdefault(c, {})
        block[row] = result
        lo, hi = c * self.chunk, min((c + 1) * self.chunk, len(self.values))
        if len(block) == hi - lo:  # the chunk is complete: write it and forget it
            self._write(lo, hi, self.pending.pop(c))

    def _write(self, lo, hi, block):
        rows = [block[r] for r in range(lo, hi)]
        data = {}
        for name, kind, _ in self.layout:
            data[name] = (self._dims(kind), np.stack([r[2][name] for r in rows]))
        data["seconds"] = ("run", np.array([r[2]["seconds"] for r in rows], dtype=float))
        data["nfev"] = ("run", np.array([r[2]["nfev"] for r in rows], dtype=np.int64))
        data["status"] = ("run", np.array([r[0] for r in rows], dtype="<U16"))
        data["message"] = ("run", np.array([r[1][:400] for r in rows], dtype="<U400"))
        ds = self.xr.Dataset(data, coords={"run": np.arange(lo, hi)})
        ds.drop_vars("run").to_zarr(self.out, region={"run": slice(lo, hi)}, zarr_format=2)

    def finish(self):
        if self.out is not None:
            return self.xr.open_zarr(self.out, zarr_format=2)
        data = {name: (self._dims(kind), self.data[name]) for name, kind, _ in self.layout}
        data.update((name, ("run", values)) for name, values in self.scalars.items())
        data["status"] = ("run", self.status.astype(str))
        data["message"] = ("run", self.message.astype(str))
        ds = self.xr.Dataset(data, coords=self._coords(slice(0, len(self.values))))
        ds = self._attrs(ds)
        ds.attrs["seconds"] = time.perf_counter() - self.started
        return ds


__all__ = ["sweep", "grid", "parameter_table"]
