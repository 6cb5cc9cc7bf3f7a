"""The checks a URDF file passes before :mod:`appell.urdf` reads its values.

yourdfpy recovers from broken XML and keeps going (a ``<axis ...>`` without its
``/`` swallows the rest of a joint and a chain loses a link), and it takes any
joint type, any mass and any link name. Here the file is parsed strictly with
lxml (yourdfpy's own XML library), so a syntax error is refused with its line,
and the tree is checked as a whole: every joint's parent and child are links of
the file, no link has two parent joints (a closed loop) and no chain of parents
runs in a circle, names are unique, masses are not negative and inertias are
positive semi-definite. Every message names the element, its line and the fix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import SpecError


@dataclass
class Facts:
    """What the strict pass learnt that yourdfpy does not keep: the source line of every joint and link
    (by name), and the joints that mimic another one (joint -> the joint it follows)."""

    joint_line: dict = field(default_factory=dict)
    link_line: dict = field(default_factory=dict)
    mimic: dict = field(default_factory=dict)


def _number(el, attr, problems, what):
    text = el.get(attr)
    try:
        value = float(text)
    except (TypeError, ValueError):
        problems.append((f"line {el.sourceline}", f"{what}: {attr}={text!r} is not a number; fix: give a number"))
        return None
    if not math.isfinite(value):
        problems.append((f"line {el.sourceline}", f"{what}: {attr}={text!r} is not finite; fix: give a finite number"))
        return None
    return value


def _first_definition(el, kind, lines, problems):
    """The name of a ``<link>`` or ``<joint>`` defined for the first time (its line noted in ``lines``),
    else ``None`` with the problem: no name, or a name defined before."""
    name, line = el.get("name"), el.sourceline
    if not name:
        problems.append((f"line {line}", f"<{kind}> without a name; fix: give it name=\"...\""))
        return None
    if name in lines:
        problems.append((f"line {line}", f"{kind} {name!r} is defined twice (first on line {lines[name]}); "
                                         "fix: rename one"))
        return None
    lines[name] = line
    return name


def check(path) -> Facts:
    """Parse ``path`` strictly and check its tree; a :class:`SpecError` lists every problem with its line."""
    from lxml import etree

    source = str(path)
    try:
        root = etree.parse(source, etree.XMLParser(recover=False, remove_comments=True)).getroot()
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else "?"
        raise SpecError([(f"line {line}", f"not well-formed XML ({exc.msg}); fix: correct the file there")],
                        source=source) from None
    if root.tag != "robot":
        raise SpecError([(f"line {root.sourceline}", f"the root element is <{root.tag}>, not <robot>; fix: give a "
                                                     "URDF file")], source=source)
    if any(isinstance(el.tag, str) and el.tag.startswith("{") and "xacro" in el.tag for el in root.iter()):
        raise SpecError([("", "is a xacro file (it has xacro: elements); fix: expand it first: "
                              "`xacro robot.urdf.xacro > robot.urdf`")], source=source)
    facts, problems = Facts(), []
    for link in root.findall("link"):
        name = _first_definition(link, "link", facts.link_line, problems)
        if name is None:
            continue
        _check_inertial(link, name, problems)
    parent_of = {}  # child link -> (joint, line)
    for joint in root.findall("joint"):
        name, line = _first_definition(joint, "joint", facts.joint_line, problems), joint.sourceline
        if name is None:
            continue
        ends = {}
        for end in ("parent", "child"):
            el = joint.find(end)
            link = None if el is None else el.get("link")
            if link is None:
                problems.append((f"line {line}", f"joint {name!r} has no <{end} link=\"...\"/>; fix: add it"))
            elif link not in facts.link_line:
                problems.append((f"line {el.sourceline}", f"joint {name!r}: its {end} link {link!r} is not a "
                                                          "<link> of the file; fix: define the link or correct "
                                                          "the name"))
            else:
                ends[end] = link
        if len(ends) < 2:
            continue
        if ends["parent"] == ends["child"]:
            problems.append((f"line {line}", f"joint {name!r} joins link {ends['child']!r} to itself (a loop); fix: "
                                             "correct its parent or child"))
            continue
        child = ends["child"]
        if child in parent_of:
            first, first_line, _ = parent_of[child]
            problems.append((f"line {line}", f"link {child!r} has two parent joints, {first!r} (line {first_line}) "
                                             f"and {name!r}: a closed loop, which URDF cannot describe and appell "
                                             "does not model; fix: cut the loop (remove one joint)"))
            continue
        parent_of[child] = (name, line, ends["parent"])
        mimic = joint.find("mimic")
        if mimic is not None:
            facts.mimic[name] = mimic.get("joint")
    problems += _cycles(parent_of)
    if problems:
        raise SpecError(problems, source=source)
    return facts


def _check_inertial(link, name, problems):
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    if mass is not None:
        m = _number(mass, "value", problems, f"link {name!r}: <mass>")
        if m is not None and m < 0:
            problems.append((f"line {mass.sourceline}", f"link {name!r} has a negative mass {m:g} kg; fix: give its "
                                                        "mass (>= 0) in kg"))
    inertia = inertial.find("inertia")
    if inertia is None:
        return
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    values = [_number(inertia, k, problems, f"link {name!r}: <inertia>") if inertia.get(k) is not None else 0.0
              for k in keys]
    if any(v is None for v in values):
        return
    ixx, iyy, izz, ixy, ixz, iyz = values
    eig = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    if eig[0] < -1e-12 * max(abs(eig[-1]), 1e-300):
        problems.append((f"line {inertia.sourceline}", f"link {name!r}: its inertia is not positive semi-definite "
                                                       f"(smallest principal moment {eig[0]:.6g} kg m^2); fix: give "
                                                       "the link's inertia about its centre of mass"))


def _cycles(parent_of):
    """Chains of parent joints that come back to where they started (no link of them is a root)."""
    problems, done = [], set()
    for start in parent_of:
        seen, link = [], start
        while link in parent_of and link not in done and link not in seen:
            seen.append(link)
            link = parent_of[link][2]
        if link in seen:
            loop = seen[seen.index(link):]
            joints = ", ".join(f"{parent_of[k][0]!r} (line {parent_of[k][1]})" for k in loop)
            problems.append((f"line {parent_of[link][1]}", f"the joints {joints} form a closed loop through links "
                                                           f"{', '.join(map(repr, loop))}; fix: cut the loop"))
        done.update(seen)
    return problems


__all__ = ["check", "Facts"]
