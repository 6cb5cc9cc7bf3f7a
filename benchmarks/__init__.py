"""Benchmarks of appell, as code (asv-style classes; see ``bench_core``).

Run everything from the repository root and write ``results.json`` and
``benchmark.md``::

    python -m benchmarks [--quick] [--out DIR]

``--quick`` (N = 1 and 2, few loops) is what the test suite runs so the
benchmark cannot rot; the full run covers N = 1, 2, 4, 6, 8, 12.
"""
