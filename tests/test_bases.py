"""Mode bases of flexible links (issue 25): clamped-loaded (the default), clamped-free, static-correction.

The references do not use :mod:`appell.shapes`: the tip-mass frequency equation of an Euler–Bernoulli
cantilever and its eigenfunctions in closed form, a Timoshenko finite-element beam with a tip mass
(:func:`test_flexible.timoshenko_fe`), the natural boundary conditions at a loaded tip, and the free
two-link chain's geometrically exact reference (Exudyn ANCF, stored in ``benchmarks/reference``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from test_flexible import ALU, STRIP, TBT_GAMMA, gauss, timoshenko_fe

import appell
from appell import shapes
from appell.shapes import ShapeFunctions, section_shapes, shape_param_value, tip_load
from benchmarks import free_motion

RHO_A = ALU["density"] * STRIP["area"]


def tip_mass_betas(mu, n):
    """The first ``n`` roots of ``1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0``."""
    f = lambda b: 1.0 + math.cos(b) * math.cosh(b) + mu * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))
    grid = np.linspace(0.05, (n + 1) * math.pi, 4000)
    values = [f(b) for b in grid]
    roots = [brentq(f, a, b, xtol=1e-15) for a, b, fa, fb in zip(grid, grid[1:], values, values[1:])
             if np.sign(fa) != np.sign(fb)]
    return roots[:n]


def tip_mass_mode(beta, xi, d=0):
    """``d``-th derivative of ``cosh - cos - sigma (sinh - sin)`` with ``phi''(1) = 0`` (the free moment),
    normalised to ``int phi^2 = 1``: the eigenfunction of the cantilever with a tip mass at root ``beta``."""
    s = (math.cosh(beta) + math.cos(beta)) / (math.sinh(beta) + math.sin(beta))

    def raw(x, k):
        x = beta * np.asarray(x, float)
        hyp = [(np.cosh(x), np.sinh(x)), (np.sinh(x), np.cosh(x))][k % 2]
        trig = [(np.cos(x), np.sin(x)), (-np.sin(x), np.cos(x)), (-np.cos(x), -np.sin(x)), (np.sin(x), -np.cos(x))][k % 4]
        return beta**k * (hyp[0] - trig[0] - s * (hyp[1] - trig[1]))

    x, w = gauss(200)
    return raw(xi, d) / math.sqrt(np.sum(w * raw(x, 0) ** 2))


def one_link(mass_ratio, modes=2, basis=None, beam="euler-bernoulli", section=STRIP):
    """A cantilever on a locked joint (1 m, the strip of test_flexible) carrying a payload of
    ``mass_ratio`` times its own mass (no inertia)."""
    link = {"name": "arm", "joint": "R", "revolute": {"mode": "locked", "initial": 0.0},
            "length": 1.0, "front_length": 1.0, "beam": beam, "modes": modes,
            "material": dict(ALU), "section": dict(section),
            "payload": {"mass": mass_ratio * RHO_A, "inertia": [0.0] * 6}}
    if basis is not None:
        link["basis"] = basis
    return appell.Spec.from_dict({"name": f"basis_{beam.replace('-', '_')}_{modes}", "gravity": [0.0, 0.0, 0.0],
                                  "link": [link]})


def in_plane(modes):
    iv = [k for k, n in enumerate(modes.names) if ".v" in n]
    return sorted(w for k, w in enumerate(modes.omega) if np.linalg.norm(modes.vectors[iv, k]) > 0.5 * np.linalg.norm(modes.vectors[:, k]))


# --------------------------------------------------------------------------
# The targets
# --------------------------------------------------------------------------


def test_tip_mass_equal_to_the_beam_two_modes(build_model):
    """A clamped beam with a tip mass equal to its own mass: with 2 modes in the default basis both
    frequencies within 1e-4 of the frequency equation (measured 3e-15 through the compiled model); the
    clamped–free basis is 1.9 % off on the second (and 1e-2 on the first)."""
    b = tip_mass_betas(1.0, 2)
    ref = np.array(b) ** 2 * math.sqrt(ALU["youngs_modulus"] * STRIP["Iz"] / (RHO_A * 1.0**4))
    errors = {}
    for basis in (None, "clamped-free"):
        model = build_model(one_link(1.0, 2, basis))
        errors[basis] = np.abs(np.array(in_plane(model.modes(0.0, model.x0))[:2]) / ref - 1.0)
    assert errors[None].max() < 1e-4, errors
    assert errors["clamped-free"].max() > 1e-2, errors  # what the default fixes


def test_free_chain_four_modes_meets_the_target(build_model):
    """The free two-link chain of issue 25 in the linear regime, 4 modes per direction, against the converged
    exact-beam reference: angles <= 0.5 %, tips <= 1.0 % of the peak (measured 0.016 / 0.010 / 0.065 /
    0.237 %); clamped–free on the same compiled model 1.64 / 0.59 / 6.8 / 13.3 %."""
    ref = free_motion.free_chain_reference("linear")
    spec = free_motion.free_chain_spec(ref["meta"]["case"], 4, False)
    assert [link.basis for link in spec.links] == ["clamped-loaded"] * 2
    dev = free_motion.run_free_chain(build_model(spec), ref)["dev"]
    assert max(dev["theta1"], dev["theta2"]) <= 0.5, dev
    assert max(dev["tip1_v"], dev["tip2_v"]) <= 1.0, dev
    data = spec.to_dict()
    for link in data["link"]:
        link["basis"] = "clamped-free"
    old = free_motion.run_free_chain(build_model(appell.Spec.from_dict(data)), ref)["dev"]
    for key in free_motion.CHAIN_OUTPUTS:
        assert old[key] > 10 * dev[key], (key, old, dev)


# --------------------------------------------------------------------------
# The bases against closed forms
# --------------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.2, 1.0, 5.0])
def test_loaded_modes_are_the_closed_form_tip_mass_modes(mu):
    """Euler–Bernoulli with a tip mass: the clamped-loaded functions are the eigenfunctions in closed form
    (to 1e-10 of their size, every derivative to the third; measured 1e-15 ... 6e-12) and their
    frequencies the frequency equation's (1e-13)."""
    n = 4
    sf = ShapeFunctions("euler-bernoulli", n, basis="clamped-loaded", load=(mu, 0.0))
    betas = tip_mass_betas(mu, n)
    x, _ = gauss(97)
    for j, b in enumerate(betas, start=1):
        assert abs(sf.eb.omega_nondim(j) / b**2 - 1.0) < 1e-13, (mu, j)
        for d in range(4):
            ours, ref = sf("phi", j, d, x), tip_mass_mode(b, x, d)
            assert np.abs(ours - np.sign(np.dot(ours, ref)) * ref).max() < 1e-10 * b**d, (mu, j, d)


