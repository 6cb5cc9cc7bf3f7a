"""Exudyn reference histories: a planar elastic beam sliding through a clamp ("sleeve") on a turning hub.

    python -m benchmarks.reference.sliding                  # both cases, ~24 min on one core
    python -m benchmarks.reference.sliding --case slide_free --jobs 2   # B: 8 min on two cores

STATUS (read first): both JSON files are written by this script (``main``,
full grid; A about 9 min on one core; B about 15 min of CPU, 7.9 min wall with
``--jobs 2``, the output does not depend on ``--jobs``).
The references are extrapolated, NOT converged to 0.2 %; the stated error
estimates (``meta.error_estimate_pct_of_peak``, % of the reference peak,
max over the 0.01 s grid, mesh/gap part + step part (+ mesh part for B)) are:
  A (clamp, meshes 80/160/320/640, step 1e-3, first-order Richardson
    2 q(640) - q(320), plus a step correction from 320 elements at steps
    1e-3/5e-4/2.5e-4): y_front 0.53 %, y_tail 2.29 %, x_front 0.004 %.
    Observed mesh order (history max norm) 1.46 / 1.05 / 1.56. The step
    convergence is irregular (history order 0.14 / 0.56, peak order 0.97 /
    2.09), so the step part of the estimate is the whole step correction.
  B (two-roller sleeve, gaps 0.05/0.025/0.0125/0.00625 m at 640 elements;
    each gap extrapolated (first order) in the step, from steps 1e-3/5e-4 at
    d = 0.05, 0.025 and from 5e-4/2.5e-4 at d = 0.0125, 0.00625; then
    Richardson to d -> 0 of the two smallest gaps with the observed order of
    the three smallest, clipped to [1, 2]: eta 1.64, y_front 1.00 (0.991),
    y_tail 1.01; previous triple 0.98 / 1.11 / 1.07): total eta 0.143 %,
    y_front 0.60 %, y_tail 3.63 %, x_front 0.144 %. Parts: gap (|E_p(last
    triple) - E_p(previous triple)|) 0.056 / 0.33 / 2.08; step 0.0002 / 0.013
    / 0.51 (single-level estimate at d = 0.0125, steps 1e-3/5e-4/2.5e-4,
    step order 1.01/1.01/0.94, times (2^p + 1/4)/(2^p - 1) for the gap
    extrapolation; cross-check: the reference with steps 1e-3/5e-4 at every
    gap differs by 0.009 / 0.036 / 1.42); mesh 0.088 / 0.25 / 1.04 (1280 vs
    640 elements at d = 0.00625, 0.060 / 0.126 / 0.526, times 2^p/(2^p - 1);
    the old estimates had no mesh part). Over t <= 2 s only (hub stops, tail
    >= 0.71 m; meta.error_estimate_pct_of_peak_before_t): eta 0.062, y_front
    0.40, y_tail 1.01 (gap 0.43, mesh 0.07, plus the full-history step part
    0.51). The y_tail error sits in the last second: the differences grow
    steadily after ~1.5 s to their maximum at t = 3 s, where the tail (0.45 m)
    vibrates at ~11 Hz with only 14 % of the peak amplitude; about half of it
    is a phase drift (zero crossings 1 ms apart at t = 2.94 s; a 1.4 ms time
    shift halves the gap-part difference, 2.08 -> 1.09 %), the rest amplitude.
    Mesh, step and gap all act there (mesh 0.53 % full vs 0.036 % t <= 2 s,
    step cross-check 1.42 vs 0.03 %). The gap 0.05 is not asymptotic for the
    short tail (the first-order pair extrapolations differ by 10.2 % for
    (0.05, 0.025)-(0.025, 0.0125), 1.27 % for the next pair at steps 1e-3/5e-4
    everywhere); second-order extrapolation (q0 + a d + b d^2) is not used:
    its last-two difference is 1.81 % (y_tail) and the finest triple's y
    orders are 1.0; it differs from the reference by 0.005 / 0.15 / 0.74 %.
    Against the previous reference (320 elements, gaps 0.05-0.0125, steps
    1e-3/5e-4, first order): max difference eta 0.0065 %, y_front 0.31 %,
    y_tail 2.51 % (t <= 2 s: 0.0036 / 0.14 / 0.49 %), x_front 0.0063 %.
  The roller sleeve has an O(step/gap) artefact (eta(3 s) at d = 0.0125, 640
  elements: 0.50650 / 0.50544 / 0.50491 m at steps 1e-3 / 5e-4 / 2.5e-4; the
  step effect doubles as the gap halves: at d = 0.00625 0.50866 / 0.50658 /
  0.50556 m), hence the per-gap step extrapolation, with the halved steps at
  the two smallest gaps; without it (320 elements, earlier version) the gap
  extrapolation of eta had an apparent order 0.15.
  Earlier versions had a one-step lead of the clamp: Exudyn calls the
  pre-step function with the END time of the coming step (checked), fixed
  here. The axialForce "eshelby" correction of the shipped joint (earlier
  versions) did not converge in the mesh and is removed; the shipped joint is
  kept as a cross-check (``exudyn_native_joint``: eta(3 s) = 0.4575 m against
  the reference's 0.5046 m, the missing Eshelby force).
  Newton absolute tolerance 2e-5: 1e-6 fails at 320 elements (round-off of
  the EA/le residual); 1e-5 vs 1e-6 at 160 elements differ by < 3e-4 %. The
  spectral-radius check of earlier versions is not rerun (RHO_INF = 0.98).

Physical model (the one appell's sliding-beam model describes): a hub at the
origin turns about z by the prescribed angle ``theta(t)``; the sleeve is at the
hub origin and its axis is the hub x axis. A uniform Euler–Bernoulli beam of
length ``L`` (density ``rho``, area ``A``, second moment ``I``, Young's modulus
``E``) passes through the sleeve; the front part (along +x) has length
``l(t) = l0 + eta(t)``, the tail (along -x) ``L - l(t)``; both are cantilevers
clamped (position and slope) at the sleeve; ``eta`` is the material
displacement along x through the sleeve. No gravity, no friction, planar.

Exudyn model: ``n`` ANCF cable elements (``ObjectANCFCable2D``, geometrically
exact: axial strain and curvature of the exact position field, cubic Hermite
position/slope interpolation, axial stiffness ``EA``) in a Lagrangian
(material) mesh from the tail end (material coordinate ``X = 0``) to the
front end (``X = L``); at ``t = 0`` the beam lies on the hub x axis from
``-(L - l0)`` to ``l0``. The hub is a rigid body whose x, y and angle are
prescribed by ``CoordinateConstraint``s (the angle through an
``offsetUserFunction``). The sleeve sits at the material point
``X_s(t) = L - l0 - eta(t)``, which moves through the elements.

* Case A (``slide_prescribed``, eta prescribed) -- sleeve "clamp": one
  ``ObjectJointGeneric`` per element between the hub marker and a
  ``MarkerBodyRigid`` on that element (position = beam point, orientation =
  slope direction), constrained axes x, y and rotation z. Before every step a
  pre-step user function moves the marker of the element holding
  ``X_s(t_{n+1})`` to that local position and activates only that element's
  joint. The index-3 constraint is therefore exact at every step end: the
  material point ``X_s(t_n)`` is at the hub origin with its slope along the
  hub x axis (checked: ``checks.sleeve_point_max_m``, ``sleeve_angle_max_rad``).
  The reaction is a full force (both components) and a couple, so the axial
  reaction is whatever drives the prescribed sliding; the configurational
  (Eshelby) force is part of that drive force and does not change the motion.

* Case B (``slide_free``, eta free). The shipped clamp (cross-check only,
  ``sleeve="exudyn"``): ``ObjectJointSliding2D``
  (``classicalFormulation=True``, ``constrainRotation=True``) between the hub
  marker and the cable elements (``slidingMarkerNumbers`` /
  ``slidingMarkerOffsets``; the global sliding coordinate ``s_g = X_s`` is a
  data coordinate updated after each step, the within-step increment ``s`` an
  algebraic unknown). What this joint does at the sleeve (Exudyn 1.13.6 docs
  of ObjectJointSliding2D and main/src/Objects/CObjectJointSliding2D.cpp):
  algebraic unknowns ``z = [lambda_0, lambda_1, s, mu]``; equations
  ``r(s) - p_hub = 0`` (2), ``[lambda_0, lambda_1] . r'(s) - |r'(s)| f_ax = 0``
  ("force in sliding direction = f_ax", the equation that determines ``s``),
  and ``r'(s) . n_hub = 0`` (slope along the sleeve axis, multiplier ``mu``);
  the beam receives ``C_q^T z`` (CSystem::ComputeODE2ProjectedReactionForces).
  Hence the joint transmits a force normal to the beam and a couple ``mu``
  but an axial force of exactly ``f_ax`` (the ``axialForce`` parameter,
  default 0): the variationally consistent sliding equation of a
  frictionless clamp is ``lambda . r'(s) + mu r''(s) . n_hub = 0`` (the
  derivative of the constraints ``lambda . (r(s) - p) + mu r'(s) . n`` with
  respect to the massless ``s``), and the term ``mu r'' . n`` -- reaction
  couple (= bending-moment jump) times curvature, i.e. the Eshelby-like force
  ``(M_front^2 - M_tail^2) / (2 EI)`` of a frictionless sleeve (Bigoni et al.)
  -- is missing. With ``f_ax = 0`` the clamp is not conservative (it does the
  work ``-mu (r'' . n) ds``). Two further details of the source: the Newton
  matrix lacks ``d(r' . n)/ds`` (``jacobian_AE(3,2) = 0``), and the ODE2
  reaction carries the term ``s * d(lambda . r')/dq`` (the third "multiplier"
  is the step increment ``s``), an O(step) artefact that vanishes under step
  refinement; in the roller sleeve (same joint, reactions ~ M/d) it is
  O(step/d), hence the step extrapolation of every gap.
  Reference (``sleeve="rollers"``): a physical sleeve of length ``d`` made of
  two frictionless bilateral rollers (two ``ObjectJointSliding2D`` without
  rotation constraint at hub x = +-d/2, each carries only a force normal to
  the beam, so the sleeve is conservative and the configurational force
  arises from the inclination of the roller forces), eta = mean of the two
  sliding displacements; extrapolated to ``d -> 0``. The mesh (640 elements,
  3.125 mm = d/2 at the smallest gap) resolves the gap; mesh check at d =
  0.00625 with 1280 elements (Newton absolute tolerance 1e-4 there: 2e-5
  fails at 0.655 s), counted in the error estimate. ``sleeve="exudyn"`` (the joint as shipped,
  ``constrainRotation=True``, ``f_ax = 0``) is a cross-check only.

Solver: generalised-alpha (index 3), spectral radius ``RHO_INF`` (0.98), fixed
step, full Newton, EigenSparse, Newton absolute tolerance ``NEWTON_ABS_TOL``.

Cases (SI units, aluminium strip 20 mm x 3 mm bending about its weak axis in
the plane of rotation): L = 2, rho = 2700, A = 6e-5, I = 4.5e-11, E = 7e10
(EI = 3.15 N m^2, rho A = 0.162 kg/m). Hub angle
``theta = travel (s - sin(2 pi s) / (2 pi))``, ``s = min(t / ramp, 1)``
(rest to rest, peak rate ``2 travel / ramp`` at ``ramp / 2``).
  A: l0 = 1.0, travel = 3 rad, ramp = 2 s (peak rate 3 rad/s), eta =
     0.5 (s - sin(2 pi s)/(2 pi)), s = min(t / 3, 1) (pushed out 0.5 m),
     t_end = 4 s.
  B: l0 = 1.05, travel = 2 rad, ramp = 2 s (peak rate 2 rad/s), eta(0) = 0,
     eta'(0) = 0, t_end = 3 s (centrifugal pull-out; the beam keeps sliding
     after the hub stops).

Outputs (hub frame: x along the sleeve axis, y perpendicular in the plane,
positive y = positive rotation sense, so y < 0 lags a positive spin-up):
``y_front``/``y_tail`` (transverse position of the front/tail end, node at
X = L / X = 0), ``x_front`` (axial position of the front end), ``eta``, and
``theta`` on a 0.01 s grid.

Convergence / reference (JSON: ``meta``, ``study``, ``step_study``, ``runs``):
Case A: meshes ``MESHES_A`` refined by 2, first-order Richardson ``E = 2
q(fine) - q(coarse)`` of the two finest; observed order from three levels
(history max norm and peak); error estimate = max |E(finest pair) - E(next
pair)| in % of the reference peak (x_front: of x_front - l0). Step study
(``STEP`` and ``STEPS_CHECK``) at one level: order p (clipped to [1, 2]);
case A adds the correction E_p(5e-4, 2.5e-4) - q(1e-3) of 320 elements to the
mesh-extrapolated histories; the step part of the estimate is |E_p(h, h/2) -
E_p(h/2, h/4)| if the observed order is >= 0.8, else the whole correction.
Case B (``gap_study``): gaps ``GAPS_B`` refined by 2, each first
step-extrapolated (``STEP``/h2 at the larger gaps, h2/h4 at the two smallest,
``STEPS_CHECK`` = (h2, h4); step order from ``step_study`` at the
second-smallest gap); per output the observed order p of each gap triple
(history max norm, clipped to [1, 2]) and ``E_p = q(d/4) + (q(d/4) -
q(d/2)) / (2^p - 1)``; reference = E_p of the three smallest gaps; error
estimate = gap part max |E_p(last) - E_p(previous)| + step part
(``step_study.propagation``) + mesh part (``mesh_check``), also over t <= 2 s
(``meta.error_estimate_pct_of_peak_before_t``); first- and second-order
alternatives in ``study.alternatives``. ``histories`` = the reference (t,
theta, eta, y_front, y_tail, x_front, x_tail on 0.01 s).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

BEAM = {"length": 2.0, "density": 2700.0, "area": 6.0e-5, "second_moment": 4.5e-11, "youngs_modulus": 7.0e10}
CASES = {
    "slide_prescribed": dict(BEAM, l0=1.0, travel=3.0, ramp=2.0, eta_travel=0.5, eta_ramp=3.0, t_end=4.0,
                             free=False),
    "slide_free": dict(BEAM, l0=1.05, travel=2.0, ramp=2.0, t_end=3.0, free=True),
}
MESHES_A = (80, 160, 320, 640)  # case A: clamp, meshes refined by 2 (first-order Richardson)
STEP = 1e-3  # step of all main runs
STEPS_CHECK = (5e-4, 2.5e-4)  # step study (with STEP) at one level: observed order and step correction
GAPS_B = (0.05, 0.025, 0.0125, 0.00625)  # case B: roller gaps (m), refined by 2 (observed-order extrapolation)
MESH_B = 640  # case B: elements of all gap runs (element length 3.125 mm = half the smallest gap)
MESH_CHECK_B = (0.00625, 1280, 1e-4, 160)  # case B: mesh check (gap, elements vs MESH_B, Newton abs. tolerance:
# 2e-5 fails at 1280 elements) and the shipped joint's elements
T_EARLY_B = 2.0  # case B: the error estimate is also given over t <= T_EARLY_B (hub stops; tail still long)
RHO_INF = 0.98
NEWTON_ABS_TOL = 2e-5  # 1e-6 fails at 320 elements (round-off of the EA/le residual); 1e-5 vs 1e-6 at 160 el: < 3e-4 %
DT_OUT = 0.01
OUTPUTS = ("y_front", "y_tail", "eta", "x_front")
MAIN_OUTPUTS = {"slide_prescribed": ("y_front", "y_tail", "x_front"), "slide_free": ("eta", "y_front", "y_tail",
                                                                                        "x_front")}


def cycloid(t, travel, ramp):
    """``travel (s - sin(2 pi s)/(2 pi))``, ``s = min(t/ramp, 1)`` (scalar, math)."""
    s = min(max(t / ramp, 0.0), 1.0)
    return travel * (s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi))


def simulate(case: str, n: int, step: float, *, rho_inf: float = RHO_INF, sleeve: str | None = None,
             gap: float = 0.05, newton_abs_tol: float | None = None) -> dict:
    """One run. ``sleeve``: ``clamp`` (case A), ``rollers`` (case B, ``gap`` m), ``exudyn`` (shipped joint).

    Returns the step-grid histories ``t``, ``theta``, ``eta``, ``y_front``,
    ``y_tail``, ``x_front``, plus ``wall_s``, ``newton_per_step``, ``checks``;
    or ``failed_at`` (s) if Newton failed.
    """
    import exudyn as exu
    from exudyn.beams import GenerateBeamElementsAlongLine
    from exudyn.itemInterface import (MarkerBodyCable2DCoordinates, MarkerBodyRigid, MarkerNodeCoordinate,
                                      NodeGenericData, NodePointGround, NodeRigidBody2D, ObjectANCFCable2D,
                                      ObjectConnectorCoordinate, ObjectJointGeneric, ObjectJointSliding2D,
                                      ObjectRigidBody2D, SensorNode)
    p = CASES[case]
    sleeve = sleeve or ("rollers" if p["free"] else "clamp")
    L, l0, travel, ramp, t_end = p["length"], p["l0"], p["travel"], p["ramp"], p["t_end"]
    le = L / n
    start = time.perf_counter()
    mbs = exu.SystemContainer().AddSystem()
    cable = ObjectANCFCable2D(physicsMassPerLength=p["density"] * p["area"],
                              physicsBendingStiffness=p["youngs_modulus"] * p["second_moment"],
                              physicsAxialStiffness=p["youngs_modulus"] * p["area"])
    beam = GenerateBeamElementsAlongLine(mbs, [-(L - l0), 0.0, 0.0], [l0, 0.0, 0.0], n, cable)
    elems, nodes = beam["elements"], beam["nodes"]
    hub_node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0]))
    hub = mbs.AddObject(ObjectRigidBody2D(nodeNumber=hub_node, mass=1.0, inertia=1.0))
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
    for i in range(3):
        kw = {"offsetUserFunction": lambda mbs, t, item, off: cycloid(t, travel, ramp)} if i == 2 else {}
        mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[ground, mbs.AddMarker(
            MarkerNodeCoordinate(nodeNumber=hub_node, coordinate=i))], **kw))
    checks: dict = {}
    rec: list = []

    if sleeve == "clamp":
        if p["free"]:
            raise ValueError("the clamp sleeve prescribes eta")
        hub_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=hub, localPosition=[0.0, 0.0, 0.0]))
        markers, joints = [], []
        for e in elems:
            markers.append(mbs.AddMarker(MarkerBodyRigid(bodyNumber=e, localPosition=[0.5 * le, 0.0, 0.0])))
            joints.append(mbs.AddObject(ObjectJointGeneric(markerNumbers=[hub_marker, markers[-1]],
                                                           constrainedAxes=[1, 1, 0, 0, 0, 1],
                                                           activeConnector=False)))
        state = {"k": -1, "pos": 0.0, "ang": 0.0}

        def eta_of(t):
            return cycloid(t, p["eta_travel"], p["eta_ramp"])

        def pre(mbs, t):
            # Exudyn calls the pre-step function with t = END time of the coming step (checked: first call
            # t = step); the state is still the converged one at t - step.
            if state["k"] >= 0:  # check the constraint at t - step: material point X_s(t - step) at the origin
                t0 = t - step
                th = cycloid(t0, travel, ramp)
                pos = mbs.GetMarkerOutput(markers[state["k"]], exu.OutputVariableType.Position)
                rot = mbs.GetMarkerOutput(markers[state["k"]], exu.OutputVariableType.Rotation)
                state["pos"] = max(state["pos"], float(np.hypot(pos[0], pos[1])))
                state["ang"] = max(state["ang"], abs(float(rot[2]) - th))
                rec.append((t0, eta_of(t0)))
            x = L - l0 - eta_of(t)  # the clamp acts at the step end t
            k = min(int(x / le), n - 1)
            mbs.SetMarkerParameter(markers[k], "localPosition", [x - k * le, 0.0, 0.0])
            if k != state["k"]:
                if state["k"] >= 0:
                    mbs.SetObjectParameter(joints[state["k"]], "activeConnector", False)
                mbs.SetObjectParameter(joints[k], "activeConnector", True)
                state["k"] = k
            return True

        pre(mbs, 0.0)  # initial configuration: clamp at X_s(0)
        state["pos"] = state["ang"] = 0.0
        finish = lambda mbs: (rec.append((t_end, eta_of(t_end))),
                              checks.update(sleeve_point_max_m=state["pos"], sleeve_angle_max_rad=state["ang"]))
    else:
        cms = [mbs.AddMarker(MarkerBodyCable2DCoordinates(bodyNumber=e)) for e in elems]
        offsets = [k * le for k in range(n)]

        def add_joint(x_hub, rotation):
            hub_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=hub, localPosition=[x_hub, 0.0, 0.0]))
            s_g = L - l0 + x_hub
            k = min(int(s_g / le + 1e-9), n - 1)
            data = mbs.AddNode(NodeGenericData(initialCoordinates=[k, s_g], numberOfDataCoordinates=2))
            j = mbs.AddObject(ObjectJointSliding2D(markerNumbers=[hub_marker, cms[k]], slidingMarkerNumbers=cms,
                                                   slidingMarkerOffsets=offsets, nodeNumber=data,
                                                   classicalFormulation=True, constrainRotation=rotation,
                                                   axialForce=0.0))
            return j, data, s_g

        joints = [add_joint(-0.5 * gap, False), add_joint(0.5 * gap, False)] if sleeve == "rollers" \
            else [add_joint(0.0, True)]
        def eta_now(mbs):
            return float(np.mean([s0 - mbs.GetNodeOutput(d, exu.OutputVariableType.Coordinates)[1]
                                  for _, d, s0 in joints]))

        def pre(mbs, t):
            rec.append((t - step, eta_now(mbs)))  # t = end time of the coming step; state at t - step
            return True

        def finish(mbs):
            rec.append((t_end, eta_now(mbs)))

    mbs.SetPreStepUserFunction(pre)
    sensors = [mbs.AddSensor(SensorNode(nodeNumber=k, outputVariableType=exu.OutputVariableType.Position,
                                        storeInternal=True, writeToFile=False)) for k in (nodes[-1], nodes[0])]
    mbs.Assemble()
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime, ti.numberOfSteps, ti.adaptiveStep, ti.verboseMode = t_end, int(round(t_end / step)), False, 0
    ti.newton.useModifiedNewton = False
    ti.newton.absoluteTolerance = newton_abs_tol or NEWTON_ABS_TOL
    ti.generalizedAlpha.spectralRadius = rho_inf
    settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = step
    built = time.perf_counter()
    try:
        exu.SolveDynamic(mbs, settings)
    except exu.SolverError:
        return {"failed_at": float(mbs.sys["dynamicSolver"].it.currentTime)}
    solved = time.perf_counter()
    finish(mbs)
    front, tail = (mbs.GetSensorStoredData(s) for s in sensors)
    t = front[:, 0]
    th = np.array([cycloid(x, travel, ramp) for x in t])
    c, s = np.cos(th), np.sin(th)
    rec = np.array(rec)
    out = {"t": t, "theta": th, "eta": np.interp(t, rec[:, 0], rec[:, 1]),
           "x_front": c * front[:, 1] + s * front[:, 2], "y_front": -s * front[:, 1] + c * front[:, 2],
           "x_tail": c * tail[:, 1] + s * tail[:, 2], "y_tail": -s * tail[:, 1] + c * tail[:, 2],
           "wall_s": solved - start, "solve_s": solved - built,
           "newton_per_step": mbs.sys["dynamicSolver"].it.newtonStepsCount / ti.numberOfSteps, "checks": checks}
    return out


def _grid(case):
    t_end = CASES[case]["t_end"]
    return np.linspace(0.0, t_end, int(round(t_end / DT_OUT)) + 1)


def _sampled(run, case):
    tg = _grid(case)
    return {k: np.interp(tg, run["t"], run[k]) for k in ("theta", "eta", "y_front", "y_tail", "x_front", "x_tail")}


def _scale(case, ref, key):
    q = ref[key] - CASES[case]["l0"] if key == "x_front" else ref[key]
    return float(np.max(np.abs(q)))


def deviations(case, run_s, ref_s, keys=None):
    """Largest difference over the 0.01 s grid, in % of the peak of ``ref_s`` (x_front: of x_front - l0)."""
    return {k: 100.0 * float(np.max(np.abs(run_s[k] - ref_s[k]))) / _scale(case, ref_s, k)
            for k in (keys or MAIN_OUTPUTS[case])}


def deviations_before(case, run_s, ref_s, t_max, keys=None):
    """As ``deviations`` but over ``t <= t_max`` only (still in % of the full-history peak of ``ref_s``)."""
    m = _grid(case) <= t_max + 1e-9
    return {"t_max": t_max, **{k: 100.0 * float(np.max(np.abs(run_s[k][m] - ref_s[k][m]))) / _scale(case, ref_s, k)
                               for k in (keys or MAIN_OUTPUTS[case])}}


def peaks(sampled, keys=OUTPUTS):
    out = {}
    for k in keys:
        i = int(np.argmax(np.abs(sampled[k])))
        out[k] = [float(sampled[k][i]), float(i * DT_OUT)]
    return out


def extrapolate(coarse, fine, order=1.0, ratio=2.0):
    """Richardson: ``fine + (fine - coarse) / (ratio**order - 1)`` (first order, ratio 2: ``2 fine - coarse``)."""
    return {k: fine[k] + (fine[k] - coarse[k]) / (ratio**order - 1.0) for k in fine}


def observed_order(s1, s2, s3, key, ratio=2.0):
    """Order from three levels refined by ``ratio``: history max-norm and peak value."""
    d12, d23 = float(np.max(np.abs(s1[key] - s2[key]))), float(np.max(np.abs(s2[key] - s3[key])))
    p1, p2, p3 = (float(s[key][np.argmax(np.abs(s[key]))]) for s in (s1, s2, s3))
    pk = (math.log(abs(p1 - p2) / abs(p2 - p3)) / math.log(ratio)) if abs(p2 - p3) > 0 and p1 != p2 else None
    return {"history_max_norm": math.log(d12 / d23) / math.log(ratio) if d23 > 0 else None, "peak": pk,
            "diff_max_norm_m": [d12, d23]}


def step_study(case, levels):
    """``levels``: [(row, sampled)] at steps h, h/2, h/4 (same mesh/gap). Per output: observed order p (history
    max norm, clipped to [1, 2]), step correction ``c = E_p(h/2, h/4) - q(h)`` (E_p: Richardson of order p), and
    the error estimate in % of the peak: ``max |E_p(h, h/2) - E_p(h/2, h/4)|`` if the observed order is >= 0.8
    (asymptotic), else (irregular step convergence) the whole correction ``max |c|``."""
    keys = MAIN_OUTPUTS[case]
    s1, s2, s3 = (x[1] for x in levels)
    corr, orders, est, size = {}, {}, {}, {}
    for k in s1:
        o = observed_order(s1, s2, s3, k) if k in keys else None
        po = o["history_max_norm"] if o else None
        pc = min(max(po if po is not None else 1.0, 1.0), 2.0)
        corr[k] = s3[k] + (s3[k] - s2[k]) / (2.0**pc - 1.0) - s1[k]
        if k in keys:
            orders[k] = {"observed": o, "used": pc}
            sc = _scale(case, s1, k)
            e12 = s2[k] + (s2[k] - s1[k]) / (2.0**pc - 1.0)
            e23 = s3[k] + (s3[k] - s2[k]) / (2.0**pc - 1.0)
            regular = po is not None and po >= 0.8
            est[k] = 100.0 * float(np.max(np.abs(e23 - e12) if regular else np.abs(corr[k]))) / sc
            orders[k]["estimate_from"] = "|E(h,h/2) - E(h/2,h/4)|" if regular else "whole correction (irregular)"
            size[k] = 100.0 * float(np.max(np.abs(corr[k]))) / sc
    return corr, {"levels": [x[0]["label"] for x in levels], "order": orders, "error_estimate_pct": est,
                  "correction_size_pct": size}


def _run(case, label, n, step=STEP, **kw):
    r = simulate(case, n, step, **kw)
    if "failed_at" in r:
        raise RuntimeError(f"{case} {label}: Newton failed at {r['failed_at']:g} s")
    smp = _sampled(r, case)
    row = {"label": label, "elements": n, "step": step, **({"gap": kw["gap"]} if "gap" in kw else {}),
           **({"newton_abs_tol": kw["newton_abs_tol"]} if "newton_abs_tol" in kw else {}),
           "sleeve": kw.get("sleeve", "rollers" if CASES[case]["free"] else "clamp"), "peaks": peaks(smp),
           "eta_end": float(smp["eta"][-1]), "x_front_end": float(smp["x_front"][-1]),
           "wall_s": round(r["wall_s"], 2), "solve_s": round(r["solve_s"], 2),
           "newton_per_step": round(r["newton_per_step"], 4), "checks": r["checks"]}
    print(f"  {case} {label}: {n} el, step {step:g}: y_front {row['peaks']['y_front'][0]:+.6f} "
          f"y_tail {row['peaks']['y_tail'][0]:+.6f} eta_end {row['eta_end']:.6f} x_front_end "
          f"{row['x_front_end']:.6f}  {r['wall_s']:.1f} s, {r['newton_per_step']:.2f} it/step", flush=True)
    return row, smp



def _run_job(job):
    case, label, n, step, kw = job
    return _run(case, label, n, step, **kw)


def _run_all(jobs, n_jobs=1):
    """Run ``jobs`` = [(case, label, n, step, kw)] (``n_jobs`` processes); returns [(row, sampled)] in order."""
    if n_jobs <= 1:
        return [_run_job(j) for j in jobs]
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=n_jobs) as pool:
        return list(pool.map(_run_job, jobs))

def _hist(s):
    return {k: [round(float(v), 8) for v in s[k]] for k in ("theta", "eta", "y_front", "y_tail", "x_front", "x_tail")}


def extrapolation_study(case, levels):
    """``levels``: [(row, sampled)] coarse to fine, refined by 2. Reference = first-order Richardson of the
    two finest; error estimate = max |E(finest pair) - E(next pair)| in % of the reference peak."""
    keys = MAIN_OUTPUTS[case]
    smp = [x[1] for x in levels]
    ext = [extrapolate(a, b) for a, b in zip(smp[:-1], smp[1:])]
    ref = ext[-1]
    out = {"observed_order": {k: observed_order(*smp[-3:], k) for k in keys} if len(smp) >= 3 else None,
           "error_estimate_pct": deviations(case, ext[-2], ref, keys) if len(ext) >= 2 else None,
           "finest_run_dev_from_reference_pct": deviations(case, smp[-1], ref, keys),
           "extrapolated_pairs": [{"from": [a[0]["label"], b[0]["label"]], "peaks": peaks(e),
                                   "max_dev_from_reference_pct": deviations(case, e, ref, keys)}
                                  for a, b, e in zip(levels[:-1], levels[1:], ext)]}
    for row, s in levels:
        row["max_dev_from_reference_pct"] = deviations(case, s, ref, keys)
    return ref, out


def gap_study(case, levels):
    """``levels``: [(row, sampled)] at gaps d_1 > d_2 > ... (refined by 2), step-extrapolated. Per output the
    observed order p of every gap triple (history max norm, clipped to [1, 2]); ``E_p(i)`` = Richardson of order
    p (of triple i) of the two smallest gaps of triple i. Reference = E_p of the last triple (the two smallest
    gaps, p from the three smallest); error estimate = max |E_p(last triple) - E_p(previous triple)| in % of
    the reference peak, also over ``t <= T_EARLY_B`` only (before the tail gets short). Reported for
    comparison: first-order pair extrapolations ``E1`` and second-order ``R2 = (8 q(d/4) - 6 q(d/2) +
    q(d)) / 3`` of the triples (q = q0 + a d + b d^2)."""
    keys = MAIN_OUTPUTS[case]
    smp = [x[1] for x in levels]
    lab = [f"{x[0]['gap']:g}" for x in levels]
    tri = list(zip(smp[:-2], smp[1:-1], smp[2:]))
    orders = [{k: observed_order(a, b, c, k) for k in keys} for a, b, c in tri]
    used = [{k: min(max(o[k]["history_max_norm"] or 1.0, 1.0), 2.0) if k in o else 1.0 for k in smp[0]}
            for o in orders]
    ep = [{k: c[k] + (c[k] - b[k]) / (2.0**u[k] - 1.0) for k in c} for (a, b, c), u in zip(tri, used)]
    e1 = [extrapolate(a, b) for a, b in zip(smp[:-1], smp[1:])]
    r2 = [{k: (8.0 * c[k] - 6.0 * b[k] + a[k]) / 3.0 for k in a} for a, b, c in tri]
    ref = ep[-1]
    pct = lambda a, b: deviations(case, a, b, keys)
    early = lambda a, b: deviations_before(case, a, b, T_EARLY_B, keys)
    out = {"observed_order": orders[-1],
           "observed_order_all_triples": [{"gaps": lab[i:i + 3], **o} for i, o in enumerate(orders)],
           "order_used": [{"gaps": lab[i:i + 3], **{k: u[k] for k in keys}} for i, u in enumerate(used)],
           "error_estimate_pct": pct(ep[-2], ref),
           "error_estimate_pct_before_t": early(ep[-2], ref),
           "alternatives": {
               "first_order_pairs_last_two_diff_pct": pct(e1[-2], e1[-1]),
               "first_order_pairs_last_two_diff_pct_before_t": early(e1[-2], e1[-1]),
               "second_order_triples_last_two_diff_pct": pct(r2[-2], r2[-1]),
               "second_order_triples_last_two_diff_pct_before_t": early(r2[-2], r2[-1]),
               "second_order_last_triple_dev_from_reference_pct": pct(r2[-1], ref),
               "first_order_last_pair_dev_from_reference_pct": pct(e1[-1], ref)},
           "finest_run_dev_from_reference_pct": pct(smp[-1], ref),
           "extrapolated_pairs": [{"from": lab[i:i + 2], "order": 1, "peaks": peaks(e),
                                   "max_dev_from_reference_pct": pct(e, ref)} for i, e in enumerate(e1)],
           "extrapolated_triples": [{"from": lab[i:i + 3], "order": "observed", "peaks": peaks(e),
                                     "max_dev_from_reference_pct": pct(e, ref)} for i, e in enumerate(ep)]
           + [{"from": lab[i:i + 3], "order": 2, "peaks": peaks(e), "max_dev_from_reference_pct": pct(e, ref)}
              for i, e in enumerate(r2)]}
    for row, s in levels:
        row["max_dev_from_reference_pct"] = pct(s, ref)
    return ref, out

def run_case(case, args):
    import exudyn as exu
    p = CASES[case]
    t0 = time.perf_counter()
    print(f"Exudyn {exu.__version__}: {case}", flush=True)
    rows, extra = [], {}
    if not p["free"]:
        meshes = args.meshes or MESHES_A
        levels = [_run(case, f"n{n}", n) for n in meshes]
        rows += [x[0] for x in levels]
        ref, study = extrapolation_study(case, levels)
        choice = (f"first-order Richardson extrapolation in the mesh of the clamp runs, 2 q({meshes[-1]}) - "
                  f"q({meshes[-2]}) elements, step {STEP:g} s")
        est_text = (f"max over the {DT_OUT} s grid of |E({meshes[-2]},{meshes[-1]}) - E({meshes[-3]},{meshes[-2]})|"
                    f" (E = first-order extrapolation of a mesh pair), in % of the reference peak; plus the "
                    f"step_study error estimate")
        n_c = meshes[-2]  # step study at the next-finest mesh
        st = [levels[-2]] + [_run(case, f"n{n_c}_step{h:g}", n_c, h) for h in STEPS_CHECK]
        rows += [x[0] for x in st[1:]]
        corr, extra["step_study"] = step_study(case, st)
        ref = {k: ref[k] + corr[k] for k in ref}
        for row, smp in levels + st[1:]:
            row["max_dev_from_reference_pct"] = deviations(case, smp, ref)
        choice += (f", plus the step correction E(step {STEPS_CHECK[0]:g}, {STEPS_CHECK[1]:g}) - q(step {STEP:g}) "
                   f"at {n_c} elements (see step_study)")
        extra["constraint_check"] = levels[-1][0]["checks"]
    else:
        gaps, n_b = args.gaps or GAPS_B, args.n_rollers or MESH_B
        h2, h4 = STEPS_CHECK
        fine = gaps[-2:]  # gaps extrapolated in the step from (h2, h4) instead of (STEP, h2)
        jobs = [(case, f"gap{g:g}_n{n_b}_step{h4:g}", n_b, h4, {"sleeve": "rollers", "gap": g}) for g in fine[::-1]]
        jobs += [(case, f"gap{g:g}_n{n_b}_step{h2:g}", n_b, h2, {"sleeve": "rollers", "gap": g}) for g in gaps[::-1]]
        jobs += [(case, f"gap{g:g}_n{n_b}", n_b, STEP, {"sleeve": "rollers", "gap": g}) for g in gaps[::-1]]
        if not args.no_checks:
            g_m, n_m, tol_m, n_x = MESH_CHECK_B
            jobs += [(case, f"gap{g_m:g}_n{n_m}", n_m, STEP, {"sleeve": "rollers", "gap": g_m, "newton_abs_tol": tol_m}),
                     (case, f"gap{MESH_CHECK_B[0]:g}_n{n_b}", n_b, STEP, {"sleeve": "rollers", "gap": MESH_CHECK_B[0]})
                     if MESH_CHECK_B[0] not in gaps else None,
                     (case, f"exudyn_joint_n{n_x}", n_x, STEP, {"sleeve": "exudyn"})]
            jobs = [j for j in jobs if j is not None]
        done = dict(zip([j[1] for j in jobs], _run_all(jobs, args.jobs)))
        raw = [done[f"gap{g:g}_n{n_b}"] for g in gaps]
        half = [done[f"gap{g:g}_n{n_b}_step{h2:g}"] for g in gaps]
        quarter = [done[f"gap{g:g}_n{n_b}_step{h4:g}"] for g in fine]
        rows += [x[0] for x in raw + half + quarter]
        # step study at the larger of the two fine gaps: its (STEP, h2) pair has the step/gap ratio of the
        # (h2, h4) pair of the smallest gap
        _, extra["step_study"] = step_study(case, [raw[-2], half[-2], quarter[-2]])
        _, extra["step_study_smallest_gap"] = step_study(case, [raw[-1], half[-1], quarter[-1]])
        extra["step_study_smallest_gap"]["note"] = "information only (its (STEP, h2) pair is not used)"
        p_used = {k: v["used"] for k, v in extra["step_study"]["order"].items()}

        def step_ext(pairs):
            out = []
            for (r1, a), (r2, b) in pairs:
                pk = {k: p_used.get(k, 1.0) for k in a}
                out.append(({"label": f"gap{r1['gap']:g}_n{n_b}_step-extrapolated({r1['step']:g},{r2['step']:g})",
                             "gap": r1["gap"], "steps": [r1["step"], r2["step"]]},
                            {k: b[k] + (b[k] - a[k]) / (2.0**pk[k] - 1.0) for k in a}))
            return out

        levels = step_ext(list(zip(raw[:-2], half[:-2])) + list(zip(half[-2:], quarter)))
        levels_coarse_step = step_ext(list(zip(raw, half)))  # (STEP, h2) at every gap: step cross-check
        ref, study = gap_study(case, levels)
        study["levels"] = [x[0] for x in levels]
        ref_cs, _ = gap_study(case, levels_coarse_step)
        pe = study["order_used"][-1]
        extra["step_study"]["error_estimate_single_level_pct"] = dict(extra["step_study"]["error_estimate_pct"])
        extra["step_study"]["error_estimate_pct"] = {
            k: v * (2.0**pe[k] + 0.25) / (2.0**pe[k] - 1.0)
            for k, v in extra["step_study"]["error_estimate_single_level_pct"].items()}
        extra["step_study"]["propagation"] = (
            "error_estimate_pct = error_estimate_single_level_pct * (2^p + 1/4) / (2^p - 1), p = gap order used: "
            "the smallest gap's level (steps h2, h4: the step/gap ratio of this study's (STEP, h2) pair) carries the "
            "single-level estimate, the gap extrapolation multiplies it by 2^p / (2^p - 1); the next gap's level "
            "(step/gap halved, second-order remainder: 1/4) enters with 1 / (2^p - 1)")
        extra["step_cross_check"] = {
            "note": "max |reference from steps (STEP, h2) at every gap - reference|, % of peak (the coarser step "
                    "extrapolation at the two smallest gaps; an upper bound-like check of the step part)",
            "max_dev_pct": deviations(case, ref_cs, ref),
            "max_dev_pct_before_t": deviations_before(case, ref_cs, ref, T_EARLY_B)}
        g3 = ", ".join(f"{g:g}" for g in gaps[-3:])
        choice = (f"two-roller sleeve (two frictionless ObjectJointSliding2D without rotation constraint at hub "
                  f"x = +-d/2), {n_b} elements; per gap extrapolated in the step (order from step_study) from steps "
                  f"{STEP:g} and {h2:g} s, at the two smallest gaps ({fine[0]:g}, {fine[1]:g} m) from {h2:g} and "
                  f"{h4:g} s; then Richardson extrapolation to d -> 0 of "
                  f"the two smallest gaps with the observed order p of the three smallest gaps d = {g3} m "
                  f"(per output, history max norm, clipped to [1, 2]; study.order_used): "
                  f"q(d/4) + (q(d/4) - q(d/2)) / (2^p - 1)")
        est_text = (f"max over the {DT_OUT} s grid of |E_p({g3}) - E_p({', '.join(f'{g:g}' for g in gaps[-4:-1])})| "
                    f"(E_p = extrapolation to d = 0 of the two smaller gaps of a triple with the triple's observed "
                    f"order, of the step-extrapolated runs), in % of the reference peak; plus the step_study error "
                    f"estimate (propagated, see step_study.propagation); error_estimate_pct_of_peak_before_t: the "
                    f"gap part over t <= {T_EARLY_B:g} s only (the tail is still long)")
        for row, smp in raw + half + quarter:
            row["max_dev_from_reference_pct"] = deviations(case, smp, ref)
        if not args.no_checks:
            g = MESH_CHECK_B[0]
            base = done[f"gap{g:g}_n{n_b}"][1]
            row, s = done[f"gap{g:g}_n{n_m}"]
            row["max_dev_from_reference_pct"] = deviations(case, s, ref)
            rows.append(row)
            if g not in gaps:
                rows.append(done[f"gap{g:g}_n{n_b}"][0])
                rows[-1]["max_dev_from_reference_pct"] = deviations(case, base, ref)
            pe = study["order_used"][-1]
            extra["mesh_check"] = {"gap": g, "elements": [n_b, n_m], "step": STEP,
                                   "newton_abs_tol": [NEWTON_ABS_TOL, tol_m],
                                   "max_dev_pct": deviations(case, s, base),
                                   "max_dev_pct_before_t": deviations_before(case, s, base, T_EARLY_B)}
            if g == gaps[-1]:  # mesh part of the estimate: the smallest gap's mesh effect times 2^p / (2^p - 1)
                amp = {k: 2.0**pe[k] / (2.0**pe[k] - 1.0) for k in MAIN_OUTPUTS[case]}
                extra["mesh_check"]["error_estimate_pct"] = {k: v * amp[k] for k, v in
                                                             extra["mesh_check"]["max_dev_pct"].items()}
                extra["mesh_check"]["error_estimate_pct_before_t"] = {
                    k: (v * amp[k] if k != "t_max" else v)
                    for k, v in extra["mesh_check"]["max_dev_pct_before_t"].items()}
                extra["mesh_check"]["note"] = (
                    "mesh part of the error estimate = max_dev_pct * 2^p / (2^p - 1) (p = gap order used): the "
                    "mesh error of the smallest gap's level as amplified by the gap extrapolation (the element "
                    "length / gap ratio, hence the mesh effect, is largest there)")
            row, s = done[f"exudyn_joint_n{n_x}"]
            row["max_dev_from_reference_pct"] = deviations(case, s, ref)
            rows.append(row)
            extra["exudyn_native_joint"] = {
                "note": ("cross-check only: ObjectJointSliding2D(classicalFormulation=True, constrainRotation=True) "
                         "as shipped (axialForce = 0) transmits no Eshelby (configurational) force, so the beam is "
                         "pulled out too slowly; NOT a reference"),
                "elements": n_x, "step": STEP, "eta_end": row["eta_end"], "reference_eta_end": float(ref["eta"][-1]),
                "max_dev_from_reference_pct": row["max_dev_from_reference_pct"]}
            extra["eta_exudyn_native_joint"] = [round(float(v), 8) for v in s["eta"]]
    wall = time.perf_counter() - t0
    ref_peaks = peaks(ref)
    mesh_part = extra.get("mesh_check", {}).get("error_estimate_pct", {}) if p["free"] else {}
    mesh_part_early = extra.get("mesh_check", {}).get("error_estimate_pct_before_t", {}) if p["free"] else {}
    print(json.dumps({"study": study, **{k: v for k, v in extra.items() if k != "eta_exudyn_native_joint"}},
                     indent=1, default=float), flush=True)
    meta = {
        "exudyn": exu.__version__, "python": platform.python_version(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "case": case, "parameters": dict(p),
        "written_by": f"python -m benchmarks.reference.sliding --case {case}",
        "hub_angle": "theta = travel*(s - sin(2 pi s)/(2 pi)), s = min(t/ramp, 1) (rad)",
        "sliding": ("eta = eta_travel*(s - sin(2 pi s)/(2 pi)), s = min(t/eta_ramp, 1) (prescribed)" if not p["free"]
                    else "free: eta(0) = 0, eta'(0) = 0"),
        "model": ("ObjectANCFCable2D x n (Lagrangian mesh, tail end X=0 to front end X=L), hub rigid body with "
                  "prescribed x, y, angle (CoordinateConstraints, angle by offsetUserFunction); sleeve at the hub "
                  "origin, axis = hub x"),
        "sleeve": (
            "clamp: per element an ObjectJointGeneric (x, y, rot z) hub marker - MarkerBodyRigid on the element; "
            "the pre-step function (called with the step END time t) moves the marker to X_s(t) = L - l0 - eta(t) "
            "and activates that element's joint only; full reaction (axial force included), so the prescribed "
            "sliding is exact at every step end (constraint_check)"
            if not p["free"] else
            "rollers: two ObjectJointSliding2D(classicalFormulation=True, constrainRotation=False, axialForce=0) "
            "at hub x = -d/2 and +d/2 (frictionless bilateral rollers: force normal to the beam only, "
            "conservative; the configurational force arises from the inclination of the roller forces); "
            "eta = mean of the two sliding coordinates' displacements"),
        "reference_choice": choice,
        "error_estimate_pct_of_peak": {k: study["error_estimate_pct"][k] + extra["step_study"]["error_estimate_pct"][k]
                                       + mesh_part.get(k, 0.0) for k in study["error_estimate_pct"]},
        **({"error_estimate_pct_of_peak_before_t": {
            "t_max": T_EARLY_B, **{k: study["error_estimate_pct_before_t"][k] + extra["step_study"]["error_estimate_pct"][k]
                                   + mesh_part_early.get(k, 0.0) for k in study["error_estimate_pct"]},
            "note": "gap and mesh parts over t <= t_max only (tail still long) + the full-history step part"}}
           if p["free"] else {}),
        "error_estimate_parts_pct": {("mesh" if not p["free"] else "gap"): study["error_estimate_pct"],
                                     "step": extra["step_study"]["error_estimate_pct"],
                                     **({"mesh": mesh_part} if mesh_part else {})},
        "error_estimate_definition": est_text,
        "observed_order": {k: v["history_max_norm"] for k, v in (study["observed_order"] or {}).items()},
        "reference_peaks": ref_peaks,
        "solver": (f"generalised-alpha index 3, spectral radius {RHO_INF}, fixed step, full Newton, EigenSparse, "
                   f"Newton absolute tolerance {NEWTON_ABS_TOL:g}"),
        "sign": ("hub frame: x along the sleeve axis (outward = front), y perpendicular in the plane, +y in the "
                 "sense of positive rotation (y < 0 lags a positive spin-up); y_front/y_tail/x_front/x_tail = "
                 "front/tail end node positions in the hub frame (m); eta = material displacement through the "
                 "sleeve toward +x (m); theta (rad)"),
        "peak_scale": "percentages are of max |q| of the reference over the grid (x_front: of x_front - l0)",
        "wall_s_total": round(wall, 1), "wall_s_runs": {r["label"]: r["wall_s"] for r in rows},
    }
    hist = {"t": [round(float(x), 6) for x in _grid(case)], **_hist(ref)}
    if "eta_exudyn_native_joint" in extra:
        hist["eta_exudyn_native_joint"] = extra.pop("eta_exudyn_native_joint")
    data = {"meta": meta, "study": study, **extra, "runs": rows, "histories": hist}
    path = HERE / f"sliding_{case}.json"
    path.write_text(json.dumps(data, indent=1, default=float))
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB, {wall:.0f} s)", flush=True)
    return data


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), action="append")
    ap.add_argument("--meshes", type=int, nargs="+", help=f"case A meshes (default {MESHES_A})")
    ap.add_argument("--gaps", type=float, nargs="+", help=f"case B roller gaps in m (default {GAPS_B})")
    ap.add_argument("--n-rollers", type=int, help=f"case B elements (default {MESH_B})")
    ap.add_argument("--no-checks", action="store_true", help="case B: skip the mesh check and the shipped joint")
    ap.add_argument("--jobs", type=int, default=1, help="case B: parallel runs (processes, default 1)")
    args = ap.parse_args()
    for case in args.case or sorted(CASES):
        run_case(case, args)


if __name__ == "__main__":
    main()
