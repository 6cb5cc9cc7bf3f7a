"""The load-carrying capacity of the Korayem arm under its motors' torque-speed limits
===================================================================================

The largest payload that the spatial two-link arm of Korayem & Dehkordi (2017)
(``korayem2017_two_link.toml``: Timoshenko links, flexible transmissions with backlash, Stribeck
friction, a ball-screw slide, gravity) can carry along a point-to-point motion, and the torque
profile that carries it: the dynamic load-carrying-capacity (DLCC) problem of Korayem's group.

**The problem.** In T = 1 s the arm moves from rest at (yaw, elevation, extension) = (0, 0, 0) to
rest at (1 rad, 0.5 rad, 0.2 m) -- the spec's own reference move, taken in 1 s instead of its
1.5 s. Find the payload mass ``m`` (kg, ``forearm.payload_mass``, the mass at the forearm's tip; its
inertia is held at the spec's 2e-4 kg m^2) and the inputs ``u(t)`` -- the yaw and elevation motor
torques (N m) and the slide force (N), joint-side -- that maximise ``m`` subject to:

- the equations of motion of the arm (open loop: the spec's PD/PID drives are removed);
- the start and the goal are static equilibria with the payload: the joints at their positions,
  every rate zero and every acceleration zero with the holding inputs ``u_start``, ``u_goal``, so the
  beams' static deflections and the transmissions' wind-up under gravity follow ``m``; the arm held
  by ``u_goal`` stays at the goal after T;
- every actuator within its DC-motor torque-speed envelope (Korayem's DLCC motor model),
  ``|u_i| <= U_i (1 - |w_i| / W_i)``, ``U_i`` the stall torque (force) and ``W_i`` the no-load
  speed, both joint-side, ``w_i`` the motor's speed (the motor coordinate's rate for the two
  revolute drives, the slide's rate for the screw). The envelope is speed-dependent because that
  is what limits a fast move: a motor's torque falls to zero at its no-load speed, so a constant
  bound would let the optimum run the motors where they have no torque left.

The limits (joint-side): yaw and elevation ``U = 15 N m``, ``W = 6 rad/s``; slide ``U = 60 N``,
``W = 1.2 m/s``. They are assumptions -- small DC motors behind the spec's gears (n = 100: 0.15 N m
of stall torque and 600 rad/s (5700 rpm) of no-load speed at the motor; the screw of 10 mm lead:
0.095 N m and 754 rad/s) -- chosen so that the drives limit the payload: the spec's 0.5 kg takes
0.88 of the envelope at its best, and at the capacity the beams deflect by millimetres and the slide
stays inside its collar, so nothing but the drives stops a larger load. A drive's ``u_i`` is the
generalised force on its joint coordinate (``upper.q``, ``forearm.q``, ``forearm.eta``), the motor's
torque times the gear ratio; ``w_i`` is the joint's rate (the motor's over the ratio).

**The model.** The spec's arm with the first bending mode per direction and link (Timoshenko,
geometric stiffening, Kelvin-Voigt damping), gravity, the Stribeck friction of the three joints and
the rotors' inertia reflected through the gears, but with rigid transmissions: the spec's
compliant transmissions with backlash put a transmission mode at about 16 Hz, a dead-zone kink
where the yaw torque reverses and a stiff joint-side hub (about -2e4 1/s) into the NLP, and IPOPT
with its quasi-Newton Hessian did not converge through them in a few hundred iterations (tried:
the same problem with compliant transmissions, with and without the backlash). The friction acts on
the joints (with rigid gears the motor turns with its joint).

**The method.** Direct multiple shooting (:func:`appell.design.shooting_step`) with the payload as a
decision variable: ``F(x0, u, m) -> x1`` is one C ``dopri5`` run of appell, its Jacobian from the
forward sensitivities of the same run, the payload's column from the parameter sensitivity
``d x / d m``. The inputs are held on N = 10 intervals, each cut into 2 shooting sub-intervals, and
the envelope is imposed at every node (21 nodes) for the inputs held on either side of it. The
start and the goal equilibria use :func:`appell.design.to_casadi` (the compiled rhs and its
``d/dm``). IPOPT's start is the spec's own PD/PID run of the quintic move in T at 0.5 kg (its
inputs averaged over each interval, run open loop from the start equilibrium); IPOPT first solves
the spec's payload at the least load factor, then maximises the payload from there.

**The checks.** The optimal inputs are replayed in one :func:`appell.simulate` run
(:func:`appell.design.piecewise_constant`) from the start equilibrium at the optimal payload: it must
end at the goal at rest, and the envelope, evaluated on the replayed motor speeds at the nodes, must
hold to 1e-6 (between the nodes it is only reported). Independently, a bisection on the payload
decides each fixed ``m`` by the smallest load factor ``s`` (the largest ``|u_i| / U_i + |w_i| / W_i``
over the nodes; feasible iff ``s <= 1``) that an OCP at that ``m`` reaches, replayed through
``simulate``; its bracket starts 1 % either side of the OCP's payload, is checked to hold it, and is
halved to 1e-3 of it (each fixed-payload OCP warm-started from the nearest solution so far).
IPOPT's maximum is a local one, and which one it reaches depends on round-off in its path: when the
payload 1 % above it is still feasible, the maximisation starts again from that feasible solution
(at most ``MAX_RESTARTS`` times; the restarts are reported), so the bracket that the bisection checks
holds the answer it reports.

    python examples/design_load_capacity.py
"""

