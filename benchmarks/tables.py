"""The tables of measured numbers in docs/, each rendered from its
``benchmarks/results/NAME.json``: ``TABLES[NAME](data) -> markdown``.

A docs file marks a generated block with ``<!-- table: NAME -->`` and
``<!-- /table -->``; ``benchmarks/render_docs.py`` fills it from these.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def refactor_cost(data: dict[str, Any]) -> str:
    """``refactor_cost.json``: verify and certify of the paper's cages, this tree
    against the reference tree, medians and their ratio."""
    meta = data["meta"]
    lines = [f"{meta['machine']}; {meta['repeats']} repeats, both trees in one run, "
             "alternating.", "",
             "| call | cage | reference [s] | this tree [s] | ratio | verdict |",
             "|---|---|---|---|---|---|"]
    for row in data["rows"]:
        call, cage = row["case"].split(" ", 1)
        verdict = row["new_verdict"] + ("" if row["new_verdict"] == row["base_verdict"]
                                        else f" (reference: {row['base_verdict']})")
        lines.append(f"| {call} | {cage.replace('-', ', ')}'s θ̄ | {row['base_s']:.3f} | "
                     f"{row['new_s']:.3f} | {row['ratio']:.2f} | {verdict} |")
    return "\n".join(lines) + "\n"


TABLES: dict[str, Callable[[dict[str, Any]], str]] = {
    "refactor_cost": refactor_cost,
}
