"""Joint models of seed 001 and the C drive: transmissions, backlash, friction, controllers.

Each law is checked against physics that does not use appell's derivation: the
two-inertia frequency, energy conservation through a backlash gap, the
Coulomb deceleration ``F_c / m``, the power balance with every dissipative
law on, tracking by computed torque; and the compiled code against the
lambdified sympy expressions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import appell
from appell.codegen import derive
from appell.drive import pack_profile

from conftest import rel_err

HALF_PI = math.pi / 2


def _body(mass, Izz, com=(0.0, 0.0, 0.0)):
    return {"mass": mass, "com": list(com), "inertia": [Izz, Izz, Izz, 0.0, 0.0, 0.0]}


def _spec(links, name, gravity=(0.0, 0.0, 0.0), controllers=()):
    d = {"name": name, "gravity": list(gravity), "link": links}
    if controllers:
        d["controller"] = list(controllers)
    return appell.Spec.from_dict(d)


def drum_spec(transmission, revolute=None, name="drum"):
    """One rigid disc of inertia 0.2 kg m^2 on a revolute joint, driven through ``transmission``."""
    link = {"name": "drum", "joint": "R", "body": _body(1.0, 0.2), "transmission": {"revolute": transmission}}
    if revolute is not None:
        link["revolute"] = revolute
    return _spec([link], name)


def every_law_spec(gravity=(0.0, 0.0, -9.81)):
    """Two links with every joint law: flexible revolute transmissions (one with backlash and
    inner stiffness), a rigid prismatic transmission, regularised and exact friction on
    joint and motor sides, an input torque, and gravity."""
    return _spec([
        {"name": "a", "joint": "R", "offset": {"rpy": [HALF_PI, 0.0, 0.0]}, "length": 0.5,
         "body": {"mass": 2.0, "com": [0.25, 0.01, 0.0], "inertia": [0.01, 0.05, 0.06, 0.001, 0.0, 0.0]},
         "revolute": {"initial": 0.2, "initial_rate": 0.5, "torque": {"profile": "sine", "amplitude": 2.0,
                                                                     "frequency": 1.5}},
         "transmission": {"revolute": {"stiffness": 800.0, "damping": 0.3, "rotor_inertia": 2e-4,
                                       "gear_ratio": 30.0, "motor_initial": 0.21, "motor_initial_rate": 0.3,
                                       "backlash": {"half_width": 0.004, "stiffness": 40.0}}},
         "friction": {"revolute": {"coulomb": 0.4, "static": 0.6, "stribeck_velocity": 0.05, "exponent": 1.5,
                                   "viscous": 0.05, "side": "motor", "regularization": 0.01}}},
        {"name": "b", "joint": "RP", "offset": {"xyz": [0.5, 0.0, 0.0]}, "length": 0.6,
         "body": {"mass": 1.0, "com": [0.3, 0.0, 0.0], "inertia": [0.004, 0.03, 0.03, 0.0, 0.0, 0.0]},
         "revolute": {"initial": -0.3, "initial_rate": -0.4},
         "prismatic": {"initial": 0.05, "initial_rate": 0.2, "force": {"profile": "constant", "value": 3.0}},
         "transmission": {"revolute": {"stiffness": 300.0, "damping": 0.1, "rotor_inertia": 1e-4,
                                       "gear_ratio": 20.0},
                          "prismatic": {"rotor_inertia": 1e-5, "gear_ratio": 200.0}},
         "friction": {"revolute": {"coulomb": 0.2, "viscous": 0.02, "regularization": 0.02},
                      "prismatic": {"coulomb": 1.5, "static": 2.0, "viscous": 0.5, "regularization": 0.0}}},
    ], "every_law", gravity)


# --------------------------------------------------------------------------
# Flexible transmission
# --------------------------------------------------------------------------


def test_two_inertia_frequency(build_model):
    """Free motor against a free link: omega = sqrt(K (1/I_m + 1/I_l)); locked link: sqrt(K/I_m)."""
    K, J_r, n, I_l = 500.0, 3e-4, 10.0, 0.2
    I_m = n * n * J_r
    tr = {"stiffness": K, "rotor_inertia": J_r, "gear_ratio": n}
    free = build_model(drum_spec(tr))
    assert free.q_names == ["drum.q", "drum.q_motor"]
    omega = free.modes(0.0, np.zeros(4)).omega
    assert abs(omega[0]) < 1e-3  # the rigid rotation of both
    assert rel_err(omega[1], math.sqrt(K * (1 / I_m + 1 / I_l))) < 1e-6
    locked = build_model(drum_spec(tr, {"mode": "locked", "initial": 0.3}, "drum_locked"))
    assert locked.q_names == ["drum.q_motor"]
    assert rel_err(locked.modes(0.0, np.array([0.3, 0.0])).omega[0], math.sqrt(K / I_m)) < 1e-6


def test_motor_takes_the_joint_input_and_starts_unloaded(build_model):
    spec = drum_spec({"stiffness": 500.0, "rotor_inertia": 3e-4, "gear_ratio": 10.0},
                     {"initial": 0.4, "initial_rate": 1.0, "torque": {"profile": "constant", "value": 2.5}})
    model = build_model(spec)
    assert model.x0.tolist() == [0.4, 0.4, 1.0, 1.0]
    assert model.inputs(0.0).tolist() == [0.0, 2.5]
    assert model.with_inputs({"drum.q": 1.5}).inputs(0.0).tolist() == [0.0, 1.5]
    assert model.inputs(0.0, {"drum.q": 1.5}).tolist() == [0.0, 1.5]  # by name: on the motor, as in the spec
    x = model.x0 + [0.0, 0.01, 0.0, 0.0]
    assert rel_err(model.rhs(0.0, x, u={"drum.q": 1.5}), model.with_inputs({"drum.q": 1.5}).rhs(0.0, x)) < 1e-15
    assert model.joint_forces(0.0, model.x0) == {"drum.q.transmission": 0.0}


# --------------------------------------------------------------------------
# Backlash
# --------------------------------------------------------------------------


BACKLASH = {"stiffness": 2000.0, "rotor_inertia": 1e-3, "gear_ratio": 5.0, "backlash": {"half_width": 0.02}}


def test_backlash_dead_zone_characteristic(build_model):
    """No torque inside the gap, K (|delta| - alpha) beyond it; with k_b, k_b delta inside."""
    K, alpha = 2000.0, 0.02
    model = build_model(drum_spec(BACKLASH, name="backlash"))
    for delta in (-0.019, -0.005, 0.0, 0.01, 0.0199):
        assert model.joint_forces(0.0, [0.1, 0.1 + delta, 0.0, 0.0])["drum.q.transmission"] == 0.0
    for delta in (0.025, -0.05, 0.3):
        expected = K * (delta - math.copysign(alpha, delta))
        assert rel_err(model.joint_forces(0.0, [0.0, delta, 0.0, 0.0])["drum.q.transmission"], expected) < 1e-12
    kb = 50.0
    inner = {"name": "drum", "joint": "R", "body": _body(1.0, 0.2), "transmission": {"revolute": {
        **BACKLASH, "backlash": {"half_width": alpha, "stiffness": kb}}}}
    model = build_model(_spec([inner], "backlash"))  # same topology: k_b is a parameter
    for delta, expected in ((0.01, kb * 0.01), (0.05, kb * alpha + K * 0.03), (-0.05, -kb * alpha - K * 0.03)):
        assert rel_err(model.joint_forces(0.0, [0.0, delta, 0.0, 0.0])["drum.q.transmission"], expected) < 1e-12


def test_backlash_bouncing_conserves_energy(build_model):
    """Motor and link bounce through the gap again and again; nothing dissipates."""
    model = build_model(drum_spec(BACKLASH, {"initial": 0.0, "initial_rate": 0.0}, "backlash"))
    x0 = np.array([0.0, 0.0, 0.0, 2.0])  # the motor flies through the gap and hits the link
    # the integrator's own error must sit well below the bound: at rtol 1e-11 the contacts leave RK45
    # 7.8e-9 and dopri5 (the default) 1.1e-8 of drift, at 1e-12 both under 3e-9
    result = appell.simulate(model, (0.0, 1.0), x0, rtol=1e-12, atol=1e-13, samples=2001)
    delta = result["drum.q_motor"] - result["drum.q"]
    assert (np.abs(delta) < 0.02).mean() > 0.2 and (np.abs(delta) > 0.02).mean() > 0.05  # in and out of the gap
    contacts = np.count_nonzero(np.diff((np.abs(delta) > 0.02).astype(int)) == 1)
    assert contacts >= 5
    T, V = result.energy()
    E = T + V
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8


# --------------------------------------------------------------------------
# Friction
# --------------------------------------------------------------------------


def block_spec(friction, force=None, initial_rate=0.0, name="block"):
    """A 2 kg block on a horizontal prismatic joint (gravity along -z, the joint along x)."""
    prismatic = {"initial": 0.0, "initial_rate": initial_rate}
    if force is not None:
        prismatic["force"] = {"profile": "constant", "value": force}
    return _spec([{"name": "block", "joint": "P", "body": _body(2.0, 0.01), "prismatic": prismatic,
                   "friction": {"prismatic": friction}}], name, gravity=(0.0, 0.0, -9.81))


def test_coulomb_friction_decelerates_at_Fc_over_m(build_model):
    Fc, m, v0 = 3.0, 2.0, 1.5
    model = build_model(block_spec({"coulomb": Fc, "regularization": 1e-4}, initial_rate=v0))
    stop = m * v0 / Fc
    t = np.linspace(0.0, 0.9 * stop, 50)
    result = appell.simulate(model, (0.0, 0.9 * stop), t_eval=t, rtol=1e-10, atol=1e-12)
    v = result["block.eta_dot"]
    slope = np.polyfit(t, v, 1)[0]
    assert rel_err(slope, -Fc / m) < 1e-8
    assert rel_err(result["block.eta"][-1], v0 * t[-1] - Fc / (2 * m) * t[-1] ** 2) < 1e-8


def test_below_static_friction_the_block_only_creeps(build_model):
    """Push 0.8 F_s from rest: with sgn = tanh(v/eps) the block creeps at about eps atanh(F/F_s)."""
    eps, Fs, F, T = 1e-4, 5.0, 4.0, 2.0
    model = build_model(block_spec({"coulomb": 3.0, "static": Fs, "stribeck_velocity": 0.1,
                                    "regularization": eps}, force=F))
    result = appell.simulate(model, (0.0, T), method="Radau", rtol=1e-8, atol=1e-12)
    creep = eps * math.atanh(F / Fs)
    assert 0.0 < result["block.eta"][-1] < 1.05 * creep * T
    assert rel_err(result["block.eta_dot"][-1], creep) < 0.02
    moving = appell.simulate(model, (0.0, T), p={"block.eta_static": 3.5, "block.eta_coulomb": 3.0},
                             method="Radau", rtol=1e-8, atol=1e-12)
    assert moving["block.eta"][-1] > 0.1  # above the static force it slides


@pytest.mark.parametrize("regularization", [0.0, 0.02])
def test_stribeck_law_matches_its_formula(build_model, regularization):
    law = {"coulomb": 1.2, "static": 2.0, "stribeck_velocity": 0.05, "exponent": 1.7, "viscous": 0.4,
           "regularization": regularization}
    model = build_model(block_spec(law, name="stribeck"))
    for v in (-1.0, -0.08, -0.01, 0.0, 1e-3, 0.03, 0.2, 2.0):
        sgn = math.copysign(1.0, v) if v else 0.0
        if regularization:
            sgn = math.tanh(v / regularization)
        expected = (1.2 + 0.8 * math.exp(-abs(v / 0.05) ** 1.7)) * sgn + 0.4 * v
        got = model.joint_forces(0.0, [0.0, v])["block.eta.friction"]
        assert abs(got - expected) <= 1e-14 * max(1.0, abs(expected))
        assert abs(model.forcing(0.0, [0.0, v], u={"block.eta": 0.0})[0] + expected) <= 1e-14 * max(1.0, abs(expected))


# --------------------------------------------------------------------------
# Power balance and compiled == lambdified with every law
# --------------------------------------------------------------------------


def test_power_balance_with_every_law(build_model):
    """E(t) - E(0) = input work - transmission damping - friction losses, along a trajectory."""
    model = build_model(every_law_spec())
    drive = model.drive(controllers=[])
    names = model.q_names
    qd = {n: k + len(names) for k, n in enumerate(names)}
    p = dict(zip(model.param_names, model.params()))

    def losses(x):
        out = 0.0
        for name, force in model.joint_forces(0.0, x).items():
            joint, _, what = name.rpartition(".")
            if what == "friction":
                out += force * x[qd[joint]]
            else:  # the damper of a transmission
                rate = x[qd[joint + "_motor"]] - x[qd[joint]]
                out += p[joint + "_damping"] * rate * rate
        return out

    def augmented(t, s):
        x = s[:-2]
        u = drive.inputs(t, x)[1]
        return np.concatenate([drive(t, x), [u @ x[len(names):], losses(x)]])

    x0 = np.concatenate([model.x0, [0.0, 0.0]])
    sol = solve_ivp(augmented, (0.0, 1.5), x0, rtol=1e-11, atol=1e-12, dense_output=False, t_eval=[0.0, 0.75, 1.5])
    assert sol.success
    E = [sum(model.energy(t, s[:-2])) for t, s in zip(sol.t, sol.y.T)]
    work, lost = sol.y[-2], sol.y[-1]
    scale = max(abs(work[-1]), lost[-1], abs(E[0]))
    assert lost[-1] > 0.05 * scale  # the losses matter
    for k in (1, 2):
        assert abs((E[k] - E[0]) - (work[k] - lost[k])) / scale < 1e-6


def test_compiled_equals_lambdified_every_law(build_model):
    spec = every_law_spec()
    model = build_model(spec)
    eom = derive(spec)
    f = eom.lambdify()
    p = model.params()
    rng = np.random.default_rng(7)
    nq = len(model.q_names)
    for _ in range(6):
        x = rng.uniform(-1.0, 1.0, 2 * nq)
        x[2] = x[0] + rng.choice([0.002, -0.003, 0.02, -0.05])  # motor a: inside and outside the gap
        u = rng.uniform(-1, 1, nq)
        qdd = rng.uniform(-1, 1, nq)
        q, v = x[:nq], x[nq:]
        assert rel_err(model.mass_matrix(0.0, x), np.array(f["mass_matrix"](q, [], p))) < 1e-12
        assert rel_err(model.forcing(0.0, x, u=u), np.array(f["forcing"](q, v, [], p, u))) < 1e-12
        assert rel_err(model.inverse_dynamics(0.0, q, v, qdd), np.array(f["inverse_dynamics"](q, v, qdd, [], p))) < 1e-12
        assert rel_err(np.array(model.energy(0.0, x)), np.array(f["energy"](q, v, [], p))) < 1e-12
        assert rel_err(np.array(list(model.joint_forces(0.0, x).values())),
                       np.array(f["joint_forces"](q, v, [], p))) < 1e-12
        # inverse dynamics inverts the forward dynamics with the joint laws in
        acc = model.rhs(0.0, x, u=u)[nq:]
        assert rel_err(model.inverse_dynamics(0.0, q, v, acc), u) < 1e-9


def test_rigid_transmission_adds_reflected_inertia(build_model):
    spec = drum_spec({"rotor_inertia": 3e-4, "gear_ratio": 10.0}, name="rotor")
    model = build_model(spec)
    assert model.q_names == ["drum.q"]
    assert rel_err(model.mass_matrix(0.0, [0.0, 0.0])[0, 0], 0.2 + 100 * 3e-4) < 1e-14
    assert rel_err(model.energy(0.0, [0.0, 2.0])[0], 0.5 * (0.2 + 0.03) * 4.0) < 1e-14


# --------------------------------------------------------------------------
# Controllers and the C drive
# --------------------------------------------------------------------------


@pytest.mark.parametrize("profile", [
    appell.Constant(0.7),
    appell.Cycloidal(0.1, 0.5, 0.8),
    appell.Quintic(-0.2, 1.0, 1.2),
    appell.Sine(0.3, 2.0, 0.4, 0.1),
    appell.Table((0.0, 0.3, 0.5, 1.0, 1.4), (0.0, 0.2, 0.1, 0.6, 0.5)),
    appell.Table((0.0, 1.0, 2.0), (0.0, 1.0, 0.5)),
])
def test_profiles_in_c_equal_python(profile):
    from appell import _drive

    code, data = pack_profile(profile)
    for t in (-0.5, 0.0, 0.05, 0.3, 0.41, 0.8, 1.0, 1.3, 1.4, 1.9, 3.0):
        assert np.allclose(_drive.evaluate(code, data, t), profile(t), rtol=1e-12, atol=1e-12), t


def test_open_loop_drive_equals_python_inputs(build_model):
    spec = every_law_spec()
    model = build_model(spec)
    x = model.x0 + 0.01
    for t in (0.0, 0.2, 0.9):
        expected = model._c.rhs(t, x, model.prescribed(t), model.params(), model.inputs(t))
        assert rel_err(model.rhs(t, x), expected) < 1e-15


def rigid_arm(controllers, name="ct_arm"):
    return _spec([
        {"name": "a", "joint": "R", "offset": {"rpy": [HALF_PI, 0.0, 0.0]}, "length": 0.5,
         "body": {"mass": 2.0, "com": [0.25, 0.0, 0.0], "inertia": [0.01, 0.05, 0.05, 0.0, 0.0, 0.0]},
         "transmission": {"revolute": {"rotor_inertia": 1e-4, "gear_ratio": 50.0}},
         "friction": {"revolute": {"coulomb": 0.3, "viscous": 0.1}}},
        {"name": "b", "joint": "RP", "offset": {"xyz": [0.5, 0.0, 0.0]}, "length": 0.5,
         "body": {"mass": 1.0, "com": [0.25, 0.0, 0.0], "inertia": [0.01, 0.02, 0.02, 0.0, 0.0, 0.0]},
         "friction": {"prismatic": {"coulomb": 1.0, "static": 1.5, "viscous": 0.5}}},
    ], name, gravity=(0.0, 0.0, -9.81), controllers=controllers)


def test_computed_torque_tracks_a_quintic_to_round_off(build_model):
    refs = {"a.q": (0.0, 1.0), "b.q": (0.0, -0.5), "b.eta": (0.0, 0.2)}
    controllers = [{"coordinate": n, "law": "computed-torque", "kp": 100.0, "kd": 20.0,
                    "reference": {"profile": "quintic", "start": s, "travel": d, "duration": 1.0}}
                   for n, (s, d) in refs.items()]
    model = build_model(rigid_arm(controllers))
    result = appell.simulate(model, (0.0, 1.5), rtol=1e-11, atol=1e-13)
    for name, (s, d) in refs.items():
        ref = appell.Quintic(s, d, 1.0)
        err = max(abs(q - ref(t)[0]) for t, q in zip(result.t, result[name]))
        assert err < 1e-9, (name, err)
    # the actuator efforts are the inverse dynamics of the motion, friction and rotor included
    assert rel_err(result.inputs(), result.efforts()) < 1e-8


def test_computed_torque_through_a_stiff_flexible_transmission(build_model):
    """Through a flexible transmission the drive sums the joint's and the motor's rigid-limit efforts
    and applies them on the motor: they equal the rigid model's inverse dynamics, and a stiff
    transmission tracks nearly as well as a rigid one."""
    refs = {"a.q": (0.0, 1.0), "b.q": (0.0, -0.5), "b.eta": (0.0, 0.2)}
    controllers = [{"coordinate": n, "law": "computed-torque", "kp": 100.0, "kd": 20.0,
                    "reference": {"profile": "quintic", "start": s, "travel": d, "duration": 1.0}}
                   for n, (s, d) in refs.items()]
    rigid = rigid_arm(controllers)
    flex = rigid.to_dict()
    flex["name"] = "ct_flex"
    flex["link"][0]["transmission"]["revolute"].update(stiffness=2e5, damping=5.0)
    flex["link"][0]["friction"]["revolute"]["side"] = "motor"
    model = build_model(appell.Spec.from_dict(flex))
    assert model.q_names == ["a.q", "a.q_motor", "b.q", "b.eta"]
    result = appell.simulate(model, (0.0, 1.5), rtol=1e-10, atol=1e-12)
    for name, (s, d) in refs.items():
        ref = appell.Quintic(s, d, 1.0)
        assert max(abs(q - ref(t)[0]) for t, q in zip(result.t, result[name])) < 2e-4, name
    reference = build_model(rigid)
    k = len(result.t) // 3
    t, x = result.t[k], result.x[k]
    joints = [model.q_names.index(n) for n in reference.q_names]
    qdd = []
    for name, (s, d) in refs.items():
        r, i = appell.Quintic(s, d, 1.0)(t), model.q_names.index(name)
        qdd.append(r[2] + 20.0 * (r[1] - x[4 + i]) + 100.0 * (r[0] - x[i]))
    tau = reference.inverse_dynamics(t, x[joints], x[[4 + i for i in joints]], np.array(qdd))
    u = result.inputs()[k]
    assert u[0] == 0.0  # nothing on the link side of the transmission
    assert rel_err(u[[1, 2, 3]], tau) < 1e-12


def test_pd_and_pid_on_the_motors_bring_a_flexible_arm_to_its_setpoint(build_model):
    """A two-link arm in the horizontal plane, link 2 an Euler-Bernoulli beam, both joints through
    flexible transmissions, PD (joint 1) and PID (joint 2) measured on the motors: the joints
    settle at the setpoints and the beam at rest."""
    tr = {"stiffness": 400.0, "damping": 0.5, "rotor_inertia": 2e-4, "gear_ratio": 30.0}
    links = [
        {"name": "a", "joint": "R", "length": 0.3, "body": _body(1.0, 0.02, (0.15, 0.0, 0.0)),
         "transmission": {"revolute": tr}},
        {"name": "b", "joint": "R", "offset": {"xyz": [0.3, 0.0, 0.0]}, "length": 0.6, "front_length": 0.6,
         "beam": "euler-bernoulli", "modes": 1,
         "material": {"density": 2700.0, "youngs_modulus": 7e10},
         "section": {"area": 2e-4, "Iy": 2e-9, "Iz": 2e-9}, "damping": {"kelvin_voigt": 1e-3},
         "payload": {"mass": 0.2}, "transmission": {"revolute": tr}},
    ]
    setpoints = {"a.q": 0.8, "b.q": -0.6}
    laws = {"a.q": ("pd", 0.0), "b.q": ("pid", 20.0)}
    controllers = [{"coordinate": n, "law": laws[n][0], "kp": 60.0, "ki": laws[n][1], "kd": 6.0, "measure": "motor",
                    "reference": {"profile": "quintic", "start": 0.0, "travel": r, "duration": 1.0}}
                   for n, r in setpoints.items()]
    model = build_model(_spec(links, "pid_flex", gravity=(0.0, 0.0, -9.81), controllers=controllers))
    result = appell.simulate(model, (0.0, 8.0), rtol=1e-8, atol=1e-10)
    for name, r in setpoints.items():
        assert abs(result[name][-1] - r) < 1e-3, name
        assert abs(result[name + "_motor"][-1] - result[name][-1]) < 1e-3  # the horizontal plane: no load
    assert abs(result.points()["b.tip_v"][-1]) < 1e-5
    assert result.z.shape == (len(result.t), 1)  # one PID integral


# --------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------


@pytest.mark.parametrize("change, field, words", [
    ({"transmission": {"revolute": {"stiffness": 10.0, "rotor_inertia": 1e-3}},
      "revolute": {"mode": "prescribed", "profile": "constant", "value": 0.0}},
     "link[0].transmission.revolute", "cannot be prescribed"),
    ({"transmission": {"revolute": {"stiffness": 10.0}}}, "link[0].transmission.revolute.rotor_inertia",
     "needs inertia"),
    ({"transmission": {"revolute": {"damping": 1.0}}}, "link[0].transmission.revolute.damping",
     "needs a flexible transmission"),
    ({"friction": {"revolute": {"coulomb": 1.0, "side": "motor"}}}, "link[0].friction.revolute.side",
     "needs a flexible transmission"),
    ({"friction": {"prismatic": {"coulomb": 1.0}}}, "link[0].friction.prismatic", "has no prismatic part"),
    ({"friction": {"revolute": {"coulomb": -1.0}}}, "link[0].friction.revolute.coulomb", ">= 0"),
    ({"transmission": {"revolute": {"stifness": 1.0}}}, "link[0].transmission.revolute.stifness",
     'did you mean "stiffness"'),
    ({"friction": {"revolute": {"coulomb": 1.0, "static": 0.5}}}, "link[0].friction.revolute.static",
     "below the Coulomb level"),
    ({"transmission": {"revolute": {"stiffness": 10.0, "rotor_inertia": 1e-3,
                                    "backlash": {"half_width": 0.01, "stiffness": 20.0}}}},
     "link[0].transmission.revolute.backlash.stiffness", "exceeds"),
])
def test_joint_model_errors_name_the_field(change, field, words):
    link = {"name": "drum", "joint": "R", "body": _body(1.0, 0.2), **change}
    with pytest.raises(appell.SpecError) as info:
        _spec([link], "bad")
    assert field in str(info.value) and words in str(info.value)


@pytest.mark.parametrize("controller, field, words", [
    ({"coordinate": "drum.eta", "reference": 0.0}, "controller[0].coordinate", "not a joint coordinate"),
    ({"coordinate": "drum.q", "reference": 0.0, "measure": "motor"}, "controller[0].measure", "no motor"),
    ({"coordinate": "drum.q", "reference": 0.0, "law": "pd", "ki": 1.0}, "controller[0].ki", "no integral"),
    ({"coordinate": "drum.q"}, "controller[0].reference", "missing"),
    ({"coordinate": "drum.q", "reference": 0.0, "law": "lqr"}, "controller[0].law", "pd"),
])
def test_controller_errors_name_the_field(controller, field, words):
    link = {"name": "drum", "joint": "R", "body": _body(1.0, 0.2)}
    with pytest.raises(appell.SpecError) as info:
        _spec([link], "bad", controllers=[controller])
    assert field in str(info.value) and words in str(info.value)


def test_spec_with_joint_models_round_trips():
    spec = every_law_spec()
    again = appell.Spec.from_dict(spec.to_dict())
    assert again.to_dict() == spec.to_dict()
    assert again.links[0].transmission["revolute"].backlash.stiffness == 40.0
    assert again.links[1].friction["prismatic"].exact


# --------------------------------------------------------------------------
# Joint reactions
# --------------------------------------------------------------------------


def test_reaction_of_a_hanging_link_balances_its_weight(build_model):
    m, c = 1.5, (0.3, 0.05, -0.02)
    spec = _spec([{"name": "arm", "joint": "R", "offset": {"rpy": [HALF_PI, 0.0, 0.0]},
                   "body": {"mass": m, "com": list(c), "inertia": [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]},
                   "revolute": {"mode": "locked", "initial": 0.7}}], "hanging", gravity=(0.0, 0.0, -9.81))
    model = build_model(spec)
    w = model.reactions(0.0, np.zeros(0))["arm"]
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    Rz = np.array([[math.cos(0.7), -math.sin(0.7), 0], [math.sin(0.7), math.cos(0.7), 0], [0, 0, 1]])
    R = Rx @ Rz  # collar in base
    weight = R.T @ np.array([0.0, 0.0, -9.81 * m])
    assert rel_err(w[:3], -weight) < 1e-14
    assert rel_err(w[3:], -np.cross(c, weight)) < 1e-14
    assert rel_err(model.inverse_dynamics(0.0, [], [], [])[0], w[5]) < 1e-14  # the locked joint's torque


def test_reactions_carry_the_joint_efforts(build_model):
    """About the axis of a revolute joint and along a slide, the reaction is the joint's effort."""
    from conftest import chain_spec, random_params, random_state

    spec = chain_spec(["RP", "R", "P"], name="react")
    model = build_model(spec)
    rng = np.random.default_rng(11)
    for _ in range(3):
        p = random_params(rng, model)
        x = random_state(rng, model)
        qdd = rng.normal(size=len(model.q_names))
        tau = dict(zip(model.effort_names, model.inverse_dynamics(0.0, x[:4], x[4:], qdd, p)))
        w = model.reactions(0.0, x, qdd, p)
        assert rel_err(w["l0"][5], tau["l0.q"]) < 1e-12 and rel_err(w["l1"][5], tau["l1.q"]) < 1e-12
        assert rel_err(w["l0"][0], tau["l0.eta"]) < 1e-12 and rel_err(w["l2"][0], tau["l2.eta"]) < 1e-12


