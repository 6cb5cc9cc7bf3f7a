"""The compiled model: against lambdified sympy, against itself, and with
prescribed and locked coordinates.

- the generated C equals ``EquationsOfMotion.lambdify()`` (all five functions);
- inverse dynamics undoes ``rhs``; the mass matrix is symmetric positive definite;
- prescribed coordinates move with their profiles' exact values, checked
  against Pinocchio's RNEA, also for a model with no free coordinate at all;
- a locked coordinate acts as a fixed joint: the same chain without that joint,
  its offset turned (revolute) or its front length and centre of mass moved
  (prismatic) by the locked value, has the same dynamics.
"""

import math

import numpy as np
import pytest

from conftest import (
    ROTATION_KEYS,
    PinChain,
    chain_spec,
    full_params,
    random_params,
    random_state,
    rel_err,
    rot_z,
)

TOL = 1e-12

SINE = {"mode": "prescribed", "profile": "sine", "amplitude": 0.2, "frequency": 0.7, "phase": 0.3, "offset": 0.1}
CYCLOIDAL = {"mode": "prescribed", "profile": "cycloidal", "start": 0.2, "travel": 1.0, "duration": 1.5}
QUINTIC = {"mode": "prescribed", "profile": "quintic", "start": 0.1, "travel": -1.2, "duration": 0.8}
SLIDE = {"mode": "prescribed", "profile": "cycloidal", "start": -0.1, "travel": 0.4, "duration": 1.0}
SWING = {"mode": "prescribed", "profile": "sine", "amplitude": 0.5, "frequency": 0.8, "phase": 0.2, "offset": 0.1}
REACH = {"mode": "prescribed", "profile": "quintic", "start": 0.05, "travel": 0.3, "duration": 1.2}
LOCK_Q, LOCK_ETA = 0.4, 0.15

# times before, during and after the profiles' motions
TIMES = (-0.1, 0.0, 0.2, 0.45, 0.9, 1.3, 1.7)


def mixed2():
    """RP + RP: l0.eta prescribed (sine), l1.eta locked."""
    return chain_spec(("RP", "RP"), name="mixed2",
                      coordinates={0: {"prismatic": SINE}, 1: {"prismatic": {"mode": "locked", "initial": 0.25}}})


def mixed3():
    """R + RP + RP: l0.q prescribed (cycloidal), l1.q and l2.eta locked."""
    return chain_spec(("R", "RP", "RP"), name="mixed3", coordinates={
        0: {"revolute": CYCLOIDAL},
        1: {"revolute": {"mode": "locked", "initial": LOCK_Q}},
        2: {"prismatic": {"mode": "locked", "initial": LOCK_ETA}},
    })


def mixed3_without_locked_joints():
    """mixed3 with the locked joint parts removed: R + P + R."""
    return chain_spec(("R", "P", "R"), name="mixed3", coordinates={0: {"revolute": CYCLOIDAL}})


def all_prescribed():
    """R + P + RP with every coordinate prescribed (quintic, cycloidal, sine, quintic)."""
    return chain_spec(("R", "P", "RP"), name="driven3",
                      coordinates={0: {"revolute": QUINTIC}, 1: {"prismatic": SLIDE},
                                   2: {"revolute": SWING, "prismatic": REACH}})


MIXED = {"mixed2": mixed2, "mixed3": mixed3}


