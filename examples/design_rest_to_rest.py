"""Rest-to-rest motion of a sliding flexible arm with the least residual vibration
================================================================================

The sliding arm of Yuksel & Gurgoze (1997) (seed 000, ``yuksel1997_fig2.toml``: an aluminium beam
of 1.4 m with a flexible tail, sliding through a prismatic joint that turns about the vertical axis,
a 0.15 kg end mass; here one mode per bending direction in the front and in the tail) turns by
1 rad and extends by 0.2 m in T = 0.5 s, starting and ending at rest. Its joint torque and slide
force are free inputs, and direct multiple shooting with CasADi and IPOPT chooses them to minimise
the vibration energy left in the beam at T:

- the inputs are held on N = 20 intervals; each interval is one C ``dopri5`` run of appell
  (:func:`appell.design.shooting_step`), and its Jacobian comes from the forward sensitivities of
  that run (the variational equations with the compiled ``d x_dot / d x`` and ``d x_dot / d u``);
- the goal is the joint position (1 rad, +0.2 m) with the joints at rest; the torque and the force
  are bounded by the peaks that the cycloidal motion of the same duration needs (the drives that
  can run the baseline);
- the residual vibration is the energy of the beam's free vibration when the joints are held at
  the goal from T on: ``E = 1/2 a_dot' M_aa a_dot + 1/2 a' K_aa a`` over the modal coordinates
  ``a``, with ``M_aa`` and ``K_aa`` the mass and stiffness at the goal.

The cycloidal profile of the same duration (the paper's eq. 28 for both joints, prescribed) is the
baseline, and its states and joint efforts are IPOPT's start. The optimum cancels the vibration
(to the integrator's accuracy) where the cycloidal profile leaves about 0.4 mJ. The optimal inputs
are then replayed in one :func:`appell.simulate` run (the held inputs as functions of time), which
reaches IPOPT's state at T, and the arm left alone after T stays at the goal. Gravity is left out,
so that the arm at rest is the undeformed beam and the motion stays in the horizontal plane.

    python examples/design_rest_to_rest.py
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

import appell
from appell.design import piecewise_constant, shooting_step

HERE = Path(__file__).resolve().parent
TURN, EXTEND, T, N = 1.0, 0.2, 0.5, 20
MODES = 1  # per bending direction, in the front and in the tail
RTOL, ATOL = 1e-9, 1e-12


def arm_spec(mode):
    """The seed-000 arm alone, without gravity: ``mode = "free"`` (torque and force inputs) or
    ``"cycloidal"`` (both joints prescribed by the cycloidal profile over T)."""
    data = tomllib.loads((HERE / "yuksel1997_fig2.toml").read_text())
    data["name"] = f"rest_to_rest_{mode}"
    data["gravity"] = [0.0, 0.0, 0.0]
    arm = data["link"][1]
    arm["offset"] = {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}
    arm["modes"] = MODES
    if mode == "free":
        arm["revolute"] = {"mode": "free", "initial": 0.0, "initial_rate": 0.0}
        arm["prismatic"] = {"mode": "free", "initial": 0.0, "initial_rate": 0.0}
    else:
        arm["revolute"] = {"mode": "prescribed", "profile": "cycloidal", "start": 0.0, "travel": TURN, "duration": T}
        arm["prismatic"] = {"mode": "prescribed", "profile": "cycloidal", "start": 0.0, "travel": EXTEND,
                            "duration": T}
    data["link"] = [arm]
    return appell.Spec.from_dict(data)


def vibration_form(model):
    """``(index, M_aa, K_aa)``: the modal coordinates' positions in ``model.q_names`` and their mass
    and stiffness at the goal (joints at 1 rad, +0.2 m, beam undeformed, at rest). ``K`` is
    ``-d(forcing)/dq`` there, from the analytic Jacobian: ``d qdd/dq = M^-1 d f/dq`` at rest."""
    nq = len(model.q_names)
    index = [i for i, n in enumerate(model.q_names) if n not in ("arm.q", "arm.eta")]
    goal = np.zeros(2 * nq)
    for name, value in (("arm.q", TURN), ("arm.eta", EXTEND)):
        if name in model.q_names:
            goal[model.q_names.index(name)] = value
    t = T
    M = model.mass_matrix(t, goal)
    A = model.jacobian(t, goal, u=np.zeros(nq))
    K = -M @ A[nq:, :nq]
    ix = np.ix_(index, index)
    return index, M[ix], 0.5 * (K[ix] + K[ix].T)


def residual_energy(x, index, M, K, nq):
    """The vibration energy (J) of the state ``x`` over ``q_names`` of length ``nq``."""
    a, ad = x[index], x[[nq + i for i in index]]
    return 0.5 * ad @ M @ ad + 0.5 * a @ K @ a


def cycloidal():
    """The baseline: ``(model, result, residual energy)`` of the cycloidal motion, sampled at the
    shooting nodes."""
    model = appell.build(arm_spec("cycloidal"))
    res = appell.simulate(model, (0.0, T), method="dopri5", rtol=RTOL, atol=ATOL, t_eval=np.linspace(0.0, T, 2 * N + 1))
    index, M, K = vibration_form(model)
    return model, res, residual_energy(res.x[-1], index, M, K, len(model.q_names))


def limits(cyc):
    """The torque (N m) and force (N) limits of the motors: the peaks the cycloidal motion needs, so
    that the optimum is found under the limits of the drives that can run the baseline."""
    efforts = cyc.efforts()
    return np.array([np.max(np.abs(efforts[:, cyc.model.effort_names.index(n)])) for n in ("arm.q", "arm.eta")])


def initial_guess(model, cyc):
    """``(X, U)`` from the cycloidal run: its states at the nodes and its joint efforts at the
    intervals' midpoints (a nearly feasible start for IPOPT)."""
    nq, free = len(model.q_names), cyc.model
    X = np.zeros((2 * nq, N + 1))
    U = np.zeros((nq, N))
    pr = np.array([free.prescribed(t) for t in cyc.t])  # [q_p, q_p_dot, q_p_ddot] of arm.q, arm.eta
    npr = len(free.prescribed_names)
    efforts = cyc.efforts()
    for i, name in enumerate(model.q_names):
        if name in free.q_names:
            j = free.q_names.index(name)
            X[i], X[nq + i] = cyc.x[::2, j], cyc.x[::2, len(free.q_names) + j]
        else:
            j = free.prescribed_names.index(name)
            X[i], X[nq + i] = pr[::2, j], pr[::2, npr + j]
            U[i] = efforts[1::2, free.effort_names.index(name)]
    return X, U


