"""The runner's jobs: one model built, checked and timed per job, in a worker process.

Every job returns one row (a plain dict) and never raises: a formulation whose
module cannot be imported gives ``status = "not available"``, any other
failure ``status = "error"`` with the message, so one broken model cannot
stop a run. Kinds (``job["kind"]``):

``rigid``
    the spatial revolute chain of N links (:func:`benchmarks.chains.revolute_chain`)
    by one formulation: build stages, op counts, ``model.rhs`` and
    ``model.inverse_dynamics`` (and their compiled functions called directly)
    interleaved with Pinocchio's ``aba`` and ``rnea`` on the same states;
    ``lambdify`` adds the sympy-lambdified rhs.
``pydy``
    the same chain derived by PyDy (:mod:`benchmarks.pydy_chain`, Kane, Cython
    rhs) and appell's Gibbs–Appell rhs built in the same process: both timed
    interleaved, and compared value for value first.
``flexible``
    a chain of N flexible RP links (Euler–Bernoulli or Timoshenko) or the Fig. 2
    model by one formulation; ``compile = False`` stops after derivation,
    emission and op counts (the big chains take minutes to compile).
``rx90``
    the Stäubli RX-90 (:mod:`benchmarks.rx90`), offsets runtime or constant:
    op counts of inverse dynamics, checked against Pinocchio plus the joint
    models, and timed.
``korayem``
    one variant of ``examples/korayem2017_two_link.toml`` (link model x joint
    flexibility, made by the example's own ``variant``): build, op counts, rhs.

Timing is :func:`benchmarks.runner.time_statements`-style (timeit, interleaved
repeats, best repeat), done in the job's process right after its build.
"""

from __future__ import annotations

import math
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from .bench_core import OP_KINDS, SEED, TimedBuild, total_ops
from .chains import (
    check_against_pinocchio,
    flexible_chain,
    pinocchio_model,
    random_state,
    revolute_chain,
    revolute_chain_dict,
    yuksel_fig2,
)

ROOT = Path(__file__).resolve().parents[1]
KORAYEM_SCRIPT = ROOT / "examples" / "korayem2017_compare.py"
KORAYEM_TOML = ROOT / "examples" / "korayem2017_two_link.toml"

#: the evaluation statements of each kind, timed bare with timeit
RIGID_STATEMENTS = {
    "rhs": "rhs(t, x)",
    "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)",
    "id": "idyn(t, q, qd, qdd)",
    "id_ext": "c_id(t, x, qdd, c_pr, p)",
    "aba": "aba(pm, data, q, qd, tau)",
    "rnea": "rnea(pm, data, q, qd, qdd)",
}
LAMBDIFY_STATEMENT = {"lambdify_rhs": "solve(M(q, pr, p), f(q, qd, pr, p, u))"}
PYDY_STATEMENTS = {"pydy_rhs": "prhs(x, t, pp)", "rhs": "rhs(t, x)", "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)"}
FLEX_STATEMENTS = {"rhs": "rhs(t, x)", "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)", "id_ext": "c_id(t, x, qdd, c_pr, p)"}
ID_STATEMENTS = {"id": "idyn(t, q, qd, qdd)", "id_ext": "c_id(t, x, qdd, c_pr, p)"}


def time_statements(namespace: dict, statements: dict, min_time: float, repeats: int) -> dict:
    """Per-call seconds of each statement: ``{name: {"best", "median", "loops"}}``.

    The loop count of each statement is raised until one repeat takes at least
    ``min_time``; then the repeats of all statements are interleaved, so a
    disturbance of the machine hits every column alike.
    """
    import timeit

    timers = {k: timeit.Timer(stmt, globals=namespace) for k, stmt in statements.items()}
    loops = {}
    for k, timer in timers.items():
        number = 1
        while True:
            elapsed = timer.timeit(number)
            if elapsed >= min_time:
                break
            number = max(2 * number, math.ceil(number * 1.2 * min_time / max(elapsed, 1e-9)))
        loops[k] = number
    runs = {k: [] for k in timers}
    for _ in range(repeats):
        for k, timer in timers.items():
            runs[k].append(timer.timeit(loops[k]) / loops[k])
    return {k: {"best": min(v), "median": float(np.median(v)), "loops": loops[k]} for k, v in runs.items()}


def _us(timing: dict) -> dict:
    return {f"{k}_us": v["best"] * 1e6 for k, v in timing.items()}


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _stages(built) -> dict:
    return {"nq": built.nq, "derive_s": built.derive_seconds, "emit_s": built.emit_seconds,
            "compile_s": built.compile_seconds, "build_s": built.build_seconds, "count_ops_s": built.count_seconds,
            "model_s": built.model_seconds, "c_bytes": built.c_bytes, "ops": built.ops}