def exact_profile(d, t):
    """Value, rate and acceleration of a coordinate table at ``t``, written out here."""
    if d["mode"] == "locked":
        return d["initial"], 0.0, 0.0
    kind = d["profile"]
    if kind == "sine":
        w = 2 * math.pi * d["frequency"]
        arg = w * t + d["phase"]
        A = d["amplitude"]
        return d["offset"] + A * math.sin(arg), A * w * math.cos(arg), -A * w * w * math.sin(arg)
    s, h, T = d["start"], d["travel"], d["duration"]
    if t <= 0:
        return s, 0.0, 0.0
    if t >= T:
        return s + h, 0.0, 0.0
    tau = t / T
    if kind == "cycloidal":
        a = 2 * math.pi * tau
        return (s + h * (tau - math.sin(a) / (2 * math.pi)), h / T * (1 - math.cos(a)),
                h / T**2 * 2 * math.pi * math.sin(a))
    if kind == "quintic":
        return (s + h * (10 * tau**3 - 15 * tau**4 + 6 * tau**5), h / T * (30 * tau**2 - 60 * tau**3 + 30 * tau**4),
                h / T**2 * (60 * tau - 180 * tau**2 + 120 * tau**3))
    raise ValueError(kind)


def non_free_tables(spec):
    """``{name: coordinate table}`` of the prescribed and locked coordinates of ``spec``."""
    out = {}
    d = spec.to_dict()
    for i, kind, c in spec.coordinates():
        if c.mode != "free":
            out[f"{spec.links[i].name}.{kind}"] = d["link"][i]["revolute" if kind == "q" else "prismatic"]
    return out


def full_motion(model, t, x, qdd_free):
    """Positions, rates and accelerations of every coordinate by name (free from ``x``, others exact)."""
    n = len(model.q_names)
    q = dict(zip(model.q_names, x[:n]))
    v = dict(zip(model.q_names, x[n:]))
    a = dict(zip(model.q_names, qdd_free))
    for name, table in non_free_tables(model.spec).items():
        q[name], v[name], a[name] = exact_profile(table, t)
    return q, v, a


def cases(build_model, make_spec, seed, draws=3, states=3):
    """``(rng, model, p, t, x)`` over random parameters, states and TIMES."""
    model = build_model(make_spec())
    rng = np.random.default_rng(seed)
    for _ in range(draws):
        p = random_params(rng, model)
        for _ in range(states):
            yield rng, model, p, float(rng.choice(TIMES)), random_state(rng, model)


# --------------------------------------------------------------------------
# compiled == lambdified
# --------------------------------------------------------------------------


@pytest.mark.parametrize("which", sorted(MIXED))
def test_compiled_functions_equal_lambdified_sympy(build_model, which):
    from appell.codegen import derive

    model = build_model(MIXED[which]())
    fns = derive(model.spec).lambdify()
    n = len(model.q_names)
    for rng, model, p, t, x in cases(build_model, MIXED[which], seed=1):
        q, qd = list(x[:n]), list(x[n:])
        pr, pv = list(model.prescribed(t)), list(model.params(p))
        u = rng.normal(size=n)
        qdd = rng.normal(size=n)
        assert rel_err(model.mass_matrix(t, x, p), np.array(fns["mass_matrix"](q, pr, pv), dtype=float)) < TOL
        assert rel_err(model.forcing(t, x, p, u=u), fns["forcing"](q, qd, pr, pv, list(u))) < TOL
        assert rel_err(model.inverse_dynamics(t, x[:n], x[n:], qdd, p),
                       fns["inverse_dynamics"](q, qd, list(qdd), pr, pv)) < TOL
        assert rel_err(model.energy(t, x, p), fns["energy"](q, qd, pr, pv)) < TOL
        points = model.points(t, x, p)
        flat = np.concatenate([points[k] for k in model.point_names])
        assert rel_err(flat, fns["points"](q, pr, pv)) < TOL


# --------------------------------------------------------------------------
# consistency of the compiled functions
# --------------------------------------------------------------------------


@pytest.mark.parametrize("which", sorted(MIXED))
def test_inverse_dynamics_of_rhs_accelerations_returns_the_inputs(build_model, which):
    for rng, model, p, t, x in cases(build_model, MIXED[which], seed=2):
        n = len(model.q_names)
        u = rng.normal(size=n) * 3.0
        qdd = model.rhs(t, x, p, u=u)[n:]
        assert np.array_equal(model.rhs(t, x, p, u=u)[:n], x[n:])
        tau = model.inverse_dynamics(t, x[:n], x[n:], qdd, p)
        assert len(tau) == len(model.effort_names)
        assert rel_err(tau[:n], u) < 1e-10


