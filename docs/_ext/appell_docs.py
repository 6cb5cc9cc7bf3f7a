"""Two directives of appell's site that read the package and the checkout instead of copying them.

``.. appell-api::`` documents every name of ``appell.__all__`` with autodoc (a class, a function, or a
module with its public members), so a new public name joins the API page by itself and a name in
``__all__`` that does not resolve fails the build.

``.. generated-header:: NAME`` shows the first ``:lines:`` lines of the stamped header of the preset
NAME in ``generated/`` (the directory carries the spec's hash, which changes with the generator).
"""

from __future__ import annotations

import inspect
import types
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)
ROOT = Path(__file__).resolve().parents[2]


def api_lines() -> list[str]:
    import appell

    lines: list[str] = []
    for name in appell.__all__:
        obj = getattr(appell, name)
        target = f"appell.{name}"
        if isinstance(obj, types.ModuleType):
            title = f"appell.{name}"
            lines += [title, "-" * len(title), "", f".. automodule:: {obj.__name__}", "   :members:",
                      "   :no-index:" if obj.__name__ != target else "", ""]
        else:
            title = f"appell.{name}"
            kind = "autoexception" if inspect.isclass(obj) and issubclass(obj, BaseException) else (
                "autoclass" if inspect.isclass(obj) else "autofunction")
            lines += [title, "-" * len(title), "", f".. {kind}:: {target}"]
            if kind == "autoclass":
                lines += ["   :members:", "   :show-inheritance:"]
            lines.append("")
    return [line for line in lines if line is not None]


class AppellApi(SphinxDirective):
    has_content = False

    def run(self):
        from sphinx.util.nodes import nested_parse_with_titles

        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(api_lines(), source="<appell-api>"), container)
        return container.children


class GeneratedHeader(SphinxDirective):
    required_arguments = 1
    option_spec = {"lines": directives.positive_int}

    def run(self):
        name = self.arguments[0]
        headers = sorted(ROOT.glob(f"generated/{name}_*/{name}_*.h"))
        if not headers:
            logger.warning(f"no generated header of {name!r} in generated/", location=(self.env.docname, self.lineno))
            return []
        self.env.note_dependency(str(headers[0]))
        text = "\n".join(headers[0].read_text().splitlines()[: self.options.get("lines", 40)])
        block = nodes.literal_block(text, text, language="c")
        return [block]


def setup(app):
    app.add_directive("appell-api", AppellApi)
    app.add_directive("generated-header", GeneratedHeader)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


def gallery_argv(gallery_conf, script_vars) -> list[str]:
    """sphinx-gallery's ``reset_argv`` hook, used to give each example its ``__file__``.

    The scripts of ``examples/`` are meant to be run as ``python examples/NAME.py`` and find their
    specs beside them with ``Path(__file__).parent``; sphinx-gallery runs them without ``__file__``.
    This hook runs after it has made the example's globals and before the first line executes."""
    script_vars["example_globals"]["__file__"] = str(script_vars["src_file"])
    return []