def test_loaded_modes_meet_the_natural_tip_conditions():
    """The loaded tip's conditions, with a rotary inertia too, to 1e-12 of the terms' size. Euler–Bernoulli:
    ``phi''(1) = lambda iota phi'(1)``, ``phi'''(1) = -lambda mu phi(1)`` with ``lambda = beta^4``.
    Timoshenko: ``chi'(1) = lambda iota chi(1)``, ``(s^2/gamma)(phi'(1) - chi(1)) = lambda mu phi(1)`` with
    ``lambda = b^2``; both clamped (``phi(0) = chi(0) = 0`` to 1e-13)."""
    mu, iota = 0.7, 0.02
    eb = ShapeFunctions("euler-bernoulli", 3, basis="clamped-loaded", load=(mu, iota))
    for j in (1, 2, 3):
        lam = eb.eb.omega_nondim(j) ** 2
        f = [float(eb("phi", j, d, 1.0)) for d in range(4)]
        assert abs(f[2] - lam * iota * f[1]) < 1e-12 * abs(lam * iota * f[1]), (j, f)
        assert abs(f[3] + lam * mu * f[0]) < 1e-12 * abs(lam * mu * f[0]), (j, f)
        assert abs(float(eb("phi", j, 0, 0.0))) < 1e-13 and abs(float(eb("phi", j, 1, 0.0))) < 1e-12
    s, gamma = 25.0, TBT_GAMMA
    tbt = ShapeFunctions("timoshenko", 3, s, gamma, basis="clamped-loaded", load=(mu, iota))
    for j in (1, 2, 3):
        lam = tbt.tbt.omega_nondim(j) ** 2
        phi, dphi = float(tbt("phi", j, 0, 1.0)), float(tbt("phi", j, 1, 1.0))
        chi, dchi = float(tbt("chi", j, 0, 1.0)), float(tbt("chi", j, 1, 1.0))
        assert abs(dchi - lam * iota * chi) < 1e-12 * abs(lam * iota * chi), j
        assert abs(s**2 / gamma * (dphi - chi) - lam * mu * phi) < 1e-12 * abs(lam * mu * phi), j
        assert abs(float(tbt("phi", j, 0, 0.0))) < 1e-13 and abs(float(tbt("chi", j, 0, 0.0))) < 1e-13