@pytest.mark.parametrize("which", ["mixed2", "mixed3", "chain8"])
def test_mass_matrix_is_symmetric_positive_definite(build_model, which):
    make = MIXED.get(which) or (lambda: chain_spec(("RP", "R", "P", "RP", "R", "P", "R", "RP")))
    model = build_model(make())
    rng = np.random.default_rng(3)
    for k in range(50):
        if k % 10 == 0:
            p = random_params(rng, model)
        t = float(rng.choice(TIMES))
        M = model.mass_matrix(t, random_state(rng, model), p)
        assert np.abs(M - M.T).max() <= 1e-14 * np.abs(M).max()
        assert np.linalg.eigvalsh(M).min() > 0.0
        np.linalg.cholesky(M)


# --------------------------------------------------------------------------
# prescribed and locked coordinates against Pinocchio
# --------------------------------------------------------------------------


@pytest.mark.parametrize("which", sorted(MIXED))
def test_prescribed_and_locked_coordinates_match_pinocchio(build_model, which):
    """With the non-free coordinates at their exact profile values, ``M`` is the free block of
    CRBA, ``f = u - rnea(q, v, [0, a_prescribed])`` on the free rows, and inverse dynamics is
    RNEA for every coordinate (the efforts that realise prescribed and locked ones too)."""
    pytest.importorskip("pinocchio")
    for rng, model, p, t, x in cases(build_model, MIXED[which], seed=4):
        n = len(model.q_names)
        chain = PinChain(model.spec, full_params(model, p))
        free = [chain.index[k] for k in model.q_names]
        effort = [chain.index[k] for k in model.effort_names]
        qdd = rng.normal(size=n)
        u = rng.normal(size=n)
        q, v, a = (chain.vector(d) for d in full_motion(model, t, x, qdd))
        assert rel_err(model.prescribed(t), np.concatenate(
            [[exact_profile(tb, t)[k] for tb in non_free_tables(model.spec).values()] for k in range(3)])) < 1e-14
        assert rel_err(model.mass_matrix(t, x, p), chain.crba(q)[np.ix_(free, free)]) < 1e-10
        a_bias = a.copy()
        a_bias[free] = 0.0
        assert rel_err(model.forcing(t, x, p, u=u), u - chain.rnea(q, v, a_bias)[free]) < 1e-10
        assert rel_err(model.inverse_dynamics(t, x[:n], x[n:], qdd, p), chain.rnea(q, v, a)[effort]) < 1e-10


def test_all_prescribed_inverse_dynamics_realises_the_profiles(build_model):
    """No free coordinate: inverse dynamics at ``t`` equals RNEA at the profiles' exact values."""
    pytest.importorskip("pinocchio")
    model = build_model(all_prescribed())
    assert model.q_names == [] and len(model.effort_names) == 4
    rng = np.random.default_rng(5)
    empty = np.zeros(0)
    tables = non_free_tables(model.spec)
    moving = 0
    for _ in range(3):
        p = random_params(rng, model)
        chain = PinChain(model.spec, full_params(model, p))
        effort = [chain.index[k] for k in model.effort_names]
        for t in TIMES + (0.6, 1.1):
            exact = {name: exact_profile(tb, t) for name, tb in tables.items()}
            q, v, a = (chain.vector({k: e[i] for k, e in exact.items()}) for i in range(3))
            moving += bool(np.any(a != 0.0))
            tau = model.inverse_dynamics(t, empty, empty, empty, p)
            assert rel_err(tau, chain.rnea(q, v, a)[effort]) < 1e-10, t
            points = model.points(t, empty, p)
            for name, ref in chain.points(q).items():
                assert np.linalg.norm(points[name] - ref) <= 1e-12 * (1 + np.linalg.norm(ref)), (t, name)
            T, V = model.energy(t, empty, p)
            assert rel_err([T, V], chain.energy(q, v)) < 1e-12
    assert moving > 10