# -- rigid chains ---------------------------------------------------------------------


def rigid(job, say) -> dict:
    import pinocchio as pin

    n, formulation = job["N"], job["formulation"]
    spec = revolute_chain(n)
    built = TimedBuild(spec, f"rigid-{formulation}-N{n}", say, formulation, compile=job.get("compile", True))
    row = _stages(built)
    row["inverse_dynamics_ops_per_N"] = row["ops"]["inverse_dynamics"]["total"] / n
    if built.model is None:
        return row
    model, module = built.model, built.module
    pm = pinocchio_model(spec)
    data = pm.createData()
    rng = np.random.default_rng([SEED, n, 1])
    q, qd = random_state(n, rng)
    qdd = rng.uniform(-1.0, 1.0, n)
    x = np.concatenate([q, qd])
    p = model.params(None)
    row["pinocchio_rel_error"] = check_against_pinocchio(model, pm, np.random.default_rng([SEED, n, 2]))
    crng = np.random.default_rng([SEED, n, 3])
    worst = 0.0
    for _ in range(3):
        cq, cqd = random_state(n, crng)
        cqdd = crng.uniform(-1.0, 1.0, n)
        worst = max(worst, _rel(model.inverse_dynamics(0.0, cq, cqd, cqdd), pin.rnea(pm, pin.Data(pm), cq, cqd, cqdd)))
    row["rnea_rel_error"] = worst
    ns = {"rhs": model.rhs, "c_rhs": module.rhs, "idyn": model.inverse_dynamics, "c_id": module.inverse_dynamics,
          "aba": pin.aba, "rnea": pin.rnea, "pm": pm, "data": data, "t": 0.0, "x": x, "q": q, "qd": qd, "qdd": qdd,
          "tau": np.zeros(n), "p": p, "c_pr": np.zeros(0), "c_u": np.zeros(n)}
    statements = dict(RIGID_STATEMENTS)
    if job.get("lambdify"):
        say("lambdify ...")
        start = time.perf_counter()
        lam = built.eom.lambdify()
        row["lambdify_setup_s"] = time.perf_counter() - start
        ns.update(M=lam["mass_matrix"], f=lam["forcing"], solve=np.linalg.solve, pr=[], u=np.zeros(n))
        qdd_lam = np.linalg.solve(ns["M"](q, [], p), ns["f"](q, qd, [], p, ns["u"]))
        row["lambdify_rel_error"] = _rel(qdd_lam, model.rhs(0.0, x)[n:])
        statements.update(LAMBDIFY_STATEMENT)
    del built
    say("timing ...")
    timing = time_statements(ns, statements, *job["timing"])
    row.update(_us(timing), timing=timing)
    row["rhs_over_aba"] = row["rhs_us"] / row["aba_us"]
    row["id_over_rnea"] = row["id_us"] / row["rnea_us"]
    if "lambdify_rhs_us" in row:
        row["lambdify_over_rhs"] = row["lambdify_rhs_us"] / row["rhs_us"]
    return row


# -- PyDy ----------------------------------------------------------------------------------


def pydy(job, say) -> dict:
    import appell
    from appell.extensions import compile_module  # noqa: F401  (compiles through appell.build)

    from .bench_core import fresh_cache
    from .pydy_chain import PydyChain

    n = job["N"]
    say("Kane's equations and PyDy's Cython rhs ...")
    from .bench_core import scratch_root

    pc = PydyChain(revolute_chain_dict(n), tmp_dir=str(scratch_root()))
    row = {"nq": n, "derive_s": pc.derive_seconds, "compile_s": pc.compile_seconds,
           "build_s": pc.derive_seconds + pc.compile_seconds, "ops": {"mass_matrix+forcing": pc.ops},
           "count_ops_s": pc.count_seconds}
    say(f"PyDy: derived in {pc.derive_seconds:.1f} s, generated and compiled in {pc.compile_seconds:.1f} s; "
        "appell's rhs of the same chain ...")
    # under its own name: the rigid job of the same chain may run later in this process, and must compile
    chain = revolute_chain_dict(n)
    chain["name"] = f"pydy_twin{n}"
    with fresh_cache(f"pydy-ga-N{n}"):
        model = appell.build(appell.Spec.from_dict(chain))
    rng = np.random.default_rng([SEED, n, 4])
    worst = 0.0
    for _ in range(3):
        q, qd = random_state(n, rng)
        xs = np.concatenate([q, qd])
        worst = max(worst, _rel(pc.rhs(xs, 0.0, pc.p), model.rhs(0.0, xs)))
    row["appell_rel_error"] = worst
    rng = np.random.default_rng([SEED, n, 1])
    q, qd = random_state(n, rng)
    x = np.concatenate([q, qd])
    ns = {"prhs": pc.rhs, "pp": pc.p, "rhs": model.rhs, "c_rhs": model._c.rhs, "t": 0.0, "x": x,
          "c_pr": np.zeros(0), "p": model.params(None), "c_u": np.zeros(n)}
    say("timing ...")
    timing = time_statements(ns, PYDY_STATEMENTS, *job["timing"])
    row.update(_us(timing), timing=timing)
    row["pydy_over_rhs"] = row["pydy_rhs_us"] / row["rhs_us"]
    return row