def solve(cyc, reference_energy, n=N, print_level=0):
    """The multiple-shooting OCP; returns a dict with the model, the optimal inputs ``U`` (nq x n),
    the nodes ``X`` (nx x n + 1), IPOPT's status, iterations, its residual energy and objective."""
    import casadi as ca

    model = appell.build(arm_spec("free"))
    nq, nx = len(model.q_names), len(model.x_names)
    iq, ie = model.q_names.index("arm.q"), model.q_names.index("arm.eta")
    index, M, K = vibration_form(model)
    F = shooting_step(model, T / n, inputs=["arm.q", "arm.eta"], rtol=RTOL, atol=ATOL)

    X0, U0 = initial_guess(model, cyc)
    # IPOPT sees states and inputs of order one: each state over its largest value along the cycloidal
    # start, the inputs over their limits
    sx = np.maximum(np.max(np.abs(X0), axis=1), 1e-3 * np.max(np.abs(X0)))
    su = limits(cyc)
    opti = ca.Opti()
    Xs = opti.variable(nx, n + 1)
    Us = opti.variable(2, n)  # torque on arm.q, force on arm.eta; the modal coordinates have no actuator
    X, U = ca.diag(sx) @ Xs, ca.diag(su) @ Us
    opti.subject_to(Xs[:, 0] == model.x0 / sx)
    for k in range(n):
        opti.subject_to(Xs[:, k + 1] == F(X[:, k], U[:, k]) / sx)
    opti.subject_to(opti.bounded(-1, Us, 1))
    xN = X[:, n]
    opti.subject_to(xN[iq] == TURN)
    opti.subject_to(xN[ie] == EXTEND)
    opti.subject_to(xN[nq + iq] == 0)
    opti.subject_to(xN[nq + ie] == 0)
    a, ad = xN[index], xN[[nq + i for i in index]]
    energy = 0.5 * ca.dot(ad, ca.mtimes(M, ad)) + 0.5 * ca.dot(a, ca.mtimes(K, a))
    opti.minimize(energy / reference_energy)
    opti.set_initial(Xs, X0 / sx[:, None])
    opti.set_initial(Us, U0[[iq, ie]] / su[:, None])
    opti.solver("ipopt", {"print_time": False},
                {"hessian_approximation": "limited-memory", "tol": 1e-8, "constr_viol_tol": 1e-10,
                 "max_iter": 200, "print_level": print_level})
    sol = opti.solve()
    stats = sol.stats()
    Uf = np.zeros((nq, n))
    Uf[[iq, ie]] = np.atleast_2d(sol.value(U))
    return {"model": model, "U": Uf, "X": sol.value(X), "energy": float(sol.value(energy)),
            "limits": su, "status": stats["return_status"],
            "iterations": stats["iter_count"], "steps": dict(F.stats), "index": index, "M": M, "K": K,
            "t_grid": np.linspace(0.0, T, n + 1), "start": (X0, U0)}