def test_slender_timoshenko_modes_keep_their_clamp():
    """The higher clamped–free Timoshenko modes of a slender beam (L/r = 857, the 12 below 1300) stay
    clamped to 1e-12 and normalised to 1e-13 (written with cosh and sinh, the 7th missed phi(0) = 0 by 3e-5
    and the 11th by 1.5)."""
    tbt = shapes.TimoshenkoShapes(857.3, 3.23, 12)
    x, w = shapes._gauss()
    for j in range(1, 13):
        assert abs(float(tbt.shape("phi", j, 0, 0.0))) < 1e-12 and abs(float(tbt.shape("chi", j, 0, 0.0))) < 1e-12
        assert abs(np.sum(w * tbt.shape("phi", j, 0, x) ** 2) - 1.0) < 1e-13


def test_timoshenko_tip_mass_two_modes_against_finite_elements(build_model):
    """A stubby Timoshenko cantilever (L/r = 20) with a tip mass equal to its own: 2 modes in the default
    basis give the first two frequencies of a finite-element beam within 1e-4 (the FE reference's own
    accuracy is 1e-6)."""
    L = 1.0
    r = L / 20.0
    area = STRIP["area"]
    section = {"area": area, "Iy": area * r**2, "Iz": area * r**2}
    spec = one_link(1.0, 2, None, "timoshenko", section)
    model = build_model(spec)
    E, G = ALU["youngs_modulus"], ALU["shear_modulus"]
    ref = timoshenko_fe(L, RHO_A, ALU["density"] * area * r**2, E * area * r**2, ALU["shear_coefficient"] * G * area,
                        n_el=400, tip_mass=RHO_A * L, count=2)
    ours = np.array(in_plane(model.modes(0.0, model.x0))[:2])
    assert np.abs(ours / ref - 1.0).max() < 1e-4, (ours, ref)


def test_a_bare_tip_keeps_the_clamped_free_modes():
    """Nothing on the tip: the default basis's shape integrals are the clamped–free ones bit for bit, so
    ``model.modes`` and every clamped–free frequency check stay exact."""
    spec = one_link(0.0, 3)
    spec.links[0].payload = None
    cf = one_link(0.0, 3, "clamped-free")
    cf.links[0].payload = None
    assert tip_load(spec, spec.links[0]) == (0.0, 0.0)
    assert section_shapes(spec, spec.links[0]).basis == "clamped-free"
    for key in ("int[phi1*phi2]", "int[phi2''*phi2'']", "at1[phi3']", "int[xi^1*phi1*H2_3]"):
        name = f"arm.front.{key}"
        assert shape_param_value(spec, name) == shape_param_value(cf, name)


@pytest.mark.parametrize("beam", ["euler-bernoulli", "timoshenko"])
def test_static_correction_holds_the_modes_and_the_static_shapes(beam):
    """Static correction with 4 functions: the first two are the clamped–free modes (1e-13), the unit
    tip-force and tip-moment deflections lie in the space (residual 1e-10 of their size), and the basis
    is orthogonal in the bare beam's mass and stiffness."""
    s, gamma = (30.0, TBT_GAMMA) if beam == "timoshenko" else (None, None)
    sc = ShapeFunctions(beam, 4, s, gamma, basis="static-correction")
    cf = ShapeFunctions(beam, 4, s, gamma)
    x, w = shapes._gauss()
    for j in (1, 2):
        assert np.abs(sc("phi", j, 0, x) - cf("phi", j, 0, x)).max() < 1e-13
    basis = np.array([sc("phi", j, 0, x) for j in range(1, 5)])
    g = 0.0 if beam == "euler-bernoulli" else gamma / s**2
    for static in (x**2 / 2 - x**3 / 6 + g * x, x**2 / 2):  # the tip force's (with its shear) and moment's
        coef = np.linalg.lstsq(basis.T * np.sqrt(w)[:, None], static * np.sqrt(w), rcond=None)[0]
        assert np.abs(coef @ basis - static).max() < 1e-10 * np.abs(static).max()
    mass, stiff = sc.ritz.gram(np.eye(4))
    scale = np.sqrt(np.outer(np.diag(stiff), np.diag(stiff)))
    assert np.abs(stiff / scale - np.eye(4)).max() < 1e-9
    scale = np.sqrt(np.outer(np.diag(mass), np.diag(mass)))
    assert np.abs(mass / scale - np.eye(4)).max() < 1e-9