# -- flexible chains and Fig. 2 --------------------------------------------------------------------


def flexible(job, say) -> dict:
    from .bench_flexible import FIG2_TIME, FlexibleFixture
    from .chains import THEORIES

    formulation, theory, n = job["formulation"], job["theory"], job.get("N")
    if job["model"] == "chain":
        spec, t = flexible_chain(n, theory), 0.0
        rng = np.random.default_rng([SEED, n, list(THEORIES).index(theory), 1])
        tag = f"flex-{THEORIES[theory]}-{formulation}-N{n}"
    else:
        spec, t, rng, tag = yuksel_fig2(), FIG2_TIME, np.random.default_rng([SEED, 2, 1]), f"fig2-{formulation}"
    if not job.get("compile", True):
        built = TimedBuild(spec, tag, say, formulation, compile=False, parts=("mass_matrix",))
        return _stages(built)
    fx = FlexibleFixture(spec, tag, t, rng, say, formulation, parts=("mass_matrix",))
    row = {"nq": fx.nq, "npr": len(fx.model.prescribed_names), "derive_s": fx.derive_seconds,
           "emit_s": fx.emit_seconds, "compile_s": fx.compile_seconds, "build_s": fx.build_seconds,
           "count_ops_s": fx.count_seconds, "model_s": fx.model_seconds, "c_bytes": fx.c_bytes, "ops": fx.ops,
           "t": fx.t, **fx.checks}
    nq = fx.nq
    qdd = np.asarray(fx.module.rhs(fx.t, fx.x, fx.c_pr, fx.p, fx.c_u))[nq:]
    ns = {**fx.namespace(), "c_id": fx.module.inverse_dynamics, "qdd": qdd}
    say("timing ...")
    timing = time_statements(ns, FLEX_STATEMENTS, *job["timing"])
    row.update(_us(timing), timing=timing)
    return row


# -- RX-90 ------------------------------------------------------------------------------------------


def rx90(job, say) -> dict:
    from . import rx90 as r

    formulation, constant = job["formulation"], job["constant_offsets"]
    spec = r.rx90(constant)
    built = TimedBuild(spec, f"rx90-{formulation}-{'c' if constant else 'p'}", say, formulation,
                       parts=("mass_matrix",))
    row = _stages(built)
    model, module = built.model, built.module
    del built
    rng = np.random.default_rng([SEED, 90, 1])
    worst = 0.0
    for _ in range(3):
        q, qd, qdd = (rng.uniform(-2.0, 2.0, 6) for _ in range(3))
        worst = max(worst, _rel(model.inverse_dynamics(0.0, q, qd, qdd), r.reference_inverse_dynamics(spec, q, qd, qdd)))
    row["reference_rel_error"] = worst
    q, qd, qdd = (rng.uniform(-2.0, 2.0, 6) for _ in range(3))
    x = np.concatenate([q, qd])
    ns = {"idyn": model.inverse_dynamics, "c_id": module.inverse_dynamics, "t": 0.0, "q": q, "qd": qd, "qdd": qdd,
          "x": x, "c_pr": np.zeros(0), "p": model.params(None)}
    say("timing ...")
    timing = time_statements(ns, ID_STATEMENTS, *job["timing"])
    row.update(_us(timing), timing=timing)
    ops = row["ops"]["inverse_dynamics"]
    row["mul_over_opensymoro"] = ops["mul"] / r.OPENSYMORO_OPS["mul"]
    row["add_over_opensymoro"] = ops["add"] / r.OPENSYMORO_OPS["add"]
    row["mul_add_over_opensymoro"] = (ops["mul"] + ops["add"]) / sum(r.OPENSYMORO_OPS.values())
    return row


