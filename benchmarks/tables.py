"""The docs' tables of measured numbers, each built by one function from one results file.

``TABLES[NAME](data)`` is the markdown of table NAME, ``data`` the parsed
``benchmarks/results/FILE.json`` where FILE is NAME up to its first dot
(``mesh_pieces`` and ``mesh_pieces.so3`` both read ``mesh_pieces.json``).
Only formatting here: nothing is measured or imported from cageopt.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

Data = dict[str, Any]


def grid(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A markdown table's lines."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


def measured(data: Data) -> str:
    """The provenance line under a table: CPU, cores, date, the command."""
    return (f"Measured on {data['cpu']} ({data['cpus']} CPUs), {data['date']}, "
            f"in {data['run_time_s']:.0f} s: `{data['command']}`.")


def mesh_pieces(data: Data) -> str:
    rows = [(r["mesh"], r["fingers"], f"{r['triangles']:,}", f"{r['reach']:.3f}",
             f"{r['lower_poses_per_s']:,.0f}", f"{r['free_share']:.2f}", r["spheres"],
             f"{r['largest_radius']:.4f}", f"{r['spheres_s']:.1f}",
             f"{r['blocked_poses_per_s']:,.0f}")
            for r in data["meshes"]]
    header = ("mesh", "N", "triangles", "reach ρ [m]", "MeshClearance.lower [poses/s]",
              "free share", "inner spheres", "largest [m]", "spheres [s]",
              "blocked test [poses/s]")
    return "\n".join([*grid(header, rows), "", measured(data)])


def mesh_pieces_so3(data: Data) -> str:
    rows = [(r["level"], f"{r['cells']:,}", f"{r['edges']:,}",
             f"{r['radius_min_deg']:.2f}–{r['radius_max_deg']:.2f}", f"{r['build_s']:.2f}")
            for r in data["so3"]]
    header = ("level", "cells", "edges", "angular radius [°]", "build [s]")
    return "\n".join([*grid(header, rows), "", measured(data)])


TABLES: dict[str, Callable[[Data], str]] = {
    "mesh_pieces": mesh_pieces,
    "mesh_pieces.so3": mesh_pieces_so3,
}