# --------------------------------------------------------------------------
# What a tip carries
# --------------------------------------------------------------------------


def test_tip_load_counts_the_outboard_mass_and_the_inertia_that_turns_with_the_tip():
    """Link 1 carries a payload (0.2 kg, 1e-3 kg m^2) and link 2 (a 0.5 kg rigid body on a locked joint,
    its com 0.3 m out along x, 2e-3 kg m^2 about it) and link 3 on a free revolute (1 kg, not turning with
    the tip): ``mu = (0.2 + 0.5 + 1) / (rho A l)``, ``iota = (1e-3 + 2e-3 + 0.5 * 0.3^2 / 2 ... )`` as below."""
    beam = {"beam": "euler-bernoulli", "modes": 2, "length": 0.8, "front_length": 0.8, "material": dict(ALU),
            "section": dict(STRIP)}
    spec = appell.Spec.from_dict({"name": "tipload", "link": [
        {"name": "a", "joint": "R", **beam, "payload": {"mass": 0.2, "inertia": [1e-3, 1e-3, 1e-3, 0, 0, 0]}},
        {"name": "b", "joint": "R", "revolute": {"mode": "locked"}, "length": 0.4, "front_length": 0.4,
         "offset": {"xyz": [0.1, 0.0, 0.0]},
         "body": {"mass": 0.5, "com": [0.3, 0.0, 0.0], "inertia": [2e-3, 2e-3, 2e-3, 0, 0, 0]}},
        {"name": "c", "joint": "R", "body": {"mass": 1.0, "com": [0.1, 0.0, 0.0]}},
    ]})
    mu, iota = tip_load(spec, spec.links[0])
    rho_a_l = RHO_A * 0.8
    assert math.isclose(mu, (0.2 + 0.5 + 1.0) / rho_a_l, rel_tol=1e-14)
    d = 0.1 + 0.3  # link b's com from link a's tip, along x: it adds m d^2 about y and about z
    assert math.isclose(iota, (1e-3 + 2e-3 + 0.5 * d**2) / (rho_a_l * 0.8**2), rel_tol=1e-12)


def test_the_stored_convergence_study_supports_the_default():
    """``benchmarks/results/convergence.json`` (``python -m benchmarks.convergence``): the default basis meets
    the chain's 4-mode target and the tip mass's 2-mode one, and is two orders of magnitude closer than
    clamped–free on the Korayem arm at 4 modes; the Korayem reference is converged (the 6-mode
    static-correction solution within 0.01 % of it)."""
    import json

    results = json.loads((free_motion.RESULTS / "convergence.json").read_text())
    rows = {(r["case"], r["basis"], r["modes"]): r for r in results["chain"] + results["korayem"]}
    chain = rows["chain", "clamped-loaded", 4]["dev"]
    assert max(chain["theta1"], chain["theta2"]) <= 0.5 and max(chain["tip1_v"], chain["tip2_v"]) <= 1.0
    for r in results["tip_mass"]:
        if r["basis"] == "clamped-loaded":
            assert max(map(abs, r["error"])) < 1e-10, r
    loaded, free = rows["korayem", "clamped-loaded", 4]["dev"], rows["korayem", "clamped-free", 4]["dev"]
    for key in loaded:
        assert loaded[key] < 0.02 * free[key], (key, loaded, free)
    assert max(rows["korayem", "static-correction", 6]["dev"].values()) < 0.01
