"""``python -m benchmarks [--quick] [--out DIR] [--sizes N ...]``: run, then write JSON and markdown."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .runner import main_sizes, markdown, run, write


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="N = 1 and 2 only, few loops (well under a minute)")
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks"),
                        help="directory for results.json and benchmark.md (default: out/benchmarks)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N", help="chain lengths to run instead of the default")
    args = parser.parse_args(argv)
    if args.sizes and any(n < 1 for n in args.sizes):
        parser.error("--sizes: every N must be at least 1")
    results = run(main_sizes(args.quick, args.sizes), quick=args.quick)
    js, md = write(results, args.out)
    print(markdown(results))
    print(f"wrote {js} and {md} in {results['meta']['wall_seconds']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
