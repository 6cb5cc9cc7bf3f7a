"""The Python code blocks of README.md and of the documentation pages run, page by page.

Each page's ```` ```python ```` blocks run in order in one namespace (a later block may use what an
earlier one made), from a scratch directory that has the checkout's ``examples/`` in it, so paths
are written as a user at the repository root writes them. A block preceded by
``<!-- not run: REASON -->`` is a fragment that cannot run alone (names the text defines, a cluster);
the reason is required and the test counts them, so the pages cannot quietly stop being tested.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
PAGES = [p for p in PAGES if "_build" not in p.parts and "auto_examples" not in p.parts]

FENCE = re.compile(r"^```(\w+)?[^\n]*\n(.*?)^```\s*$", re.S | re.M)
NOT_RUN = re.compile(r"<!--\s*not run:\s*(.*?)\s*-->", re.S)


def blocks(text: str) -> list[tuple[str, str | None, int]]:
    """``(code, reason_not_run, line)`` of every python block of a Markdown page, in order."""
    out = []
    markers = [(m.end(), m.group(1)) for m in NOT_RUN.finditer(text)]
    last = 0
    for m in FENCE.finditer(text):
        if (m.group(1) or "") != "python":
            last = m.end()
            continue
        # a marker applies to the first python block after it (with only text and other blocks between)
        reason = next((r for end, r in markers if last <= end <= m.start()), None)
        if reason is not None:
            markers = [(end, r) for end, r in markers if end > m.start()]
        out.append((m.group(2), reason, text.count("\n", 0, m.start()) + 1))
        last = m.end()
    return out


def page_id(path: Path) -> str:
    return str(path.relative_to(ROOT))


def test_the_pages_have_python_blocks_and_every_skipped_one_says_why():
    found = {page_id(p): blocks(p.read_text(encoding="utf-8")) for p in PAGES}
    run = sum(1 for bs in found.values() for _, reason, _ in bs if reason is None)
    skipped = [(page, line, reason) for page, bs in found.items() for _, reason, line in bs if reason is not None]
    assert run >= 20, found.keys()
    assert all(reason.strip() for _, _, reason in skipped)
    assert len(skipped) <= 3, skipped  # fragments are the exception
    for page, bs in found.items():
        text = (ROOT / page).read_text(encoding="utf-8")
        assert len(NOT_RUN.findall(text)) == sum(r is not None for _, r, _ in bs), f"{page}: a marker without a block"


@pytest.mark.parametrize("page", [p for p in PAGES if any(r is None for _, r, _ in blocks(p.read_text("utf-8")))],
                         ids=page_id)
def test_the_python_blocks_of_a_page_run(page, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    for code, reason, line in blocks(page.read_text(encoding="utf-8")):
        if reason is not None:
            continue
        try:
            exec(compile(code, f"{page_id(page)}:{line}", "exec"), namespace)
        except Exception as exc:  # name the page and line of the block that failed
            raise AssertionError(f"{page_id(page)}, the python block at line {line} failed: {exc!r}") from exc
    import matplotlib.pyplot as plt

    plt.close("all")
    assert os.getcwd() == str(tmp_path)
