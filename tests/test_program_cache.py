"""The cross-process cache of built programs (cageopt.nlp.cache)."""

from __future__ import annotations

import ast
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cageopt.nlp import cache

PACKAGE = Path(cache.__file__).resolve().parent.parent

#: A process that gets the program of one structure and solves the paper's
#: sphere once from a fixed start: prints where the program came from and the
#: solution, to the last bit.
_SOLVE = """
import json, sys
import numpy as np
from cageopt.formulation import formulate
from cageopt.nlp import cage_program
from cageopt.problem import load_problem
problem = load_problem(sys.argv[1])
f = formulate(problem)
program = cage_program(problem.object.shape, problem.hand.fingers, problem.hand.links)
out = program.solve(f.parameters, 0.5 * (f.theta_bounds[0] + f.theta_bounds[1]),
                    f.placement_guess, f.theta_bounds, f.placement_bounds)
print(json.dumps({"origin": program.origin, "status": out.solver_status,
                  "x": [float(v).hex() for v in out.x]}))
"""

ROOT = PACKAGE.parent


def _run(folder: Path, problem: str = "paper_sphere", **env: str) -> dict[str, object]:
    environment = {k: v for k, v in os.environ.items() if k != cache.NO_CACHE_ENV}
    environment.update({cache.CACHE_DIR_ENV: str(folder), **env})
    problem_file = str(ROOT / "problems" / f"{problem}.toml")
    done = subprocess.run([sys.executable, "-c", _SOLVE, problem_file],
                          capture_output=True, text=True, env=environment, check=True)
    return json.loads(done.stdout)


def _files(folder: Path) -> list[Path]:
    return sorted(folder.glob("program-*.json"))


def test_a_second_process_loads_what_the_first_built(tmp_path: Path) -> None:
    first = _run(tmp_path)
    assert first["origin"] == "built" and len(_files(tmp_path)) == 1
    second = _run(tmp_path)
    assert second["origin"] == "cache"
    assert second["x"] == first["x"]  # the same solve, bit for bit
    assert second["status"] == first["status"] == "Solve_Succeeded"


def test_no_cache_env_builds_every_time(tmp_path: Path) -> None:
    for _ in range(2):
        assert _run(tmp_path, **{cache.NO_CACHE_ENV: "1"})["origin"] == "built"
    assert _files(tmp_path) == []


