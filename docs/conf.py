"""Sphinx configuration of appell's documentation site.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (needs the ``docs`` extra).
The gallery runs every ``examples/*.py`` at build time; set ``APPELL_CACHE`` to a model cache that
already holds the examples' models (the test suite's, in CI) and the gallery only opens them.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(ROOT))  # benchmarks.* for the pages that show what they measure

import appell  # noqa: E402

project = "appell"
author = "the appell developers"
copyright = "2026, the appell developers"
release = version = appell.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx_autodoc_typehints",
    "sphinx.ext.mathjax",
    "sphinx_copybutton",
    "sphinx_design",
    "sphinxcontrib.bibtex",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "spec_keys",
    "appell_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.json", "auto_examples/*.md5",
                    "korayem2017.md", "sweep_fig2.md"]  # generated tables, included by the pages that show them

# --- MyST: Markdown pages with equations, cards and anchors --------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist", "attrs_inline"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]  # the README's sections keep their own heading levels when included

# --- API: the docstrings as they are, type hints in the signature's description -------------------
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True
napoleon_numpy_docstring = True
napoleon_google_docstring = False
typehints_fully_qualified = False
always_document_param_types = False
typehints_document_rtype = True

# --- citations -------------------------------------------------------------------------------------
bibtex_bibfiles = ["references.bib"]
bibtex_default_style = "unsrt"
bibtex_reference_style = "author_year"

# --- gallery: every examples/*.py runs at build time -----------------------------------------------
#: examples that only repeat at length what shorter ones show, and cost minutes on a cold model cache:
#: shown with their code and their stored output (the pages that discuss them include the figure and
#: table they write), run with APPELL_DOCS_LONG_EXAMPLES=1.
LONG_EXAMPLES = {
    # six variants of the Korayem arm, four of them flexible models with analytic derivatives for
    # radau5: ~9 min of compiling on 2 cores from an empty cache; docs/korayem2017.{png,md} are its output
    "korayem2017_compare.py",
    # the Korayem arm's load-carrying capacity: an OCP and a bisection of seven more, ~5 min of CPU;
    # docs/design_load_capacity.png is its figure, docs/tutorials/design.md states its table
    "design_load_capacity.py",
}


def _run_pattern() -> str:
    if os.environ.get("APPELL_DOCS_LONG_EXAMPLES") == "1":
        return r"/[^/]+\.py$"
    return r"/(?!(" + "|".join(name.replace(".", r"\.") for name in sorted(LONG_EXAMPLES)) + r")$)[^/]+\.py$"


# the scripts that write a figure and a table into docs/ write them here instead during a build
os.environ.setdefault("APPELL_EXAMPLES_OUT", str(HERE / "_build" / "examples-out"))
Path(os.environ["APPELL_EXAMPLES_OUT"]).mkdir(parents=True, exist_ok=True)
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": str(HERE / "auto_examples"),
    # run them all, so that a new example joins (and is run) without a change here, except those in
    # LONG_EXAMPLES unless APPELL_DOCS_LONG_EXAMPLES=1
    "filename_pattern": _run_pattern(),
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "plot_gallery": "True",
    "abort_on_example_error": False,  # one broken example is reported (and fails -W), the rest still run
    "remove_config_comments": True,
    "show_memory": False,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "reset_modules": ("matplotlib",),
    "reset_argv": "appell_docs.gallery_argv",  # no arguments, and the script's __file__ (see there)
    "capture_repr": ("_repr_html_", "__repr__"),
    "min_reported_time": 1,
}

# --- HTML ------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "appell"
html_logo = "_static/appell.svg"
html_favicon = "_static/appell.svg"
html_static_path = ["_static"]
html_css_files = ["appell.css"]
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "header_links_before_dropdown": 7,
    "navbar_align": "left",
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
}
html_context = {"default_mode": "light"}
html_sidebars = {"index": [], "start": []}
html_show_sourcelink = False
pygments_style = "sphinx"

# MathJax 3 served with the site (the docs extra brings it: django-static-mathjax ships MathJax's
# es5 build), so pages render their equations without a network; without the package, Sphinx's CDN.
try:
    import mathjax as _mathjax_pkg

    MATHJAX_ES5 = Path(_mathjax_pkg.__file__).parent / "static" / "mathjax" / "es5"
except ImportError:  # pragma: no cover - a docs build without the docs extra
    MATHJAX_ES5 = None
if MATHJAX_ES5 is not None and (MATHJAX_ES5 / "tex-chtml.js").is_file():
    mathjax_path = "mathjax/tex-chtml.js"


def _copy_mathjax(app, exception):
    """Copy the parts of MathJax that tex-chtml.js loads (fonts, a11y and UI components) to _static."""
    if exception is not None or app.builder.format != "html" or MATHJAX_ES5 is None:
        return
    out = Path(app.outdir) / "_static" / "mathjax"
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy2(MATHJAX_ES5 / "tex-chtml.js", out / "tex-chtml.js")
    for part in ("output", "input", "a11y", "ui", "adaptors"):
        if (MATHJAX_ES5 / part).is_dir():
            shutil.copytree(MATHJAX_ES5 / part, out / part, dirs_exist_ok=True)


def _title_untitled_examples(app, docname, source):
    """Give a gallery page whose script's docstring has no reST title one, from its first line.

    sphinx-gallery takes the first paragraph of a docstring as the example's title but only writes a
    heading when the docstring has one; ``examples/identify_boom.py`` (and any new script written as a
    plain docstring) would otherwise be a page without a title, which breaks its links."""
    if not docname.startswith("auto_examples/") or docname.endswith("index"):
        return
    text = source[0]
    lines = text.splitlines()
    label = next((k for k, line in enumerate(lines) if line.startswith(".. _sphx_glr_auto_examples_")), None)
    if label is None:
        return
    rest = [k for k in range(label + 1, len(lines)) if lines[k].strip()]
    if len(rest) >= 2 and set(lines[rest[1]].strip()) <= set("=-~^*#+") and lines[rest[1]].strip():
        return  # the docstring has its own title
    first = lines[rest[0]].strip() if rest else docname.rsplit("/", 1)[-1]
    title = first.split(": ")[0].rstrip(".")  # the first clause of the first line
    source[0] = "\n".join(lines[: label + 1] + ["", title, "=" * len(title), ""] + lines[label + 1:])


def setup(app):
    app.connect("build-finished", _copy_mathjax)
    app.connect("source-read", _title_untitled_examples)
    os.environ.setdefault("MPLBACKEND", "Agg")
