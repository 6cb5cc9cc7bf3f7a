"""The benchmark suite runs end to end (``python -m benchmarks --quick``), so it cannot rot.

Runs in a subprocess from the repository root, as a developer would, and
checks the shape of ``results.json`` (the core rows N = 1 and 2, the flexible
Euler–Bernoulli N = 1 row) and that every measured number is positive; the performance targets are reported by the benchmark, not
asserted here. Needs a C compiler and Pinocchio: without them it skips
locally and fails in CI.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from appell.extensions import find_c_compiler

ROOT = Path(__file__).resolve().parents[1]

_prog, _cc_path = find_c_compiler()
if not os.environ.get("CI"):
    if _cc_path is None:
        pytest.skip(f"no C compiler ({_prog!r} not on PATH)", allow_module_level=True)
    pytest.importorskip("pinocchio", reason="the benchmark compares against Pinocchio (pip install pin)")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    env = dict(os.environ, APPELL_CACHE=str(out / "cache"))
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--out", str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=600, check=False,
    )
    assert proc.returncode == 0, f"python -m benchmarks --quick failed:\n{proc.stdout}\n{proc.stderr}"
    return out, json.loads((out / "results.json").read_text(encoding="utf-8"))


def test_quick_run_writes_a_row_per_chain_length(quick_run):
    _, results = quick_run
    assert results["meta"]["quick"] is True
    assert [r["N"] for r in results["rows"]] == [1, 2]
    assert [r["nq"] for r in results["rows"]] == [1, 2]


@pytest.mark.parametrize(
    "key",
    ["derive_s", "emit_s", "compile_s", "build_s", "rhs_us", "rhs_ext_us", "aba_us", "lambdify_rhs_us",
     "rhs_over_aba", "lambdify_over_rhs", "inverse_dynamics_ops_per_N"],
)
def test_every_measured_number_is_positive(quick_run, key):
    _, results = quick_run
    for row in results["rows"]:
        value = row[key]
        assert isinstance(value, (int, float)) and value > 0, f"N = {row['N']}: {key} = {value!r}"


def test_op_counts_are_reported_for_each_function(quick_run):
    _, results = quick_run
    for row in results["rows"]:
        for name in ("mass_matrix", "forcing", "inverse_dynamics", "rhs"):
            ops = row["ops"][name]
            assert ops["total"] == ops["add"] + ops["mul"] + ops["div"] + ops["call"] > 0, (row["N"], name, ops)


def test_timed_paths_compute_the_same_dynamics(quick_run):
    # a benchmark that times wrong code is worse than none
    _, results = quick_run
    for row in results["rows"]:
        assert row["pinocchio_rel_error"] < 1e-10, row["N"]
        assert row["lambdify_rel_error"] < 1e-10, row["N"]


def test_markdown_has_the_table_and_the_targets(quick_run):
    out, results = quick_run
    text = (out / "benchmark.md").read_text(encoding="utf-8")
    assert "| N | nq |" in text and "## Targets" in text
    assert len([line for line in text.splitlines() if line.startswith(("| 1 |", "| 2 |"))]) == 2
    statuses = {t["status"] for t in results["targets"]}
    assert statuses <= {"met", "not met", "not evaluated"}


def test_quick_run_has_the_flexible_one_link_row(quick_run):
    _, results = quick_run
    assert results["meta"]["suites"] == ["core", "flexible"]
    rows = results["flexible"]["rows"]
    assert [(r["model"], r["theory"], r["N"]) for r in rows] == [("chain", "euler-bernoulli", 1)]
    # one RP link with 2 modes per bending direction: q, eta, v1, v2, w1, w2
    assert rows[0]["nq"] == 6 and rows[0]["npr"] == 0


@pytest.mark.parametrize("key", ["derive_s", "emit_s", "compile_s", "build_s", "rhs_us", "rhs_ext_us"])
def test_every_flexible_number_is_positive(quick_run, key):
    _, results = quick_run
    for row in results["flexible"]["rows"]:
        value = row[key]
        assert isinstance(value, (int, float)) and value > 0, f"{row['theory']} N = {row['N']}: {key} = {value!r}"


def test_flexible_op_counts_are_reported_for_each_function(quick_run):
    _, results = quick_run
    for row in results["flexible"]["rows"]:
        for name in ("mass_matrix", "forcing", "inverse_dynamics", "rhs"):
            ops = row["ops"][name]
            assert ops["total"] == ops["add"] + ops["mul"] + ops["div"] + ops["call"] > 0, (row["N"], name, ops)


def test_timed_flexible_code_is_consistent(quick_run):
    # no reference tool exists for sliding flexible links; rhs, M and inverse dynamics must agree
    _, results = quick_run
    for row in results["flexible"]["rows"]:
        assert row["rhs_finite"], row["N"]
        assert row["mass_matrix_asymmetry"] < 1e-12 and row["mass_matrix_min_eigenvalue"] > 0, row["N"]
        assert row["inverse_dynamics_rel_error"] < 1e-10, row["N"]


def test_flexible_targets_are_reported(quick_run):
    out, results = quick_run
    flexible = [t for t in results["targets"] if t["suite"] == "flexible"]
    assert len(flexible) == 2
    # the quick run has no 3-link chain, so the targets are there but not evaluated
    assert {t["status"] for t in flexible} == {"not evaluated"}
    text = (out / "benchmark.md").read_text(encoding="utf-8")
    assert "| model | theory | N | nq |" in text
    assert len([line for line in text.splitlines() if line.startswith("| RP chain | euler-bernoulli | 1 |")]) == 1
