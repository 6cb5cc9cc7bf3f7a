"""The mass matrix of the default stiffening is positive definite wherever users go (rung 7, domain).

``stiffening = true`` is the consistent beam (``"consistent"``): the exact kinematic map in an
untruncated Gibbs function, so ``M`` is the Gram matrix of the map's Jacobian and positive definite
at every regular state by construction. These tests hold the compiled models to that, by a
Cholesky factorisation of ``M`` along modal rays out to 25 % tip deflection of every flexible section
(the largest deflection a user of an assumed-mode model reaches; the fraction is the tip's
transverse deflection over the section's current length):

* each section's first mode alone, in each bending plane;
* at least 8 random directions over all modal coordinates at once;

at 5, 10, ..., 25 %, on

* every shipped flexible example (Korayem's arm at its initial state and at the end pose of its own
  motion);
* a strip on a free revolute hub with no hub inertia at all (2, 4 and 6 modes), where the joint's
  effective inertia is only what the clamped modes cannot represent and where the second-order form
  turns indefinite at 0.16 % deflection;
* a free two-link flexible chain: an Euler–Bernoulli beam sliding through its ``RP`` joint with a
  flexible tail, carrying a Timoshenko link on a free revolute joint.

The states are never shrunk to make a case pass: every probe reaches 25 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import appell

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FRACTIONS = (0.05, 0.10, 0.15, 0.20, 0.25)
RANDOM_RAYS = 8
ALU = {"density": 2700.0, "youngs_modulus": 7.0e10, "shear_modulus": 2.6e10, "shear_coefficient": 0.8333}
STRIP = {"area": 4.0e-5, "Iy": 0.002 * 0.02**3 / 12, "Iz": 0.02 * 0.002**3 / 12}  # 20 x 2 mm, bends in y


def shipped_flexible_examples():
    out = []
    for path in sorted(EXAMPLES.glob("*.toml")):
        spec = appell.Spec.from_toml(path)
        if any(link.beam != "rigid" for link in spec.links):
            out.append(path.name)
    return out


def free_hub_spec(modes: int):
    return appell.Spec.from_dict({
        "name": f"pd_free_hub_{modes}", "gravity": [0.0, 0.0, 0.0],
        "link": [{"name": "beam", "joint": "R", "revolute": {"mode": "free"}, "length": 1.0, "front_length": 1.0,
                  "beam": "euler-bernoulli", "modes": modes, "tail": "none", "stiffening": True,
                  "material": dict(ALU), "section": dict(STRIP)}],
    })


def free_chain_spec():
    return appell.Spec.from_dict({
        "name": "pd_free_chain", "gravity": [0.0, 0.0, -9.81],
        "link": [
            {"name": "boom", "joint": "RP", "revolute": {"mode": "free"}, "prismatic": {"mode": "free"},
             "length": 0.9, "front_length": 0.5, "beam": "euler-bernoulli", "modes": 2, "tail": "flexible",
             "rotary_inertia": True, "stiffening": True, "material": dict(ALU),
             "section": {"area": 2.0e-4, "Iy": 6.67e-10, "Iz": 1.67e-10}},
            {"name": "forearm", "joint": "R", "revolute": {"mode": "free"},
             "offset": {"xyz": [0.0, 0.0, 0.02], "rpy": [0.3, 0.0, 0.0]},
             "length": 0.4, "front_length": 0.4, "beam": "timoshenko", "modes": 2, "tail": "none",
             "stiffening": True, "material": dict(ALU), "section": {"area": 1.5e-4, "Iy": 2.0e-10, "Iz": 1.1e-10},
             "payload": {"mass": 0.05, "inertia": [1e-6, 1e-6, 1e-6]}},
        ],
    })


def is_modal(name: str) -> bool:
    kind = name.rsplit(".", 1)[1].removeprefix("tail_")
    return kind[:1] in ("v", "w") and kind[1:].isdigit()


def sections(model):
    """``[(length of the section at x, [(deflection output, its modal coordinate names)]), ...]``."""
    out = []
    for link in model.spec.links:
        if link.beam == "rigid":
            continue
        n = link.name

        def front(x, n=n, link=link):
            eta = x[model.q_names.index(f"{n}.eta")] if f"{n}.eta" in model.q_names else 0.0
            return link.front_length + eta

        out.append((front, [f"{n}.tip_v", f"{n}.tip_w"], [f"{n}.v1", f"{n}.w1"]))
        if link.tail == "flexible":
            out.append((lambda x, n=n, link=link: link.length - front(x), [f"{n}.tail_tip_v", f"{n}.tail_tip_w"],
                        [f"{n}.tail_v1", f"{n}.tail_w1"]))
    return out


def deflection(model, x):
    """The largest tip deflection over every flexible section at ``x``, as a fraction of its length."""
    points = model.points(0.0, x)
    return max(abs(points[key]) / length(x) for length, keys, _ in sections(model) for key in keys)


def rays(model, rng):
    """Unit directions in the modal coordinates: each section's first modes alone, and random ones."""
    modal = [k for k, name in enumerate(model.q_names) if is_modal(name)]
    out = []
    for _, _, firsts in sections(model):
        for name in firsts:
            d = np.zeros(len(model.q_names))
            d[model.q_names.index(name)] = 1.0
            out.append((name, d))
    for k in range(RANDOM_RAYS):
        d = np.zeros(len(model.q_names))
        d[modal] = rng.normal(size=len(modal))
        out.append((f"random {k}", d / np.linalg.norm(d)))
    return out


