"""Check that every paragraph, table, list item and code block of a README is on some page.

    python docs/tools/readme_moved.py REV        # the README of git revision REV (e.g. 569ac1c)
    python docs/tools/readme_moved.py FILE.md    # or a README file

The README of the given revision is split into blocks (paragraphs, list items, table rows, code
blocks; headings are left out) and each block is looked for, with whitespace normalised, in the
current README.md and the Markdown pages of docs/ (the generated tables they include count too).
Links may have been re-pointed from README paths to site paths, so link targets are dropped before
comparing. Prints the blocks not found and exits 1 if there are any.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def normalise(text: str) -> str:
    text = re.sub(r"\]\([^)]*\)", "]", text)  # link targets change with the page the text moved to
    return " ".join(text.split())


def split_blocks(text: str) -> list[str]:
    out, para, fence = [], [], None
    for line in text.splitlines():
        if fence is not None:
            fence.append(line)
            if line.startswith("```"):
                out.append("\n".join(fence))
                fence = None
            continue
        if line.startswith("```"):
            if para:
                out.append("\n".join(para))
                para = []
            fence = [line]
            continue
        starts_item = re.match(r"^\s*([*-]|\d+\.)\s", line) or line.startswith("|")
        if not line.strip() or line.startswith("#") or line.startswith("<!--") or starts_item:
            if para:
                out.append("\n".join(para))
            para = [] if (not line.strip() or line.startswith("#") or line.startswith("<!--")) else [line]
            if line.startswith("|"):  # a table row is a block of its own
                out.append(line)
                para = []
            continue
        para.append(line)
    if para:
        out.append("\n".join(para))
    return [b for b in out if b.strip()]


def corpus() -> str:
    pages = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "benchmarks" / "results").glob("*.md")]
    pages = [p for p in pages if "_build" not in p.parts]
    return normalise("\n".join(p.read_text(encoding="utf-8") for p in pages))


def main(argv: list[str]) -> int:
    source = argv[1] if len(argv) > 1 else "HEAD"
    if Path(source).is_file():
        text = Path(source).read_text(encoding="utf-8")
    else:
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{source}:README.md"], check=True,
                              capture_output=True, text=True).stdout
    have = corpus()
    blocks = split_blocks(text)
    missing = [b for b in blocks if normalise(b) not in have]
    for b in missing:
        print("---- not on any page:\n" + b)
    print(f"{len(blocks) - len(missing)} of {len(blocks)} blocks of the README are on a page")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
