"""Sweeps: a table of parameter overrides, one run per row, in threads or on a Dask cluster, in memory or
streamed to Zarr; every row equals its own simulate, a failing row is recorded and the others go on."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import appell

xr = pytest.importorskip("xarray", reason="sweeps need the sweep extra: pip install 'appell[sweep]'")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def arm():
    return appell.build(EXAMPLES / "two_link_rp.toml")


@pytest.fixture(scope="module")
def boom():
    return appell.build(EXAMPLES / "rotating_extending_link.toml")


def test_grid_is_the_full_factorial_with_the_last_name_fastest():
    g = appell.grid({"a.x": [1.0, 2.0]}, b=[10.0, 20.0, 30.0])
    assert list(g) == ["a.x", "b"]
    np.testing.assert_array_equal(g["a.x"], [1, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(g["b"], [10, 20, 30, 10, 20, 30])
    with pytest.raises(appell.AppellError, match="non-empty"):
        appell.grid({"a": []})


def test_every_row_equals_its_own_simulate(boom):
    table = appell.grid({"boom.payload_mass": [0.05, 0.2, 0.4], "boom.youngs_modulus": [5e10, 7e10]})
    outputs = ["boom.q", "boom.v1", "boom.tip_v", "boom.tip", "boom.eta"]
    ds = appell.sweep(boom, table, (0.0, 0.3), outputs=outputs, samples=31, n_jobs=2, rtol=1e-9, atol=1e-12,
                      progress=False)
    assert ds.sizes == {"run": 6, "time": 31, "axis": 3}
    assert list(ds["status"].values) == ["ok"] * 6
    np.testing.assert_array_equal(ds["boom.payload_mass"].values, table["boom.payload_mass"])
    for k in range(6):
        p = {n: table[n][k] for n in table}
        r = appell.simulate(boom, (0.0, 0.3), p=p, samples=31, method="dopri5", rtol=1e-9, atol=1e-12)
        pts = r.points()
        for name, want in (("boom.q", r["boom.q"]), ("boom.v1", r["boom.v1"]), ("boom.tip_v", pts["boom.tip_v"]),
                           ("boom.tip", pts["boom.tip"]), ("boom.eta", r["boom.eta"])):
            got = ds[name].isel(run=k).values
            assert np.max(np.abs(got - want)) <= 1e-12 * max(np.max(np.abs(want)), 1e-300), (k, name)


def test_a_failing_row_is_recorded_and_the_others_go_on(boom):
    """One row's stiff beam makes RK4 diverge, one row has a negative payload: both are recorded with
    their messages, the rest runs."""
    table = {"boom.youngs_modulus": [7e10, 7e14, 7e10, 7e10], "boom.payload_mass": [0.1, 0.1, -1.0, 0.2]}
    ds = appell.sweep(boom, table, (0.0, 0.2), method="rk4", dt=1e-3, samples=21, outputs=["boom.q"],
                      progress=False)
    assert list(ds["status"].values) == ["ok", "failed", "failed", "ok"]
    assert "diverged" in str(ds["message"].values[1]) and "payload_mass" in str(ds["message"].values[2])
    assert np.all(np.isfinite(ds["boom.q"].isel(run=0))) and np.all(np.isfinite(ds["boom.q"].isel(run=3)))
    assert np.isnan(ds["boom.q"].isel(run=1).values[-1])  # after the failure: NaN


def test_bad_tables_are_refused_before_anything_runs(arm):
    with pytest.raises(appell.errors.NameNotFound, match=r"unknown parameter\(s\) \['arm.nothing'\]"):
        appell.sweep(arm, {"arm.nothing": [1.0]}, (0.0, 0.1), progress=False)
    with pytest.raises(appell.AppellError, match="different lengths"):
        appell.sweep(arm, {"arm.payload_mass": [1.0, 2.0], "arm.mass": [1.0]}, (0.0, 0.1), progress=False)
    with pytest.raises(appell.AppellError, match="outputs"):
        appell.sweep(arm, {"arm.payload_mass": [1.0]}, (0.0, 0.1), outputs=["arm.nope"], progress=False)
    with pytest.raises(appell.AppellError, match="method"):
        appell.sweep(arm, {"arm.payload_mass": [1.0, 2.0]}, (0.0, 0.1), method="euler", progress=False)
    with pytest.raises(appell.AppellError, match=".zarr"):
        appell.sweep(arm, {"arm.payload_mass": [1.0]}, (0.0, 0.1), out="x.nc", progress=False)


def test_the_progress_bar_starts_before_the_first_run(arm, monkeypatch):
    """The first run used to finish before the bar started, whose first rate then read 28149.69 run/s."""
    module = sys.modules["appell.sweep"]  # appell.sweep is the function

    events, real_bar, real_rows = [], module._bar, module.run_rows
    monkeypatch.setattr(module, "_bar", lambda progress, total: events.append("bar") or real_bar(False, total))
    monkeypatch.setattr(module, "run_rows", lambda *a, **k: events.append("run") or real_rows(*a, **k))
    ds = appell.sweep(arm, {"arm.payload_mass": [0.1, 0.2, 0.3]}, (0.0, 0.05), samples=3, n_jobs=1)
    assert events[0] == "bar" and events.count("run") >= 2 and list(ds["status"].values) == ["ok"] * 3


def test_a_dataframe_is_a_table(arm):
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame({"arm.payload_mass": [0.1, 0.3]})
    ds = appell.sweep(arm, frame, (0.0, 0.1), samples=5, progress=False)
    assert ds.sizes["run"] == 2 and list(ds["status"].values) == ["ok", "ok"]


def test_streaming_to_zarr_gives_the_dataset_in_memory(arm, tmp_path):
    pytest.importorskip("zarr")
    table = appell.grid({"arm.payload_mass": np.linspace(0.05, 0.4, 5), "arm.mass": [1.0, -1.0, 2.0]})
    kw = dict(outputs=["arm.q", "arm.tip"], samples=11, progress=False)
    mem = appell.sweep(arm, table, (0.0, 0.2), **kw)
    disk = appell.sweep(arm, table, (0.0, 0.2), out=str(tmp_path / "s.zarr"), chunk=4, **kw)
    assert (tmp_path / "s.zarr").is_dir()
    xr.testing.assert_equal(disk["arm.tip"].load(), mem["arm.tip"])
    assert list(disk["status"].values) == list(mem["status"].values)
    assert list(disk["message"].values) == list(mem["message"].values)


def test_a_pickled_model_loads_in_a_fresh_process(arm, tmp_path):
    path = tmp_path / "model.pkl"
    path.write_bytes(pickle.dumps(arm))
    code = ("import pickle, sys, numpy as np; m = pickle.load(open(sys.argv[1], 'rb'));"
            "print(m.name, float(m.rhs(0.0, m.x0)[-1]))")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True).stdout
    name, value = out.split()
    assert name == arm.name and float(value) == pytest.approx(float(arm.rhs(0.0, arm.x0)[-1]), rel=1e-15)


def test_a_dask_cluster_gives_the_dataset_of_the_threads(arm):
    distributed = pytest.importorskip("distributed")
    table = appell.grid({"arm.payload_mass": np.linspace(0.05, 0.4, 6), "arm.mass": [1.0, -1.0]})
    kw = dict(outputs=["arm.q", "arm.tip", "arm.eta"], samples=11, progress=False)
    threads = appell.sweep(arm, table, (0.0, 0.2), n_jobs=2, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        dist = appell.sweep(arm, table, (0.0, 0.2), client=client, chunk=3, **kw)
    for name in ("arm.q", "arm.tip", "arm.eta", "status", "message"):
        xr.testing.assert_equal(dist[name], threads[name])
