"""Start-up: what ``solve``/``check`` import, and the numpy replacements of
scipy's Rotation (cageopt.objects) and bounded scalar search (cageopt.placement)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt.errors import ProblemError
from cageopt.geometry.rotations import quaternion_matrix
from cageopt.objects import Pose
from cageopt.placement import bounded_minimum

ROOT = Path(__file__).resolve().parent.parent

#: Must not be imported by ``solve`` or ``check``: each costs more
#: than the command's own work (importlib.metadata, for --version: ~0.1 s).
HEAVY = ("pandas", "dask", "distributed", "matplotlib", "mujoco", "scipy.spatial",
         "scipy.optimize", "scipy.ndimage", "trimesh", "cvxpy", "pyarrow", "importlib.metadata",
         "numba", "llvmlite")

_PROBE = """
import contextlib, io, json, sys
from cageopt.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


@pytest.mark.parametrize("argv", [
    ["solve", "problems/paper_sphere.toml", "--starts", "2"],
    ["solve", "problems/paper_ring.toml", "--starts", "1", "--no-polish"],
    ["check", "problems/paper_sphere.toml", "--theta", "1.469,0.1018,0.9305"],
    ["check", "problems/paper_ring.toml", "--theta", "1.2,0.5,0.5"],
])
def test_solve_and_check_import_nothing_heavy(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, "-c", _PROBE, *argv], cwd=ROOT, check=True,
                          capture_output=True, text=True)
    report = json.loads(done.stdout)
    assert report["code"] in (0, 1)
    loaded = [m for m in report["modules"] if any(m == h or m.startswith(h + ".")
                                                  for h in HEAVY)]
    assert loaded == []
    if argv[0] == "check":  # certify needs no solver
        assert "casadi" not in report["modules"]


def _hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Quaternion product p q, [w, x, y, z]."""
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: sum(v * v for v in q) > 1e-6)
vectors = st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)


@settings(max_examples=300, deadline=None)
@given(quaternions, vectors)
def test_the_matrix_rotates_as_the_quaternion_product(q: list[float], v: list[float]) -> None:
    unit = np.array(q) / np.linalg.norm(q)
    conjugate = unit * np.array([1.0, -1.0, -1.0, -1.0])
    rotated = _hamilton(_hamilton(unit, np.concatenate([[0.0], v])), conjugate)[1:]
    assert np.allclose(quaternion_matrix(*q) @ np.array(v), rotated, atol=1e-12, rtol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quaternions)
def test_the_matrix_is_scipys_rotation(q: list[float]) -> None:
    from scipy.spatial.transform import Rotation

    expected = Rotation.from_quat(q, scalar_first=True).as_matrix()
    matrix = quaternion_matrix(*q)
    assert np.allclose(matrix, expected, atol=1e-13)
    assert np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-13)
    assert math.isclose(float(np.linalg.det(matrix)), 1.0, abs_tol=1e-12)


def test_hand_made_rotations() -> None:
    half = math.sqrt(0.5)
    # 90° about z: x → y; 180° about x: y → −y, z → −z.
    assert np.allclose(quaternion_matrix(half, 0.0, 0.0, half), [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.allclose(quaternion_matrix(0.0, 1.0, 0.0, 0.0), np.diag([1.0, -1.0, -1.0]))
    assert np.array_equal(quaternion_matrix(1.0, 0.0, 0.0, 0.0), np.eye(3))
    pose = Pose(np.zeros(3), np.array([half, 0.0, 0.0, half]))
    assert not pose.rotation.flags.writeable
    with pytest.raises(ProblemError):
        quaternion_matrix(0.0, 0.0, 0.0, 0.0)


def _scipy_bounded(f, low: float, high: float, xatol: float) -> tuple[float, float]:
    from scipy.optimize import minimize_scalar

    result = minimize_scalar(f, bounds=(low, high), method="bounded", options={"xatol": xatol})
    return float(result.x), float(result.fun)


@settings(max_examples=200, deadline=None)
@given(st.floats(-5.0, 5.0), st.floats(0.01, 5.0), st.floats(-3.0, 3.0), st.floats(0.0, 3.0),
       st.integers(1, 4), st.sampled_from([1e-6, 1e-5, 1e-3]))
def test_the_bounded_search_takes_scipys_steps(low: float, width: float, centre: float,
                                               wiggle: float, power: int,
                                               xatol: float) -> None:
    # Smooth and bumpy, interior and boundary minima; a plateau (a sentinel).
    def f(x: float) -> float:
        if x > centre + 2.0:
            return 1e6
        return abs(x - centre) ** power + wiggle * math.sin(5.0 * x)

    assert bounded_minimum(f, low, low + width, xatol=xatol) == _scipy_bounded(
        f, low, low + width, xatol)


def test_the_bounded_search_finds_a_known_minimum() -> None:
    x, value = bounded_minimum(lambda h: (h - 0.3) ** 2 + 1.0, 0.0, 1.0, xatol=1e-9)
    assert abs(x - 0.3) < 1e-8 and abs(value - 1.0) < 1e-15
    x, _ = bounded_minimum(lambda h: -h, 0.0, 2.0, xatol=1e-6)  # at the bound
    assert 2.0 - 1e-5 < x <= 2.0