from __future__ import annotations

import os
import time
import tomllib
from pathlib import Path

import numpy as np

import appell
from appell.design import piecewise_constant, shooting_step, to_casadi

HERE = Path(__file__).resolve().parent
PAYLOAD = "forearm.payload_mass"
ACTUATED = ["upper.q", "forearm.q", "forearm.eta"]  # the inputs: yaw, elevation, slide
JOINTS = ["upper.q", "forearm.q", "forearm.eta"]  # the positions the move prescribes
START, GOAL = np.zeros(3), np.array([1.0, 0.5, 0.2])  # rad, rad, m
STALL = np.array([15.0, 15.0, 60.0])  # U_i: N m, N m, N (joint-side)
NO_LOAD = np.array([6.0, 6.0, 1.2])  # W_i: rad/s, rad/s, m/s (joint-side)
T, N, SUB = 1.0, 10, 2  # the move (s), the input intervals, shooting sub-intervals per input interval
MODES = 1  # per bending direction and link
RTOL, ATOL = 1e-8, 1e-10
BRACKET, BISECTION_TOL = 0.01, 1e-3  # the bisection's start bracket and its final width, of the OCP's payload
MAX_RESTARTS = 4  # maximisations started again from a feasible larger payload (IPOPT's optimum is local)
IPOPT = {"hessian_approximation": "limited-memory", "limited_memory_max_history": 50, "tol": 1e-8, "constr_viol_tol": 1e-9, "max_iter": 400}


def arm_spec(closed_loop=False):
    """The Korayem arm of the spec with ``MODES`` modes per bending direction: open loop (the inputs
    are the OCP's) or, with ``closed_loop``, the spec's own PD/PID drives on its quintic move in T."""
    data = tomllib.loads((HERE / "korayem2017_two_link.toml").read_text())
    data["name"] = "korayem_lcc_loop" if closed_loop else "korayem_lcc"
    for link in data["link"]:
        link["modes"] = MODES
    # rigid transmissions (the rotors' inertia reflected through the gears, the friction kept): see
    # the module docstring for why the OCP leaves out the transmissions' compliance and backlash
    for link in data["link"]:
        tr = link["transmission"]["revolute"]
        link["transmission"]["revolute"] = {"rotor_inertia": tr["rotor_inertia"], "gear_ratio": tr["gear_ratio"]}
        if "revolute" in link.get("friction", {}):
            link["friction"]["revolute"]["side"] = "joint"
    if closed_loop:
        for c in data["controller"]:
            c["measure"], c["reference"]["duration"] = "joint", T
    else:
        data.pop("controller")
        data["link"][1]["revolute"].pop("torque")  # the gravity feed-forward: the OCP chooses the inputs
    return appell.Spec.from_dict(data)


