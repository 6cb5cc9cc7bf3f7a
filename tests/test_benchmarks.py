"""The benchmark suite runs end to end (``python -m benchmarks --quick``), so it cannot rot.

Runs in a subprocess from the repository root, as a developer would, and
checks the shape of ``results.json`` (rigid chains N = 1 and 2 by Gibbs–Appell,
N = 1 by the other formulations, PyDy N = 1, the flexible Euler–Bernoulli N = 1
chain, the RX-90, one Korayem variant), that the plots are written, that every
measured number is positive and that every timed path computes the same
dynamics as its reference. The performance targets are reported by the
benchmark, not asserted here. Needs a C compiler and Pinocchio: without them it
skips locally and fails in CI. PyDy is optional (the ``bench`` extra): without
it the PyDy rows say "not available".
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from appell.extensions import find_c_compiler

ROOT = Path(__file__).resolve().parents[1]
FORMULATIONS = ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")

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


def _ok(rows):
    return [r for r in rows if r["status"] == "ok"]


def test_quick_run_has_every_suite_and_the_plots(quick_run):
    out, results = quick_run
    assert results["meta"]["quick"] is True
    assert results["meta"]["suites"] == ["rigid", "pydy", "flexible", "rx90", "korayem"]
    for name in ("benchmark.md", "results.json", "ops_vs_N.png", "us_vs_N.png", "build_time.png"):
        path = out / name
        assert path.exists() and path.stat().st_size > 0, name
    assert (out / "ops_vs_N.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_formulation_has_a_rigid_row(quick_run):
    _, results = quick_run
    rows = results["rigid"]["rows"]
    assert sorted((r["formulation"], r["N"]) for r in rows) == sorted(
        [("gibbs-appell", 1), ("gibbs-appell", 2), ("newton-euler", 1), ("gibbs-appell-4x4", 1)])
    for r in rows:  # all three formulations ship with appell: each must build and run
        assert r["status"] == "ok", r


@pytest.mark.parametrize(
    "key",
    ["derive_s", "emit_s", "compile_s", "build_s", "rhs_us", "rhs_ext_us", "id_us", "id_ext_us", "aba_us", "rnea_us",
     "lambdify_rhs_us", "rhs_over_aba", "lambdify_over_rhs", "inverse_dynamics_ops_per_N"],
)
def test_every_measured_rigid_number_is_positive(quick_run, key):
    _, results = quick_run
    for row in results["rigid"]["rows"]:
        if row["formulation"] == "gibbs-appell":
            value = row[key]
            assert isinstance(value, (int, float)) and value > 0, f"N = {row['N']}: {key} = {value!r}"


def test_op_counts_are_reported_for_each_function(quick_run):
    _, results = quick_run
    for row in _ok(results["rigid"]["rows"]) + _ok(results["flexible"]["rows"]) + _ok(results["rx90"]["rows"]):
        for name in ("mass_matrix", "inverse_dynamics", "rhs"):
            ops = row["ops"][name]
            assert ops["total"] == ops["add"] + ops["mul"] + ops["div"] + ops["call"] > 0, (row["kind"], name, ops)


def test_timed_rigid_paths_compute_the_same_dynamics(quick_run):
    # a benchmark that times wrong code is worse than none
    _, results = quick_run
    for row in _ok(results["rigid"]["rows"]):
        if "rhs_us" in row:
            assert row["pinocchio_rel_error"] < 1e-10, row["N"]
            assert row["rnea_rel_error"] < 1e-10, row["N"]
    for row in results["rigid"]["rows"]:
        if "lambdify_rel_error" in row:
            assert row["lambdify_rel_error"] < 1e-10, row["N"]


def test_pydy_agrees_before_it_is_timed(quick_run):
    _, results = quick_run
    (row,) = results["pydy"]["rows"]
    if importlib.util.find_spec("pydy") is None:
        assert row["status"] == "not available"
        return
    assert row["status"] == "ok", row
    assert row["appell_rel_error"] < 1e-10
    assert row["pydy_rhs_us"] > 0 and row["rhs_us"] > 0 and row["compile_s"] > 0


def test_flexible_one_link_row(quick_run):
    _, results = quick_run
    (row,) = results["flexible"]["rows"]
    assert (row["model"], row["formulation"], row["theory"], row["N"], row["status"]) == (
        "chain", "gibbs-appell", "euler-bernoulli", 1, "ok")
    # one RP link with 2 modes per bending direction: q, eta, v1, v2, w1, w2
    assert row["nq"] == 6 and row["npr"] == 0
    for key in ("derive_s", "emit_s", "compile_s", "build_s", "rhs_us", "rhs_ext_us", "id_ext_us"):
        assert row[key] > 0, key
    # no reference tool exists for sliding flexible links; rhs, M and inverse dynamics must agree
    assert row["rhs_finite"]
    assert row["mass_matrix_asymmetry"] < 1e-12 and row["mass_matrix_min_eigenvalue"] > 0
    assert row["inverse_dynamics_rel_error"] < 1e-10


def test_rx90_is_counted_and_checked(quick_run):
    _, results = quick_run
    assert results["rx90"]["opensymoro"] == {"mul": 378, "add": 329}
    (row,) = results["rx90"]["rows"]
    assert row["status"] == "ok" and row["constant_offsets"] is True
    assert row["nq"] == 6
    # the counted function computes the RX-90's torques (Pinocchio rnea + rotor, friction, tip wrench)
    assert row["reference_rel_error"] < 1e-9
    ops = row["ops"]["inverse_dynamics"]
    assert row["mul_over_opensymoro"] == pytest.approx(ops["mul"] / 378)


def test_korayem_variant(quick_run):
    _, results = quick_run
    (row,) = results["korayem"]["rows"]
    if not (ROOT / "examples" / "korayem2017_compare.py").exists():
        assert row["status"] == "not available"
        return
    assert row["status"] == "ok", row
    assert (row["beam"], row["flexible_joints"]) == ("rigid", False)
    assert row["rhs_us"] > 0 and row["inverse_dynamics_rel_error"] < 1e-10


def test_markdown_has_the_tables_and_the_targets(quick_run):
    out, results = quick_run
    text = (out / "benchmark.md").read_text(encoding="utf-8")
    for heading in ("## Rigid", "## PyDy", "## Flexible", "## Stäubli RX-90", "## Korayem", "## Targets"):
        assert heading in text, heading
    assert "| formulation | N | derive s |" in text
    assert len([line for line in text.splitlines() if line.startswith(("| GA-3x3 | 1 |", "| GA-3x3 | 2 |"))]) == 2
    assert "| RP chain | GA-3x3 | 1 |" in text
    statuses = {t["status"] for t in results["targets"]}
    assert statuses <= {"met", "not met", "not evaluated"}
    # a quick run is not the full run: its 20-minute target is not judged
    (full,) = [t for t in results["targets"] if t["suite"] == "all"]
    assert full["status"] == "not evaluated"


def test_a_missing_formulation_is_a_row_not_a_crash(tmp_path):
    from benchmarks.jobs import run_job

    row = run_job({"kind": "rigid", "formulation": "no-such-formulation", "N": 1, "timing": [0.001, 1]},
                  str(tmp_path))
    assert row["status"] == "not available" and "no-such-formulation" in row["error"]


def test_plan_is_within_the_documented_sizes():
    from benchmarks.runner import PYDY_MAX_N, plan

    jobs = plan()
    rigid = {(j["formulation"], j["N"]) for j in jobs if j["kind"] == "rigid"}
    for f in FORMULATIONS:
        assert {n for g, n in rigid if g == f} >= set(range(1, 9)), f
    assert max(j["N"] for j in jobs if j["kind"] == "pydy") == PYDY_MAX_N
    assert {(j["formulation"], j["constant_offsets"]) for j in jobs if j["kind"] == "rx90"} == {
        (f, c) for f in FORMULATIONS for c in (True, False)}
    costs = [j["cost"] for j in jobs]
    assert costs == sorted(costs, reverse=True)
