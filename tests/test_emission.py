"""The emitter's cuts change no number: a model emitted as one function per output and the
same model cut into many parts, partial sums and translation units agree to round-off."""

import os

import numpy as np
import pytest

import appell
from appell.codegen import emit as emitter
from appell.codegen.generate import derive
from appell.extensions import compile_module, find_c_compiler
from appell.models import Model, model_id, module_name

_prog, _cc = find_c_compiler()
if _cc is None and not os.environ.get("CI"):
    pytest.skip(f"no C compiler ({_prog!r} not on PATH)", allow_module_level=True)

SPEC = {
    "name": "emission_cut",
    "gravity": [0.0, 0.0, -9.81],
    "link": [
        {"name": "base", "joint": "R", "offset": {"xyz": [0.0, 0.0, 0.1], "rpy": [1.5707963267948966, 0.0, 0.0]},
         "front_length": 0.2, "body": {"mass": 1.2, "com": [0.1, 0.01, 0.0], "inertia": [0.01, 0.02, 0.015, 0.001, 0.0, 0.0]},
         "transmission": {"revolute": {"rotor_inertia": 1e-4, "gear_ratio": 20.0, "stiffness": 500.0, "damping": 0.5,
                                       "backlash": {"half_width": 1e-3, "stiffness": 5.0}}},
         "friction": {"revolute": {"coulomb": 0.2, "static": 0.3, "stribeck_velocity": 0.05, "viscous": 0.1,
                                   "side": "motor"}}},
        {"name": "arm", "joint": "RP", "offset": {"xyz": [0.0, 0.0, 0.05], "rpy": [-1.5707963267948966, 0.0, 0.0]},
         "revolute": {"mode": "free"}, "prismatic": {"mode": "free"},
         "length": 0.9, "front_length": 0.5, "beam": "euler-bernoulli", "modes": 2, "tail": "flexible",
         "rotary_inertia": True, "stiffening": True, "damping": {"kelvin_voigt": 1e-4, "air": 0.1},
         "material": {"density": 2700.0, "youngs_modulus": 7.0e10},
         "section": {"area": 2.0e-4, "Iy": 6.67e-10, "Iz": 1.67e-10},
         "payload": {"mass": 0.2, "inertia": [1e-5, 1e-5, 1e-5]}},
    ],
}


@pytest.fixture(scope="module")
def pair(tmp_path_factory, monkeypatch_module):
    monkeypatch_module.setenv("APPELL_CACHE", str(tmp_path_factory.mktemp("cache")))
    spec = appell.Spec.from_dict(SPEC)
    name = module_name(spec)
    eom = derive(spec)
    eom.notes["model_id"] = model_id(spec)
    whole, whole_info = emitter.emit(eom, name, part_ops=0)
    monkeypatch_module.setattr(emitter, "STATEMENT_NODES", 40)
    monkeypatch_module.setattr(emitter, "UNIT_OPS", 600)
    cut, cut_info = emitter.emit(eom, name, part_ops=150)
    models = [Model(compile_module(name, files, jobs=2), spec) for files in (whole, cut)]
    return models, whole, cut, whole_info, cut_info


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_the_cut_model_has_parts_units_and_partial_sums(pair):
    _, whole, cut, whole_info, cut_info = pair
    assert whole_info["units"] == 1 and len(whole) == 2
    assert cut_info["units"] >= 4 and len(cut) == cut_info["units"] + 1
    source = "".join(cut.values())
    assert "_part0(" in source and "double w[" in source
    # the same operations are emitted, only cut (a partial sum adds no operation)
    assert cut_info["ops"] == whole_info["ops"]


def test_cut_and_whole_agree_to_round_off(pair):
    (a, b), *_ = pair
    rng = np.random.default_rng(3)
    nq = len(a.q_names)
    for _ in range(5):
        # joints 0.2, modal coordinates 0.001 (tip deflections up to 1 % of the front)
        scale = np.array([0.001 if n.split(".")[1][0] in "vwt" else 0.2 for n in a.q_names])
        x = np.concatenate([rng.uniform(-1, 1, nq) * scale, rng.uniform(-1, 1, nq)])
        qdd = rng.uniform(-1, 1, nq)
        for fn in (lambda m: m.rhs(0.1, x), lambda m: m.mass_matrix(0.1, x), lambda m: m.forcing(0.1, x),
                   lambda m: m.inverse_dynamics(0.1, x[:nq], x[nq:], qdd), lambda m: np.array(m.energy(0.1, x)),
                   lambda m: np.concatenate(list(m.reactions(0.1, x, qdd).values())),
                   lambda m: np.array(list(m.joint_forces(0.1, x).values())),
                   lambda m: np.concatenate([np.atleast_1d(v) for v in m.points(0.1, x).values()])):
            va, vb = fn(a), fn(b)
            assert np.all(np.isfinite(va))
            np.testing.assert_allclose(vb, va, rtol=1e-11, atol=1e-11 * max(1.0, np.abs(va).max()))

