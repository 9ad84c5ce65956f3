"""Write the docs' tables of measured numbers from the committed results.

In README.md and docs/*.md, a block between ``<!-- table: NAME -->`` and
``<!-- /table -->`` is replaced by ``tables.TABLES[NAME](data)``, ``data`` the
parsed ``benchmarks/results/FILE.json`` (FILE: NAME up to its first dot).
No benchmark runs here: the numbers are those of the results files.

Usage: ``python benchmarks/render_docs.py`` rewrites the blocks;
``python benchmarks/render_docs.py --check`` changes nothing and exits 1
listing the blocks that differ from what it would write (and blocks that name
a table with no renderer or no results file).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from tables import TABLES, results_name

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
BLOCK = re.compile(r"(<!-- table: (?P<name>[\w.]+) -->\n)(?P<body>.*?)(<!-- /table -->)", re.S)


def documents(root: Path = ROOT) -> list[Path]:
    """The markdown files that may hold generated blocks."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


@dataclass(frozen=True)
class Block:
    """One generated block of one document: what it holds and what it should."""

    path: Path
    name: str
    committed: str
    rendered: str | None  # None: no renderer or no results file
    problem: str = ""

    @property
    def stale(self) -> bool:
        return self.rendered is None or self.committed != self.rendered


def render(name: str, results: Path = RESULTS) -> tuple[str | None, str]:
    """(the block's text for table ``name``, or None, and why not)."""
    if name not in TABLES:
        return None, f"no renderer TABLES[{name!r}] in benchmarks/tables.py"
    source = results / f"{results_name(name)}.json"
    if not source.exists():
        return None, f"no results file benchmarks/results/{source.name}"
    return TABLES[name](json.loads(source.read_text())).rstrip("\n") + "\n", ""


def blocks(path: Path, results: Path = RESULTS) -> list[Block]:
    """Every generated block of ``path``."""
    found = []
    for match in BLOCK.finditer(path.read_text()):
        rendered, problem = render(match["name"], results)
        found.append(Block(path, match["name"], match["body"], rendered, problem))
    return found


def rewrite(path: Path, results: Path = RESULTS) -> bool:
    """Rewrite ``path``'s blocks; True if it changed. A block without a
    renderer or results is left as it is."""
    text = path.read_text()

    def replaced(match: re.Match[str]) -> str:
        rendered, _ = render(match["name"], results)
        body = match["body"] if rendered is None else rendered
        return f"{match[1]}{body}{match[4]}"

    new = BLOCK.sub(replaced, text)
    if new != text:
        path.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="change nothing; exit 1 naming the stale blocks")
    args = parser.parse_args(argv)
    stale = [b for path in documents() for b in blocks(path) if b.stale]
    broken = [b for b in stale if b.rendered is None]
    for block in stale if args.check else broken:
        where = block.path.relative_to(ROOT)
        print(f"{where}: table {block.name}: {block.problem or 'differs from its results'}",
              file=sys.stderr)
    if args.check:
        return 1 if stale else 0
    for path in documents():
        if rewrite(path):
            print(f"rewrote {path.relative_to(ROOT)}")
    return 1 if broken else 0


if __name__ == "__main__":
    raise SystemExit(main())
