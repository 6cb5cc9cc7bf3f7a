"""The command line on the shipped examples, and its errors for bad specs."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "appell.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd)


def test_simulate_writes_csv_and_png(tmp_path):
    out = tmp_path / "out"
    r = run("simulate", ROOT / "examples" / "cylindrical_arm.toml", "--out", out)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "cylindrical_arm.csv").open()))
    assert len(rows) == 301
    # prescribed cycloidal motions end where the spec says
    assert float(rows[-1]["column.eta"]) == pytest.approx(0.5)
    assert float(rows[-1]["arm.q"]) == pytest.approx(np.pi)
    # at rest at t = 0 the column carries the weight of the beam and the payload
    mass = 2700.0 * 7.5e-4 * 1.4 + 0.15
    assert float(rows[0]["column.eta.effort"]) == pytest.approx(mass * 9.81, rel=1e-12)
    png = (out / "cylindrical_arm.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_info_lists_coordinates_parameters_and_op_counts():
    r = run("info", ROOT / "examples" / "two_link_rp.toml")
    assert r.returncode == 0, r.stderr
    assert "shoulder.q, arm.q" in r.stdout
    assert "arm.eta" in r.stdout
    assert "inverse_dynamics" in r.stdout and "arm.payload_mass" in r.stdout


def test_bad_spec_gives_one_clear_error_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\n[[link]]\nname = "a"\njoint = "RX"\nbody = { mass = -1.0 }\nfront_lenght = 0.3\n'
    )
    r = run("simulate", bad, "--out", tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    for fragment in ("bad.toml", "link[0].joint", "link[0].body.mass", "link[0].front_lenght", "fix:"):
        assert fragment in r.stderr


def test_missing_spec_file_is_a_clear_error(tmp_path):
    r = run("build", tmp_path / "nope.toml")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "nope.toml" in r.stderr


def test_modes_lists_the_linearised_frequencies_of_the_flexible_example():
    import appell

    spec_path = ROOT / "examples" / "yuksel1997_fig2.toml"
    r = run("modes", spec_path, "--count", "4")
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 4
    model = appell.build(appell.Spec.from_toml(spec_path))
    expected = model.modes(0.0, model.x0).frequency[:4]
    assert [float(row[1]) for row in rows] == pytest.approx(expected, rel=1e-5)
    assert expected[0] > 0.0


def test_out_is_checked_before_the_run_and_results_are_not_overwritten(tmp_path):
    spec = ROOT / "examples" / "cylindrical_arm.toml"
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    r = run("simulate", spec, "--out", a_file, "--t-end", "0.1")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "is a file, not a directory" in r.stderr
    assert "simulating" not in r.stderr  # refused before the run
    out = tmp_path / "out"
    assert run("simulate", spec, "--out", out, "--t-end", "0.1").returncode == 0
    first = (out / "cylindrical_arm.csv").read_bytes()
    r = run("simulate", spec, "--out", out, "--t-end", "0.2")
    assert r.returncode == 2 and "exist already" in r.stderr and "--force" in r.stderr
    assert (out / "cylindrical_arm.csv").read_bytes() == first  # nothing lost
    r = run("simulate", spec, "--out", out, "--t-end", "0.2", "--force")
    assert r.returncode == 0 and (out / "cylindrical_arm.csv").read_bytes() != first


def test_bad_run_arguments_are_one_line_errors(tmp_path):
    spec = ROOT / "examples" / "cylindrical_arm.toml"
    for args, fragment in ((("--t-end", "inf"), "t_span"), (("--method", "rk4", "--dt", "-0.01"), "dt"),
                           (("--samples", "1"), "samples"), (("--jobs", "0"), "at least 1 job")):
        r = run("simulate", spec, "--out", tmp_path / "o", *args)
        assert r.returncode == 2 and "Traceback" not in r.stderr and fragment in r.stderr, (args, r.stderr)


def test_linearize_prints_the_eigenvalues_and_writes_the_state_space(tmp_path):
    spec = ROOT / "examples" / "rotating_extending_link.toml"
    out = tmp_path / "ss.npz"
    r = run("linearize", spec, "--output", "boom.tip_v", "--set", "boom.q_dot=0.5", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "analytic Jacobian" in r.stdout and "eigenvalues of A" in r.stdout and "Hz" in r.stdout
    data = np.load(out)
    assert data["A"].shape == (10, 10) and data["C"].shape == (1, 10) and list(data["y_names"]) == ["boom.tip_v"]
    assert data["x"][list(data["x_names"]).index("boom.q_dot")] == 0.5
    again = run("linearize", spec, "--out", out)  # not overwritten without --force
    assert again.returncode == 2 and "--force" in again.stderr
    for args, words in ((("--set", "boom.q=abc"), "not a number"), (("--set", "nothing=1"), "not a free coordinate"),
                        (("--output", "boom.nothing"), "is not a state, point or deflection"),
                        (("--out", tmp_path / "ss.txt"), ".npz or a .json")):
        bad = run("linearize", spec, *args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr, bad.stderr


def test_sweep_writes_a_zarr_store_of_the_full_factorial(tmp_path):
    pytest.importorskip("zarr")
    import xarray as xr

    out = tmp_path / "s.zarr"
    r = run("sweep", ROOT / "examples" / "two_link_rp.toml", "--param", "arm.payload_mass=0.1:0.3:3",
            "--param", "arm.mass=1.0,2.0", "--t-end", "0.1", "--samples", "11", "--output", "arm.q", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "6 runs, 6 ok, 0 failed" in r.stdout
    ds = xr.open_zarr(out)
    assert ds.sizes["run"] == 6 and ds.sizes["time"] == 11
    np.testing.assert_allclose(ds["arm.payload_mass"].values, [0.1, 0.1, 0.2, 0.2, 0.3, 0.3])
    for args, words in ((("--param", "arm.mass=1:2"), "start:stop:count"), (("--param", "arm.mass"), "NAME="),
                        (("--param", "arm.nope=1,2"), "unknown parameter"), ((), "--param"),
                        (("--param", "arm.mass=1,2", "--out", tmp_path / "x.nc"), ".zarr"),
                        (("--param", "arm.mass=1,2", "--out", out), "--force")):
        bad = run("sweep", ROOT / "examples" / "two_link_rp.toml", *args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr, bad.stderr


def test_export_writes_a_c_library_that_make_builds(tmp_path):
    out = tmp_path / "c"
    r = run("export", ROOT / "examples" / "two_link_rp.toml", "--c", out)
    assert r.returncode == 0, r.stderr
    assert (out / "Makefile").exists() and (out / "main.c").exists()
    again = run("export", ROOT / "examples" / "two_link_rp.toml", "--c", out)
    assert again.returncode == 2 and "--force" in again.stderr and "Traceback" not in again.stderr
    missing = run("export", ROOT / "examples" / "two_link_rp.toml")
    assert missing.returncode == 2 and "--c DIR" in missing.stderr and "--fmu" in missing.stderr


def test_animate_writes_a_gif_from_a_simulation_or_a_result_csv(tmp_path):
    spec = ROOT / "examples" / "two_link_rp.toml"
    r = run("animate", spec, "--out", tmp_path / "a.gif", "--t-end", "0.2", "--frames", "5")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "a.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    sim = run("simulate", spec, "--t-end", "0.2", "--out", tmp_path / "out")
    assert sim.returncode == 0, sim.stderr
    r = run("animate", spec, "--csv", tmp_path / "out" / "two_link_rp.csv", "--out", tmp_path / "b.gif",
            "--frames", "4")
    assert r.returncode == 0 and "4 frames" in r.stdout, r.stderr
    for args, words in ((("--out", tmp_path / "a.gif"), "--force"), (("--out", tmp_path / "a.png"), ".gif, .mp4"),
                        (("--out", tmp_path / "c.gif", "--csv", tmp_path / "none.csv"), "cannot be read")):
        bad = run("animate", spec, *args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
