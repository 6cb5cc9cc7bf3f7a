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
    for args, fragment in ((("--t-end", "inf"), "--t-end"), (("--method", "rk4", "--dt", "-0.01"), "--dt"),
                           (("--samples", "1"), "--samples"), (("--jobs", "0"), "--jobs")):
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
                        (("--out", tmp_path / "ss.txt"), ".npz or .json")):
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
    for args, words in ((("--out", tmp_path / "a.gif"), "--force"), (("--out", tmp_path / "a.png"), ".gif or .mp4"),
                        (("--out", tmp_path / "c.gif", "--csv", tmp_path / "none.csv"), "cannot be read")):
        bad = run("animate", spec, *args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr, bad.stderr


@pytest.mark.parametrize("command, args, option", [
    ("simulate", ("--samples", "0"), "--samples"), ("simulate", ("--method", "rk4", "--dt", "0"), "--dt"),
    ("simulate", ("--rtol", "0"), "--rtol"), ("simulate", ("--atol", "-1e-9"), "--atol"),
    ("simulate", ("--t-end", "0"), "--t-end"), ("simulate", ("--rtol", "nan"), "--rtol"),
    ("modes", ("--count", "-2"), "--count"), ("modes", ("--count", "0"), "--count"),
    ("linearize", ("--t", "nan"), "--t"), ("animate", ("--frames", "0"), "--frames"),
    ("animate", ("--frames", "-3"), "--frames"), ("animate", ("--exaggerate", "inf"), "--frames|--exaggerate"),
    ("sweep", ("--param", "arm.mass=1,2", "--samples", "0"), "--samples"),
    ("sweep", ("--param", "arm.mass=1,2", "--threads", "0"), "--threads"),
])
def test_a_value_that_cannot_be_used_is_refused_with_its_option_before_any_work(tmp_path, command, args, option):
    """Zero, negative and nan values were replaced by the spec's defaults (``args.x or spec``) or failed late."""
    out = {"animate": ("--out", tmp_path / "a.gif"), "sweep": ("--out", tmp_path / "s.zarr")}.get(command, ())
    r = run(command, ROOT / "examples" / "two_link_rp.toml", *out, *args)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    import re

    assert re.search(f"argument ({option})", r.stderr), r.stderr
    assert "deriving" not in r.stderr and "simulating" not in r.stderr


def test_options_the_method_does_not_use_are_refused_and_valid_ones_are_used(tmp_path):
    spec = ROOT / "examples" / "two_link_rp.toml"
    r = run("simulate", spec, "--out", tmp_path / "a", "--dt", "0.01")
    assert r.returncode == 2 and "--dt: " in r.stderr and "chooses its own steps" in r.stderr, r.stderr
    r = run("simulate", spec, "--out", tmp_path / "a", "--method", "rk4", "--rtol", "1e-6")
    assert r.returncode == 2 and "--rtol: rk4 takes a fixed step" in r.stderr, r.stderr
    r = run("simulate", spec, "--out", tmp_path / "b", "--method", "rk4", "--dt", "0.05", "--t-end", "0.2",
            "--samples", "3")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "b" / "two_link_rp.csv").open()))
    assert [float(row["t"]) for row in rows] == [0.0, 0.1, 0.2]  # the samples given, not the spec's 501


def test_output_paths_are_checked_before_any_derivation(tmp_path):
    spec = ROOT / "examples" / "two_link_rp.toml"
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    for args, words in ((("--c", a_file), "--c " + str(a_file) + ": is a file, not a directory"),
                        (("--fmu", tmp_path / "nowhere" / "x.fmu"), "does not exist; create it"),
                        (("--fmu", a_file / "x.fmu"), "is a file, not a directory"),
                        (("--c", a_file / "sub"), "is a file, not a directory")):
        r = run("export", spec, *args)
        assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert "no such file; fix: give the path of a spec file" not in r.stderr
        assert "deriving" not in r.stderr and "[appell] " not in r.stderr.replace("[appell] done", ""), r.stderr
    for command, args in (("animate", ("--out", tmp_path / "nowhere" / "a.gif")),
                          ("linearize", ("--out", tmp_path / "nowhere" / "ss.npz")),
                          ("sweep", ("--param", "arm.mass=1,2", "--out", tmp_path / "nowhere" / "s.zarr"))):
        r = run(command, spec, *args)
        assert r.returncode == 2 and "does not exist; create it" in r.stderr, r.stderr
    r = run("build", tmp_path / "nope.toml")
    assert r.returncode == 2 and "nope.toml: no such file; fix: give the path of a spec file" in r.stderr


