"""Import boundaries (docs/architecture.md): each heavy dependency has one owner package.

The rule is read from the source with :mod:`ast`, every ``import`` and
``from … import`` counted wherever it stands (module level or inside a
function: a lazy import is still an import the owner must own).
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "cageopt"

#: Heavy dependency → the packages of cageopt allowed to import it.
OWNERS: dict[str, tuple[str, ...]] = {
    "fcl": ("collision",),
    "casadi": ("nlp",),
    "matplotlib": ("viz",),
    "mujoco": ("sim",),
    "coacd": ("sim",),
    "dask": ("sweep",),
    "distributed": ("sweep",),
    "pyarrow": ("sweep",),
    "pandas": ("sweep", "viz"),
    "trimesh": ("mesh", "viz", "sim"),
    "cvxpy": ("mesh",),
    "clarabel": ("mesh",),
    "manifold3d": ("mesh",),
}


def imported_roots(source: str) -> set[str]:
    """Top-level names of every module ``source`` imports (absolute imports only)."""
    roots: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def violations(package: Path) -> list[str]:
    """``module: dependency`` for every import of a heavy dependency outside its owners."""
    found = []
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package).parts
        owner = parts[0] if len(parts) > 1 else ""  # top-level modules own nothing heavy
        for root in sorted(imported_roots(path.read_text(encoding="utf-8"))):
            if root in OWNERS and owner not in OWNERS[root]:
                found.append(f"{'/'.join(parts)}: {root}")
    return found


def test_every_heavy_import_stays_in_its_owner_package() -> None:
    assert violations(PACKAGE) == []


def test_the_owners_named_exist() -> None:
    # A renamed package must not make its rule vacuous.
    owners = {owner for names in OWNERS.values() for owner in names}
    missing = sorted(o for o in owners if not (PACKAGE / o / "__init__.py").is_file())
    assert missing == []


@pytest.mark.parametrize(("module", "line", "expected"), [
    ("hand.py", "import casadi as ca", "hand.py: casadi"),
    ("certificate.py", "def f():\n    from matplotlib import pyplot\n",
     "certificate.py: matplotlib"),
    ("nlp/program.py", "import fcl", "nlp/program.py: fcl"),
    ("sweep/run.py", "from mujoco import rollout", "sweep/run.py: mujoco"),
])
def test_a_planted_violation_is_caught(tmp_path: Path, module: str, line: str,
                                       expected: str) -> None:
    tree = tmp_path / "cageopt"
    shutil.copytree(PACKAGE, tree, ignore=shutil.ignore_patterns("__pycache__"))
    target = tree / module
    target.write_text(target.read_text(encoding="utf-8") + "\n" + line + "\n", encoding="utf-8")
    assert violations(tree) == [expected]


def test_relative_and_plain_imports_are_read() -> None:
    source = "import numpy as np, fcl\nfrom . import sibling\nfrom casadi import SX\n"
    assert imported_roots(source) == {"numpy", "fcl", "casadi"}
