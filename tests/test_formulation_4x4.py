"""Gibbs–Appell with 4x4 homogeneous transforms against the 3x3 formulation.

The two formulations share only the chain symbols and the link models' tip
transforms (and, for flexible links, the beam sections' Gibbs function); the
kinematics, the Gibbs function of the rigid bodies, the backward recursion
and the mass-matrix accumulation differ. Both must give the same mass matrix,
forcing, inverse dynamics, energies and points to 1e-10 (relative), at random
states, rates, accelerations, inputs and random physical parameters (random
offsets, rotations, masses, centres of mass, full inertia tensors, gravity of
random direction), compared through ``EquationsOfMotion.lambdify()``:

* rigid chains of R, P and RP joints, 1 to 4 links, with bodies and payloads,
  a fixed joint and massless links;
* prescribed and locked coordinates (random values, rates and accelerations);
* Euler–Bernoulli links with flexible tails, rotary inertia, stiffening and a
  payload, with a rigid link on the deformed tip; a Timoshenko link with a rigid
  tail on a sliding column, its joint prescribed and locked;
* joint models: with a flexible transmission (a motor coordinate in
  ``q_names``), both pipelines (formulation plus the shared joint layer) agree.

And one small 4x4 model compiled: the C equals the lambdified sympy.

The whole module runs in about half a minute (most of it in ``lambdify``).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from appell.codegen import gibbs_appell, gibbs_appell_4x4
from conftest import chain_spec, random_params, rel_err

import appell
from appell.layout import default_params
from appell.shapes import shape_param_value

TOL = 1e-10
FUNCTIONS = ("mass_matrix", "forcing", "inverse_dynamics", "energy", "points")
ALU = {"density": 2700.0, "youngs_modulus": 7.0e10, "shear_modulus": 2.6e10, "shear_coefficient": 0.8333}


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------


def param_vector(eom, spec, overrides):
    """Values of ``eom``'s parameters (physical, then shape integrals) by name, with ``overrides``."""
    defaults = default_params(spec, eom.layout)
    physical = set(eom.layout.param_names)
    return [overrides.get(n, defaults[n] if n in physical else shape_param_value(spec, n)) for n in eom.symbols.p]


def random_overrides(rng, spec, eom):
    """conftest's random chain parameters; flexible links get front lengths that keep both sections long."""
    p = random_params(rng, SimpleNamespace(param_names=list(eom.symbols.p), spec=spec))
    for link in spec.links:
        if link.beam != "rigid":
            p[f"{link.name}.front_length"] = float(rng.uniform(0.5, 0.8))
    return p


def random_motion(rng, layout, modal=0.02):
    """``q, qd, qdd, u`` over the free coordinates and ``pr`` of the prescribed ones."""
    q = []
    for name in layout.q_names:
        kind = name.split(".")[-1]
        q.append(rng.uniform(-np.pi, np.pi) if kind in ("q", "q_motor") else
                 rng.uniform(-0.3, 0.3) if kind in ("eta", "eta_motor") else rng.normal() * modal)
    n, npr = len(q), len(layout.prescribed_names)
    qd, qdd, u = (list(rng.normal(size=n)) for _ in range(3))
    pr = list(rng.uniform(-0.3, 0.3, size=3 * npr))
    return q, qd, qdd, u, pr


def evaluate(fns, name, p, q, qd, qdd, u, pr):
    args = {
        "mass_matrix": (q, pr, p),
        "forcing": (q, qd, pr, p, u),
        "inverse_dynamics": (q, qd, qdd, pr, p),
        "energy": (q, qd, pr, p),
        "points": (q, pr, p),
    }[name]
    return np.array(fns[name](*args), dtype=float)


def compare(spec, seed, derive3=gibbs_appell.derive, derive4=gibbs_appell_4x4.derive, draws=3, states=3):
    """Worst relative difference of the 4x4 against the 3x3 formulation, per function."""
    spec = spec.validate()
    e3, e4 = derive3(spec), derive4(spec)
    assert e4.formulation == "gibbs-appell-4x4"
    assert list(e4.layout.q_names) == list(e3.layout.q_names)
    assert set(e4.symbols.p) == set(e3.symbols.p)  # the same shape integrals, maybe in another order
    f3, f4 = e3.lambdify(), e4.lambdify()
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(FUNCTIONS, 0.0)
    for _ in range(draws):
        over = random_overrides(rng, spec, e3)
        p3, p4 = param_vector(e3, spec, over), param_vector(e4, spec, over)
        for _ in range(states):
            motion = random_motion(rng, e3.layout)
            for name in FUNCTIONS:
                ref = evaluate(f3, name, p3, *motion)
                got = evaluate(f4, name, p4, *motion)
                assert got.shape == ref.shape, (name, got.shape, ref.shape)
                if ref.size:
                    assert np.linalg.norm(ref) > 0, name
                    worst[name] = max(worst[name], rel_err(got, ref))
    return worst


