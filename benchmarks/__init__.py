"""Benchmarks of appell, as code (asv-style classes; see ``bench_core`` and ``bench_flexible``).

Run everything from the repository root and write ``results.json`` and
``benchmark.md``::

    python -m benchmarks [--suite core|flexible|all] [--quick] [--sizes N ...] [--out DIR]

Suites: ``core``, rigid spatial revolute chains (N = 1, 2, 4, 6, 8, 12)
against Pinocchio and sympy lambdify; ``flexible``, spatial chains of flexible
RP links (Euler–Bernoulli and Timoshenko, N = 1 to 6) and the Fig. 2 model of
the examples. ``--quick`` (core N = 1 and 2, flexible Euler–Bernoulli N = 1,
few loops) is what the test suite runs so the benchmark cannot rot.
"""
