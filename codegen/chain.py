"""The kinematic chain shared by the formulations: joint symbols, rotations, offsets.

Link ``i`` hangs from the tip frame of link ``i-1`` (the base frame for the
first link). Its collar frame is that tip frame moved by the constant offset
``(d_i, R_off_i)`` and turned by ``q_i`` about z: ``R_i = R_off_i Rz(q_i)``.
Where the tip frame sits relative to the collar is the link model's business
(:mod:`.links`). All vectors of link ``i`` are written in its own frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from appell.layout import MOTOR_KINDS

from .vectors import ZERO, add, column, scale


@dataclass
class JointCoordinate:
    """One coordinate of a link: its layout entry and its symbols (or prescribed values)."""

    info: object  # appell.layout.CoordinateInfo
    q: sp.Expr
    qd: sp.Expr
    qdd: sp.Expr


@dataclass
class LinkFrame:
    index: int
    name: str
    q: sp.Expr
    qd: sp.Expr
    qdd: sp.Expr
    eta: sp.Expr
    etad: sp.Expr
    etadd: sp.Expr
    R: tuple  # rows of the rotation collar frame -> parent tip frame
    d: tuple  # collar origin in the parent's tip frame (the constant offset)
    l0: sp.Expr  # front length at eta = 0
    coordinates: list  # revolute first, then the internal ones (eta, modal)


def build_chain(spec, layout, symbols, b):
    """The :class:`LinkFrame` of every link, rotations named in the builder ``b``."""
    p = symbols.p
    frames = []
    by_link = {}
    for c in layout.coordinates:
        if c.kind not in MOTOR_KINDS:  # motors are not part of the mechanism (see .joints)
            by_link.setdefault(c.link, []).append(c)
    for i, link in enumerate(spec.links):
        n = link.name
        sym = {"q": (ZERO, ZERO, ZERO), "eta": (ZERO, ZERO, ZERO)}
        for c in by_link.get(i, []):
            if c.kind in sym:
                sym[c.kind] = symbols.coordinate[c.name]
        (q, qd, qdd), (eta, etad, etadd) = sym["q"], sym["eta"]
        if link.offset.constant:
            xyz, rows = link.offset.compiled()
            Roff = tuple(tuple(_number(v) for v in row) for row in rows)
            d = tuple(_number(v) for v in xyz)
        else:
            Roff = tuple(tuple(p[f"{n}.offset_R{r}{s}"] for s in (1, 2, 3)) for r in (1, 2, 3))
            d = (p[f"{n}.offset_x"], p[f"{n}.offset_y"], p[f"{n}.offset_z"])
        if q == 0:
            R = Roff
        else:
            cq = b.let(sp.cos(q), f"{n}_cos_q")
            sq = b.let(sp.sin(q), f"{n}_sin_q")
            col0 = add(scale(cq, column(Roff, 0)), scale(sq, column(Roff, 1)))
            col1 = add(scale(-sq, column(Roff, 0)), scale(cq, column(Roff, 1)))
            cols = (b.vec(col0, f"{n}_Rc1"), b.vec(col1, f"{n}_Rc2"), column(Roff, 2))
            R = tuple(tuple(cols[j][i2] for j in range(3)) for i2 in range(3))
        coords = []
        for c in by_link.get(i, []):
            cq_, cqd, cqdd = symbols.coordinate[c.name]
            coords.append(JointCoordinate(c, cq_, cqd, cqdd))
        l0 = p[f"{n}.front_length"]
        frames.append(LinkFrame(i, n, q, qd, qdd, eta, etad, etadd, R, d, l0, coords))
    return frames


def _number(x: float) -> sp.Expr:
    """An exact 0 or +-1 where the offset has one, else the float."""
    return sp.Integer(int(x)) if x in (0.0, 1.0, -1.0) else sp.Float(x)


__all__ = ["JointCoordinate", "LinkFrame", "build_chain"]
