"""Rewrite the generated tables of docs/*.md from benchmarks/results/*.json.

A block ``<!-- table: NAME -->`` … ``<!-- /table -->`` gets
``TABLES[NAME](json.load(benchmarks/results/NAME.json))`` (benchmarks/tables.py).
``--check`` rewrites nothing: it lists the stale blocks and exits 1 if any.
"""

from __future__ import annotations

import argparse
import json
import re
import sys

from _common import RESULTS, ROOT
from tables import TABLES

BLOCK = re.compile(r"(<!-- table: (\w+) -->\n)(.*?)(<!-- /table -->)", re.S)


def rendered(text: str) -> str:
    def table(match: re.Match[str]) -> str:
        data = json.loads((RESULTS / f"{match.group(2)}.json").read_text())
        return match.group(1) + TABLES[match.group(2)](data) + match.group(4)

    return BLOCK.sub(table, text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="list stale blocks, exit 1")
    args = parser.parse_args()
    stale = []
    for path in sorted((ROOT / "docs").glob("*.md")):
        text = path.read_text()
        new = rendered(text)
        if new != text:
            stale.append(path.relative_to(ROOT))
            if not args.check:
                path.write_text(new)
    for path in stale:
        print(f"{path}: {'stale' if args.check else 'rewritten'}")
    sys.exit(1 if args.check and stale else 0)


if __name__ == "__main__":
    main()
