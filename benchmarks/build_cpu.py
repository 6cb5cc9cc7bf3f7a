"""CPU seconds of one cold build, per formulation: derive + emit in this process, compile in the compiler's children.

    PYTHONPATH=. python -m benchmarks.build_cpu rigid24 gibbs-appell
    PYTHONPATH=. python -m benchmarks.build_cpu flex8 gibbs-appell-on

Cases are those of :mod:`benchmarks.build_levers` (``rigidN``, ``flexN``, ``slideM``). The build goes
into an empty cache with one compile job, so the CPU time is the work of the build whatever else the
machine runs (wall clock on a shared machine is not); run each build in its own process, as the
README's O(N) build-time table was. Prints one line.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time


def measure(case: str, formulation: str) -> dict:
    from appell.extensions import compile_module
    from appell.models import generate_sources, module_name

    from .build_levers import case_spec

    os.environ["APPELL_CACHE"] = tempfile.mkdtemp(prefix="appell-build-cpu-")
    spec = case_spec(case)
    c0, w0 = time.process_time(), time.perf_counter()
    files, info = generate_sources(spec, formulation)
    c1 = time.process_time()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    compile_module(module_name(spec, formulation), files, jobs=1)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cc = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"case": case, "formulation": formulation, "derive_emit_cpu_s": c1 - c0, "compile_cpu_s": cc,
            "total_cpu_s": c1 - c0 + cc, "wall_s": time.perf_counter() - w0,
            "rhs_ops": sum(info["ops"]["rhs"].values())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("formulation", nargs="?", default="gibbs-appell")
    args = ap.parse_args(argv)
    r = measure(args.case, args.formulation)
    print(f"{r['case']} {r['formulation']}: derive+emit cpu {r['derive_emit_cpu_s']:.1f} s, compile cpu "
          f"{r['compile_cpu_s']:.1f} s, total cpu {r['total_cpu_s']:.1f} s (wall {r['wall_s']:.1f}); "
          f"rhs ops {r['rhs_ops']}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
