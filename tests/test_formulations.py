"""Newton–Euler against Gibbs–Appell: the same equations by two derivations.

The two formulations share the kinematics (joint chain, tip frames, beam fields
and shape integrals) but not the dynamics: Gibbs–Appell differentiates a Gibbs
function, Newton–Euler writes ``F = m a``, ``N = J alpha + w x J w`` and the
d'Alembert forces along the beams. Both are lambdified (no compilation) and
evaluated at random states, random prescribed motions and random physical
parameters; mass matrix, forcing, inverse dynamics, energies and points must
agree to 1e-10 relative. Topologies: rigid chains (R, P, RP, random offsets,
N = 1..4), prescribed and locked coordinates, payloads, Euler–Bernoulli and
Timoshenko links (rotary inertia, stiffening on and off, rigid and flexible
tails, a rigid link on the deformed tip), and both of Newton–Euler's mass-matrix
methods. One small Newton–Euler model is compiled: compiled == lambdified and
compiled Newton–Euler == compiled Gibbs–Appell.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import chain_spec, inertia_entries, random_inertia, rel_err, rpy_matrix

import appell
from appell.layout import default_params
from appell.shapes import is_shape_param, shape_param_value

TOL = 1e-10
ROTATION_KEYS = tuple(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
WORST = {}  # largest relative difference seen per output, reported by test_report_agreement


def lambdify(eom):
    return eom.lambdify()


def derive_both(spec, mass_matrix="composite", joint_layer=False):
    """``(GA, NE)`` equations of ``spec``: the formulations alone, or with the shared joint models."""
    from appell.codegen import derive, gibbs_appell, newton_euler

    spec = spec.validate()
    if joint_layer:
        return derive(spec, "gibbs-appell"), derive(spec, "newton-euler")
    return gibbs_appell.derive(spec), newton_euler.derive(spec, mass_matrix)


def random_param_vector(rng, spec, eom):
    """Every parameter of ``eom``: random offsets, masses, inertias, gravity; beams around the spec's
    numbers; shape integrals from the spec's beam theory."""
    base = default_params(spec)
    p = dict(base)
    g = rng.normal(size=3)
    p.update(zip(("gravity_x", "gravity_y", "gravity_z"), 9.81 * g / np.linalg.norm(g)))
    for link in spec.links:
        n = link.name
        p.update(zip((f"{n}.offset_x", f"{n}.offset_y", f"{n}.offset_z"), rng.normal(size=3) * 0.2))
        R = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3))
        p.update({f"{n}.offset_{k}": R[i, j] for (i, j), k in zip(np.ndindex(3, 3), ROTATION_KEYS)})
        if link.beam == "rigid":
            p[f"{n}.front_length"] = rng.uniform(0.1, 0.6)
            if f"{n}.mass" in base:
                p[f"{n}.mass"] = rng.uniform(0.5, 2.0)
                p.update(zip((f"{n}.com_x", f"{n}.com_y", f"{n}.com_z"), rng.normal(size=3) * 0.1))
                p.update(zip((f"{n}.{k}" for k in INERTIA_KEYS), inertia_entries(random_inertia(rng, 0.02))))
        else:
            for k in ("density", "area", "Iy", "Iz", "youngs_modulus", "kelvin_voigt", "air"):
                p[f"{n}.{k}"] = base[f"{n}.{k}"] * rng.uniform(0.7, 1.3)
        if f"{n}.payload_mass" in base:
            p[f"{n}.payload_mass"] = rng.uniform(0.1, 0.5)
            p.update(zip((f"{n}.payload_{k}" for k in INERTIA_KEYS), inertia_entries(random_inertia(rng, 0.005))))
    out = []
    for name in eom.param_names:
        out.append(float(p[name]) if name in p else shape_param_value(spec, name))
    assert all(is_shape_param(n) for n in eom.param_names[len(base):])
    return out


def random_motion(rng, layout, scale_modal=0.02):
    """``(q, qd, qdd, pr)``: angles in (-pi, pi), slides in (-0.2, 0.2), small modal amplitudes."""

    def value(name):
        kind = name.rsplit(".", 1)[1]
        if kind == "q":
            return rng.uniform(-math.pi, math.pi)
        if kind == "eta":
            return rng.uniform(-0.2, 0.2)
        return rng.normal() * scale_modal

    q = [value(n) for n in layout.q_names]
    qd, qdd = list(rng.normal(size=len(q))), list(rng.normal(size=len(q)))
    pr = [value(n) for n in layout.prescribed_names]
    pr += list(rng.normal(size=2 * len(pr)))
    return q, qd, qdd, pr