class Problem:
    """The shooting NLP of the DLCC problem: ``solve()`` maximises the payload, ``solve(m)`` minimises
    the load factor ``s`` at the payload ``m``."""

    def __init__(self, model):
        self.model = model
        q = model.q_names
        self.nq, self.nx = len(q), len(model.x_names)
        self.ia = [q.index(n) for n in ACTUATED]
        self.ij = [q.index(n) for n in JOINTS]
        self.step = shooting_step(model, T / (N * SUB), inputs=ACTUATED, parameters=[PAYLOAD], method="dopri5",
                                  rtol=RTOL, atol=ATOL)
        self.rhs = to_casadi(model, [PAYLOAD])
        self.nominal = float(model.params()[model.param_names.index(PAYLOAD)])
        self.t_nodes = np.linspace(0.0, T, N * SUB + 1)

    def full_inputs(self, u):
        """The generalised forces over ``model.q_names`` with ``u`` on the actuated ones, zero elsewhere."""
        E = np.zeros((self.nq, 3))
        E[self.ia, range(3)] = 1.0
        return E @ u

    def solve(self, m=None, guess=None, print_level=0):
        """The OCP, warm-started from ``guess`` (a previous solution's dict, or ``initial_guess()``)."""
        import casadi as ca

        nq, nx, K = self.nq, self.nx, N * SUB + 1
        ia, ij = self.ia, self.ij
        X0 = guess["X"]
        sx = np.maximum(np.max(np.abs(X0), axis=1), 1e-3 * np.max(np.abs(X0)))  # each state over its size
        sx = np.maximum(sx, 1e-6)
        opti = ca.Opti()
        Xs, Us = opti.variable(nx, K), opti.variable(3, N)
        hold_s, hold_g = opti.variable(3), opti.variable(3)  # holding inputs at the start and the goal
        X, U = ca.diag(sx) @ Xs, ca.diag(STALL) @ Us
        if m is None:
            ms = opti.variable()
            mass = self.nominal * ms
            s = 1.0
            opti.set_initial(ms, guess["m"] / self.nominal)
            opti.subject_to(ms >= 0)
        else:
            mass, s = float(m), opti.variable()
            opti.set_initial(s, guess.get("s", 1.0))
        for x, hold, joints in ((X[:, 0], hold_s, START), (X[:, K - 1], hold_g, GOAL)):
            opti.subject_to(x[ij] == joints)
            opti.subject_to(x[nq:] == 0)
            # zero accelerations, in the units of the gaps: the displacement over a sub-interval squared
            h2 = (T / (N * SUB)) ** 2
            opti.subject_to(self.rhs(x, self.full_inputs(ca.diag(STALL) @ hold), mass)[nq:] * h2 / sx[:nq] == 0)
            opti.subject_to(opti.bounded(-s, hold, s))  # at rest: within the stall torque
        for j in range(K - 1):
            opti.subject_to(Xs[:, j + 1] == self.step(X[:, j], U[:, j // SUB], mass) / sx)
        # the envelope at every node, for the inputs held on either side of it
        for j in range(K):
            w = X[[nq + i for i in ia], j] / NO_LOAD
            for k in {min(j, K - 2) // SUB, max(j - 1, 0) // SUB}:
                for sign in (1.0, -1.0):
                    opti.subject_to(Us[:, k] + sign * w <= s)
                    opti.subject_to(-Us[:, k] + sign * w <= s)
        opti.minimize(-ms if m is None else s)
        opti.set_initial(Xs, X0 / sx[:, None])
        opti.set_initial(Us, guess["U"] / STALL[:, None])
        opti.set_initial(hold_s, guess["hold_start"] / STALL)
        opti.set_initial(hold_g, guess["hold_goal"] / STALL)
        options = dict(IPOPT, print_level=print_level)
        if m is not None and "lam_g" in guess and guess.get("fixed"):
            # a bisection step: the last fixed-payload solution's multipliers too (the same constraints)
            opti.set_initial(opti.lam_g, guess["lam_g"])
            options.update(warm_start_init_point="yes", warm_start_bound_push=1e-9, warm_start_mult_bound_push=1e-9,
                           mu_init=1e-6)
        opti.solver("ipopt", {"print_time": False}, options)
        cpu = time.process_time()
        sol = opti.solve()
        stats = sol.stats()
        return {"m": float(sol.value(mass)), "s": float(sol.value(s)), "X": np.asarray(sol.value(X)),
                "fixed": m is not None, "lam_g": np.asarray(sol.value(opti.lam_g)).ravel(),
                "U": np.atleast_2d(sol.value(U)), "hold_start": np.asarray(sol.value(ca.diag(STALL) @ hold_s)).ravel(),
                "hold_goal": np.asarray(sol.value(ca.diag(STALL) @ hold_g)).ravel(),
                "status": stats["return_status"], "iterations": int(stats["iter_count"]),
                "cpu": time.process_time() - cpu}

    def equilibrium(self, joints, m):
        """``(x, hold)``: the arm at rest with its joints at ``joints`` and the payload ``m``, the beams'
        deflections and the motors' positions where every acceleration is zero under the holding
        inputs ``hold`` (found by Newton on the compiled rhs)."""
        from scipy.optimize import fsolve

        model, nq = self.model, self.nq
        rest = [i for i in range(nq) if i not in self.ij]
        p = model.params({PAYLOAD: m})

        def state(z):
            x = np.zeros(self.nx)
            x[self.ij], x[rest] = joints, z[:len(rest)]
            return x

        def residual(z):
            u = np.zeros(nq)
            u[self.ia] = z[len(rest):]
            return model.rhs(0.0, state(z), p, u)[nq:]

        z = fsolve(residual, np.zeros(nq), xtol=1e-13)
        assert np.max(np.abs(residual(z))) < 1e-8, "no static equilibrium found"
        return state(z), z[len(rest):]

    def initial_guess(self):
        """IPOPT's start: the inputs of the spec's PD/PID run of the quintic move in T at the nominal
        payload, averaged over each interval, and the states at the nodes of those held inputs run
        open loop from the start equilibrium (so that the start has no shooting gaps, only the goal
        missed by the open loop's drift)."""
        loop = appell.build(arm_spec(closed_loop=True))
        t = np.linspace(0.0, T, N * SUB * 8 + 1)
        x0, hold = self.equilibrium(START, self.nominal)
        res = appell.simulate(loop, (0.0, T), x0=x0, method="radau5", rtol=1e-7, atol=1e-9, t_eval=t)
        inputs = res.inputs()[:, [loop.q_names.index(n) for n in ACTUATED]]
        U = np.array([inputs[8 * SUB * k: 8 * SUB * (k + 1)].mean(axis=0) for k in range(N)]).T
        X = np.zeros((self.nx, N * SUB + 1))
        X[:, 0] = x0
        for j in range(N * SUB):
            X[:, j + 1] = np.asarray(self.step(X[:, j], U[:, j // SUB], self.nominal)).ravel()
        _, hold_goal = self.equilibrium(GOAL, self.nominal)
        return {"m": self.nominal, "X": X, "U": U, "hold_start": hold, "hold_goal": hold_goal}

    def replay(self, sol, dense=2001):
        """The solution's inputs in one :func:`appell.simulate` run from its start equilibrium at its
        payload: ``(result, load factor at the nodes, load factor on a dense grid, state gap at T)``."""
        model = self.model
        grid = np.linspace(0.0, T, N + 1)
        Uf = np.zeros((self.nq, N))
        Uf[self.ia] = sol["U"]
        t_eval = np.union1d(self.t_nodes, np.linspace(0.0, T, dense))
        res = appell.simulate(model, (0.0, T), x0=sol["X"][:, 0], p={PAYLOAD: sol["m"]},
                              inputs=piecewise_constant(model, grid, Uf), controllers=[], method="dopri5",
                              rtol=RTOL, atol=ATOL, t_eval=t_eval)
        return res, self.load_factor(res, sol, self.t_nodes), self.load_factor(res, sol, res.t), \
            self.goal_gap(res.x[-1], sol)

    def load_factor(self, res, sol, times):
        """``max_i |u_i| / U_i + |w_i| / W_i`` at ``times`` (on both sides of a switch of the held
        inputs), on the replayed motor speeds: <= 1 inside the envelope."""
        w = np.abs(res.x[:, [self.nq + i for i in self.ia]]) / NO_LOAD
        idx = np.searchsorted(res.t, times)
        assert np.allclose(res.t[idx], times)
        worst = 0.0
        for j, tj in zip(idx, times):
            ks = {min(int(np.floor(tj / (T / N) + 1e-9)), N - 1), min(max(int(np.ceil(tj / (T / N) - 1e-9)) - 1, 0),
                                                                       N - 1)}
            for k in ks:
                worst = max(worst, float(np.max(np.abs(sol["U"][:, k]) / STALL + w[j])))
        return worst

    def goal_gap(self, x_T, sol):
        """The replayed state at T against the goal: joint positions (m or rad) and every rate (per s)."""
        nq = self.nq
        return float(max(np.max(np.abs(x_T[self.ij] - GOAL)), np.max(np.abs(x_T[nq:]))))

    def feasible(self, m, guess):
        """The bisection's test at payload ``m``: the least load factor the fixed-``m`` OCP reaches,
        replayed; ``(feasible, solution, replayed load factor)``."""
        sol = self.solve(m, guess)
        _, s_nodes, _, gap = self.replay(sol)
        return s_nodes <= 1.0, sol, s_nodes, gap


def bisection(problem, ocp, known=None):
    """The largest feasible payload by bisection, started 1 % either side of the OCP's, each test
    warm-started from the nearest solution so far (``known``: ``{m: problem.feasible(m, ...)}`` already
    decided). Returns a dict with the bracket's history."""
    m_star = ocp["m"]
    lo, hi = m_star * (1 - BRACKET), m_star * (1 + BRACKET)
    history = []
    solutions = {m_star: ocp}
    known = dict(known or {})

    def test(m):
        near = min(solutions, key=lambda k: abs(k - m))
        ok, sol, s, gap = known.pop(m) if m in known else problem.feasible(m, solutions[near])
        solutions[m] = sol
        history.append({"m": m, "feasible": bool(ok), "s": s, "iterations": sol["iterations"], "cpu": sol["cpu"],
                        "gap": gap, "status": sol["status"]})
        return ok

    bracket_holds = test(lo) and not test(hi)
    while bracket_holds and hi - lo > BISECTION_TOL * m_star:
        mid = 0.5 * (lo + hi)
        if test(mid):
            lo = mid
        else:
            hi = mid
    return {"low": lo, "high": hi, "m": 0.5 * (lo + hi), "bracket_holds": bracket_holds, "history": history}


def run(print_level=0):
    """Everything the example reports: the OCP, its replay, the bisection, and the figures."""
    cpu = time.process_time()
    model = appell.build(arm_spec(), parameters=[PAYLOAD])
    problem = Problem(model)
    guess = problem.initial_guess()
    # the spec's payload first, at the least load factor (a problem that is feasible from any start),
    # then the largest payload from there
    nominal = problem.solve(problem.nominal, guess, print_level=print_level)
    ocp = problem.solve(None, nominal, print_level=print_level)
    # IPOPT's optimum is local: if 1 % more payload is still feasible, maximise again from that solution
    restarts = []
    for _ in range(MAX_RESTARTS + 1):
        upper = ocp["m"] * (1 + BRACKET)
        check = problem.feasible(upper, ocp)
        if not check[0] or len(restarts) == MAX_RESTARTS:
            break
        restarts.append({"m": ocp["m"], "feasible_above": upper, "s": check[2], "iterations": ocp["iterations"]})
        ocp = problem.solve(None, check[1], print_level=print_level)
    res, s_nodes, s_dense, gap = problem.replay(ocp)
    bis = bisection(problem, ocp, known={upper: check})  # the loop ends having checked this ocp's upper end
    tip = res.points()["forearm.tip_v"], res.points()["forearm.tip_w"]
    summary = {"status": ocp["status"], "iterations": ocp["iterations"], "ocp_cpu": ocp["cpu"],
               "payload": ocp["m"], "nominal": problem.nominal, "restarts": restarts,
               "bisection_payload": bis["m"], "bisection_low": bis["low"], "bisection_high": bis["high"],
               "bracket_holds": bis["bracket_holds"], "ratio": bis["m"] / ocp["m"],
               "bisection_solves": len(bis["history"]),
               "bisection_iterations": sum(h["iterations"] for h in bis["history"]),
               "bisection_cpu": sum(h["cpu"] for h in bis["history"]),
               "replay_goal_gap": gap, "replay_node_gap": float(np.max(np.abs(res.x[-1] - ocp["X"][:, -1]))),
               "load_nodes": s_nodes, "load_dense": s_dense,
               "hold_goal": ocp["hold_goal"].tolist(),
               "tip_deflection_mm": 1e3 * float(np.max(np.hypot(*tip))),
               "shooting_runs": dict(problem.step.stats), "cpu": time.process_time() - cpu}
    return {"problem": problem, "ocp": ocp, "replay": res, "bisection": bis, "summary": summary,
            "guess": guess}


def table(out):
    """The result table (text)."""
    s = out["summary"]
    rows = [f"IPOPT (max m): {s['status']}, {s['iterations']} iterations, {s['ocp_cpu']:.1f} s CPU",
            f"payload capacity (OCP)        {s['payload']:.5f} kg  ({s['payload'] / s['nominal']:.3f} x the spec's "
            f"{s['nominal']} kg)",
            f"payload capacity (bisection)  {s['bisection_payload']:.5f} kg  bracket [{s['bisection_low']:.5f}, "
            f"{s['bisection_high']:.5f}], {s['bisection_solves']} solves, {s['bisection_iterations']} iterations, "
            f"{s['bisection_cpu']:.1f} s CPU",
            f"bisection / OCP               {s['ratio']:.6f}",
            *[f"  restart: IPOPT stopped at {r['m']:.5f} kg, but {r['feasible_above']:.5f} kg is feasible "
              f"(s = {r['s']:.6f}): maximised again from there" for r in s["restarts"]],
            f"replay: goal gap at T {s['replay_goal_gap']:.2e} (rad, m, per s); IPOPT's last node "
            f"{s['replay_node_gap']:.2e}",
            f"replay: load factor max |u|/U + |w|/W at the nodes {s['load_nodes']:.8f}, between them "
            f"{s['load_dense']:.6f}",
            f"peak tip deflection {s['tip_deflection_mm']:.2f} mm; whole example {s['cpu']:.0f} s CPU"]
    for h in out["bisection"]["history"]:
        rows.append(f"  bisection m = {h['m']:.5f} kg: s = {h['s']:.6f} "
                    f"({'feasible' if h['feasible'] else 'infeasible'}), {h['iterations']} iterations, "
                    f"{h['cpu']:.1f} s CPU")
    return "\n".join(rows)


def figure(out, path=None):
    """The optimal inputs against their speed-dependent limits on the replayed motion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = path or Path(os.environ.get("APPELL_EXAMPLES_OUT", ".")) / "design_load_capacity.png"
    problem, ocp, res = out["problem"], out["ocp"], out["replay"]
    w = np.abs(res.x[:, [problem.nq + i for i in problem.ia]])
    fig, ax = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    grid = np.linspace(0.0, T, N + 1)
    for i, (label, unit) in enumerate((("yaw torque", "N m"), ("elevation torque", "N m"), ("slide force", "N"))):
        env = STALL[i] * (1 - w[:, i] / NO_LOAD[i])
        ax[i].fill_between(res.t, env, STALL[i] * 1.05, color="0.85", lw=0)
        ax[i].fill_between(res.t, -STALL[i] * 1.05, -env, color="0.85", lw=0, label="outside the envelope")
        ax[i].step(grid, np.append(ocp["U"][i], ocp["U"][i, -1]), where="post", label="optimal input")
        ax[i].set_ylabel(f"{label} ({unit})")
        ax[i].set_ylim(-STALL[i] * 1.05, STALL[i] * 1.05)
    ax[0].set_title(f"payload {ocp['m']:.3f} kg: inputs and the limits U (1 - |w|/W) on the replayed speeds")
    ax[0].legend(loc="lower left", fontsize=8)
    ax[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


if __name__ == "__main__":
    out = run(print_level=0)
    print(table(out))
    print("wrote", figure(out))
