"""URDF in: a serial chain of a robot description as an appell spec (``Spec.from_urdf``).

The file is read with ``yourdfpy`` (the ``urdf`` extra), the de-facto Python
URDF parser; nothing here walks XML. The chain runs from ``base`` (default:
the root link) to ``tip`` (default: the end of the only chain of movable
joints). Each ``revolute``, ``continuous`` or ``prismatic`` joint becomes a
link of its own (``R`` or ``P``):

* appell turns a revolute joint about its collar's z axis and slides a
  prismatic one along its collar's x axis, so each joint's frame is rotated by
  a constant ``A`` that takes z (or x) onto the joint's axis: the collar frame
  is the URDF child frame times ``A``, and the offset of the next joint,
  ``A_i^-1 O_(i+1) A_(i+1)`` with ``O`` the URDF origins between them (fixed
  joints composed in), becomes the next link's ``offset``;
* the child link's inertial (mass, centre of mass, full inertia) becomes the
  link's ``body``, in the collar frame; links attached by fixed joints (and the
  part of the tree beyond ``tip``, as if its joints were locked at zero) are
  merged into the body they hang on, by the parallel-axis theorem;
* subtrees of fixed joints that carry no mass (``tool0``, ``ee_link``) are
  frames, not branches: they become named points of the link they hang on
  (``model.points()["wrist_3_link.tool0"]``; names in ``spec.urdf["frames"]``);
  frames on the base before the first joint are left out;
* joint limits are kept as metadata in ``spec.urdf["limits"]`` (name ->
  ``(lower, upper, effort, velocity)``).

A second movable chain (two fingers of a gripper) is refused with an error
naming the link where the tree branches and suggesting ``tip=`` (or
``base=``); URDF cannot describe closed loops. ``overlay`` (a dict or TOML
file keyed by URDF link name, with the keys of a spec's ``[[link]]``) adds
what URDF cannot say: a flexible beam (``beam``, ``material``, ``section``,
``modes``, ``length``, ``front_length``: the body is then dropped and the next
offset is taken from the beam's tip), transmissions, friction, prescribed
profiles.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np

from .errors import SpecError


def _load(path):
    try:
        import yourdfpy
    except ImportError:
        raise SpecError("reading URDF needs yourdfpy: pip install \"appell[urdf]\"") from None
    path = Path(path)
    if not path.is_file():
        raise SpecError([("", f"{path}: no such URDF file; fix: give the path of a .urdf file")])
    try:
        return yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # the parser's own errors (XML, schema) are many kinds
        raise SpecError([("", f"{path}: not a readable URDF ({type(exc).__name__}: {exc}); fix: correct the file")]) \
            from None


def _identifier(name: str) -> str:
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return out if re.match(r"[A-Za-z_]", out) else "_" + out


def _align(axis, onto) -> np.ndarray:
    """A rotation taking the unit vector ``onto`` (e_z or e_x) to ``axis``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    b = np.asarray(onto, dtype=float)
    c = float(np.dot(b, a))
    v = np.cross(b, a)
    s = np.linalg.norm(v)
    if s < 1e-15:
        if c > 0:
            return np.eye(3)
        k = np.array([1.0, 0.0, 0.0]) if abs(b[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        k = np.cross(b, k)
        k /= np.linalg.norm(k)
        return 2.0 * np.outer(k, k) - np.eye(3)  # half a turn about k, normal to b
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]) / s
    return np.eye(3) + s * K + (1 - c) * K @ K


def _rpy(R) -> list:
    """``[roll, pitch, yaw]`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (also at pitch = +-pi/2)."""
    cp = math.hypot(R[0, 0], R[1, 0])
    if cp < 1e-12:  # pitch = +-pi/2: only yaw - roll (or yaw + roll) is defined; take roll = 0
        pitch = math.copysign(math.pi / 2, -R[2, 0])
        return [0.0, pitch, math.atan2(-R[0, 1], R[1, 1])]
    return [math.atan2(R[2, 1], R[2, 2]), math.atan2(-R[2, 0], cp), math.atan2(R[1, 0], R[0, 0])]


def _transform(origin) -> np.ndarray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def _inertial(link):
    """``(mass, com, inertia about com)`` of a URDF link in its own frame."""
    inertial = link.inertial
    if inertial is None or not inertial.mass:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    T = _transform(inertial.origin)
    R = T[:3, :3]
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    return float(inertial.mass), T[:3, 3].copy(), R @ inertia @ R.T