def replay(opt, coast=0.0):
    """The optimal inputs in one :func:`appell.simulate` run from rest, with no input after T over
    ``coast`` seconds more: ``(result, residual energy at T)``."""
    model = opt["model"]
    grid, U = opt["t_grid"], opt["U"]
    if coast:
        grid, U = np.append(grid, T + coast), np.column_stack([U, np.zeros(len(model.q_names))])
    t_eval = np.union1d(np.linspace(0.0, T + coast, 401), [T])
    res = appell.simulate(model, (0.0, T + coast), inputs=piecewise_constant(model, grid, U), controllers=[],
                          method="dopri5", rtol=RTOL, atol=ATOL, t_eval=t_eval)
    at_T = res.x[np.searchsorted(res.t, T)]
    return res, at_T, residual_energy(at_T, opt["index"], opt["M"], opt["K"], len(model.q_names))


def run(print_level=0):
    """Everything the example reports, as a dict: the cycloidal baseline, the OCP's solution, its
    replay (with the arm left alone for T after the end), and the figures compared."""
    cyc_model, cyc, e_cyc = cycloidal()
    opt = solve(cyc, e_cyc, print_level=print_level)
    res, x_T, e_replay = replay(opt, coast=T)
    X_N = opt["X"][:, -1]
    return {"cycloidal": (cyc_model, cyc, e_cyc), "optimal": opt, "replay": (res, e_replay),
            "summary": {"status": opt["status"], "iterations": int(opt["iterations"]),
                        "cycloidal_energy": float(e_cyc), "ipopt_energy": opt["energy"],
                        "replay_energy": float(e_replay),
                        # the replayed state at T against IPOPT's last node, over the state's size
                        "replay_state_gap": float(np.max(np.abs(x_T - X_N)) / np.max(np.abs(X_N))),
                        "replay_energy_gap": float(abs(e_replay - opt["energy"]) / e_cyc),
                        "input_over_limit": float(np.max(np.abs(opt["U"][[opt["model"].q_names.index(n) for n in
                                                                          ("arm.q", "arm.eta")]])
                                                         / opt["limits"][:, None])),
                        "limits": opt["limits"].tolist(), "shooting_runs": dict(opt["steps"])}}


def figure(out, path="design_rest_to_rest.png"):
    """The tip's deflection in the plane of the motion over T and the next T (the arm left alone:
    the cycloidal profile held at its end, the optimal inputs off), and the optimal inputs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cyc_model, _, _ = out["cycloidal"]
    opt, (res, _) = out["optimal"], out["replay"]
    held = appell.simulate(cyc_model, (0.0, 2 * T), method="dopri5", rtol=RTOL, atol=ATOL, samples=401)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(held.t, 1e3 * held.points()["arm.tip_v"], label="cycloidal")
    ax[0].plot(res.t, 1e3 * res.points()["arm.tip_v"], label="optimal (IPOPT)")
    ax[0].axvline(T, color="0.6", lw=0.8)
    ax[0].set_ylabel("tip deflection v (mm)")
    ax[0].legend()
    q = opt["model"].q_names
    for name, label in (("arm.q", "joint torque (N m)"), ("arm.eta", "slide force (N)")):
        u = opt["U"][q.index(name)]
        ax[1].step(opt["t_grid"], np.append(u, u[-1]), where="post", label=label)
    ax[1].set_xlabel("t (s)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


if __name__ == "__main__":
    out = run(print_level=5)
    s = out["summary"]
    print(f"IPOPT: {s['status']} after {s['iterations']} iterations ({s['shooting_runs']})")
    print(f"residual vibration energy: cycloidal {s['cycloidal_energy']:.4e} J; optimal {s['ipopt_energy']:.4e} J "
          f"(IPOPT), {s['replay_energy']:.4e} J replayed in one simulate run")
    print(f"replay against IPOPT: state at T {s['replay_state_gap']:.2e} of its size, residual energy "
          f"{s['replay_energy_gap']:.2e} of the cycloidal one; inputs at {s['input_over_limit']:.3f} of the limits "
          f"{s['limits']}")
    print("wrote", figure(out))
