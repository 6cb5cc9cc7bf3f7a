"""``python -m benchmarks [--suite core|flexible|all] [--quick] [--sizes N ...] [--out DIR]``:
run, then write JSON and markdown.

Progress goes to stderr, one line per stage of every model (a full flexible run
compiles 13 models, the largest for minutes); the markdown table goes to stdout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .runner import flexible_plan, main_sizes, markdown, run, write


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", choices=("core", "flexible", "all"), default="all",
                        help="core: rigid revolute chains; flexible: flexible RP chains and Fig. 2; all (default): both")
    parser.add_argument("--quick", action="store_true",
                        help="core N = 1 and 2, flexible Euler-Bernoulli N = 1 only (no Fig. 2), few loops "
                        "(well under 90 s)")
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks"),
                        help="directory for results.json and benchmark.md (default: out/benchmarks)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N",
                        help="chain lengths to run instead of the default, in every suite that runs "
                        "(full: core 1 2 4 6 8 12, flexible 1 to 6 for both theories; Fig. 2 still runs)")
    args = parser.parse_args(argv)
    if args.sizes and any(n < 1 for n in args.sizes):
        parser.error("--sizes: every N must be at least 1")
    suites = ("core", "flexible") if args.suite == "all" else (args.suite,)
    cases, fig2 = flexible_plan(args.quick, args.sizes)
    results = run(main_sizes(args.quick, args.sizes), quick=args.quick, suites=suites, flexible_cases=cases, fig2=fig2)
    js, md = write(results, args.out)
    print(markdown(results))
    print(f"wrote {js} and {md} in {results['meta']['wall_seconds']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