def _combine(parts):
    """One rigid body of ``(mass, com, inertia about com)`` parts given in one frame."""
    m = sum(p[0] for p in parts)
    if m <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(p[0] * p[1] for p in parts) / m
    inertia = np.zeros((3, 3))
    for mk, ck, Ik in parts:
        d = ck - com
        inertia += Ik + mk * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return m, com, inertia


class _Ids:
    """Membership by identity (yourdfpy's joints are unhashable dataclasses)."""

    def __init__(self, items):
        self.ids = {id(x) for x in items}

    def __contains__(self, item):
        return id(item) in self.ids


class _Tree:
    def __init__(self, robot):
        self.links = {link.name: link for link in robot.links}
        self.joints = list(robot.joints)
        self.children = {}  # link -> joints leaving it
        self.parent = {}  # link -> joint into it
        for j in self.joints:
            self.children.setdefault(j.parent, []).append(j)
            self.parent[j.child] = j

    def movable(self, joint) -> bool:
        return joint.type in ("revolute", "continuous", "prismatic")

    def has_movable(self, link) -> bool:
        return any(self.movable(j) or self.has_movable(j.child) for j in self.children.get(link, []))

    def mass_below(self, link) -> float:
        return _inertial(self.links[link])[0] + sum(self.mass_below(j.child) for j in self.children.get(link, []))

    def rigid_parts(self, link, T):
        """Mass parts of ``link`` and of everything below it taken as locked at zero, in the frame where ``link``
        sits at ``T``."""
        m, c, inertia = _inertial(self.links[link])
        R = T[:3, :3]
        parts = [(m, R @ c + T[:3, 3], R @ inertia @ R.T)] if m else []
        for j in self.children.get(link, []):
            parts += self.rigid_parts(j.child, T @ _transform(j.origin))
        return parts

    def frames(self, link, cut=(), T=None):
        """``(name, transform from link)`` of every link below ``link`` off the ``cut`` joints."""
        T = np.eye(4) if T is None else T
        out = []
        for j in self.children.get(link, []):
            if j not in cut:
                Tj = T @ _transform(j.origin)
                out += [(j.child, Tj)] + self.frames(j.child, cut, Tj)
        return out


def _chain(tree, base, tip):
    """The joints from ``base`` to ``tip`` (every joint on the way, fixed ones too)."""
    if tip is not None:
        path, link = [], tip
        while link != base:
            j = tree.parent.get(link)
            if j is None:
                raise SpecError([("tip", f"{tip!r} is not below the base link {base!r} in the URDF; fix: give a link "
                                         "of the chain after base=")])
            path.append(j)
            link = j.parent
        return path[::-1]
    path, link = [], base
    while True:
        moving = [j for j in tree.children.get(link, []) if tree.movable(j) or tree.has_movable(j.child)]
        if not moving:
            return path
        if len(moving) > 1:
            names = ", ".join(j.child for j in moving)
            raise SpecError([("tip", f"the URDF branches at link {link!r} into movable chains ({names}); appell "
                                     "models serial chains: fix: give tip= (the last link of the chain you want) "
                                     "or base=")])
        path.append(moving[0])
        link = moving[0].child