def test_efforts_of_a_python_input_callable_are_its_inputs(build_model):
    """With u(t, x) from Python the result still knows what acted: efforts equal the inputs."""
    model = build_model(rigid_arm([]))
    law = lambda t, x: -20.0 * x[:3] - 2.0 * x[3:]  # noqa: E731 - a PD law written in Python
    result = appell.simulate(model, (0.0, 0.5), inputs=law, rtol=1e-10, atol=1e-12, samples=11)
    assert result.drive is None
    assert rel_err(result.efforts(), result.inputs()) < 1e-8
    assert rel_err(result.inputs()[3], law(result.t[3], result.x[3])) < 1e-15


def test_a_bare_controller_is_taken_as_a_list(build_model):
    model = build_model(rigid_arm([]))
    pd = appell.Controller("a.q", "pd", appell.Constant(0.3), kp=50.0, kd=5.0)
    result = appell.simulate(model, (0.0, 0.2), controllers=pd, samples=5)
    assert result.inputs()[-1, 0] != 0.0


def test_pid_holds_a_gravity_loaded_arm_through_a_flexible_transmission(build_model):
    """Joint a turns about a horizontal axis, through a flexible transmission measured on the motor:
    the PID integrals take over the gravity load, the joints settle at their setpoints and the
    motor torque equals the static gravity torque up to the Coulomb band."""
    flex = rigid_arm([]).to_dict()
    flex["name"] = "ct_flex"  # the topology of the computed-torque test above: compiled once
    flex["link"][0]["transmission"]["revolute"].update(stiffness=2e5, damping=5.0)
    flex["link"][0]["friction"]["revolute"]["side"] = "motor"
    setpoints = {"a.q": 0.6, "b.q": -0.4, "b.eta": 0.1}
    flex["controller"] = [{"coordinate": n, "law": "pid", "kp": 400.0, "ki": 800.0, "kd": 40.0,
                           "measure": "motor" if n == "a.q" else "joint",
                           "reference": {"profile": "quintic", "start": 0.0, "travel": v, "duration": 1.0}}
                          for n, v in setpoints.items()]
    model = build_model(appell.Spec.from_dict(flex))
    result = appell.simulate(model, (0.0, 6.0), method="LSODA", rtol=1e-9, atol=1e-11)
    for name, value in setpoints.items():
        assert abs(result[name][-1] - value) < 1e-3, name
    q = result.q[-1]
    hold = model.inverse_dynamics(result.t[-1], q, np.zeros(4), np.zeros(4))  # static load, rest
    u = result.inputs()[-1]
    load = hold[0] + hold[1]  # the spring carries it: link side ~0, motor side the whole load
    assert abs(load) > 2.0 and abs(hold[0]) < 1e-3 * abs(load)
    assert abs(u[1] - load) < 0.3 + 0.05 * abs(load)  # up to the Coulomb band (0.3 N m) on the motor
