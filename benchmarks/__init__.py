"""Benchmarks of appell: formulations side by side, against Pinocchio, PyDy and OpenSYMORO.

Run everything from the repository root and write ``results.json``,
``benchmark.md`` and the plots ``ops_vs_N.png``, ``us_vs_N.png`` and
``build_time.png``::

    python -m benchmarks [--quick] [--suite rigid pydy flexible rx90 korayem] [--formulation ...]
                         [--sizes N ...] [--jobs 2] --out DIR

Suites (see :mod:`benchmarks.runner`): ``rigid``, spatial revolute chains
N = 1 to 8 by every formulation against Pinocchio's ``aba`` and ``rnea``;
``pydy``, PyDy's Kane derivation and Cython rhs of the same chains;
``flexible``, chains of Euler–Bernoulli RP links and the Fig. 2 model;
``rx90``, the Stäubli RX-90's inverse dynamics against OpenSYMORO's op count;
``korayem``, the variants of the two-link example of issue 4. Each model is
one job (:mod:`benchmarks.jobs`), run two at a time. ``--quick`` (tiny sizes,
few loops, under a minute) is what the test suite runs so the benchmark cannot
rot. The asv-style classes of :mod:`benchmarks.bench_core` and
:mod:`benchmarks.bench_flexible` time the Gibbs–Appell models for asv.
"""