def from_urdf(path, overlay=None, base=None, tip=None):
    """:meth:`appell.Spec.from_urdf`."""
    from .spec import Spec

    urdf = _load(path)
    tree = _Tree(urdf.robot)
    roots = [name for name in tree.links if name not in tree.parent]
    if base is None:
        if len(roots) != 1:
            raise SpecError([("base", f"the URDF has {len(roots)} root links ({', '.join(roots)}); fix: give base=")])
        base = roots[0]
    if base not in tree.links:
        raise SpecError([("base", f"{base!r} is not a link of the URDF; its links are {', '.join(tree.links)}")])
    if tip is not None and tip not in tree.links:
        raise SpecError([("tip", f"{tip!r} is not a link of the URDF; its links are {', '.join(tree.links)}")])
    if isinstance(overlay, (str, Path)):
        try:
            overlay = tomllib.loads(Path(overlay).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise SpecError([("overlay", f"{overlay}: cannot be read as TOML ({exc})")]) from None
    overlay = dict(overlay or {})
    chain = _chain(tree, base, tip)
    movable = [j for j in chain if tree.movable(j)]
    if not movable:
        raise SpecError([("", f"{path}: no revolute, continuous or prismatic joint between {base!r} and "
                              f"{tip or 'the end'}; there is nothing to move")])
    unknown = sorted(set(overlay) - {j.child for j in movable})
    if unknown:
        raise SpecError([(f"overlay.{n}", f"{n!r} is not the child link of a movable joint of the chain; those are "
                                          f"{', '.join(j.child for j in movable)}") for n in unknown])
    on_chain = _Ids(chain)
    links, frames, limits = [], [], {}
    T_acc = np.eye(4)  # from the previous collar (or the base) to the parent frame of the next joint
    A_prev = np.eye(3)
    front_prev = 0.0
    for j in chain:
        O = _transform(j.origin)
        if not tree.movable(j):  # a fixed joint on the way: compose its origin, its link's mass goes below
            T_acc = T_acc @ O
            continue
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        if not np.linalg.norm(axis) > 0:
            raise SpecError([(f"joint {j.name}", "has a zero axis; fix: give its axis in the URDF")])
        A = _align(axis, (0.0, 0.0, 1.0) if j.type != "prismatic" else (1.0, 0.0, 0.0))
        off = T_acc @ O
        R_off = A_prev.T @ off[:3, :3] @ A
        xyz = A_prev.T @ off[:3, 3] - np.array([front_prev, 0.0, 0.0])
        # the link: the child and everything rigidly attached to it, up to the next movable joint of the chain
        # (off the chain, and beyond the tip, the tree is taken as locked at zero)
        cut = [c for c in tree.children.get(j.child, []) if c in on_chain]
        m, com, inertia = _combine(_parts_to_next(tree, j.child, on_chain))
        com_c, I_c = A.T @ com, A.T @ inertia @ A
        here = [(n, T) for n, T in tree.frames(j.child, _Ids(cut)) if tree.mass_below(n) == 0]
        frames += [n for n, _ in here]
        name = _identifier(j.child)
        kind = "R" if j.type != "prismatic" else "P"
        link = {"name": name, "joint": kind, "offset": {"xyz": xyz.tolist(), "rpy": _rpy(R_off)},
                "body": {"mass": m, "com": com_c.tolist(),
                         "inertia": [I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2]]}}
        extra = overlay.get(j.child, {})
        tip_x = float(extra.get("front_length", 0.0)) if extra.get("beam", "rigid") != "rigid" else 0.0
        if here:  # massless frames hanging off the link: named points in its tip frame
            link["points"] = {_identifier(n): (A.T @ T[:3, 3] - np.array([tip_x, 0.0, 0.0])).tolist()
                              for n, T in here}
        if extra.get("beam", "rigid") != "rigid":
            link.pop("body")
        link.update(extra)
        links.append(link)
        if j.limit is not None:
            limits[f"{name}.{'q' if kind == 'R' else 'eta'}"] = (j.limit.lower, j.limit.upper, j.limit.effort,
                                                                 j.limit.velocity)
        T_acc, A_prev = np.eye(4), A  # fixed joints after this one on the chain compose into the next offset
        front_prev = float(extra.get("front_length", 0.0)) if extra.get("beam", "rigid") != "rigid" else 0.0
    spec = Spec.from_dict({"name": _identifier(urdf.robot.name or Path(path).stem), "link": links},
                          source=str(path))
    spec.urdf = {"file": str(path), "base": base, "tip": tip or chain[-1].child, "limits": limits, "frames": frames}
    return spec


def _parts_to_next(tree, link, on_chain):
    """Mass parts rigidly attached to ``link`` (in its frame): fixed joints followed, the next movable joint of
    the chain not; off the chain everything beyond is taken as locked at zero."""
    m, c, inertia = _inertial(tree.links[link])
    parts = [(m, c, inertia)] if m else []
    for j in tree.children.get(link, []):
        if j in on_chain and tree.movable(j):
            continue
        T = _transform(j.origin)
        if j in on_chain:  # a fixed joint on the chain: its link belongs to this body too
            for mk, ck, Ik in _parts_to_next(tree, j.child, on_chain):
                R = T[:3, :3]
                parts.append((mk, R @ ck + T[:3, 3], R @ Ik @ R.T))
        else:
            parts += tree.rigid_parts(j.child, T)
    return parts


__all__ = ["from_urdf"]
