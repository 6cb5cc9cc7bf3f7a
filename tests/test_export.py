"""C out: the exported standalone library and program build with make and with cmake, and run the spec's
motion as appell.simulate does."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import appell
from appell.extensions import default_jobs, find_c_compiler

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
if find_c_compiler()[1] is None:
    pytest.skip("no C compiler", allow_module_level=True)


def _build_make(directory, module):
    subprocess.run(["make", "-s", "-C", str(directory)], check=True, capture_output=True, text=True)
    return directory / module


#: cmake: the one the test extra installs beside this Python, else the one on PATH
CMAKE = next((str(p) for p in [Path(sys.executable).parent / "cmake"] if p.exists()), None) or shutil.which("cmake")


def _build_cmake(directory, module):
    build = directory / "build"
    subprocess.run([CMAKE, "-S", str(directory), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"], check=True,
                   capture_output=True, text=True)
    subprocess.run([CMAKE, "--build", str(build), "--parallel", str(default_jobs())], check=True,
                   capture_output=True, text=True)
    return build / module


@pytest.mark.parametrize("example, builders", [
    ("two_link_rp", ("make", "cmake")),
    ("korayem2017_two_link", ("cmake",)),
    # the same sources through the Makefile (one compiler call, about a minute): two_link_rp covers it
    pytest.param("korayem2017_two_link", ("make",), marks=pytest.mark.slow),
], ids=["two_link_rp-make-cmake", "korayem2017_two_link-cmake", "korayem2017_two_link-make"])
def test_the_exported_program_runs_the_spec_as_simulate_does(tmp_path, example, builders):
    """two_link_rp: a prescribed slide and input torques; Korayem: flexible links and transmissions, backlash,
    friction and PID controllers with their integral states."""
    spec = appell.Spec.from_toml(EXAMPLES / f"{example}.toml")
    model = appell.build(spec)
    from appell.models import module_name

    module = module_name(spec, jacobian=True)  # the export carries the derivatives
    written = appell.export.export_c(model, tmp_path / "c")
    assert {p.name for p in written} >= {"main.c", "Makefile", "CMakeLists.txt", f"{module}.h", "appell_runtime.c"}
    if not (CMAKE or os.environ.get("CI")):
        builders = tuple(b for b in builders if b != "cmake") or ("make",)  # no cmake here: make covers it
    builders = [{"make": _build_make, "cmake": _build_cmake}[b] for b in builders]
    sim = spec.simulate
    method = "radau5" if str(sim.method).lower() in ("radau", "bdf", "lsoda", "radau5") else "dopri5"
    ref = appell.simulate(model, (0.0, sim.t_end), method=method, rtol=sim.rtol, atol=sim.atol,
                          samples=sim.samples)
    drive = model.drive()
    s0 = np.concatenate([model.x0, np.zeros(drive.nz)])
    for build in builders:
        program = build(tmp_path / "c", model.name)  # the program carries the model's name, not the hash
        rhs = np.array(subprocess.run([str(program), "rhs"], check=True, capture_output=True, text=True)
                       .stdout.split(), dtype=float)
        want = drive(0.0, s0)
        assert np.max(np.abs(rhs - want)) <= 1e-12 * max(np.max(np.abs(want)), 1.0), build.__name__
        out = subprocess.run([str(program)], check=True, capture_output=True, text=True).stdout.splitlines()
        assert out[0].split(",")[1:] == model.x_names + [f"pid{k}_integral" for k in range(drive.nz)]
        rows = np.array([line.split(",") for line in out[1:]], dtype=float)
        np.testing.assert_allclose(rows[:, 0], ref.t, rtol=0, atol=1e-12)
        x = rows[:, 1: 1 + len(model.x_names)]
        assert np.max(np.abs(x - ref.x)) <= 1e-8 * max(np.max(np.abs(ref.x)), 1.0), build.__name__
        shutil.rmtree(tmp_path / "c" / "build", ignore_errors=True)


def test_export_refuses_what_c_cannot_run_and_a_full_directory(tmp_path):
    model = appell.build(EXAMPLES / "two_link_rp.toml")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("mine")
    with pytest.raises(appell.AppellError, match="not empty"):
        appell.export.export_c(model, tmp_path / "full")
    python_input = model.with_inputs({"arm.q": appell.FromCallable(lambda t: (0.0, 0.0, 0.0))})
    with pytest.raises(appell.AppellError, match="Python function"):
        appell.export.export_c(python_input, tmp_path / "py")
