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

``python -m benchmarks.first_result [--cold] [--python A B]`` (:mod:`benchmarks.first_result`) times
what a user waits for, in fresh processes: ``import appell``, opening a built model, its default
run, and (``--cold``) the build into an empty cache, for every example, the KRB spin-up with 6
modes and the flexible chain N = 8, installs side by side.
"""