def assert_agree(worst):
    bad = {k: v for k, v in worst.items() if not v < TOL}
    assert not bad, f"4x4 vs 3x3 relative differences above {TOL}: {bad} (all: {worst})"


# --------------------------------------------------------------------------
# Specs
# --------------------------------------------------------------------------

RIGID = [("R",), ("P",), ("RP",), ("R", "P"), ("RP", "RP"), ("P", "R", "RP"), ("R", "RP", "P", "R"), ("RP",) * 4]

PRESCRIBED = {"mode": "prescribed", "profile": "sine", "amplitude": 0.2, "frequency": 0.7, "phase": 0.3, "offset": 0.1}


def mixed_spec():
    """R + RP + fixed + RP: l0.q prescribed, l1.q locked, l1.eta prescribed, l3.eta locked."""
    return chain_spec(("R", "RP", "fixed", "RP"), name="mixed4x4", coordinates={
        0: {"revolute": PRESCRIBED},
        1: {"revolute": {"mode": "locked", "initial": 0.4}, "prismatic": dict(PRESCRIBED, amplitude=0.1)},
        3: {"prismatic": {"mode": "locked", "initial": 0.15}},
    })


def sparse_spec():
    """RP + R + P with a massless first link (no body), no payload on the second, nothing on the last but a payload."""
    spec = chain_spec(("RP", "R", "P"), name="sparse4x4").to_dict()
    del spec["link"][0]["body"]
    del spec["link"][1]["payload"]
    del spec["link"][2]["body"]
    return appell.Spec.from_dict(spec)


def flexible_link(beam="euler-bernoulli", modes=1, tail="flexible", **extra):
    link = {
        "name": "arm", "joint": "RP",
        "offset": {"xyz": [0.05, -0.02, 0.3], "rpy": [0.08, -0.05, 0.4]},
        "revolute": {"mode": "free", "initial": 0.3},
        "prismatic": {"mode": "free", "initial": 0.05},
        "length": 1.4, "front_length": 0.7, "beam": beam, "modes": modes, "tail": tail,
        "rotary_inertia": True, "stiffening": True,
        "material": dict(ALU), "section": {"area": 7.5e-4, "Iy": 1.406e-9, "Iz": 5.0e-10},
        "payload": {"mass": 0.15, "inertia": [2e-5, 3e-5, 4e-5, 1e-6, -2e-6, 1.5e-6]},
    }
    link.update(extra)
    return link


HAND = {
    "name": "hand", "joint": "RP", "front_length": 0.2,
    "offset": {"xyz": [0.0, 0.01, 0.03], "rpy": [0.9, 0.2, 0.0]},
    "body": {"mass": 0.3, "com": [0.1, 0.02, -0.01], "inertia": [1e-3, 2e-3, 2.5e-3, 1e-4, 0.0, -2e-4]},
    "payload": {"mass": 0.1, "inertia": [1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0]},
}

COLUMN = {
    "name": "column", "joint": "P", "front_length": 0.0,
    "offset": {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, -1.5707963267948966, 0.0]},
    "body": {"mass": 2.0, "com": [0.05, 0.0, 0.0], "inertia": [1e-2, 2e-2, 2e-2, 0.0, 0.0, 0.0]},
}


def eb_hand_spec(modes=1):
    """EB link (free R and P, flexible tail, rotary inertia, stiffening, payload) + rigid RP hand on its tip."""
    return appell.Spec.from_dict({"name": f"ga4_eb_hand{modes}", "gravity": [0.0, 0.0, -9.81],
                                  "link": [flexible_link(modes=modes), HAND]})


def tbt_spec():
    """Sliding column (P) + Timoshenko RP link, revolute prescribed, slide locked, rigid tail, stiffening off."""
    arm = flexible_link("timoshenko", tail="rigid", stiffening=False,
                        revolute=PRESCRIBED, prismatic={"mode": "locked", "initial": 0.1})
    return appell.Spec.from_dict({"name": "ga4_tbt", "gravity": [0.0, 0.0, -9.81], "link": [COLUMN, arm]})


