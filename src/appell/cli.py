"""Command line: ``appell build|simulate|info|modes|linearize|sweep|export|animate|bench SPEC``."""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from .errors import AppellError


def _say(msg: str) -> None:
    print(f"[appell] {msg}", file=sys.stderr, flush=True)


def _spec(args):
    """The spec named on the command line: a TOML spec file, or a URDF (with ``--base``, ``--tip``,
    ``--overlay``, as :meth:`appell.Spec.from_urdf`)."""
    from .errors import SpecError
    from .spec import Spec

    path = Path(args.spec)
    if not path.exists():
        raise AppellError(f"{args.spec}: no such file; fix: give the path of a spec file (.toml) or of a URDF "
                          "(.urdf)")
    if path.suffix.lower() == ".urdf":
        return Spec.from_urdf(path, overlay=args.overlay, base=args.base, tip=args.tip)
    for option in ("base", "tip", "overlay"):
        if getattr(args, option) is not None:
            raise AppellError(f"--{option}: only for a URDF (a .urdf file); {args.spec} is a spec file, which "
                              "says its links itself")
    try:
        return Spec.from_toml(path)
    except SpecError as exc:
        head = path.read_bytes()[:200].lstrip() if path.is_file() else b""
        if "not a valid TOML file" in str(exc) and head.startswith(b"<"):
            raise AppellError(f"{exc}\n  {args.spec} looks like XML: if it is a URDF, name it .urdf (the CLI "
                              "then reads it with --base/--tip/--overlay, as appell.Spec.from_urdf does)") from None
        raise


def _load(args, spec=None):
    from .models import build

    spec = _spec(args) if spec is None else spec
    return spec, build(spec, formulation=args.formulation, progress=_say, jobs=args.jobs)


def _run_options(args, sim, method):
    """The integrator's settings: what the command line gives, else the spec's ``[simulate]``; an option
    the method does not use is refused, not dropped."""
    rk4 = str(method).lower() == "rk4"
    if rk4:
        for option in ("rtol", "atol"):
            if getattr(args, option) is not None:
                raise AppellError(f"--{option}: rk4 takes a fixed step and no tolerance; give --dt, or an "
                                  "adaptive --method (dopri5, radau5, RK45, ...)")
        return {"dt": args.dt if args.dt is not None else (sim.dt or 1e-3)}
    if args.dt is not None:
        raise AppellError(f"--dt: {method} chooses its own steps; give --rtol/--atol, or --method rk4 for a "
                          "fixed step")
    return {"rtol": args.rtol if args.rtol is not None else sim.rtol,
            "atol": args.atol if args.atol is not None else sim.atol}


def cmd_build(args) -> int:
    _, model = _load(args)
    print(f"{model.name}: {model.module_file}")
    return 0


def cmd_info(args) -> int:
    from .extensions import cache_dir

    spec, model = _load(args)
    print(f"model        {model.name} ({model.formulation}, {len(spec.links)} links)")
    print(f"compiled     {model.module_file}")
    print(f"cache        {cache_dir()}")
    print(f"free         {', '.join(model.q_names) or '(none)'}")
    print(f"prescribed   {', '.join(model.prescribed_names) or '(none)'}")
    print(f"points       {', '.join(model.point_names)}")
    if model.deflection_names:
        print(f"deflections  {', '.join(model.deflection_names)}")
    if model.joint_force_names:
        print(f"joint forces {', '.join(model.joint_force_names)}")
    for c in spec.controllers:
        print(f"controller   {c.coordinate}: {c.law} kp={c.kp:g} ki={c.ki:g} kd={c.kd:g} on the {c.measure}")
    from .models import AUTO, rhs_op_counts

    counts = rhs_op_counts(spec, progress=_say)
    print("rhs ops      " + ", ".join(f"{f} {'not covered' if n is None else n}" for f, n in counts.items())
          + f" (--formulation auto builds {min((f for f in AUTO if counts[f] is not None), key=counts.get)})")
    print("operations   (after CSE)")
    for name, ops in model.ops.items():
        total = sum(ops.values())
        detail = ", ".join(f"{k} {v}" for k, v in ops.items())
        print(f"  {name:<18} {total:>7}  ({detail})")
    print("parameters")
    for name in model.param_names:
        print(f"  {name:<28} {model.default_params[name]: .10g}")
    return 0