def test_locked_coordinates_behave_as_fixed_joints(build_model):
    """mixed3 (l1.q locked at LOCK_Q, l2.eta locked at LOCK_ETA) against R + P + R with
    ``R_off(l1) <- R_off(l1) Rz(LOCK_Q)``, ``l0(l2) += LOCK_ETA`` and ``com_x(l2) += LOCK_ETA``."""
    locked = build_model(mixed3())
    fixed = build_model(mixed3_without_locked_joints())
    assert locked.q_names == fixed.q_names == ["l1.eta", "l2.q"]
    assert set(locked.effort_names) - set(fixed.effort_names) == {"l1.q", "l2.eta"}
    common = [k for k in locked.effort_names if k in fixed.effort_names]
    rng = np.random.default_rng(6)
    n = len(locked.q_names)
    for _ in range(3):
        p = random_params(rng, locked)
        pf = {k: v for k, v in p.items() if k in fixed.param_names}
        R = np.array([[p[f"l1.offset_R{i}{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)]) @ rot_z(LOCK_Q)
        pf.update({f"l1.offset_{k}": float(R[i, j]) for (i, j), k in zip(np.ndindex(3, 3), ROTATION_KEYS)})
        pf["l2.front_length"] = p["l2.front_length"] + LOCK_ETA
        pf["l2.com_x"] = p["l2.com_x"] + LOCK_ETA
        assert set(pf) == set(fixed.param_names)
        for _ in range(4):
            t = float(rng.choice(TIMES))
            x = random_state(rng, locked)
            u = rng.normal(size=n)
            qdd = rng.normal(size=n)
            assert rel_err(locked.mass_matrix(t, x, p), fixed.mass_matrix(t, x, pf)) < 1e-12
            assert rel_err(locked.forcing(t, x, p, u=u), fixed.forcing(t, x, pf, u=u)) < 1e-12
            assert rel_err(locked.rhs(t, x, p, u=u), fixed.rhs(t, x, pf, u=u)) < 1e-12
            assert rel_err(locked.energy(t, x, p), fixed.energy(t, x, pf)) < 1e-12
            tl = dict(zip(locked.effort_names, locked.inverse_dynamics(t, x[:n], x[n:], qdd, p)))
            tf = dict(zip(fixed.effort_names, fixed.inverse_dynamics(t, x[:n], x[n:], qdd, pf)))
            assert rel_err([tl[k] for k in common], [tf[k] for k in common]) < 1e-12
            pl, pfx = locked.points(t, x, p), fixed.points(t, x, pf)
            for name in ("l0.tip", "l1.collar", "l1.tip", "l2.collar", "l2.tip"):
                assert np.linalg.norm(pl[name] - pfx[name]) <= 1e-12 * (1 + np.linalg.norm(pfx[name])), name


def test_locked_values_change_the_dynamics(build_model):
    """Guards the comparison above: the locked values are not ignored."""
    base = build_model(mixed3())
    other_spec = mixed3()
    other_spec.links[1].revolute.initial = LOCK_Q + 0.5
    other_spec.links[2].prismatic.initial = LOCK_ETA + 0.2
    other = build_model(other_spec.validate())
    assert other.prescribed_names == base.prescribed_names
    rng = np.random.default_rng(7)
    p = random_params(rng, base)
    x = random_state(rng, base)
    u = np.zeros(len(base.q_names))
    # the l1.q lock turns the outboard links as a whole: gravity and the l0 motion feel it
    assert rel_err(base.forcing(0.3, x, p, u=u), other.forcing(0.3, x, p, u=u)) > 1e-3
    # the l2.eta lock moves l2's mass along its axis
    assert rel_err(base.mass_matrix(0.3, x, p), other.mass_matrix(0.3, x, p)) > 1e-3
    assert rel_err(base.points(0.3, x, p)["l2.tip"], other.points(0.3, x, p)["l2.tip"]) > 1e-3