# --------------------------------------------------------------------------
# 4x4 == 3x3
# --------------------------------------------------------------------------


@pytest.mark.parametrize("joints", RIGID, ids=["-".join(j) for j in RIGID])
def test_rigid_chains_agree_with_3x3(joints):
    assert_agree(compare(chain_spec(joints, name="ga4_" + "".join(joints)), seed=len(joints) * 7 + len(joints[0])))


def test_prescribed_locked_and_fixed_joints_agree_with_3x3():
    assert_agree(compare(mixed_spec(), seed=41))


def test_massless_links_and_missing_payloads_agree_with_3x3():
    assert_agree(compare(sparse_spec(), seed=43))


def test_euler_bernoulli_link_with_tail_and_hand_agrees_with_3x3():
    assert_agree(compare(eb_hand_spec(), seed=51, draws=2, states=3))


def test_timoshenko_link_on_a_column_agrees_with_3x3():
    assert_agree(compare(tbt_spec(), seed=53, draws=2, states=3))


def test_two_mode_euler_bernoulli_link_agrees_with_3x3():
    spec = appell.Spec.from_dict({"name": "ga4_eb2", "gravity": [0.0, 0.0, -9.81], "link": [flexible_link(modes=2)]})
    assert_agree(compare(spec, seed=55, draws=2, states=2))


def transmission_spec():
    """RP + R with a flexible transmission on l0's revolute joint: a motor coordinate in q_names."""
    spec = chain_spec(("RP", "R"), name="ga4_motor").to_dict()
    spec["link"][0]["transmission"] = {"revolute": {"stiffness": 50.0, "damping": 0.3, "rotor_inertia": 0.01,
                                                    "gear_ratio": 5.0}}
    return appell.Spec.from_dict(spec)


def test_joint_models_agree_with_3x3():
    """The whole pipeline (formulation, then the shared joint layer) with a motor coordinate."""
    from appell.codegen import derive

    try:
        spec = transmission_spec().validate()
    except appell.errors.AppellError as exc:  # joint models not in this version yet
        pytest.skip(str(exc))
    bare = gibbs_appell_4x4.derive(spec)
    motors = [k for k, n in enumerate(bare.layout.q_names) if n.endswith(("q_motor", "eta_motor"))]
    assert motors, bare.layout.q_names
    n = len(bare.layout.q_names)
    assert len(bare.mass_matrix) == n and all(len(row) == n for row in bare.mass_matrix)
    assert all(bare.mass_matrix[k][j] == 0 for k in motors for j in range(n))
    assert_agree(compare(spec, seed=61, derive3=lambda s: derive(s, "gibbs-appell"),
                         derive4=lambda s: derive(s, "gibbs-appell-4x4")))


# --------------------------------------------------------------------------
# compiled == lambdified
# --------------------------------------------------------------------------


def test_compiled_4x4_model_equals_lambdified(appell_cache):
    from appell.codegen import derive

    spec = chain_spec(("RP", "R"), name="ga4_compiled", coordinates={1: {"revolute": PRESCRIBED}})
    model = appell.build(spec, formulation="gibbs-appell-4x4")
    assert model.formulation == "gibbs-appell-4x4"
    fns = derive(spec, "gibbs-appell-4x4").lambdify()
    rng = np.random.default_rng(71)
    n = len(model.q_names)
    for _ in range(3):
        p = random_params(rng, model)
        pv = list(model.params(p))
        for t in (0.0, 0.3, 1.1):
            x = np.concatenate([rng.uniform(-1.0, 1.0, n), rng.normal(size=n)])
            q, qd = list(x[:n]), list(x[n:])
            pr = list(model.prescribed(t))
            u, qdd = rng.normal(size=n), rng.normal(size=n)
            assert rel_err(model.mass_matrix(t, x, p), np.array(fns["mass_matrix"](q, pr, pv), dtype=float)) < 1e-12
            assert rel_err(model.forcing(t, x, p, u=u), fns["forcing"](q, qd, pr, pv, list(u))) < 1e-12
            assert rel_err(model.inverse_dynamics(t, x[:n], x[n:], qdd, p),
                           fns["inverse_dynamics"](q, qd, list(qdd), pr, pv)) < 1e-12
            assert rel_err(model.energy(t, x, p), fns["energy"](q, qd, pr, pv)) < 1e-12
            points = model.points(t, x, p)
            flat = np.concatenate([points[k] for k in model.point_names])
            assert rel_err(flat, fns["points"](q, pr, pv)) < 1e-12
