"""FMU out: FMPy's checks pass, and its model-exchange and co-simulation runs reproduce appell.simulate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import appell
from appell.extensions import find_c_compiler

fmpy = pytest.importorskip("fmpy", reason="FMU export needs the fmu extra: pip install 'appell[fmu]'")
from fmpy.validation import validate_fmu  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
if find_c_compiler()[1] is None:
    pytest.skip("no C compiler", allow_module_level=True)


def _states(result, names):
    return np.column_stack([result[n] for n in names])


@pytest.fixture(scope="module")
def arm_fmu(tmp_path_factory):
    model = appell.build(EXAMPLES / "two_link_rp.toml")
    return model, appell.fmu.export_fmu(model, tmp_path_factory.mktemp("fmu") / "arm.fmu")


def test_the_fmu_passes_fmpys_checks_and_both_interfaces_reproduce_simulate(arm_fmu):
    model, path = arm_fmu
    assert validate_fmu(str(path)) == []
    ref = appell.simulate(model, (0.0, 1.0), method="dopri5", rtol=1e-12, atol=1e-14, samples=51)
    scale = np.max(np.abs(ref.x))
    cs = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=1.0, output_interval=0.02,
                           output=model.x_names)
    np.testing.assert_allclose(cs["time"], ref.t, atol=1e-12)
    assert np.max(np.abs(_states(cs, model.x_names) - ref.x)) < 1e-8 * scale
    me = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                           stop_time=1.0, output_interval=0.02, output=model.x_names)
    assert np.max(np.abs(_states(me, model.x_names) - ref.x)) < 1e-8 * scale


def test_parameters_inputs_and_outputs_of_the_fmu(arm_fmu):
    model, path = arm_fmu
    p = {"arm.payload_mass": 2.0}
    u = np.zeros(len(model.q_names))
    u[model.q_names.index("shoulder.q")] = 0.5  # a constant input torque on top of the spec's
    base = model.input_profile("shoulder.q")

    def torque(t):
        v = base(t) if base is not None else (0.0, 0.0, 0.0)
        return (v[0] + 0.5, 0.0, 0.0)

    ref = appell.simulate(model, (0.0, 0.5), method="dopri5", rtol=1e-12, atol=1e-14, samples=26, p=p,
                          inputs={"shoulder.q": appell.FromCallable(torque)})
    signal = np.array([(0.0, 0.5), (0.5, 0.5)], dtype=[("time", float), ("shoulder.q.input", float)])
    tip = model.point_names[-1]
    cs = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=0.5, output_interval=0.02,
                           start_values=p, input=signal, output=model.x_names + [f"{tip}.z"])
    assert np.max(np.abs(_states(cs, model.x_names) - ref.x)) < 1e-8 * np.max(np.abs(ref.x))
    assert np.max(np.abs(cs[f"{tip}.z"] - ref.points()[tip][:, 2])) < 1e-8


@pytest.fixture(scope="module")
def korayem_fmu(tmp_path_factory):
    """The Korayem arm's FMU, compiled once for the tests below (about a minute of gcc)."""
    model = appell.build(EXAMPLES / "korayem2017_two_link.toml")
    return model, appell.fmu.export_fmu(model, tmp_path_factory.mktemp("fmu") / "korayem.fmu")


def test_the_korayem_fmu_with_its_pid_drives_in_co_simulation(korayem_fmu):
    model, path = korayem_fmu
    assert validate_fmu(str(path)) == []
    ref = appell.simulate(model, (0.0, 0.5), method="dopri5", rtol=1e-12, atol=1e-14, samples=26)
    cs = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=0.5, output_interval=0.02,
                           output=model.x_names + ["upper.tip_v"])
    assert np.max(np.abs(_states(cs, model.x_names) - ref.x)) < 1e-8 * np.max(np.abs(ref.x))
    assert np.max(np.abs(cs["upper.tip_v"] - ref.points()["upper.tip_v"])) < 1e-10
    with pytest.raises(appell.AppellError, match="--force"):
        appell.fmu.export_fmu(model, path)


def test_directional_derivatives_are_the_analytic_jacobian(korayem_fmu):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    model, path = korayem_fmu
    md = read_model_description(str(path))
    assert md.modelExchange.providesDirectionalDerivative
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="jac")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    drive = model.build_jacobian() and model.drive()
    n = 2 * len(model.q_names) + drive.nz
    rng = np.random.default_rng(5)
    modal = np.array([n.split(".")[1][0] in "vwt" for n in model.x_names] + [False] * drive.nz)
    # 0.01 on joints and rates, 5e-4 on the modal coordinates (tips deflect about a millimetre)
    s = np.concatenate([model.x0, np.zeros(drive.nz)]) + np.where(modal, 5e-4, 0.01) * rng.standard_normal(n)
    fmu.setTime(0.3)
    import ctypes

    fmu.setContinuousStates((ctypes.c_double * n)(*s), n)
    dv = rng.standard_normal(n)
    dz = np.array(fmu.getDirectionalDerivative(vUnknown_ref=list(range(n, 2 * n)), vKnown_ref=list(range(n)),
                                               dvKnown=dv.tolist()))
    want = drive.jacobian(0.3, s) @ dv
    fmu.terminate()
    fmu.freeInstance()
    assert np.max(np.abs(dz - want)) <= 1e-10 * np.max(np.abs(want))


def test_fmu_parameters_carry_the_specs_bounds_and_a_value_outside_them_is_refused_by_name(arm_fmu):
    """A start value arm.payload_mass = -2 was accepted and failed later in fmi2DoStep without a name."""
    from fmpy import read_model_description

    model, path = arm_fmu
    variables = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert float(variables["arm.payload_mass"].min) == 0.0
    assert variables["shoulder.offset_x"].min is None  # any number goes
    logged = []

    def logger(env, name, status, category, message):
        logged.append(message.decode())

    with pytest.raises(Exception, match="fmi2EnterInitializationMode"):
        fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=0.1, start_values={"arm.payload_mass": -2.0},
                          logger=logger, debug_logging=True)
    assert any("parameter arm.payload_mass = -2; it must be >= 0" in m for m in logged), logged