def cmd_simulate(args) -> int:
    from .simulate import simulate

    stem = Path(args.spec).stem  # several spec files may share one model name
    out = _output_directory(args.out)
    targets = [out / f"{stem}.csv", out / f"{stem}.png", out / f"{stem}.csv.json"]
    existing = [str(p) for p in targets if p.exists()]
    if existing and not args.force:
        raise AppellError(f"--out {args.out}: {', '.join(existing)} exist already; give another --out, or "
                          "--force to overwrite them")
    spec = _spec(args)
    sim = spec.simulate
    method = args.method or sim.method
    options = _run_options(args, sim, method)
    t_end = args.t_end if args.t_end is not None else sim.t_end
    _, model = _load(args, spec)
    _say(f"simulating {t_end:g} s with {method} ...")
    result = simulate(model, (0.0, t_end), method=method, samples=args.samples if args.samples is not None
                      else sim.samples, progress=_say, **options)
    csv_path = result.to_csv(targets[0])
    png_path = targets[1]
    result.plot(png_path)
    T, V = result.energy()
    print(f"{model.name}: {len(result)} samples to t = {result.t[-1]:g} s")
    for n in model.q_names + model.prescribed_names:
        v = result[n]
        print(f"  {n:<20} start {v[0]: .6g}  end {v[-1]: .6g}  min {v.min(): .6g}  max {v.max(): .6g}")
    print(f"  energy T+V: start {T[0] + V[0]: .8g} J, end {T[-1] + V[-1]: .8g} J")
    print(f"wrote {csv_path}")
    print(f"wrote {png_path}")
    return 0


def _output_directory(text: str) -> Path:
    """``--out`` as a writable directory (created if missing), checked before anything runs."""
    import os

    out = Path(text)
    if out.exists() and not out.is_dir():
        raise AppellError(f"--out {text}: is a file, not a directory; give a directory for the results")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AppellError(f"--out {text}: cannot be created ({exc.strerror}); give a directory you can write") \
            from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise AppellError(f"--out {text}: is not writable; give a directory you can write")
    return out


