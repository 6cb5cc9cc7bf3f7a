"""The spec-key reference, generated from the schema that reads a spec (``appell.spec``).

``.. spec-keys::`` walks the tables the reader checks (``_SPEC``, ``_LINK``, ``_OFFSET``, ...,
the coordinate tables by mode, the joint models' parts and every profile's keys) and writes one
table per TOML table: key, kind, default and bound, as the reader has them, and what the key means
from :data:`spec_key_docs.DOCS`.  The keys come from the schema, not from that dict: a key the
schema reads and the dict does not describe is a build warning (an error under ``-W``), and so is a
description of a key the schema no longer reads.  A new key therefore cannot go undocumented.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)


@dataclass
class Table:
    """One TOML table as the reader sees it: where it sits and its schema."""

    path: str  # as written in a spec, e.g. "[[link]].transmission.revolute"
    anchor: str
    schema: dict
    intro: str = ""


def tables() -> list[Table]:
    """Every table of a spec, in the order a spec file is written, from the reader's own schemas."""
    from appell import profiles, spec

    coord_free = {part: spec._COORDINATE["free"](key) for part, key in spec._INPUT_KEY.items()}
    coord_locked = spec._COORDINATE["locked"]("")
    prescribed = {"mode": spec._MODE, "profile": None}
    out = [
        Table("top level", "spec-top", spec._SPEC),
        Table("[simulate]", "spec-simulate", spec._SIMULATE),
        Table("[[link]]", "spec-link", spec._LINK),
        Table("[[link]].offset", "spec-link-offset", spec._OFFSET),
    ]
    for part in spec.PARTS:
        out.append(Table(f"[[link]].{part} (mode = \"free\")", f"spec-link-{part}-free", coord_free[part]))
    out.append(Table("[[link]].revolute / prismatic (mode = \"locked\")", "spec-link-locked", coord_locked))
    out.append(Table("[[link]].revolute / prismatic (mode = \"prescribed\")", "spec-link-prescribed", prescribed,
                     "The profile's own keys (below) stand beside ``profile`` in the same table."))
    out += [
        Table("[[link]].body", "spec-link-body", spec._BODY),
        Table("[[link]].material", "spec-link-material", spec._MATERIAL),
        Table("[[link]].section", "spec-link-section", spec._SECTION),
        Table("[[link]].payload", "spec-link-payload", spec._PAYLOAD),
        Table("[[link]].tip_load", "spec-link-tip-load", spec._TIP_LOAD),
        Table("[[link]].damping", "spec-link-damping", spec._DAMPING),
        Table("[[link]].transmission.revolute / prismatic", "spec-link-transmission", spec._TRANSMISSION),
        Table("[[link]].transmission.*.backlash", "spec-link-backlash", spec._BACKLASH),
        Table("[[link]].friction.revolute / prismatic", "spec-link-friction", spec._FRICTION),
        Table("[[controller]]", "spec-controller", spec._CONTROLLER),
    ]
    for kind, cls in profiles.KINDS.items():
        out.append(Table(f'profile = "{kind}"', f"spec-profile-{kind}", dict(cls.schema),
                         f"A profile table ``{{ profile = \"{kind}\", ... }}``: an input (``torque``, ``force``), "
                         "a prescribed coordinate, or a controller's ``reference``."))
    return out


def _num(x) -> str:
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e6:
        return f"{x:.1f}"
    return f"{x:g}" if isinstance(x, float) else repr(x)


def _default(reader) -> str:
    from appell._checks import REQUIRED

    if reader is None:
        return "required"
    d = getattr(reader, "default", REQUIRED)
    if d is REQUIRED:
        return "required"
    if d is None or d == {} or d == []:
        return "not set"
    if isinstance(d, bool):
        return "``true``" if d else "``false``"
    if isinstance(d, str):
        return f'``"{d}"``'
    if isinstance(d, float):
        return f"``{_num(d)}``"
    if isinstance(d, int):
        return f"``{d}``"
    if isinstance(d, tuple) and all(isinstance(v, (int, float)) for v in d):
        return "``[" + ", ".join(_num(float(v)) for v in d) + "]``"
    return "the table's defaults" if hasattr(d, "__dataclass_fields__") else f"``{d!r}``"


