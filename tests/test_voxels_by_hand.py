"""The sphere's voxel escape (cageopt/proofs/voxels.py) from moves and grids
laid out by hand: the paper's four-fingered sphere hand, open (θ̄ = 0: fingers
flat in z = 0), a sphere of radius 0.1 m above it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from cageopt import Pose, Sphere, load_problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.proofs import Verdict
from cageopt.proofs import voxels as voxels_module

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
RADIUS = 0.1


def open_hand() -> tuple[HandShape, Sphere]:
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    return HandShape.of(problem.hand, np.zeros(3)), Sphere(RADIUS)


def test_a_rechecked_escape_keeps_every_move_before_the_voxels() -> None:
    """Three moves straight up, 15 to 17 cm above the palm (each sphere 5 cm
    or more clear of the flat hand): the re-checked escape starts with all
    three, in order, before the voxels' chain."""
    shape, sphere = open_hand()
    moves = np.array([[0.0, 0.0, 0.15], [0.0, 0.0, 0.16], [0.0, 0.0, 0.17]])
    grid = voxels_module._coarse_grid(shape, RADIUS, moves[-1], 0.005)
    grid.pad()
    escape = voxels_module._escape(shape, sphere, moves, grid, want_path=True)
    assert escape is not None
    path, clearance = escape
    np.testing.assert_array_equal(path[:3], moves)
    assert clearance is not None and clearance > 0.0


def test_the_voxel_floods_go_best_first_a_batch_at_a_time(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Both floods of the open hand's escape (the component's reach of the
    boundary, and the escape towards a target voxel) expand the voxels
    nearest their goal first, :data:`~cageopt.proofs.voxels._BATCH` at a time."""
    batches: list[int | None] = []
    real = voxels_module.flood

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        batches.append(kwargs.get("batch"))
        return real(*args, **kwargs)

    monkeypatch.setattr(voxels_module, "flood", spy)
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    problem = dataclasses.replace(problem, object=Sphere(RADIUS))
    proof = voxels_module.prove_voxels(problem, [0.0] * 3, Pose(np.array([0.0, 0.0, 0.15])),
                                       resolution=0.005, budget=10 ** 6)
    assert proof.verdict is Verdict.ESCAPES
    assert len(batches) == 2 and batches == [voxels_module._BATCH] * 2
