"""Import boundaries (docs/architecture.md): each heavy dependency has one owner
package, nothing imports in a circle, the prover stands below ``certify`` and
``verify``, which do not import each other.

The rules are read from the source with :mod:`ast`, every ``import`` and
``from … import`` counted wherever it stands (module level, inside a
function, or under ``TYPE_CHECKING``: a lazy import is still an import).
"""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "cageopt"

#: Heavy dependency → the packages of cageopt allowed to import it.
OWNERS: dict[str, tuple[str, ...]] = {
    "fcl": ("collision",),
    "casadi": ("nlp",),
    "matplotlib": ("viz",),
    "mujoco": ("sim", "mjcf"),
    "coacd": ("sim",),
    "dask": ("sweep",),
    "distributed": ("sweep",),
    "pyarrow": ("sweep",),
    "pandas": ("sweep", "viz"),
    "trimesh": ("mesh_objects", "mesh", "viz", "sim"),
    "cvxpy": ("mesh",),
    "clarabel": ("mesh",),
    "manifold3d": ("mesh",),
    "scipy": ("mesh", "sweep", "planners"),
    "numba": ("kernels",),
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


# --- the graph of cageopt's units (packages and top-level modules) ------------------------

def unit(module: str) -> str:
    """``cageopt.proofs.cells`` → ``cageopt.proofs``; ``cageopt.certificate`` stays."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else parts[0]


def internal_imports(package: Path) -> dict[str, set[str]]:
    """Every cageopt module (dotted) → the cageopt modules it imports (relative
    imports resolved; ``from a import b`` counts ``a`` and ``a.b``)."""
    edges: dict[str, set[str]] = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        is_init = parts[-1] == "__init__"
        me = ".".join(parts[:-1] if is_init else parts)
        base = me if is_init else me.rsplit(".", 1)[0]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                module = node.module or ""
                if node.level:
                    up = base.split(".")[: len(base.split(".")) - node.level + 1]
                    module = ".".join(up + ([module] if module else []))
                found.add(module)
                found.update(f"{module}.{alias.name}" for alias in node.names)
        edges[me] = {m for m in found if m.startswith("cageopt.")}
    return edges


def unit_graph(package: Path) -> dict[str, set[str]]:
    """Units → the other units they import (the top package ``cageopt`` left out)."""
    graph: dict[str, set[str]] = {}
    for module, targets in internal_imports(package).items():
        me = unit(module)
        graph.setdefault(me, set()).update(
            unit(t) for t in targets if unit(t) not in (me, "cageopt"))
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one unit (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def reaches(graph: dict[str, set[str]], start: str) -> set[str]:
    """Every unit ``start`` imports, directly or through others."""
    seen: set[str] = set()
    todo = [start]
    while todo:
        for w in graph.get(todo.pop(), ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def planted(tmp_path: Path, module: str, line: str) -> Path:
    """A copy of the package with ``line`` appended to ``module``."""
    tree = tmp_path / "cageopt"
    shutil.copytree(PACKAGE, tree, ignore=shutil.ignore_patterns("__pycache__"))
    target = tree / module
    target.write_text(target.read_text(encoding="utf-8") + "\n" + line + "\n", encoding="utf-8")
    return tree


def test_no_unit_imports_in_a_circle() -> None:
    assert cycles(unit_graph(PACKAGE)) == []


@pytest.mark.parametrize(("module", "line"), [
    ("geometry/rotations.py", "from cageopt.objects import Pose"),
    ("hand.py", "def f():\n    from cageopt.certificate import certify\n"),
    ("proofs/cells.py", "from cageopt.verify import verify"),
])
def test_a_planted_cycle_is_caught(tmp_path: Path, module: str, line: str) -> None:
    assert cycles(unit_graph(planted(tmp_path, module, line))) != []


def test_certify_and_verify_stand_on_the_prover_and_not_on_each_other() -> None:
    graph = unit_graph(PACKAGE)
    assert "cageopt.proofs" in graph["cageopt.certificate"]
    assert "cageopt.proofs" in graph["cageopt.verify"]
    assert "cageopt.verify" not in reaches(graph, "cageopt.certificate")
    assert "cageopt.certificate" not in reaches(graph, "cageopt.verify")


def test_a_planted_dependency_between_certify_and_verify_is_caught(tmp_path: Path) -> None:
    graph = unit_graph(planted(tmp_path, "verify/report.py",
                               "def f():\n    from cageopt.certificate import certify\n"))
    assert "cageopt.certificate" in reaches(graph, "cageopt.verify")


#: What the geometry and the prover may import of cageopt.
LAYERS = {
    "cageopt.geometry": {"cageopt.errors", "cageopt._validate"},
    "cageopt.proofs": {"cageopt.errors", "cageopt._validate", "cageopt.exit_codes",
                       "cageopt.progress", "cageopt.geometry", "cageopt.hand",
                       "cageopt.objects", "cageopt.problem", "cageopt.kernels"},
    "cageopt.kernels": set(),
}
#: The third-party packages each may import (numpy only, but numba for the kernels).
THIRD_PARTY = {"cageopt.kernels": {"numpy", "numba"}}


#: What the model of a hand may import of cageopt (its numpy kinematics; the
#: finger tables and the problem files build on it, never the other way).
MODEL = {
    "cageopt.hand_model": {"cageopt.errors", "cageopt._validate"},
    # AnyHand names every kind of hand: the paper's, finger tables, chains of bodies.
    "cageopt.hand": {"cageopt.errors", "cageopt._validate", "cageopt.hand_model",
                     "cageopt.serial_hand"},
    "cageopt.finger_tables": {"cageopt.errors", "cageopt._validate", "cageopt.hand",
                              "cageopt.hand_model"},
    "cageopt.trajectory": {"cageopt.errors", "cageopt._validate", "cageopt.hand"},
    # The MJCF reader: below the problem files that call it, beside sim/ (which
    # owns simulating); it reads with mujoco and builds the model's hand.
    "cageopt.serial_hand": {"cageopt.errors", "cageopt._validate", "cageopt.hand_model"},
    "cageopt.mjcf": {"cageopt.errors", "cageopt.finger_tables", "cageopt.hand_model",
                     "cageopt.serial_hand"},
}


@pytest.mark.parametrize("module", sorted(MODEL))
def test_the_hand_model_imports_only_the_foundation(module: str) -> None:
    assert unit_graph(PACKAGE).get(module, set()) <= MODEL[module]
    name = module.split(".")[1]
    path = PACKAGE / f"{name}.py"
    if not path.is_file():
        path = PACKAGE / name / "__init__.py"
    allowed = {"cageopt", "numpy"} | ({"mujoco"} if name == "mjcf" else set())
    outside = imported_roots(path.read_text(encoding="utf-8")) - allowed
    assert outside - set(sys.stdlib_module_names) == set()


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_the_geometry_and_the_prover_import_only_what_is_below_them(layer: str) -> None:
    assert unit_graph(PACKAGE).get(layer, set()) <= LAYERS[layer]
    outside = set()
    for path in (PACKAGE / layer.split(".")[1]).rglob("*.py"):
        outside |= imported_roots(path.read_text(encoding="utf-8")) - {"cageopt"}
    standard = set(sys.stdlib_module_names)
    assert outside - standard <= THIRD_PARTY.get(layer, {"numpy"})


_FRESH = """
import json, sys
import cageopt.proofs
print(json.dumps(sorted(sys.modules)))
"""


def test_importing_the_prover_loads_neither_fcl_nor_scipy_nor_numba() -> None:
    done = subprocess.run([sys.executable, "-c", _FRESH], check=True, capture_output=True,
                          text=True, cwd=PACKAGE.parent)
    loaded = json.loads(done.stdout)
    assert "cageopt.proofs.cascade" in loaded  # the whole prover was imported
    heavy = [m for m in loaded if m.split(".")[0] in ("fcl", "scipy", "numba")]
    assert heavy == []