# -- Korayem & Dehkordi (2017) two-link variants ------------------------------------------------------


def korayem_variant_maker():
    """``(variant, base, beams)`` from ``examples/korayem2017_compare.py`` and its TOML, or None if absent."""
    if not (KORAYEM_SCRIPT.exists() and KORAYEM_TOML.exists()):
        return None
    import importlib.util

    import tomllib

    spec = importlib.util.spec_from_file_location("korayem2017_compare", KORAYEM_SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    base = tomllib.loads(KORAYEM_TOML.read_text(encoding="utf-8"))
    return mod.variant, base, tuple(getattr(mod, "BEAMS", ("rigid", "euler-bernoulli", "timoshenko")))


def korayem(job, say) -> dict:
    from .bench_flexible import FlexibleFixture

    made = korayem_variant_maker()
    if made is None:
        return {"status": "not available", "error": f"{KORAYEM_SCRIPT.relative_to(ROOT)} or its TOML is missing"}
    variant, base, _ = made
    spec = variant(base, job["beam"], job["flexible_joints"])
    fx = FlexibleFixture(spec, f"korayem-{job['beam']}-{int(job['flexible_joints'])}", 0.0,
                         np.random.default_rng([SEED, 2017, 1]), say, job["formulation"], parts=("mass_matrix",))
    row = {"nq": fx.nq, "derive_s": fx.derive_seconds, "emit_s": fx.emit_seconds, "compile_s": fx.compile_seconds,
           "build_s": fx.build_seconds, "count_ops_s": fx.count_seconds, "model_s": fx.model_seconds,
           "c_bytes": fx.c_bytes, "ops": fx.ops, "q_names": fx.model.q_names, **fx.checks}
    say("timing ...")
    # model.rhs evaluates the spec's inputs and prescribed motions (through the C drive); rhs_ext is the bare C
    timing = time_statements(fx.namespace(), {"rhs": "rhs(t, x)", "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)"},
                             *job["timing"])
    row.update(_us(timing), timing=timing)
    return row


KINDS = {"rigid": rigid, "pydy": pydy, "flexible": flexible, "rx90": rx90, "korayem": korayem}


def label(job) -> str:
    k = job["kind"]
    f = {"gibbs-appell": "GA", "newton-euler": "NE", "gibbs-appell-4x4": "GA4"}.get(job.get("formulation"), "")
    if k == "rigid":
        return f"rigid {f} N={job['N']}{'' if job.get('compile', True) else ' (ops only)'}"
    if k == "pydy":
        return f"pydy N={job['N']}"
    if k == "flexible":
        what = f"{job['theory']} N={job['N']}" if job["model"] == "chain" else "Fig. 2"
        return f"flexible {f} {what}{'' if job.get('compile', True) else ' (ops only)'}"
    if k == "rx90":
        return f"RX-90 {f} {'constant' if job['constant_offsets'] else 'runtime'} offsets"
    return f"korayem {job['beam']} {'flexible' if job['flexible_joints'] else 'rigid'} joints"


def _not_available(exc: BaseException) -> bool:
    """A formulation's module that is missing or cannot be imported."""
    from appell.errors import AppellError

    if isinstance(exc, ImportError):
        return True
    return isinstance(exc, AppellError) and "is not available" in str(exc)


def run_job(job: dict, scratch: str) -> dict:
    """Run one job (in a worker process) and return its row; never raises."""
    from . import bench_core

    bench_core._scratch_root = Path(scratch)
    name = label(job)
    started = time.perf_counter()

    def say(msg):
        print(f"[benchmarks] {name} [{time.perf_counter() - started:.0f} s]: {msg}", file=sys.stderr, flush=True)

    keys = {k: v for k, v in job.items() if k not in ("timing", "cost")}
    try:
        row = KINDS[job["kind"]](job, say)
        row.setdefault("status", "ok")
    except Exception as exc:  # noqa: BLE001 - every failure becomes a row
        status = "not available" if _not_available(exc) else "error"
        row = {"status": status, "error": f"{type(exc).__name__}: {exc}"}
        say(f"{status}: {row['error']}")
        if status == "error":
            traceback.print_exc(file=sys.stderr)
    row = {**keys, **row, "job_seconds": time.perf_counter() - started, "worker_pid": os.getpid()}
    say(f"done ({row['status']})")
    bench_core.cleanup_fixtures()
    return row


__all__ = ["KINDS", "OP_KINDS", "label", "run_job", "time_statements", "total_ops"]