def compare(spec, seed, draws=4, mass_matrix="composite", outputs=("M", "f", "tau", "E", "points"),
            joint_layer=False):
    """Largest relative difference per output between GA and NE over random draws (asserted < TOL)."""
    ga, ne = derive_both(spec, mass_matrix, joint_layer)
    assert ne.formulation == "newton-euler"
    assert ne.param_names == ga.param_names and ne.layout.q_names == ga.layout.q_names
    if getattr(ga, "reactions", None) and getattr(ne, "reactions", None):
        outputs = (*outputs, "reactions") if "tau" in outputs else outputs
    fg, fn = lambdify(ga), lambdify(ne)
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(outputs, 0.0)
    nq = len(ga.layout.q_names)
    for _ in range(draws):
        p = random_param_vector(rng, spec, ga)
        q, qd, qdd, pr = random_motion(rng, ga.layout)
        u = list(rng.normal(size=nq))
        calls = {
            "M": ("mass_matrix", (q, pr, p)),
            "f": ("forcing", (q, qd, pr, p, u)),
            "tau": ("inverse_dynamics", (q, qd, qdd, pr, p)),
            "E": ("energy", (q, qd, pr, p)),
            "points": ("points", (q, pr, p)),
            "reactions": ("reactions", (q, qd, qdd, pr, p)),
        }
        for key in outputs:
            fname, args = calls[key]
            a = np.array(fg[fname](*args), dtype=float)
            b = np.array(fn[fname](*args), dtype=float)
            if not a.size:
                continue
            assert np.all(np.isfinite(a)), (key, a)
            err = rel_err(b, a) if np.linalg.norm(a) else float(np.linalg.norm(b))
            worst[key] = max(worst[key], err)
    for key, err in worst.items():
        WORST[key] = max(WORST.get(key, 0.0), err)
        assert err < TOL, (spec.name, key, err)
    return worst


# --------------------------------------------------------------------------
# Rigid chains
# --------------------------------------------------------------------------

RIGID = {
    "R": ("R",),
    "P": ("P",),
    "RP": ("RP",),
    "R_P": ("R", "P"),
    "RP_R": ("RP", "R"),
    "P_RP_R": ("P", "RP", "R"),
    "RP_P_R_RP": ("RP", "P", "R", "RP"),
    "R_R_R_R": ("R", "R", "R", "R"),
}


@pytest.mark.parametrize("which", sorted(RIGID))
def test_rigid_chains_agree(which):
    compare(chain_spec(RIGID[which], name=f"ne_{which}"), seed=sum(map(ord, which)))


def test_rigid_chain_without_bodies_or_payloads_agrees():
    """Massless links in between and a payload only at the end."""
    from appell.spec import Spec

    links = []
    for i, joint in enumerate(("RP", "R", "P")):
        link = {"name": f"l{i}", "joint": joint, "front_length": 0.3}
        if i == 1:
            link["body"] = {"mass": 1.0, "com": [0.1, 0.0, 0.0], "inertia": [0.02, 0.02, 0.02, 0.0, 0.0, 0.0]}
        if i == 2:
            link["payload"] = {"mass": 0.2, "inertia": [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]}
        links.append(link)
    compare(Spec.from_dict({"name": "ne_sparse", "link": links}), seed=5)


PRESCRIBED = {
    "mixed": {"joints": ("R", "RP", "RP"), "coordinates": {
        0: {"revolute": {"mode": "prescribed", "profile": "cycloidal", "start": 0.2, "travel": 1.0, "duration": 1.5}},
        1: {"revolute": {"mode": "locked", "initial": 0.4}},
        2: {"prismatic": {"mode": "locked", "initial": 0.15}},
    }},
    "slide_prescribed": {"joints": ("RP", "RP"), "coordinates": {
        0: {"prismatic": {"mode": "prescribed", "profile": "sine", "amplitude": 0.2, "frequency": 0.7}},
        1: {"prismatic": {"mode": "locked", "initial": 0.25}},
    }},
    "all_prescribed": {"joints": ("R", "P"), "coordinates": {
        0: {"revolute": {"mode": "prescribed", "profile": "sine", "amplitude": 0.5, "frequency": 0.8}},
        1: {"prismatic": {"mode": "prescribed", "profile": "quintic", "start": 0.0, "travel": 0.3, "duration": 1.0}},
    }},
}


@pytest.mark.parametrize("which", sorted(PRESCRIBED))
def test_prescribed_and_locked_coordinates_agree(which):
    case = PRESCRIBED[which]
    spec = chain_spec(case["joints"], name=f"ne_{which}", coordinates=case["coordinates"])
    outputs = ("tau", "E", "points") if which == "all_prescribed" else ("M", "f", "tau", "E", "points")
    compare(spec, seed=11, outputs=outputs)


