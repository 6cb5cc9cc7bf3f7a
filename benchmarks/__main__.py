"""``python -m benchmarks [--quick] [--suite S ...] [--formulation F ...] [--sizes N ...] [--jobs K] --out DIR``:
run, then write results.json, benchmark.md and PNG plots.

Progress goes to stderr, one line per stage of every job; the markdown goes to stdout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .runner import FORMULATIONS, SUITES, markdown, run, write

ALIASES = {"core": "rigid", "all": None}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", nargs="+", default=["all"], choices=SUITES + tuple(ALIASES),
                        help="rigid (alias core): revolute chains vs Pinocchio; pydy: PyDy's Kane rhs; flexible: "
                        "Euler-Bernoulli RP chains and Fig. 2; rx90: Staubli RX-90 vs OpenSYMORO; korayem: the "
                        "two-link variants of issue 4; all (default)")
    parser.add_argument("--quick", action="store_true",
                        help="tiny sizes (rigid N = 1, 2 for GA and 1 for the others, PyDy N = 1, flexible N = 1, "
                        "RX-90 GA, one Korayem variant), few loops: what the test suite runs (under a minute)")
    parser.add_argument("--formulation", nargs="+", choices=FORMULATIONS, default=list(FORMULATIONS),
                        help="formulations to run (default: all; a missing one gives 'not available' rows)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N",
                        help="chain lengths instead of each suite's own (flexible ones are then compiled only at "
                        "the sizes they would be compiled at anyway)")
    parser.add_argument("--jobs", type=int, default=2, metavar="K",
                        help="worker processes (default 2, the cores of the project's machine; 1: in this process)")
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks"),
                        help="directory for results.json, benchmark.md and the plots (default: out/benchmarks)")
    args = parser.parse_args(argv)
    if args.sizes and any(n < 1 for n in args.sizes):
        parser.error("--sizes: every N must be at least 1")
    suites = set()
    for s in args.suite:
        suites |= set(SUITES) if s == "all" else {ALIASES.get(s, s)}
    results = run(tuple(suites), quick=args.quick, formulations=args.formulation, sizes=args.sizes,
                  workers=max(1, args.jobs))
    paths = write(results, args.out)
    print(markdown(results))
    print(f"wrote {', '.join(str(p) for p in paths.values())} in {results['meta']['wall_seconds']:.0f} s",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
