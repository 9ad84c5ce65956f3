"""Mesh objects in MuJoCo: convex pieces that cover the mesh, their cache, the
MJCF body (one mesh geom per piece, the exact mesh's mass), and a shake in which
a far-opened hand lets an L-shaped mesh out, proven against the exact mesh."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cageopt.cli import main
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import Pose
from cageopt.problem import load_problem

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("coacd")

from cageopt.sim import pieces as pieces_module  # noqa: E402
from cageopt.sim.pieces import convex_pieces  # noqa: E402
from cageopt.sim.scene import DENSITY, ContactModel, scene_xml  # noqa: E402

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: The L: two 0.12 × 0.04 × 0.04 m bars overlapping in a 0.04 m cube.
LONG, THICK = 0.12, 0.04
L_VOLUME = 2 * LONG * THICK * THICK - THICK ** 3  # [m³], by hand


def l_shape() -> trimesh.Trimesh:
    a = trimesh.creation.box(extents=[LONG, THICK, THICK])
    b = trimesh.creation.box(extents=[THICK, LONG, THICK])
    a.apply_translation([0.0, -0.04, 0.0])
    b.apply_translation([-0.04, 0.0, 0.0])
    united = trimesh.boolean.union([a, b], engine="manifold")
    assert isinstance(united, trimesh.Trimesh) and not united.is_convex
    return united


@pytest.fixture(autouse=True)
def own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("CAGEOPT_CACHE_DIR", str(folder))
    monkeypatch.delenv("CAGEOPT_NO_CACHE", raising=False)
    return folder


@pytest.fixture(scope="module")
def l_pieces() -> tuple:
    return convex_pieces(l_shape(), cache=False)


def as_mesh(piece) -> trimesh.Trimesh:
    return trimesh.Trimesh(piece.vertices, piece.faces)


def test_the_pieces_are_convex_and_cover_the_surface_of_the_l(l_pieces: tuple) -> None:
    mesh = l_shape()
    assert len(l_pieces) >= 2  # non-convex: more than one piece
    assert all(as_mesh(p).is_convex and as_mesh(p).is_watertight for p in l_pieces)
    samples, _ = trimesh.sample.sample_surface(mesh, 2000, seed=1)
    # Signed distance to each piece (> 0 inside): every sample is in some piece.
    inside = np.max([trimesh.proximity.signed_distance(as_mesh(p), samples)
                     for p in l_pieces], axis=0)
    assert inside.min() > -1e-5
    # ...and the pieces do not stick out of the L by more than 1 mm.
    shell = np.vstack([trimesh.sample.sample_surface(as_mesh(p), 500, seed=2)[0]
                       for p in l_pieces])
    assert (-trimesh.proximity.signed_distance(mesh, shell)).max() < 1e-3


def test_a_convex_mesh_is_one_piece_without_decomposition(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(mesh: trimesh.Trimesh) -> list:
        raise AssertionError("a convex mesh must not be decomposed")

    monkeypatch.setattr(pieces_module, "_decompose", refuse)
    box = trimesh.creation.box(extents=[0.2, 0.1, 0.3])
    (piece,) = convex_pieces(box)
    corners = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.05, 0.05)
                        for z in (-0.15, 0.15)])
    assert sorted(map(tuple, np.round(piece.vertices, 12))) == sorted(map(tuple, corners))


def test_the_pieces_are_cached_by_content(own_cache: Path, l_pieces: tuple,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    decompose = pieces_module._decompose

    def counted(mesh: trimesh.Trimesh) -> list:
        calls.append(1)
        return decompose(mesh)

    monkeypatch.setattr(pieces_module, "_decompose", counted)
    first = convex_pieces(l_shape())
    again = convex_pieces(l_shape())
    assert len(calls) == 1 and len(list(own_cache.glob("pieces-*.json"))) == 1
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    # A damaged file is decomposed again (and rewritten), never trusted.
    (path,) = own_cache.glob("pieces-*.json")
    path.write_text(path.read_text()[:-20])
    convex_pieces(l_shape())
    assert len(calls) == 2
    # Another mesh (moved by 1 mm) is another entry.
    moved = l_shape()
    moved.apply_translation([0.001, 0.0, 0.0])
    convex_pieces(moved)
    assert len(calls) == 3 and len(list(own_cache.glob("pieces-*.json"))) == 2


def test_the_mjcf_body_has_one_mesh_geom_per_piece_and_the_meshs_mass(
        l_pieces: tuple) -> None:
    hand = load_problem(PROBLEMS / "cuboid.toml").hand
    obj = MeshObject(l_shape())
    pose = Pose([0.01, -0.02, 0.25], [0.9238795, 0.0, 0.3826834, 0.0])
    xml = scene_xml(hand, obj, np.array([0.3, 0.3, 0.3]), pose,
                    ContactModel.for_speed(hand, 5.0), joints=False)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body("object").id
    assert model.jnt_type[model.body_jntadr[body]] == mujoco.mjtJoint.mjJNT_FREE
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    assert len(geoms) == len(l_pieces)
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in geoms)
    assert model.body_mass[body] == pytest.approx(DENSITY * L_VOLUME, rel=1e-6)
    # Each geom's vertices, placed in the world by MuJoCo, are the piece's at the pose
    # (MuJoCo stores mesh vertices re-centred, in float32).
    for g, piece in zip(geoms, l_pieces, strict=True):
        mesh = model.geom_dataid[g]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start:start + count].astype(float)
        world = local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        expected = pose.apply(piece.vertices)
        gaps = np.linalg.norm(world[:, None, :] - expected[None, :, :], axis=2)
        assert gaps.min(axis=1).max() < 1e-6 and gaps.min(axis=0).max() < 1e-6


def test_a_far_opened_hand_lets_the_l_out_proven_on_the_exact_mesh(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    l_shape().export(tmp_path / "l.stl")
    hand = (PROBLEMS / "cuboid.toml").read_text().split("[object]")[0]
    problem = tmp_path / "l.toml"
    problem.write_text(hand + '[object]\nshape = "mesh"\npath = "l.stl"\nprimitive = "sphere"\n'
                       "position = [0.0, 0.0, 0.2]\n\n[start]\ntheta = [0.0, 0.0, 0.0]\n")
    # θ = 0: the fingers lie flat, straight out of the palm; the L floats 0.2 m above.
    code = main(["simulate", str(problem), "--theta", "0,0,0", "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 1 and payload["verdict"] == "escaped"
    assert payload["through"].startswith("mesh: ") and payload["certified"] is False
    assert payload["escaped_tests"] >= 13  # at least every push away from the palm
    assert payload["escape_proven"] is True and payload["proof"]["clearance"] > 0.0


def test_the_exact_mesh_clearance_matches_point_to_box_distances() -> None:
    from cageopt.mesh.composite import MESH_TOL
    from cageopt.sim.shake import exact_clearance

    problem = load_problem(PROBLEMS / "cuboid.toml")  # a 0.2 × 0.2 × 0.22 m box
    theta = np.array([0.2, 0.3, 0.1])
    bound = exact_clearance(problem, theta)
    assert bound is not None
    pose = Pose([0.01, 0.02, 0.2], [1.0, 0.0, 0.0, 0.0])
    half = np.array([0.1, 0.1, 0.11])
    hand = problem.hand
    joints = hand.joint_positions(theta)
    # Independently: distances of dense points of each link axis (less r_f) and of
    # the palm polygon to the box, |max(|p − c| − h, 0)|.
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    axes = (starts[:, None] * (1 - t) + ends[:, None] * t).reshape(-1, 3)

    def to_box(points: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.maximum(np.abs(points - pose.position) - half, 0.0), axis=1)

    u, v = np.meshgrid(np.linspace(-1, 1, 401), np.linspace(-1, 1, 401))
    disk = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1) * hand.palm_radius
    palm = disk[np.linalg.norm(disk[:, :2], axis=1) <= hand.palm_radius * np.cos(np.pi / 6)]
    expected = min(to_box(axes).min() - hand.finger_radius, to_box(palm).min())
    assert bound(pose, 1e-3) + MESH_TOL == pytest.approx(expected, abs=2e-5)
