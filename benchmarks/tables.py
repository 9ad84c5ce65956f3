"""The tables of measured numbers in docs/, one renderer per results file:
``TABLES[NAME](data)`` is the markdown of the block ``<!-- table: NAME -->`` …
``<!-- /table -->``, ``data`` the parsed ``benchmarks/results/NAME.json``
(``python benchmarks/render_docs.py`` rewrites the blocks).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def _percent(value: float | None) -> str:
    return "–" if value is None else f"{100.0 * value:.1f} %"


def mutation(data: dict[str, Any]) -> str:
    """benchmarks/mutation.py: the mutation score per module."""
    lines = ["| module | functions | mutants | killed | survived | equivalent | timeouts "
             "| not run | score | time |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in data["targets"]:
        functions = ", ".join(f"`{f}`" for f in row["functions"])
        lines.append(f"| `{row['module']}` | {functions} | {row['mutants']} | {row['killed']} "
                     f"| {row['survived']} | {row['equivalent']} | {row['timeouts']} "
                     f"| {row['not_run']} | {_percent(row['score'])} | {row['time_s']:.0f} s |")
    lines += ["", f"{data['tool']}, {data['workers']} worker(s), {data['time_s'] / 60:.0f} min "
                  f"in all; {data['machine']}."]
    return "\n".join(lines) + "\n"


TABLES: dict[str, Callable[[dict[str, Any]], str]] = {"mutation": mutation}