def test_export_refuses_a_computed_torque_spec_naming_the_door_it_came_through(tmp_path):
    text = (ROOT / "examples" / "two_link_rp.toml").read_text()
    spec = tmp_path / "ct.toml"
    spec.write_text(text + '\n[[controller]]\ncoordinate = "shoulder.q"\nlaw = "computed-torque"\nreference = 0.5'
                           '\nkp = 100.0\nkd = 20.0\n')
    for door in ("--c", "--fmu"):
        target = tmp_path / ("c" if door == "--c" else "x.fmu")
        r = run("export", spec, door, target)
        assert r.returncode == 2 and f"export {door}: computed-torque" in r.stderr, r.stderr
        assert "deriving" not in r.stderr


def test_a_urdf_is_a_spec_on_the_command_line(tmp_path):
    urdf = ROOT / "tests" / "urdf" / "tilted_mount.urdf"
    r = run("info", urdf, "--base", "mount", "--tip", "lower")
    assert r.returncode == 0, r.stderr
    assert "upper.q, lower.q" in r.stdout and "ram" not in r.stdout.split("free")[1].split("\n")[0]
    bad = run("info", ROOT / "examples" / "two_link_rp.toml", "--base", "x")
    assert bad.returncode == 2 and "--base: only for a URDF" in bad.stderr
    misnamed = tmp_path / "robot.toml"
    misnamed.write_text(urdf.read_text())
    bad = run("build", misnamed)
    assert bad.returncode == 2 and "name it .urdf" in bad.stderr and "Spec.from_urdf" in bad.stderr, bad.stderr


def test_a_repeated_sweep_parameter_is_refused_and_an_unknown_one_is_name_not_found(tmp_path):
    spec = ROOT / "examples" / "two_link_rp.toml"
    r = run("sweep", spec, "--param", "arm.mass=1", "--param", "arm.mass=2,3", "--out", tmp_path / "s.zarr")
    assert r.returncode == 2 and "arm.mass is given twice" in r.stderr, r.stderr
    import appell
    from appell.errors import NameNotFound

    model = appell.build(spec)
    with pytest.raises(NameNotFound, match="arm.nope"):
        appell.sweep(model, {"arm.nope": [1.0, 2.0]}, (0.0, 0.01), progress=False)


def test_animate_refuses_a_result_of_another_model_and_draws_one_with_its_own_parameters(tmp_path):
    import appell

    spec = ROOT / "examples" / "two_link_rp.toml"
    sim = run("simulate", spec, "--t-end", "0.1", "--samples", "5", "--out", tmp_path / "out")
    assert sim.returncode == 0, sim.stderr
    csv_path = tmp_path / "out" / "two_link_rp.csv"
    meta = tmp_path / "out" / "two_link_rp.csv.json"
    assert meta.exists()
    # the same model with a longer arm: its result is drawn with the length it ran with, not the spec's
    longer = tmp_path / "longer" / "two_link_rp.toml"
    longer.parent.mkdir()
    longer.write_text(spec.read_text().replace("offset = { xyz = [0.0, 0.0, 0.1]", "offset = { xyz = [0.0, 0.0, 0.7]"))
    assert run("simulate", longer, "--t-end", "0.1", "--samples", "5", "--out", tmp_path / "long").returncode == 0
    model = appell.build(spec)
    r = appell.Result.from_csv(model, tmp_path / "long" / "two_link_rp.csv")
    assert len(r) == 5 and r.p[model.param_names.index("arm.offset_z")] == 0.7
    assert model.params()[model.param_names.index("arm.offset_z")] == 0.1
    # a result of another topology (a flexible arm, say) under the same names is refused
    import json

    ident = json.loads(meta.read_text())
    ident["topology"] = "0123456789abcdef"
    meta.write_text(json.dumps(ident))
    bad = run("animate", spec, "--csv", csv_path, "--out", tmp_path / "x.gif", "--frames", "2")
    assert bad.returncode == 2 and "not of 'two_link_rp'" in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
    meta.unlink()
    bad = run("animate", spec, "--csv", csv_path, "--out", tmp_path / "x.gif", "--frames", "2")
    assert bad.returncode == 2 and "two_link_rp.csv.json is missing" in bad.stderr, bad.stderr