def _writable_parent(option: str, path: Path) -> None:
    """The nearest existing folder above ``path`` is a folder we may write in."""
    import os

    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise AppellError(f"{option} {path}: {parent} is a file, not a directory; give a path in a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise AppellError(f"{option} {path}: {parent} is not writable; give a path in a directory you can write")


def _output_file(option: str, text: str, force: bool, suffixes, what: str) -> Path:
    """An output path checked before any work: its ending, that it does not exist (without --force), that it
    can be written."""
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise AppellError(f"{option} {text}: write {what} to a path ending in {' or '.join(suffixes)}")
    if path.exists() and not force:
        raise AppellError(f"{option} {text}: exists already; give another path, or --force to overwrite it")
    if path.is_dir() and suffixes != (".zarr",):
        raise AppellError(f"{option} {text}: is a directory; give a file name")
    if not path.absolute().parent.exists():
        raise AppellError(f"{option} {text}: the directory {path.absolute().parent} does not exist; create it, or "
                          "give a path in an existing directory")
    _writable_parent(option, path)
    return path


def _output_directory_unmade(option: str, text: str, force: bool) -> Path:
    """A directory to write into, checked before any work (not made yet)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise AppellError(f"{option} {text}: is a file, not a directory; give a directory for the files")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise AppellError(f"{option} {text}: is not empty; give a new directory, or --force to write into it")
    _writable_parent(option, path)
    return path


def _operating_point(args, model):
    """The spec's initial state with the ``--set COORD=VALUE`` changes (coordinates or rates)."""
    x = model.x0.copy()
    for item in args.set or []:
        name, eq, value = item.partition("=")
        if not eq or name not in model.x_names:
            raise AppellError(f"--set {item}: {name!r} is not a free coordinate or rate; give COORD=VALUE with "
                              f"COORD one of {model.x_names}")
        try:
            x[model.x_names.index(name)] = float(value)
        except ValueError:
            raise AppellError(f"--set {item}: {value!r} is not a number; give COORD=VALUE with a number") from None
    return x


def cmd_modes(args) -> int:
    """Natural frequencies at the spec's initial configuration (or with --set)."""
    import numpy as np

    _, model = _load(args)
    x = _operating_point(args, model)
    model.build_jacobian(progress=_say)
    modes = model.modes(args.t, x)
    print(f"{model.name}: linearised at t = {args.t:g} s, rates zero, no inputs")
    print(modes.table(args.count))
    if not np.all(np.isfinite(modes.omega)):
        return 1
    return 0


def cmd_linearize(args) -> int:
    """The state space (A, B, C, D) at the spec's initial state (or with --set), printed or written."""
    import numpy as np

    if args.out:
        _output_file("--out", args.out, args.force, (".npz", ".json"), "a linearisation")
    _, model = _load(args)
    x = _operating_point(args, model)
    model.build_jacobian(progress=_say)
    ss = model.linearize(args.t, x, outputs=args.output or [])
    print(f"{model.name}: linearised at t = {args.t:g} s ({len(ss.x_names)} states, {len(ss.u_names)} inputs, "
          f"{len(ss.y_names)} outputs), analytic Jacobian")
    print(f"  x = {', '.join(ss.x_names)}")
    print(f"  u = {', '.join(ss.u_names) or '(none)'}")
    if ss.y_names:
        print(f"  y = {', '.join(ss.y_names)}")
    ev = ss.eigenvalues()
    print("eigenvalues of A (1/s):")
    for v in ev[ev.imag >= 0]:
        if v.imag > 0:
            zeta = -v.real / abs(v)
            print(f"  {v.real: .6g} +/- {v.imag:.6g}i   f = {abs(v) / (2 * np.pi):.6g} Hz, damping ratio {zeta:.4g}")
        else:
            print(f"  {v.real: .6g}")
    if args.full or (not args.out and len(ss.x_names) <= 12):
        with np.printoptions(precision=6, linewidth=150, suppress=False):
            for name in ("A", "B", "C", "D"):
                m = getattr(ss, name)
                if m.size:
                    print(f"{name} =\n{m}")
    if args.out:
        ss.save(args.out)
        print(f"wrote {args.out}")
    return 0


def parse_values(text: str):
    """``a:b:n`` (n evenly spaced values from a to b) or ``v1,v2,...``."""
    import numpy as np

    try:
        if ":" in text:
            a, b, n = text.split(":")
            if int(n) < 1:
                raise ValueError
            return np.linspace(float(a), float(b), int(n))
        return np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise AppellError(f"--param: {text!r} is not a range start:stop:count or a list v1,v2,...") from None


def cmd_sweep(args) -> int:
    """One simulation per combination of the --param values (full factorial), into a Zarr store."""
    import numpy as np

    from .sweep import grid, sweep

    axes = {}
    for item in args.param or []:
        name, eq, values = item.partition("=")
        if not eq:
            raise AppellError(f"--param {item}: give NAME=start:stop:count or NAME=v1,v2,...")
        if name in axes:
            raise AppellError(f"--param {item}: {name} is given twice; give each parameter once, with all its "
                              "values (NAME=v1,v2,v3)")
        axes[name] = parse_values(values)
    if not axes:
        raise AppellError("give at least one --param NAME=start:stop:count (or NAME=v1,v2,...)")
    out = _output_file("--out", args.out, args.force, (".zarr",), "a sweep (a Zarr store)")
    spec = _spec(args)
    sim = spec.simulate
    t_end = args.t_end if args.t_end is not None else sim.t_end
    table = grid(axes)
    method = args.method or "dopri5"
    options = _run_options(args, sim, method)
    _, model = _load(args, spec)
    n = len(next(iter(table.values())))
    _say(f"sweeping {n} runs of {t_end:g} s with {method} ...")
    ds = sweep(model, table, (0.0, t_end), outputs=args.output, method=method, n_jobs=args.threads,
               samples=args.samples if args.samples is not None else sim.samples, out=str(out), progress=True,
               **options)
    status = ds["status"].values
    failed = int(np.sum(status != "ok"))
    print(f"{model.name}: {n} runs, {n - failed} ok, {failed} failed; wrote {out}")
    for name in ds.data_vars:
        if name in ("status", "message", "seconds", "nfev"):
            continue
        peak = np.abs(ds[name]).max(dim=[d for d in ds[name].dims if d != "run"]).values
        print(f"  {name:<20} peak |value| over the runs: min {np.nanmin(peak):.6g}  max {np.nanmax(peak):.6g}")
    for k in np.flatnonzero(status != "ok")[:5]:
        print(f"  run {k} failed: {str(ds['message'].values[k])[:200]}")
    return 0


def cmd_export(args) -> int:
    """The model and a program running the spec's motion as plain C (a library, main.c, Makefile, CMake)."""
    from .export import export_c
    from .fmu import export_fmu

    from .export import refuse_unexportable

    if not args.c and not args.fmu:
        raise AppellError("give --c DIR (C sources) and/or --fmu OUT.fmu (an FMI 2.0 FMU)")
    if args.c:
        _output_directory_unmade("--c", args.c, args.force)
    if args.fmu:
        _output_file("--fmu", args.fmu, args.force, (".fmu",), "an FMU")
    spec = _spec(args)
    for door in (["--c"] if args.c else []) + (["--fmu"] if args.fmu else []):
        refuse_unexportable(spec, f"export {door}")
    _, model = _load(args, spec)
    if args.c:
        from .export import program_name

        written = export_c(model, args.c, force=args.force, progress=_say)
        program = Path(args.c) / program_name(model)
        print(f"{model.name}: wrote {len(written)} files to {args.c}; build with `make -C {args.c}` (or cmake), "
              f"then run `{program}` (CSV of t and the state on stdout; `{program} rhs`: the rhs at the start)")
    if args.fmu:
        export_fmu(model, args.fmu, force=args.force, progress=_say)
        print(f"{model.name}: wrote {args.fmu} (FMI 2.0, model exchange and co-simulation)")
    return 0


def cmd_animate(args) -> int:
    """The arm over time (its beams deformed) as a GIF, MP4 or interactive HTML."""
    from .results import Result
    from .simulate import simulate

    out = _output_file("--out", args.out, args.force, (".gif", ".mp4", ".html"), "an animation")
    if args.csv and not Path(args.csv).is_file():
        raise AppellError(f"--csv {args.csv}: cannot be read (no such file); give a CSV that `appell simulate` "
                          "wrote")
    spec, model = _load(args)
    if args.csv:
        result = Result.from_csv(model, args.csv, what=f"--csv {args.csv}")
    else:
        sim = spec.simulate
        t_end = args.t_end if args.t_end is not None else sim.t_end
        _say(f"simulating {t_end:g} s with {sim.method} ...")
        result = simulate(model, (0.0, t_end), method=sim.method, rtol=sim.rtol, atol=sim.atol, dt=sim.dt,
                          samples=sim.samples, progress=_say)
    result.animate(out, exaggerate=args.exaggerate, frames=args.frames)
    print(f"{model.name}: wrote {out} ({min(args.frames, len(result.t))} frames)")
    return 0


def cmd_bench(args) -> int:
    root = Path.cwd()
    if not (root / "benchmarks" / "__main__.py").exists():
        raise AppellError("appell bench runs the benchmark suite of a source checkout; run it from the repository root")
    cmd = [sys.executable, "-m", "benchmarks", "--out", args.out] + (["--quick"] if args.quick else [])
    return subprocess.call(cmd, cwd=root)


def _checked(convert, test, expect: str):
    """An argparse type: ``convert`` the text, keep it if ``test`` holds, else refuse it (argparse then names
    the option and exits with status 2 before anything runs)."""
    import math

    def read(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expect}, got {text!r}") from None
        if isinstance(value, float) and not math.isfinite(value) or not test(value):
            raise argparse.ArgumentTypeError(f"expected {expect}, got {text!r}")
        return value

    return read


_positive_int = _checked(int, lambda v: v >= 1, "a whole number >= 1")
_positive = _checked(float, lambda v: v > 0, "a finite number > 0")
_finite = _checked(float, lambda v: True, "a finite number")
_samples = _checked(int, lambda v: v >= 2, "a whole number of samples >= 2 (the start and the end)")


def cmd_fit(args) -> int:
    """Identify runtime parameters from measured time series (appell.design.fit) and print them with
    their standard errors and confidence intervals."""
    import json

    from .design import fit

    if not args.param:
        raise AppellError("fit: name the parameters to identify with --param NAME[=start] (see model.param_names)")
    if not args.output:
        raise AppellError("fit: name the measured outputs with --output NAME (columns of the CSV)")
    start = {}
    for item in args.param:
        name, eq, value = item.partition("=")
        try:
            start[name.strip()] = float(value) if eq else None
        except ValueError:
            raise AppellError(f"--param {item}: the start after '=' must be a number") from None
    weights = None
    if args.weight:
        weights = {}
        for item in args.weight:
            name, _, value = item.partition("=")
            try:
                weights[name.strip()] = float(value)
            except ValueError:
                raise AppellError(f"--weight {item}: expected OUTPUT=WEIGHT (1 / noise sigma)") from None
    if args.out:
        _output_file("--out", args.out, args.force, (".json",), "a fit")
    _, model = _load(args)
    model.build_sensitivities([n for n in start if n in model.param_names], progress=_say)
    result = fit(model, args.data, start, outputs=args.output, weights=weights, x0_free=args.x0_free,
                 method=args.method or "dopri5", rtol=args.rtol or 1e-8, atol=args.atol or 1e-10,
                 progress=_say if args.verbose else None)
    print(result.summary())
    if args.out:
        Path(args.out).write_text(json.dumps({
            "names": result.names, "estimates": result.estimates, "stderr": result.stderr,
            "confidence": {k: list(v) for k, v in result.confidence.items()}, "level": result.level,
            "covariance": result.covariance.tolist(), "cost": result.cost, "sigma2": result.sigma2,
            "runs": result.runs, "seconds": result.seconds, "message": result.message}, indent=2))
        _say(f"wrote {args.out}")
    return 0 if result.success else 1


class _Parser(argparse.ArgumentParser):
    """argparse, its errors in appell's one line (``appell: error: argument --rtol: ...``, exit status 2)."""

    def error(self, message):
        self.exit(2, f"appell: error: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="appell", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    def with_spec(name, help_):
        p = sub.add_parser(name, help=help_)
        p.add_argument("spec", help="spec file (TOML), or a URDF (.urdf, read as appell.Spec.from_urdf)")
        p.add_argument("--formulation", default="gibbs-appell",
                       help="derivation: gibbs-appell (default), newton-euler, gibbs-appell-4x4, gibbs-appell-on "
                            "(O(N) forward dynamics) or auto (of gibbs-appell and gibbs-appell-on the one of fewer "
                            "rhs operations)")
        p.add_argument("--jobs", type=_positive_int, default=None,
                       help="compiler processes at once when the model is built (default: the cores available)")
        p.add_argument("--base", help="with a URDF: the link the chain starts on (default: the root)")
        p.add_argument("--tip", help="with a URDF: the last link of the chain (default: the end of the only chain)")
        p.add_argument("--overlay", help="with a URDF: a TOML file of [[link]] keys by link name (flexible beams, "
                                         "transmissions, profiles)")
        return p

    with_spec("build", "derive, emit and compile (cached)").set_defaults(fn=cmd_build)
    with_spec("info", "coordinates, parameters, op counts, cache path").set_defaults(fn=cmd_info)
    def run_options(p, method_help, samples_help):
        p.add_argument("--t-end", type=_positive, help="end time in s (default: the spec's [simulate] t_end)")
        p.add_argument("--method", help=method_help)
        p.add_argument("--rtol", type=_positive, help="relative tolerance of an adaptive method")
        p.add_argument("--atol", type=_positive, help="absolute tolerance of an adaptive method")
        p.add_argument("--dt", type=_positive, help="RK4 step in s")
        p.add_argument("--samples", type=_samples, help=samples_help)

    p = with_spec("simulate", "simulate and write CSV and a PNG of coordinates and tip paths")
    run_options(p, "rk4, dopri5, radau5 (in C) or a solve_ivp method (default: the spec's)", "output samples")
    p.add_argument("--out", default="out", help="output directory (default ./out)")
    p.add_argument("--force", action="store_true", help="overwrite results already in --out")
    p.set_defaults(fn=cmd_simulate)
    p = with_spec("modes", "natural frequencies and mode shapes linearised at the initial configuration")
    p.add_argument("--t", type=_finite, default=0.0, help="time (s) for prescribed coordinates (default 0)")
    p.add_argument("--set", action="append", metavar="COORD=VALUE", help="change a free coordinate first")
    p.add_argument("--count", type=_positive_int, default=12, help="modes to list (default 12)")
    p.set_defaults(fn=cmd_modes)
    p = with_spec("linearize", "state space A, B (and C, D for --output) at the initial state, analytic")
    p.add_argument("--t", type=_finite, default=0.0,
                   help="time (s) for prescribed coordinates and inputs (default 0)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="change a free coordinate or rate first")
    p.add_argument("--output", action="append", metavar="NAME",
                   help="an output: a state, a point (arm.tip, arm.tip.z) or a deflection (arm.tip_v)")
    p.add_argument("--out", help="write the matrices and names to a .npz or .json file")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.add_argument("--full", action="store_true", help="print the matrices even when they are large")
    p.set_defaults(fn=cmd_linearize)
    p = with_spec("sweep", "one simulation per combination of --param values, streamed to a Zarr store")
    p.add_argument("--param", action="append", metavar="NAME=A:B:N|NAME=V1,V2",
                   help="a parameter and its values: N values from A to B, or a list (full factorial)")
    p.add_argument("--output", action="append", metavar="NAME",
                   help="a state, prescribed coordinate, point or deflection (default: free coordinates, deflections)")
    run_options(p, "dopri5 (default), rk4, radau5 or a solve_ivp method", "output samples per run")
    p.add_argument("--threads", type=_positive_int, default=None,
                   help="runs at once, in threads (default: the cores available)")
    p.add_argument("--out", default="sweep.zarr", help="Zarr store (default ./sweep.zarr)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(fn=cmd_sweep)
    p = with_spec("fit", "identify runtime parameters from measured time series (least squares, sensitivities)")
    p.add_argument("data", help="CSV with a header: a time column 't' and one column per --output")
    p.add_argument("--param", action="append", metavar="NAME[=START]",
                   help="a runtime parameter to identify, started at START (default: the spec's value)")
    p.add_argument("--output", action="append", metavar="NAME",
                   help="a measured output: a state (arm.q), a point coordinate (arm.tip.z) or a deflection")
    p.add_argument("--weight", action="append", metavar="NAME=W",
                   help="the weight of an output's residuals, 1 / its noise sigma (default 1)")
    p.add_argument("--x0-free", action="store_true", help="fit the initial state too")
    p.add_argument("--method", help="dopri5 (default) or radau5")
    p.add_argument("--rtol", type=_positive, help="relative tolerance of the runs (default 1e-8)")
    p.add_argument("--atol", type=_positive, help="absolute tolerance of the runs (default 1e-10)")
    p.add_argument("--out", help="write the estimates, covariance and intervals to a .json file")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.add_argument("--verbose", action="store_true", help="print every run's parameters")
    p.set_defaults(fn=cmd_fit)
    p = with_spec("export", "the model as plain C (library, program, Makefile, CMake) or as an FMI 2.0 FMU")
    p.add_argument("--c", metavar="DIR", help="directory for the C library, main.c, Makefile and CMakeLists.txt")
    p.add_argument("--fmu", metavar="OUT.fmu", help="an FMI 2.0 FMU, model exchange and co-simulation")
    p.add_argument("--force", action="store_true", help="write into a non-empty DIR or over OUT.fmu")
    p.set_defaults(fn=cmd_export)
    p = with_spec("animate", "the arm over time, its beams deformed, as a GIF, MP4 or interactive HTML")
    p.add_argument("--out", required=True, help="arm.gif, arm.mp4 (needs ffmpeg) or arm.html (needs plotly)")
    p.add_argument("--csv", help="a result CSV written by `appell simulate` (default: simulate the spec)")
    p.add_argument("--t-end", type=_positive, help="end time in s when simulating (default: the spec's)")
    p.add_argument("--exaggerate", type=_finite, default=1.0, help="scale of the beams' deflections (default 1)")
    p.add_argument("--frames", type=_positive_int, default=100, help="frames (default 100)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(fn=cmd_animate)
    p = sub.add_parser("bench", help="run the benchmark suite (from a source checkout)")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--out", default="bench-out")
    p.set_defaults(fn=cmd_bench)
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    start = time.perf_counter()
    try:
        code = args.fn(args)
    except AppellError as exc:
        print(f"appell: error: {exc}", file=sys.stderr)
        if getattr(exc, "log", ""):
            print("(the full compiler log is in the exception's .log; see the build directory above)", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"appell: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2
    except FloatingPointError as exc:  # a run that cannot go on: the message says why
        print(f"appell: error: {exc}", file=sys.stderr)
        return 2
    _say(f"done in {time.perf_counter() - start:.1f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