def motor_spec():
    """RP + R with a flexible transmission on the first revolute joint: a motor coordinate
    ``l0.q_motor`` in ``q_names`` that the mechanism does not know."""
    tr = {"revolute": {"stiffness": 50.0, "damping": 0.1, "rotor_inertia": 1e-3, "gear_ratio": 10.0}}
    return chain_spec(("RP", "R"), name="ne_motor", coordinates={0: {"transmission": tr}}).validate()


def test_motor_coordinates_have_zero_rows_and_the_joint_layer_agrees():
    from appell.codegen import newton_euler

    spec = motor_spec()
    ne = newton_euler.derive(spec)
    k = ne.layout.q_names.index("l0.q_motor")
    assert all(e == 0 for e in ne.mass_matrix[k]) and all(row[k] == 0 for row in ne.mass_matrix)
    assert ne.forcing[k] == ne.symbols.u[k]
    compare(spec, seed=29)
    compare(spec, seed=31, joint_layer=True)


def test_unit_acceleration_mass_matrix_agrees():
    """The unit-acceleration passes give the composite-inertia mass matrix."""
    compare(chain_spec(("RP", "P", "R"), name="ne_unit"), seed=3, mass_matrix="unit", outputs=("M",))


# --------------------------------------------------------------------------
# Flexible links
# --------------------------------------------------------------------------

ALU = {"density": 2700.0, "youngs_modulus": 7.0e10, "shear_modulus": 2.6e10, "shear_coefficient": 0.8333}


def flexible_spec(name, beam="euler-bernoulli", tail="flexible", rotary=True, stiffening=True, modes=2,
                  hand=False, revolute=None, prismatic=None, payload=True, joint="RP"):
    """A flexible link (gravity, tilted collar, Kelvin–Voigt and air damping, payload), optionally
    with a rigid RP link on its deformed tip."""
    arm = {
        "name": "arm", "joint": joint,
        "offset": {"xyz": [0.05, -0.02, 0.3], "rpy": [0.08, -0.05, 0.4]},
        "revolute": revolute or {"mode": "free", "initial": 0.3},
        "length": 1.4, "front_length": 0.7, "beam": beam, "modes": modes, "tail": tail,
        "rotary_inertia": rotary, "stiffening": stiffening,
        "material": dict(ALU), "section": {"area": 7.5e-4, "Iy": 1.406e-7, "Iz": 5.0e-8},
        "damping": {"kelvin_voigt": 1e-3, "air": 0.1},
    }
    if "P" in joint:
        arm["prismatic"] = prismatic or {"mode": "free", "initial": 0.05}
    if payload:
        arm["payload"] = {"mass": 0.15, "inertia": [2e-5, 3e-5, 4e-5, 1e-6, -2e-6, 1.5e-6]}
    links = [arm]
    if hand:
        links.append({
            "name": "hand", "joint": "RP", "front_length": 0.2,
            "offset": {"xyz": [0.0, 0.01, 0.03], "rpy": [0.9, 0.2, 0.0]},
            "body": {"mass": 0.3, "com": [0.1, 0.02, -0.01], "inertia": [1e-3, 2e-3, 2.5e-3, 1e-4, 0.0, -2e-4]},
            "payload": {"mass": 0.1, "inertia": [1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0]},
        })
    return appell.Spec.from_dict({"name": name, "gravity": [0.0, 0.0, -9.81], "link": links})


FLEXIBLE = {
    "eb_flexible_tail": {},
    "eb_plain_no_rotary": {"rotary": False, "stiffening": False},
    "eb_rigid_tail": {"tail": "rigid"},
    "eb_no_tail_revolute": {"tail": "none", "joint": "R"},
    "eb_locked_slide": {"tail": "rigid", "prismatic": {"mode": "locked", "initial": 0.05}},
    "eb_prescribed": {"revolute": {"mode": "prescribed", "profile": "sine", "amplitude": 0.5, "frequency": 0.8},
                          "prismatic": {"mode": "prescribed", "profile": "cycloidal", "start": 0.0, "travel": 0.2,
                                     "duration": 1.0}},
    "tbt_flexible_tail": {"beam": "timoshenko"},
    "tbt_plain_rigid_tail": {"beam": "timoshenko", "tail": "rigid", "stiffening": False},
    "eb_no_payload_one_mode": {"modes": 1, "payload": False},
}


@pytest.mark.parametrize("which", sorted(FLEXIBLE))
def test_flexible_link_agrees(which):
    compare(flexible_spec(f"ne_{which}", **FLEXIBLE[which]), seed=sum(map(ord, which)), draws=3)