def _kind(key: str, reader) -> str:
    """What the reader accepts, in words."""
    from appell import _checks as c
    from appell import spec

    if reader is None:
        return "string: the profile's name"
    if isinstance(reader, c.Number):
        bound = "" if reader.lower is None or (reader.lower == -math.inf) else (
            f" {'>' if reader.strict else '≥'} {_num(reader.lower)}")
        return "number" + bound
    if isinstance(reader, c.Integer):
        return f"integer ≥ {reader.lower}"
    if isinstance(reader, c.Boolean):
        return "boolean"
    if isinstance(reader, c.Switch):
        return "``false``, ``true`` (= ``\"" + reader.on + "\"``) or one of " + ", ".join(
            f'``"{w}"``' for w in reader.choices)
    if isinstance(reader, c.Vector):
        return f"{reader.size} numbers"
    if isinstance(reader, c.NumberList):
        return "list of numbers"
    if isinstance(reader, c.Choice):
        return "one of " + ", ".join(f'``"{w}"``' for w in reader.choices)
    if isinstance(reader, c.Identifier):
        return "name ``[A-Za-z_][A-Za-z0-9_]*``"
    if isinstance(reader, spec.Inertia):
        return "6 numbers ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` or 3"
    if isinstance(reader, spec.Sub):
        return "table"
    if isinstance(reader, c.Using):
        return {"link": "array of tables", "controller": "array of tables", "points": "table of name = 3 numbers",
                "transmission": "table of parts", "friction": "table of parts", "revolute": "table (a coordinate)",
                "prismatic": "table (a coordinate)", "torque": "a profile (table) or a number",
                "force": "a profile (table) or a number", "reference": "a profile (table) or a number"}.get(
            key, "value")
    return type(reader).__name__


def walk() -> list[tuple[Table, str, object]]:
    return [(table, key, reader) for table in tables() for key, reader in table.schema.items()]


def check(docs: dict) -> list[str]:
    """Problems between the schema and the descriptions: undocumented keys and stale descriptions."""
    problems = []
    seen = set()
    for table, key, _ in walk():
        seen.add((table.anchor, key))
        if (table.anchor, key) not in docs:
            problems.append(f"spec key {key!r} of {table.path} ({table.anchor}) has no description in "
                            "docs/_ext/spec_key_docs.py")
    for anchor, key in docs:
        if (anchor, key) not in seen:
            problems.append(f"docs/_ext/spec_key_docs.py describes {key!r} of {anchor}, which the spec reader "
                            "does not read")
    return problems


def _md(text: str) -> str:
    """A description written with reST roles, for the MyST page: ``:ref:`x``` -> ``{ref}`x```."""
    return re.sub(r":(ref|doc):`", r"{\1}`", text)


def render(docs: dict) -> list[str]:
    """MyST Markdown (the page is Markdown, and MyST registers the targets with the document)."""
    lines: list[str] = []
    for table in tables():
        lines += [f"({table.anchor})=", f"```{{rubric}} {table.path}", ":class: spec-table", "```", ""]
        if table.intro:
            lines += [_md(table.intro), ""]
        lines += ["```{list-table}", ":header-rows: 1", ":widths: 18 24 14 44", "",
                  "* - key", "  - kind", "  - default", "  - meaning"]
        for key, reader in table.schema.items():
            lines += [f"* - ``{key}``", f"  - {_kind(key, reader)}", f"  - {_default(reader)}",
                      f"  - {_md(docs.get((table.anchor, key), ''))}"]
        lines += ["```", ""]
    return lines


class SpecKeys(SphinxDirective):
    has_content = False

    def run(self):
        from spec_key_docs import DOCS

        for problem in check(DOCS):
            logger.warning(problem, location=(self.env.docname, self.lineno))
        container = nodes.container(classes=["spec-keys"])
        self.state.nested_parse(StringList(render(DOCS), source="<spec-keys>"), self.content_offset, container)
        return [container]


def setup(app):
    app.add_directive("spec-keys", SpecKeys)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
