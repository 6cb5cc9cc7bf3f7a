"""What a model's build costs, stage by stage, and what the levers of the emitter buy.

    python -m benchmarks.build_levers                      # the issue's cases, default emission
    python -m benchmarks.build_levers --cases flex4 --parts 0 1000 2000 4000 --jobs 1 2

For each case and setting it derives, emits and compiles into a fresh empty
cache (``derive_s``, ``emit_s``, ``compile_s``, their sum ``build_s``), reports
the peak resident memory of the compiler processes (``cc_peak_MB``, the
largest child's, from ``getrusage``) and of this process, the number of
translation units, and the median time of one call of the compiled ``rhs``
through the generic wrapper at a seeded random state (``rhs_us``). Peak memory is the largest
since the process started: run one case per process for per-case figures. ``--parts``
sets the operations of one part function
(:data:`appell.codegen.emit.PART_OPS`; 0 gives one function per output,
as before the cut), ``--jobs`` the parallel compile, ``--flags`` the compiler flags of the plain units
(:data:`appell.extensions.COMPILE_ARGS`). Cases: ``slide4`` (one
sliding RP link, Euler–Bernoulli, 4 modes per direction, flexible tail,
stiffening, both joint coordinates free), ``flexN`` (the flexible benchmark
chain), ``rigidN`` (the rigid revolute chain), ``krbM`` (the Kane-Ryan-Banerjee spin-up beam
with M modes per plane). Writes nothing; prints one
Markdown table.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
import timeit

import numpy as np


def sliding_link(modes: int = 4):
    """One sliding flexible link (the build-speed issue's case) as an :class:`appell.Spec`."""
    import appell

    return appell.Spec.from_dict({
        "name": f"slide{modes}",
        "gravity": [0.0, 0.0, -9.81],
        "link": [{
            "name": "boom", "joint": "RP",
            "offset": {"xyz": [0.0, 0.0, 0.5], "rpy": [0.0, 0.0, 0.0]},
            "revolute": {"mode": "free"}, "prismatic": {"mode": "free"},
            "length": 1.2, "front_length": 0.5, "beam": "euler-bernoulli", "modes": modes, "tail": "flexible",
            "rotary_inertia": True, "stiffening": True, "damping": {"kelvin_voigt": 1e-4, "air": 0.0},
            "material": {"density": 2700.0, "youngs_modulus": 7.0e10},
            "section": {"area": 2.0e-4, "Iy": 6.67e-10, "Iz": 1.67e-10},
            "payload": {"mass": 0.2, "inertia": [1e-5, 1e-5, 1e-5]},
        }],
    })


def case_spec(case: str):
    from .chains import flexible_chain, revolute_chain

    if case.startswith("slide"):
        return sliding_link(int(case[5:] or 4))
    if case.startswith("flex"):
        return flexible_chain(int(case[4:]))
    if case.startswith("rigid"):
        return revolute_chain(int(case[5:]))
    if case.startswith("krb"):
        from .first_result import krb_spec

        return krb_spec(int(case[3:] or 6))
    raise SystemExit(f"unknown case {case!r}: slideM, flexN, rigidN or krbM")


def measure(case: str, parts: int | None, jobs: int | None, flags: str | None = None) -> dict:
    from appell import extensions
    from appell.codegen import emit as emitter
    from appell.codegen.generate import derive
    from appell.extensions import compile_module, default_jobs
    from appell.models import Model, model_id, module_name

    from .chains import random_flexible_state

    spec = case_spec(case)
    name = module_name(spec)
    if flags is not None:
        extensions.COMPILE_ARGS[:] = flags.split()
    with tempfile.TemporaryDirectory(prefix="appell-levers-") as cache:
        os.environ["APPELL_CACHE"] = cache
        t0 = time.perf_counter()
        eom = derive(spec)
        eom.notes["model_id"] = model_id(spec)
        t1 = time.perf_counter()
        files, info = emitter.emit(eom, name, part_ops=parts)
        t2 = time.perf_counter()
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        compiled = compile_module(name, files, jobs=jobs)
        t3 = time.perf_counter()
        cc_peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        model = Model(compiled, spec)
        x = random_flexible_state(model.layout, np.random.default_rng(7))
        pr, p, u = model._pr_const, model._p, model._u0
        compiled.rhs(0.0, x, pr, p, u)
        reps = timeit.repeat(lambda: compiled.rhs(0.0, x, pr, p, u), number=2000, repeat=7)
    return {
        "case": case, "flags": " ".join(extensions.COMPILE_ARGS), "parts": emitter.PART_OPS if parts is None else parts, "jobs": jobs or default_jobs(),
        "units": info["units"], "derive_s": t1 - t0, "emit_s": t2 - t1, "compile_s": t3 - t2, "build_s": t3 - t0,
        "cc_peak_MB": max(cc_peak, before) / 1024, "self_peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rhs_us": statistics.median(reps) / 2000 * 1e6, "rhs_ops": sum(info["ops"]["rhs"].values()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=["rigid6", "rigid12", "flex4", "flex8", "slide4"])
    ap.add_argument("--parts", nargs="+", type=int, default=[None])
    ap.add_argument("--jobs", nargs="+", type=int, default=[None])
    ap.add_argument("--flags", nargs="+", default=[None],
                    help="compiler flags of the plain units instead of appell.extensions.COMPILE_ARGS, e.g. -O1")
    args = ap.parse_args(argv)
    cols = ["case", "flags", "parts", "jobs", "units", "derive_s", "emit_s", "compile_s", "build_s", "cc_peak_MB",
            "self_peak_MB", "rhs_us", "rhs_ops"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for case in args.cases:
        for parts in args.parts:
            for jobs in args.jobs:
                for flags in args.flags:
                    row = measure(case, parts, jobs, flags)
                    print("| " + " | ".join(f"{row[c]:.2f}" if isinstance(row[c], float) else str(row[c])
                                            for c in cols) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