@pytest.mark.parametrize("beam", ["euler-bernoulli", "timoshenko"])
def test_rigid_link_on_a_flexible_tip_agrees(beam):
    compare(flexible_spec(f"ne_hand_{beam[:3]}", beam=beam, hand=True, modes=1), seed=17, draws=3)


def test_flexible_unit_acceleration_mass_matrix_agrees():
    compare(flexible_spec("ne_unit_flex", hand=True, modes=1), seed=19, mass_matrix="unit", draws=2, outputs=("M",))


# --------------------------------------------------------------------------
# Compiled
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_compiled_newton_euler_equals_lambdified_and_gibbs_appell(build_model):
    from appell.codegen import newton_euler

    spec = chain_spec(("RP", "R"), name="ne_compiled",
                      coordinates={1: {"revolute": {"mode": "prescribed", "profile": "sine", "amplitude": 0.4,
                                                    "frequency": 0.5}}}).validate()
    ne = appell.build(spec, formulation="newton-euler")
    ga = build_model(spec)
    assert ne.formulation == "newton-euler" and ga.formulation == "gibbs-appell"
    assert ne.q_names == ga.q_names and ne.param_names == ga.param_names
    eom = newton_euler.derive(spec)
    fns = eom.lambdify()
    rng = np.random.default_rng(23)
    n = len(ne.q_names)
    for _ in range(5):
        p = dict(zip(ne.param_names, random_param_vector(rng, spec, eom)))
        t = float(rng.uniform(-0.5, 2.0))
        q, qd, qdd, _ = random_motion(rng, ne.layout)
        x = np.array(q + qd)
        u = rng.normal(size=n)
        pr, pv = list(ne.prescribed(t)), list(ne.params(p))
        cases = [
            (ne.mass_matrix(t, x, p), ga.mass_matrix(t, x, p), fns["mass_matrix"](q, pr, pv)),
            (ne.forcing(t, x, p, u=u), ga.forcing(t, x, p, u=u), fns["forcing"](q, qd, pr, pv, list(u))),
            (ne.inverse_dynamics(t, x[:n], x[n:], np.array(qdd), p), ga.inverse_dynamics(t, x[:n], x[n:], np.array(qdd), p),
             fns["inverse_dynamics"](q, qd, qdd, pr, pv)),
            (ne.energy(t, x, p), ga.energy(t, x, p), fns["energy"](q, qd, pr, pv)),
            (ne.rhs(t, x, p, u=u), ga.rhs(t, x, p, u=u), None),
        ]
        for compiled, other, lam in cases:
            assert rel_err(compiled, other) < TOL
            if lam is not None:
                assert rel_err(compiled, np.array(lam, dtype=float)) < 1e-12
        pn, pg = ne.points(t, x, p), ga.points(t, x, p)
        for k in ne.point_names:
            assert rel_err(pn[k], pg[k]) < TOL


def test_every_joint_model_agrees():
    """Rotor inertia, flexible transmissions with backlash, friction of every kind: the shared joint
    layer on top of either formulation."""
    from test_joints import every_law_spec

    compare(every_law_spec(), seed=21, joint_layer=True)


def test_tip_load_and_constant_offsets_agree():
    spec = chain_spec(["RP", "R", "P"], name="loaded")
    spec.links[2].tip_load = appell.TipLoad(force=(1.0, -2.0, 0.5), moment=(0.3, 0.0, -0.4))
    spec.links[1].offset = appell.Offset(xyz=(0.1, 0.0, 0.2), rpy=(math.pi / 2, 0.0, 0.0), constant=True)
    from appell.codegen import gibbs_appell_4x4

    ga, ne = derive_both(spec)
    fg, fn, f4 = lambdify(ga), lambdify(ne), lambdify(gibbs_appell_4x4.derive(spec))
    p = [default_params(spec)[n] for n in ga.param_names]
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, qd, qdd, pr = random_motion(rng, ga.layout)
        for name, args in (("inverse_dynamics", (q, qd, qdd, pr, p)), ("forcing", (q, qd, pr, p, [0.0] * 4)),
                           ("mass_matrix", (q, pr, p)), ("reactions", (q, qd, qdd, pr, p))):
            assert rel_err(np.array(fn[name](*args)), np.array(fg[name](*args))) < TOL, name
            if name != "reactions":  # the 4x4 formulation does not give them
                assert rel_err(np.array(f4[name](*args)), np.array(fg[name](*args))) < TOL, name


def test_report_agreement():
    """Prints the worst relative differences seen by the tests above (run with ``-s``)."""
    for key, err in sorted(WORST.items()):
        print(f"NE vs GA worst relative difference {key:>7}: {err:.2e}")
    assert all(err < TOL for err in WORST.values())
