"""URDF in: a serial chain of a robot description as an appell spec (``Spec.from_urdf``).

The file is first parsed strictly (:mod:`appell._urdf_check`: malformed XML,
an undefined parent or child link, a link with two parent joints (a closed
loop), a negative mass or an inertia that is not positive semi-definite are
refused with their line), then read with ``yourdfpy`` (the ``urdf`` extra),
the de-facto Python URDF parser. The chain runs from ``base`` (default: the
root link) to ``tip`` (default: the end of the only chain of movable
joints). Each ``revolute``, ``continuous`` or ``prismatic`` joint becomes a
link of its own (``R`` or ``P``); a ``planar``, ``floating`` or unknown joint
type, and a joint that mimics another, are refused where they lie on the
chain (never welded, never made independent), and locked at zero off it like
the rest of the tree:

* appell turns a revolute joint about its collar's z axis and slides a
  prismatic one along its collar's x axis, so each joint's frame is rotated by
  a constant ``A`` that takes z (or x) onto the joint's axis: the collar frame
  is the URDF child frame times ``A``, and the offset of the next joint,
  ``A_i^-1 O_(i+1) A_(i+1)`` with ``O`` the URDF origins between them (fixed
  joints composed in), becomes the next link's ``offset``;
* the child link's inertial (mass, centre of mass, full inertia) becomes the
  link's ``body``, in the collar frame; links attached by fixed joints (and the
  part of the tree beyond ``tip``, as if its joints were locked at zero) are
  merged into the body they hang on, by the parallel-axis theorem; a zero mass
  is kept as given (with its rotational inertia, as Pinocchio keeps it);
* subtrees of fixed joints that carry no mass (``tool0``, ``ee_link``) are
  frames, not branches: they become named points of the link they hang on
  (``model.points()["wrist_3_link.tool0"]``; names in ``spec.urdf["frames"]``);
  frames on the base before the first joint are left out;
* gravity is the world's ``(0, 0, -9.81)``, the world being the root link
  above ``base`` (``spec.urdf["world"]``), expressed in the base frame: a base
  link tilted on its mount gets its gravity tilted (joints between the root and
  ``base`` are taken at zero);
* joint limits are kept as metadata in ``spec.urdf["limits"]`` (name ->
  ``(lower, upper, effort, velocity)``).

A second movable chain (two fingers of a gripper) is refused with an error
naming the link where the tree branches and suggesting ``tip=`` (or
``base=``). ``overlay`` (a dict or TOML file keyed by URDF link name, with
the keys of a spec's ``[[link]]``) adds what URDF cannot say: transmissions,
friction, prescribed profiles, and flexible beams (``beam``, ``material``,
``section``, ``modes``, ``tail``). A flexible link's beam is laid from its
joint to the next joint of the chain: normal to a revolute axis, starting on
the axis level with the next joint and pointing at it (along a prismatic axis,
offset normal to it), so the next joint sits at the beam's tip;
``front_length`` (and ``length``, without a tail) is that distance. The
URDF's inertial of the link is replaced by the beam's; a beam is refused on
the last link (no next joint to reach), where the next joint lies on the
axis, and where other links with mass hang on it by fixed joints. Keys the
URDF sets (``name``, ``joint``, ``offset``, ``points``; a rigid link's
lengths) are refused in an overlay, and the spec's own errors name
``overlay.<link>`` (or ``URDF link <link>``), not ``link[k]``.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np

from .errors import SpecError


def _load(path):
    """``(yourdfpy URDF, Facts)``: the file checked strictly (:mod:`appell._urdf_check`), then read."""
    try:
        import yourdfpy
    except ImportError:
        raise SpecError("reading URDF needs yourdfpy: pip install \"appell[urdf]\"") from None
    from ._urdf_check import check

    path = Path(path)
    if not path.is_file():
        raise SpecError([("", f"{path}: no such URDF file; fix: give the path of a .urdf file")])
    facts = check(path)
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                   build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # the parser's own errors (values, schema) are many kinds
        raise SpecError([("", f"{path}: not a readable URDF ({type(exc).__name__}: {exc}); fix: correct the file")]) \
            from None
    return robot, facts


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
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    T = _transform(inertial.origin)
    R = T[:3, :3]
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    return float(inertial.mass or 0.0), T[:3, 3].copy(), R @ inertia @ R.T


def _combine(parts):
    """One rigid body of ``(mass, com, inertia about com)`` parts given in one frame."""
    m = sum(p[0] for p in parts)
    if m <= 0:  # massless parts: their rotational inertia alone, the same about any point
        return 0.0, np.zeros(3), sum((p[2] for p in parts), np.zeros((3, 3)))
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
        """Not welded: revolute, continuous, prismatic, and the types appell refuses on its chain."""
        return joint.type != "fixed"

    def has_movable(self, link) -> bool:
        return any(self.movable(j) or self.has_movable(j.child) for j in self.children.get(link, []))

    def mass_below(self, link) -> float:
        """Mass plus the trace of the inertia of ``link`` and everything below it: zero for a frame."""
        m, _, inertia = _inertial(self.links[link])
        return m + np.trace(inertia) + sum(self.mass_below(j.child) for j in self.children.get(link, []))

    def rigid_parts(self, link, T):
        """Mass parts of ``link`` and of everything below it taken as locked at zero, in the frame where ``link``
        sits at ``T``."""
        m, c, inertia = _inertial(self.links[link])
        R = T[:3, :3]
        parts = [(m, R @ c + T[:3, 3], R @ inertia @ R.T)] if m or inertia.any() else []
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


#: URDF joint types appell models, and the joint each becomes
KINDS = {"revolute": "R", "continuous": "R", "prismatic": "P"}
#: what to do about a joint type appell does not model
_INSTEAD = {
    "planar": "replace it by two prismatic joints and a revolute one through massless links",
}
#: overlay keys that URDF already sets (the overlay adds what URDF cannot say)
_FROM_URDF = ("name", "joint", "offset", "points")


def _base_pose(tree, base):
    """The transform from the root link above ``base`` to ``base`` with every joint on the way at zero."""
    T, link = np.eye(4), base
    while link in tree.parent:
        j = tree.parent[link]
        T = _transform(j.origin) @ T
        link = j.parent
    return link, T


def _read_overlay(overlay):
    if isinstance(overlay, (str, Path)):
        try:
            overlay = tomllib.loads(Path(overlay).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise SpecError([("overlay", f"{overlay}: cannot be read as TOML ({exc})")]) from None
    if overlay is None:
        return {}
    if not isinstance(overlay, dict):
        raise SpecError([("overlay", f"expected a dict (or a TOML file) keyed by URDF link name, got "
                                     f"{type(overlay).__name__}")])
    problems = []
    for name, extra in overlay.items():
        if not isinstance(extra, dict):
            problems.append((f"overlay.{name}", f"expected a table of [[link]] keys (beam, material, section, "
                                                f"...), got {extra!r}; fix: give e.g. {{beam = \"euler-bernoulli\", "
                                                "...}}"))
            continue
        for key in _FROM_URDF:
            if key in extra:
                problems.append((f"overlay.{name}.{key}", f"the URDF sets the {key} of a link; fix: remove it from "
                                                          "the overlay (change the URDF instead)"))
        if extra.get("beam", "rigid") == "rigid":
            for key in ("length", "front_length"):
                if key in extra:
                    problems.append((f"overlay.{name}.{key}", f"a rigid link's geometry comes from the URDF; fix: "
                                                              f"remove {key}, or make the link flexible (beam = ...)"))
    if problems:
        raise SpecError(problems)
    return overlay


def _refuse_joints(tree, chain, facts, path):
    """Joints on the chain appell cannot model faithfully: unknown or unsupported types, mimic joints."""
    problems = []
    for j in chain:
        line = facts.joint_line.get(j.name, "?")
        if j.type != "fixed" and j.type not in KINDS:
            fix = _INSTEAD.get(j.type, "make it revolute, continuous, prismatic or fixed")
            if j.type == "floating":
                fix = f"give base={j.child!r}: the chain then starts on the body it carries"
            problems.append((f"joint {j.name} (line {line})",
                             f"type {j.type!r} is not one appell models (revolute, continuous, prismatic, fixed), "
                             f"and welding it would change the robot: fix: {fix}"
                             + ("" if j.type == "floating" else ", or choose base=/tip= so that the chain does not "
                                "cross it")))
        elif j.name in facts.mimic and j.type != "fixed":
            problems.append((f"joint {j.name} (line {line})",
                             f"mimics joint {facts.mimic[j.name]!r}; appell has no coupling constraint and would "
                             "make it an independent coordinate: fix: make it fixed in the URDF, or give tip= a "
                             "link before it"))
    if problems:
        raise SpecError(problems, source=str(path))


def _collar(j, A, target, extra):
    """The collar frame of a flexible link in its URDF child frame, ``(R, c)``, and its front length: the
    beam, normal to a revolute axis (along a prismatic one), reaches from the joint's axis to ``target``
    (the next joint's origin, in the child frame)."""
    beam = extra.get("beam")
    if target is None:
        raise SpecError([(f"overlay.{j.child}", f"a {beam} beam on the last link of the chain has no next joint to "
                                                 "point at; fix: give tip= a link further out (the beam then "
                                                 "reaches its joint), or keep the last link rigid")])
    pa = A.T @ target
    if j.type == "prismatic":  # the beam slides along the axis: a constant offset normal to it, then the beam
        c, front = A @ np.array([0.0, pa[1], pa[2]]), float(pa[0])
        R = A
        if not front > 1e-12:
            raise SpecError([(f"overlay.{j.child}", f"the next joint is {front:.6g} m along the slide of joint "
                                                     f"{j.name!r}, not ahead of it: a beam along the slide cannot "
                                                     "reach it; fix: keep the link rigid")])
    else:  # the beam turns about the axis: it starts on the axis, level with the target, and points at it
        front = float(math.hypot(pa[0], pa[1]))
        if not front > 1e-12:
            raise SpecError([(f"overlay.{j.child}", f"the next joint lies on the axis of joint {j.name!r}: a beam "
                                                     "normal to the axis cannot reach it; fix: keep the link "
                                                     "rigid")])
        t = math.atan2(pa[1], pa[0])
        Rz = np.array([[math.cos(t), -math.sin(t), 0.0], [math.sin(t), math.cos(t), 0.0], [0.0, 0.0, 1.0]])
        c, R = A @ np.array([0.0, 0.0, pa[2]]), A @ Rz
    given = extra.get("front_length")
    if given is not None and not (isinstance(given, (int, float)) and abs(given - front) <= 1e-9 * max(front, 1.0)):
        raise SpecError([(f"overlay.{j.child}.front_length",
                          f"is {given!r}, but the next joint is {front:.12g} m from the axis of joint {j.name!r} "
                          "along the beam; fix: leave front_length out (it is taken from the URDF) or give "
                          f"{front:.12g}")])
    return R, c, front


def from_urdf(path, overlay=None, base=None, tip=None):
    """:meth:`appell.Spec.from_urdf`."""
    from .spec import Spec

    urdf, facts = _load(path)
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
    overlay = dict(_read_overlay(overlay))
    chain = _chain(tree, base, tip)
    _refuse_joints(tree, chain, facts, path)
    movable = [j for j in chain if tree.movable(j)]
    if not movable:
        raise SpecError([("", f"{path}: no revolute, continuous or prismatic joint between {base!r} and "
                              f"{tip or 'the end'}; there is nothing to move")])
    unknown = sorted(set(overlay) - {j.child for j in movable})
    if unknown:
        raise SpecError([(f"overlay.{n}", f"{n!r} is not the child link of a movable joint of the chain; those are "
                                          f"{', '.join(j.child for j in movable)}") for n in unknown])
    # where each movable joint's successor sits: fixed joints after it composed with the next one's origin
    to_next, T_acc = [], None
    for j in chain:
        if tree.movable(j):
            if T_acc is not None:
                to_next.append(T_acc @ _transform(j.origin))
            T_acc = np.eye(4)
        elif T_acc is not None:
            T_acc = T_acc @ _transform(j.origin)
    to_next.append(None)
    on_chain = _Ids(chain)
    links, frames, limits, names = [], [], {}, {}
    T_acc = np.eye(4)  # from the previous collar (or the base) to the parent frame of the next joint
    G_prev = np.eye(4)  # the previous collar frame in its URDF child frame
    front_prev = 0.0
    k = 0
    for j in chain:
        O = _transform(j.origin)
        if not tree.movable(j):  # a fixed joint on the way: compose its origin, its link's mass goes below
            T_acc = T_acc @ O
            continue
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        if not np.linalg.norm(axis) > 0:
            raise SpecError([(f"joint {j.name} (line {facts.joint_line.get(j.name, '?')})",
                              "has a zero axis; fix: give its axis in the URDF")])
        A = _align(axis, (0.0, 0.0, 1.0) if j.type != "prismatic" else (1.0, 0.0, 0.0))
        extra = dict(overlay.get(j.child, {}))
        flexible = extra.get("beam", "rigid") != "rigid"
        # the link: the child and everything rigidly attached to it, up to the next movable joint of the chain
        # (off the chain, and beyond the tip, the tree is taken as locked at zero)
        parts = _parts_to_next(tree, j.child, on_chain)
        G = np.eye(4)
        G[:3, :3] = A
        front = 0.0
        if flexible:
            G[:3, :3], G[:3, 3], front = _collar(j, A, None if to_next[k] is None else to_next[k][:3, 3], extra)
            extra.setdefault("front_length", front)
            extra.setdefault("length", front)
            own = _inertial(tree.links[j.child])
            if len(parts) > (1 if own[0] or own[2].any() else 0):
                raise SpecError([(f"overlay.{j.child}", "links rigidly attached to it (fixed joints) carry mass, "
                                                         "which a beam has no place for; fix: keep the link rigid, "
                                                         "or give that mass as the beam's payload and remove it "
                                                         "from the URDF")])
        off = np.linalg.inv(G_prev) @ T_acc @ O @ G
        xyz = off[:3, 3] - np.array([front_prev, 0.0, 0.0])
        Ginv = np.linalg.inv(G)
        cut = [c for c in tree.children.get(j.child, []) if c in on_chain]
        m, com, inertia = _combine(parts)
        R = G[:3, :3]
        com_c, I_c = (Ginv @ np.append(com, 1.0))[:3], R.T @ inertia @ R
        here = [(n, T) for n, T in tree.frames(j.child, _Ids(cut)) if tree.mass_below(n) == 0]
        frames += [n for n, _ in here]
        name = _identifier(j.child)
        names[name] = j.child
        kind = KINDS[j.type]
        link = {"name": name, "joint": kind, "offset": {"xyz": xyz.tolist(), "rpy": _rpy(off[:3, :3])},
                "body": {"mass": m, "com": com_c.tolist(),
                         "inertia": [I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2]]}}
        if here:  # massless frames hanging off the link: named points in its tip frame
            link["points"] = {_identifier(n): ((Ginv @ T)[:3, 3] - np.array([front, 0.0, 0.0])).tolist()
                              for n, T in here}
        if flexible:
            link.pop("body")
        link.update(extra)
        links.append(link)
        if j.limit is not None:
            limits[f"{name}.{'q' if kind == 'R' else 'eta'}"] = (j.limit.lower, j.limit.upper, j.limit.effort,
                                                                 j.limit.velocity)
        T_acc, G_prev, front_prev = np.eye(4), G, front
        k += 1
    root, T_base = _base_pose(tree, base)
    gravity = T_base[:3, :3].T @ np.array([0.0, 0.0, -9.81])  # the world's -z (the root link's) in the base frame
    try:
        spec = Spec.from_dict({"name": _identifier(urdf.robot.name or Path(path).stem), "gravity": gravity.tolist(),
                               "link": links}, source=str(path))
    except SpecError as exc:
        raise _in_urdf_terms(exc, links, names, overlay) from None
    spec.urdf = {"file": str(path), "base": base, "tip": tip or chain[-1].child, "limits": limits, "frames": frames,
                 "world": root}
    return spec


def _in_urdf_terms(exc, links, names, overlay):
    """The spec's problems with ``link[k]`` spelt as the URDF link (``overlay.<link>`` where the overlay set
    the field)."""
    problems = []
    for where, message in exc.problems:
        m = re.match(r"link\[(\d+)\]", where)
        if m and int(m.group(1)) < len(links):
            urdf_name = names[links[int(m.group(1))]["name"]]
            rest = where[m.end():]
            field = rest.lstrip(".").split(".")[0].split("[")[0]
            head = f"overlay.{urdf_name}" if field in overlay.get(urdf_name, {}) else f"URDF link {urdf_name}"
            where = head + rest
        problems.append((where, message))
    return SpecError(problems, source=exc.source)


def _parts_to_next(tree, link, on_chain):
    """Mass parts rigidly attached to ``link`` (in its frame): fixed joints followed, the next movable joint of
    the chain not; off the chain everything beyond is taken as locked at zero."""
    m, c, inertia = _inertial(tree.links[link])
    parts = [(m, c, inertia)] if m or inertia.any() else []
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