def probe(model, q0, rng):
    """Cholesky of ``M`` along every ray at every fraction of :data:`FRACTIONS`; returns the smallest
    eigenvalue ratio met and the largest deflection reached."""
    n = len(model.q_names)
    worst, reached = np.inf, 0.0
    for label, d in rays(model, rng):
        x_unit = np.concatenate([q0 + d, np.zeros(n)])
        per_unit = deflection(model, x_unit)  # the tip deflections are linear in the modal coordinates
        assert per_unit > 0.0, label
        for fraction in FRACTIONS:
            x = np.concatenate([q0 + d * fraction / per_unit, np.zeros(n)])
            reached = max(reached, deflection(model, x))
            M = model.mass_matrix(0.0, x)
            assert np.abs(M - M.T).max() <= 1e-12 * np.abs(M).max()
            try:
                np.linalg.cholesky(M)
            except np.linalg.LinAlgError:
                lam = np.linalg.eigvalsh(M)
                pytest.fail(f"{model.spec.name}: M not positive definite along {label} at {fraction:.0%} tip deflection "
                            f"(eigenvalues {lam[:3]})")
            lam = np.linalg.eigvalsh(M)
            worst = min(worst, lam[0] / lam[-1])
    return worst, reached


@pytest.mark.parametrize("example", shipped_flexible_examples())
def test_shipped_flexible_examples_stay_positive_definite(build_model, example):
    model = build_model(appell.Spec.from_toml(EXAMPLES / example))
    rng = np.random.default_rng(sum(map(ord, example)))
    n = len(model.q_names)
    worst, reached = probe(model, model.x0[:n].copy(), rng)
    assert reached >= FRACTIONS[-1] * (1 - 1e-9) and worst > 0.0


def test_korayem_at_the_end_pose_of_its_motion_stays_positive_definite(build_model):
    spec = appell.Spec.from_toml(EXAMPLES / "korayem2017_two_link.toml")
    model = build_model(spec)
    run = appell.simulate(model, (0.0, spec.simulate.t_end), method="dopri5", rtol=1e-7, atol=1e-9)
    n = len(model.q_names)
    q_end = run.x[-1, :n].copy()
    modal = [k for k, name in enumerate(model.q_names) if is_modal(name)]
    q_end[modal] = 0.0  # the rays start from the undeformed arm in the end pose
    worst, reached = probe(model, q_end, np.random.default_rng(7))
    assert reached >= FRACTIONS[-1] * (1 - 1e-9) and worst > 0.0


# 6 modes in CI; 2 and 4 are the same check on smaller bases (two more compiled models)
@pytest.mark.parametrize("modes", [pytest.param(2, marks=pytest.mark.slow), pytest.param(4, marks=pytest.mark.slow), 6])
def test_free_hub_without_hub_inertia_stays_positive_definite(build_model, modes):
    model = build_model(free_hub_spec(modes))
    worst, reached = probe(model, np.zeros(len(model.q_names)), np.random.default_rng(modes))
    assert reached >= FRACTIONS[-1] * (1 - 1e-9) and worst > 0.0


def test_free_two_link_flexible_chain_stays_positive_definite(build_model):
    model = build_model(free_chain_spec())
    rng = np.random.default_rng(5)
    for _ in range(3):  # three poses: joint angles anywhere, the slide within its beam
        q0 = np.zeros(len(model.q_names))
        for name in ("boom.q", "forearm.q"):
            q0[model.q_names.index(name)] = rng.uniform(-np.pi, np.pi)
        q0[model.q_names.index("boom.eta")] = rng.uniform(-0.3, 0.3)
        worst, reached = probe(model, q0, rng)
        assert reached >= FRACTIONS[-1] * (1 - 1e-9) and worst > 0.0