def _in_process(folder: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[str, list[str]]:
    """``(origin, x)`` of :data:`_SOLVE`'s solve, in this process, bypassing
    the process's own memo of programs (a fresh ``cage_program`` call)."""
    from cageopt.formulation import formulate
    from cageopt.nlp.program import cage_program
    from cageopt.problem import load_problem

    monkeypatch.setenv(cache.CACHE_DIR_ENV, str(folder))
    problem = load_problem(ROOT / "problems" / "paper_sphere.toml")
    f = formulate(problem)
    program = cage_program.__wrapped__("sphere", problem.hand.fingers, problem.hand.links)
    out = program.solve(f.parameters, 0.5 * (f.theta_bounds[0] + f.theta_bounds[1]),
                        f.placement_guess, f.theta_bounds, f.placement_bounds)
    return program.origin, [float(v).hex() for v in out.x]


def _rewrite(path: Path, header: dict[str, object], record: dict[str, object]) -> None:
    body = json.dumps(record).encode()
    header = {**header, "sha256": hashlib.sha256(body).hexdigest()}
    path.write_bytes(json.dumps(header).encode() + b"\n" + body)


@pytest.mark.parametrize("damage", ["truncated", "flipped", "garbage", "empty", "other_key",
                                    "bad_solver", "bad_fields"])
def test_a_stale_or_corrupt_file_is_rebuilt_with_the_same_answer(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, damage: str) -> None:
    origin, reference = _in_process(tmp_path, monkeypatch)
    assert origin == "built"
    (path,) = _files(tmp_path)
    data = path.read_bytes()
    head, _, body = data.partition(b"\n")
    header, record = json.loads(head), json.loads(body)
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flipped":  # one character of a serialised solver changed
        middle = len(head) + 1 + len(body) // 2
        path.write_bytes(data[:middle] + bytes([data[middle] ^ 1]) + data[middle + 1:])
    elif damage == "garbage":
        path.write_bytes(b"\x00\xff not json")
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "other_key":  # a file left by another cageopt (an upgrade)
        header["key"]["cageopt"] = "0.0.0-older"
        path.write_bytes(json.dumps(header).encode() + b"\n" + body)
    elif damage == "bad_solver":  # whole and of this key, but its solver is not one
        record["functions"]["sqp"] = "not a CasADi function"
        _rewrite(path, header, record)
    else:
        record["families"] = record["families"][:-1]
        _rewrite(path, header, record)
    assert _in_process(tmp_path, monkeypatch) == ("built", reference)
    assert _in_process(tmp_path, monkeypatch) == ("cache", reference)  # whole again


def test_the_key_names_the_versions_and_the_structure() -> None:
    import casadi

    import cageopt

    key = cache.cache_key("ring", 2, 3)
    assert key["cageopt"] == cageopt.__version__
    assert key["casadi"] == casadi.__version__
    assert (key["shape"], key["fingers"], key["links"]) == ("ring", 2, 3)
    other = cache.cache_path(Path("/c"), cache.cache_key("ring", 2, 4))
    assert cache.cache_path(Path("/c"), key) != other


def test_the_version_is_the_installed_one() -> None:
    from importlib.metadata import version

    import cageopt

    assert cageopt.__version__ == version("cageopt")


def test_the_cache_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(cache.CACHE_DIR_ENV, raising=False)
    monkeypatch.delenv(cache.NO_CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", "/x/cache")
    assert cache.cache_dir() == Path("/x/cache/cageopt")
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", "/home/u")
    assert cache.cache_dir() == Path("/home/u/.cache/cageopt")
    monkeypatch.setenv(cache.CACHE_DIR_ENV, "/elsewhere")
    assert cache.cache_dir() == Path("/elsewhere")
    monkeypatch.setenv(cache.NO_CACHE_ENV, "1")
    assert cache.cache_dir() is None


def test_an_unwritable_folder_only_costs_the_build(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")  # a file where the folder should be: mkdir fails
    assert _run(blocker / "sub")["origin"] == "built"
    assert _run(blocker / "sub")["origin"] == "built"


def test_racing_writers_leave_one_whole_file(tmp_path: Path) -> None:
    environment = {**os.environ, cache.CACHE_DIR_ENV: str(tmp_path)}
    problem = str(ROOT / "problems" / "paper_sphere.toml")
    racers = [subprocess.Popen([sys.executable, "-c", _SOLVE, problem], env=environment,
                               stdout=subprocess.PIPE, text=True) for _ in range(3)]
    answers = [json.loads(r.communicate()[0]) for r in racers]
    assert all(r.returncode == 0 for r in racers)
    assert len({json.dumps(a["x"]) for a in answers}) == 1
    assert len(_files(tmp_path)) == 1 and not list(tmp_path.glob(".tmp-*"))
    assert _run(tmp_path)["origin"] == "cache"


def _cageopt_imports(path: Path) -> set[str]:
    """Files of cageopt that ``path`` imports (absolute ``cageopt.…`` imports)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cageopt"):
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.startswith("cageopt")]
        else:
            continue
        for name in names:
            parts = name.split(".")[1:]
            if not parts:
                continue  # `from cageopt import __version__`: the version is in the key
            module, package = PACKAGE.joinpath(*parts).with_suffix(".py"), PACKAGE.joinpath(
                *parts, "__init__.py")
            found.add(str((module if module.is_file() else package).relative_to(PACKAGE)))
    return found


def test_the_hashed_sources_cover_what_the_program_is_built_from() -> None:
    # Every module nlp/program.py imports, transitively, is hashed into the key:
    # an edit to any of them is a new key (never a program of other code).
    todo, seen = ["nlp/program.py"], set()
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(_cageopt_imports(PACKAGE / name) - {"nlp/__init__.py"})
    assert seen <= set(cache.PROGRAM_SOURCES)
