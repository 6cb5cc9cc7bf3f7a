"""The built documentation site: internal links resolve, the generated reference is complete, the
gallery ran, and the pages load in headless Chromium with their equations rendered and search working.

The site is built by ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (``.ci/run``
does it after the test suite, with the suite's model cache) and these tests read the tree named by
``APPELL_DOCS_HTML``. Without it they skip, except where ``APPELL_DOCS_REQUIRED=1`` (CI), where a
missing site is a failure: CI must exercise them.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import os
import re
import shutil
import threading
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

pytestmark = pytest.mark.docs

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if os.path.exists(p)),
                None) or shutil.which("chromium")


@pytest.fixture(scope="session")
def site() -> Path:
    where = os.environ.get("APPELL_DOCS_HTML")
    required = os.environ.get("APPELL_DOCS_REQUIRED") == "1"
    if not where:
        if required:
            pytest.fail("APPELL_DOCS_REQUIRED=1 but APPELL_DOCS_HTML is not set: build the site first")
        pytest.skip("the documentation site is not built (set APPELL_DOCS_HTML to its html directory)")
    path = Path(where)
    if not (path / "index.html").is_file():
        pytest.fail(f"APPELL_DOCS_HTML={where} has no index.html")
    return path


class _Refs(HTMLParser):
    """Every href/src of a page and every id it defines."""

    def __init__(self):
        super().__init__()
        self.refs: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        for key in ("href", "src"):
            if a.get(key) and not (tag == "link" and a.get("rel") in ("preconnect", "dns-prefetch")):
                self.refs.append(a[key])


@functools.lru_cache(maxsize=None)
def _parse(path: Path) -> _Refs:
    parser = _Refs()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    return parser


def test_every_internal_link_and_anchor_of_the_site_resolves(site):
    pages = sorted(p for p in site.rglob("*.html") if p.relative_to(site).parts[0] not in ("_static", "_sources"))
    assert len(pages) > 30  # the site's pages, not the theme's templates under _static
    broken = []
    for page in pages:
        for ref in _parse(page).refs:
            parts = urlsplit(ref)
            if parts.scheme or ref.startswith(("//", "mailto:", "javascript:")):
                continue  # external: not checked here (CI has no network)
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if parts.path.endswith("/"):
                target = target / "index.html"
            if not target.exists():
                broken.append(f"{page.relative_to(site)}: {ref} (no such file)")
            elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in _parse(target).ids:
                broken.append(f"{page.relative_to(site)}: {ref} (no such anchor)")
    assert not broken, "\n".join(broken[:40])


def test_every_public_name_of_appell_is_on_the_api_page(site):
    import appell

    ids = _parse(site / "reference" / "api.html").ids
    missing = [name for name in appell.__all__ if f"appell.{name}" not in ids
               and not any(i.startswith(f"module-appell.{name}") for i in ids)]
    assert not missing, missing
    text = (site / "reference" / "api.html").read_text(encoding="utf-8")
    assert "mass_matrix" in text and "linearize" in text  # members, with their docstrings


def test_the_spec_page_lists_every_key_the_reader_reads(site):
    import sys

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import spec_keys
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))
    page = site / "reference" / "spec.html"
    ids = _parse(page).ids
    text = re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8"))
    for table, key, _ in spec_keys.walk():
        assert table.anchor in ids, table.anchor
        assert key in text, (table.path, key)


def test_the_cli_page_documents_every_command_of_the_parser(site):
    from appell.cli import parser

    ap = parser()
    (sub,) = [a for a in ap._actions if a.__class__.__name__ == "_SubParsersAction"]
    page = site / "reference" / "cli.html"
    ids = _parse(page).ids
    text = re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8"))
    for name, command in sub.choices.items():
        assert f"appell-{name}" in ids, name
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue  # sphinx-argparse leaves -h out
            for option in action.option_strings:
                assert option in text, (name, option)


def test_the_gallery_ran_every_example_it_runs(site):
    """Every examples/*.py has a gallery page; every one the build runs (all but docs/conf.py's
    LONG_EXAMPLES) shows its output or a figure."""
    import ast

    tree = ast.parse((ROOT / "docs" / "conf.py").read_text(encoding="utf-8"))
    (long_examples,) = [ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign)
                        and any(getattr(t, "id", None) == "LONG_EXAMPLES" for t in node.targets)]
    assert long_examples <= {p.name for p in (ROOT / "examples").glob("*.py")}
    scripts = sorted((ROOT / "examples").glob("*.py"))
    for script in scripts:
        page = site / "auto_examples" / (script.stem + ".html")
        assert page.is_file(), f"{script.name} is not in the gallery"
        if script.name in long_examples:
            continue
        html = page.read_text(encoding="utf-8")
        ran = "sphx-glr-script-out" in html or "sphx-glr-single-img" in html or "sphx-glr-multi-img" in html
        assert ran, f"{script.name} did not run in the gallery (no output, no figure)"
    index = (site / "auto_examples" / "index.html").read_text(encoding="utf-8")
    assert index.count("sphx-glr-thumbcontainer") >= len(scripts)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def served(site):
    """The site over HTTP on the loopback interface, as a browser would get it from a server."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def test_the_pages_load_in_headless_chromium_with_equations_and_search(served):
    playwright = pytest.importorskip("playwright.sync_api")
    if CHROMIUM is None:  # .ci/run installs it from Debian's packages
        if os.environ.get("APPELL_DOCS_REQUIRED") == "1":
            pytest.fail("no Chromium, and CI requires the browser test")
        pytest.skip("no Chromium (apt install chromium)")
    pages = ["index.html", "start.html", "tutorials/linearisation.html", "reference/api.html",
             "auto_examples/index.html", "theory/kinematics.html"]
    errors: list[str] = []
    seen = {}
    with playwright.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page()
        page.on("console", lambda msg: errors.append(f"{page.url}: {msg.text}") if msg.type == "error" else None)
        page.on("pageerror", lambda exc: errors.append(f"{page.url}: {exc}"))
        page.on("requestfailed", lambda req: errors.append(f"{page.url}: failed to load {req.url}"))
        # a resource the page asks for and the site does not have
        page.on("response", lambda r: errors.append(f"{page.url}: {r.status} {r.url}") if r.status >= 400 else None)
        for name in pages:
            page.goto(served + name)
            page.wait_for_load_state("networkidle")
            seen[name] = page.title()
        # MathJax typesets the equations of a theory page and of a tutorial
        for name in ("theory/kinematics.html", "tutorials/linearisation.html"):
            page.goto(served + name)
            page.wait_for_selector("mjx-container", timeout=30000)
            count = page.evaluate("document.querySelectorAll('mjx-container').length")
            svg_or_chars = page.evaluate("document.querySelectorAll('mjx-container mjx-c, mjx-container svg').length")
            assert count >= 3 and svg_or_chars > 10, (name, count, svg_or_chars)
        # the search page finds the stiffening pages
        page.goto(served + "search.html?q=stiffening")
        page.wait_for_selector("#search-results li, ul.search li", timeout=30000)
        hits = page.evaluate("Array.from(document.querySelectorAll('#search-results li a, ul.search li a'))"
                             ".map(a => a.getAttribute('href'))")
        browser.close()
    assert all(seen.values()), seen
    assert not errors, errors
    assert any("stiffening" in h for h in hits), hits
