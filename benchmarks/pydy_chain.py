"""PyDy's Kane derivation of the benchmark's rigid revolute chain, and its Cython rhs.

The chain is :func:`benchmarks.chains.revolute_chain_dict`: link ``i``'s collar
frame is the previous tip frame moved by the offset ``xyz`` and turned by
``R = Rz(yaw) Ry(pitch) Rx(roll)``, then by ``q_i`` about its z axis; the tip is
the collar moved by ``front_length`` along x; the body (mass, centre of mass,
inertia about it, in the collar frame) turns with the collar. Here it is written
with :mod:`sympy.physics.mechanics` (``KanesMethod``, generalised speeds
``u_i = q_i'``), so the equations are PyDy's own, and
:func:`pydy.codegen.ode_function_generators.generate_ode_function` with
``generator="cython"`` compiles them into PyDy's rhs ``rhs(x, t, p)`` (it
evaluates ``M`` and ``f`` in C and solves ``M u' = f`` with numpy).

Masses, centres of mass, inertias, offsets, link lengths and gravity are
symbolic constants (runtime parameters, as in appell); the offset rotations
are numbers (``±pi/2`` rolls, folded by sympy), as PyDy users write them.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np


def kane_chain(chain: dict):
    """``(kane, q, u, constants, values, seconds)`` of the chain dict ``chain`` (TOML shape).

    ``values`` are the numbers of ``constants`` in the same order; ``seconds`` the
    derivation time (frames, points, bodies and ``kanes_equations``).
    """
    import sympy as sp
    import sympy.physics.mechanics as me

    start = time.perf_counter()
    links = chain["link"]
    n = len(links)
    q = me.dynamicsymbols(f"q0:{n}")
    u = me.dynamicsymbols(f"u0:{n}")
    g = sp.Symbol("g")
    constants, values = [g], [float(chain["gravity"][2])]
    if any(abs(float(v)) > 0 for v in chain["gravity"][:2]):
        raise ValueError("kane_chain: gravity along base z only")

    def const(name, value):
        s = sp.Symbol(name)
        constants.append(s)
        values.append(float(value))
        return s

    N = me.ReferenceFrame("N")
    origin = me.Point("O")
    origin.set_vel(N, 0)
    parent_frame, parent_tip = N, origin
    bodies, loads = [], []
    for i, link in enumerate(links):
        off = link.get("offset", {})
        xyz = off.get("xyz", [0.0, 0.0, 0.0])
        roll, pitch, yaw = (sp.nsimplify(float(a), [sp.pi], tolerance=1e-12) for a in off.get("rpy", [0.0, 0.0, 0.0]))
        F = me.ReferenceFrame(f"F{i}")
        F.orient_body_fixed(parent_frame, (yaw, pitch, roll), "ZYX")
        F.set_ang_vel(parent_frame, 0)
        C = me.ReferenceFrame(f"C{i}")
        C.orient_axis(F, F.z, q[i])
        C.set_ang_vel(F, u[i] * F.z)
        collar = me.Point(f"P{i}")
        d = [const(f"d{i}_{a}", v) for a, v in zip("xyz", xyz)]
        collar.set_pos(parent_tip, d[0] * parent_frame.x + d[1] * parent_frame.y + d[2] * parent_frame.z)
        collar.v2pt_theory(parent_tip, N, parent_frame)
        body = link["body"]
        m = const(f"m{i}", body["mass"])
        c = [const(f"c{i}_{a}", v) for a, v in zip("xyz", body.get("com", [0.0, 0.0, 0.0]))]
        ixx, iyy, izz, ixy, ixz, iyz = (const(f"I{i}_{k}", v) for k, v in zip(
            ("xx", "yy", "zz", "xy", "xz", "yz"), body.get("inertia", [0.0] * 6)))
        com = me.Point(f"G{i}")
        com.set_pos(collar, c[0] * C.x + c[1] * C.y + c[2] * C.z)
        com.v2pt_theory(collar, N, C)
        inertia = me.inertia(C, ixx, iyy, izz, ixy, iyz, ixz)
        bodies.append(me.RigidBody(f"B{i}", com, C, m, (inertia, com)))
        loads.append((com, m * g * N.z))
        tip = me.Point(f"T{i}")
        tip.set_pos(collar, const(f"l{i}", link.get("front_length", 0.0)) * C.x)
        tip.v2pt_theory(collar, N, C)
        parent_frame, parent_tip = C, tip
    kd = [q[i].diff() - u[i] for i in range(n)]
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    kane.kanes_equations(bodies, loads)
    return kane, q, u, constants, np.array(values), time.perf_counter() - start


class PydyChain:
    """A chain derived by :func:`kane_chain` and compiled by PyDy's Cython generator, each stage timed.

    ``rhs(x, t, p)`` is PyDy's generated function (``x = [q, u]``); ``p`` the
    constants' values. ``derive_seconds`` (Kane), ``compile_seconds``
    (``generate_ode_function``: code generation, Cython and the C compiler; PyDy
    does not time them apart; its files go to a new directory in ``tmp_dir``); ``ops`` of ``M`` and ``f`` after one CSE
    (sympy's ``count_ops`` is not the emitter's; counted with appell's
    :func:`appell.codegen.printer.count_ops` on ``sympy.cse`` of both).
    """

    def __init__(self, chain: dict, count=True, tmp_dir=None):
        import sympy as sp
        from pydy.codegen.ode_function_generators import generate_ode_function

        kane, q, u, constants, values, self.derive_seconds = kane_chain(chain)
        M, f = kane.mass_matrix, kane.forcing
        # PyDy writes its Cython sources and the extension into tmp_dir (else the working directory)
        tmp = tempfile.mkdtemp(prefix="pydy-", dir=tmp_dir)
        start = time.perf_counter()
        self.rhs = generate_ode_function(f, q, u, constants, mass_matrix=M, coordinate_derivatives=sp.Matrix(u),
                                         generator="cython", tmp_dir=tmp)
        self.compile_seconds = time.perf_counter() - start
        self.p = values
        self.nq = len(q)
        self.ops = None
        if count:
            from collections import Counter

            from appell.codegen.printer import count_ops

            start = time.perf_counter()
            subs = {**{qi: sp.Symbol(f"q{i}_") for i, qi in enumerate(q)},
                    **{ui: sp.Symbol(f"u{i}_") for i, ui in enumerate(u)}}
            exprs = [e.xreplace(subs) for e in list(M) + list(f)]
            reps, reduced = sp.cse(exprs, order="canonical")
            ops = Counter()
            for _, e in reps:
                ops += count_ops(e)
            for e in reduced:
                ops += count_ops(e)
            self.ops = {k: int(ops.get(k, 0)) for k in ("add", "mul", "div", "call")}
            self.ops["total"] = sum(self.ops.values())
            self.count_seconds = time.perf_counter() - start
