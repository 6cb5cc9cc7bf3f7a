"""Joint models of seed 001, added to any formulation's equations of the mechanism.

A formulation derives the mechanism: links, payloads, gravity, beam elasticity.
Every coordinate it does not know (the motors of flexible transmissions) has a
zero row. This module adds, the same way for every formulation:

* **rotor inertia** ``J = n^2 J_r`` reflected through gear ratio ``n``: on the
  motor coordinate of a flexible transmission, else on the joint coordinate
  (the rotor turns with it). The rotor's gyroscopic coupling with the carrying
  link is neglected, as in seed 001 and Spong's model;
* **flexible transmission** between motor ``q_m`` and joint ``q``:
  ``tau_t = K f(delta) + C delta_dot`` with ``delta = q_m - q``, acting on the
  joint and, with the opposite sign, on the motor. ``f`` is the backlash dead
  zone: with ``c = clamp(delta, -alpha, alpha)``,
  ``f = (delta - c) + (k_b / K) c``, so no torque passes inside the gap
  unless the inner stiffness ``k_b`` is given; its potential
  ``K (delta - c)^2 / 2 + k_b (c^2 / 2 + c (delta - c))`` is continuous with a
  continuous derivative, so energy checks still hold. Emitted with
  ``fmin``/``fmax``: no branches;
* **friction** ``F(v) = [F_c + (F_s - F_c) exp(-|v/v_s|^delta)] sgn(v) + B v``
  against the joint or the motor velocity, ``sgn(v) = tanh(v/eps)`` (or the exact
  sign, compiled in when ``eps = 0``).

Inputs ``u`` stay on the coordinate they are indexed by; the runtime routes a
joint's input to its motor when there is one. Each transmission and friction
force is also an output (``joint_forces``), so results can report them.
"""

from __future__ import annotations

import sympy as sp

from appell.layout import PART_KIND

ZERO = sp.Integer(0)


def dead_zone(delta, alpha, k_ratio):
    """``(f, V/K)``: the backlash characteristic and its potential per unit stiffness."""
    c = sp.Min(sp.Max(delta, -alpha), alpha)
    gap = delta - c
    return gap + k_ratio * c, gap**2 / 2 + k_ratio * (c**2 / 2 + c * gap)


def friction_force(v, p, pre, law):
    """The friction law (a :class:`appell.spec.Friction`) at velocity ``v``, parameters ``<pre>coulomb`` ... of ``p``."""
    level = p[pre + "coulomb"]
    if law.stribeck:
        vs, k = p[pre + "stribeck_velocity"], p[pre + "exponent"]
        level += (p[pre + "static"] - level) * sp.exp(-sp.Abs(v / vs) ** k)
    sgn = sp.sign(v) if law.exact else sp.tanh(v / p[pre + "regularization"])
    return level * sgn + p[pre + "viscous"] * v


def joint_terms(layout, s, spec):
    """What the joint models of ``spec`` add, coordinate by coordinate: ``(inertia, forces, outputs, T, V)``
    with ``inertia[name]`` the reflected rotor inertia on coordinate ``name`` (its mass-matrix diagonal),
    ``forces[name]`` the list of generalised forces on it, ``outputs`` the ``joint_forces`` and ``T``, ``V``
    the rotors' kinetic and the transmissions' potential energy. :func:`add_joint_models` adds them to the
    equations of any formulation; the O(N) forward dynamics (:mod:`.gibbs_appell_on`) puts them in the
    coordinate's own block."""
    p = s.p
    inertia, forces, outputs = {}, {}, []
    T, V = ZERO, ZERO

    def act(name, force):
        forces.setdefault(name, []).append(force)

    for link in spec.links:
        for part, kind in PART_KIND.items():
            tr, fr = link.transmission.get(part), link.friction.get(part)
            if tr is None and fr is None:
                continue
            joint = f"{link.name}.{kind}"
            pre = f"{joint}_"
            q, qd, qdd = s.coordinate[joint]
            motor = joint + "_motor" if tr is not None and tr.flexible else None
            if tr is not None:
                J = p[pre + "gear_ratio"] ** 2 * p[pre + "rotor_inertia"]
                rotor = motor or joint
                qm, qmd, qmdd = s.coordinate[rotor]
                inertia[rotor] = inertia.get(rotor, ZERO) + J
                T += J * qmd**2 / 2
            if motor is not None:
                K, C = p[pre + "stiffness"], p[pre + "damping"]
                delta, ddelta = qm - q, qmd - qd
                if tr.backlash is not None:
                    shape, energy = dead_zone(delta, p[pre + "backlash_half_width"], p[pre + "backlash_stiffness"] / K)
                else:
                    shape, energy = delta, delta**2 / 2
                transmitted = K * shape + C * ddelta
                act(joint, transmitted)
                act(motor, -transmitted)
                V += K * energy
                outputs.append((f"{joint}.transmission", transmitted))
            if fr is not None:
                on = motor if fr.side == "motor" else joint
                F = friction_force(s.coordinate[on][1], p, pre, fr)
                act(on, -F)
                outputs.append((f"{on}.friction", F))
    assert [n for n, _ in outputs] == layout.joint_force_names
    return inertia, forces, outputs, T, V


def add_joint_models(eom, spec):
    """``eom`` with the rotor inertias, transmissions and friction of ``spec`` added (in place)."""
    layout, s = eom.layout, eom.symbols
    q_index = {n: k for k, n in enumerate(layout.q_names)}
    effort_index = {n: k for k, n in enumerate(layout.effort_names)}
    M = None if eom.mass_matrix is None else [list(row) for row in eom.mass_matrix]
    f = None if eom.forcing is None else list(eom.forcing)
    tau = list(eom.inverse_dynamics)
    inertia, forces, outputs, T, V = joint_terms(layout, s, spec)
    for name, J in inertia.items():
        if name in q_index and M is not None:
            k = q_index[name]
            M[k][k] += J
        tau[effort_index[name]] += J * s.coordinate[name][2]
    for name, terms in forces.items():
        for force in terms:
            if name in q_index and f is not None:
                f[q_index[name]] += force
            tau[effort_index[name]] -= force
    eom.mass_matrix, eom.forcing, eom.inverse_dynamics = M, f, tau
    eom.kinetic_energy, eom.potential_energy = eom.kinetic_energy + T, eom.potential_energy + V
    eom.joint_forces = outputs
    return eom


__all__ = ["add_joint_models", "dead_zone", "friction_force", "joint_terms"]
