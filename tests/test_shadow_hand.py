"""The Shadow hand of gymnasium-robotics' MJCF files read as a serial hand
(cageopt.mjcf.serial, cageopt.serial_hand).

Expected values are MuJoCo's own: ``mj_kinematics`` and ``mj_fwdPosition`` of
the file at joint values set by name (the wrist moved too, which must not move
anything in the palm's frame), capsule ends from ``geom_xpos``/``geom_xmat``
and boxes from their world frames; the couplings against the tendon
coefficients written in the file (J0 = 0.00805 / 0.00705 · J1) and MuJoCo's
tendon lengths.
"""

from __future__ import annotations

import importlib.util
import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from cageopt.errors import ProblemError

mujoco = pytest.importorskip("mujoco")
_SPEC = importlib.util.find_spec("gymnasium_robotics")  # found, not imported (it warns)
if _SPEC is None or not _SPEC.submodule_search_locations:
    pytest.skip("the Shadow hand's MJCF comes with gymnasium-robotics (the test extra)",
                allow_module_level=True)

from cageopt.mjcf.serial import serial_hand  # noqa: E402
from cageopt.serial_hand import SerialHand  # noqa: E402

SHADOW = Path(_SPEC.submodule_search_locations[0]) / "envs" / "assets" / "hand" / "reach.xml"
PALM = "robot0:palm"
LITTLE_METACARPAL = 0.3  # LFJ4, held [rad]


@lru_cache(maxsize=1)
def _shadow() -> SerialHand:
    return serial_hand(SHADOW, PALM, {"robot0:LFJ4": LITTLE_METACARPAL})


@lru_cache(maxsize=1)
def _model() -> Any:
    return mujoco.MjModel.from_xml_path(str(SHADOW))


def _hand_geoms(model: Any) -> list[int]:
    """The collision geoms of the palm and the bodies below it, in MuJoCo's order."""
    palm = model.body(PALM).id

    def below(body: int) -> bool:
        while body not in (palm, 0):
            body = model.body_parentid[body]
        return body == palm

    return [g for g in range(model.ngeom) if below(model.geom_bodyid[g])
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


def test_the_hand_is_the_files_fingers_joints_and_ties() -> None:
    hand = _shadow()
    assert len(hand.digits) == 5 and len(hand.names) == 21  # LFJ4 held: 22 - 1
    assert "robot0:LFJ4" not in hand.names and hand.coordinates == 17  # 4 distal joints tied
    theta = np.random.default_rng(1).uniform(0.0, 1.0, hand.coordinates)
    angles = dict(zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True))
    for finger in "FMRL":
        np.testing.assert_allclose(angles[f"robot0:{finger}FJ0"],
                                   0.00805 / 0.00705 * angles[f"robot0:{finger}FJ1"],
                                   rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_capsules_are_mujocos_at_random_joint_values(seed: int) -> None:
    hand, model = _shadow(), _model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    lo, hi = hand.coordinate_limits.T
    theta = rng.uniform(lo, hi)
    for name, value in zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    data.qpos[model.joint("robot0:LFJ4").qposadr[0]] = LITTLE_METACARPAL
    for wrist in ("robot0:WRJ0", "robot0:WRJ1"):
        low, high = model.jnt_range[model.joint(wrist).id]
        data.qpos[model.joint(wrist).qposadr[0]] = rng.uniform(low, high)
    mujoco.mj_fwdPosition(model, data)
    palm = model.body(PALM).id
    rotation, origin = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    starts, ends, radii = hand.segments(theta)
    geoms = _hand_geoms(model)
    assert len(geoms) == len(radii) == 20
    for k, g in enumerate(geoms):
        a, b = rotation @ starts[k] + origin, rotation @ ends[k] + origin
        centre, axes = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            event("capsule")
            theirs = [centre - size[1] * axes[:, 2], centre + size[1] * axes[:, 2]]
            assert min(np.abs(a - theirs[0]).max() + np.abs(b - theirs[1]).max(),
                       np.abs(a - theirs[1]).max() + np.abs(b - theirs[0]).max()) < 1e-12
            assert radii[k] == size[0]
        else:  # a box: our capsule lies inside it, as thick as its thinnest side
            event("box")
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            for end in (a, b):
                assert np.all(np.abs(axes.T @ (end - centre)) + radii[k] <= size + 1e-12)
            assert radii[k] == size.min()
            assert np.linalg.norm(b - a) + 2 * radii[k] == pytest.approx(2 * size.max())
    for t in range(model.ntendon):  # the ties hold exactly; every other tendon in range
        name, length = model.tendon(t).name, data.ten_length[t]
        if name.endswith("J1c"):
            assert abs(length) < 1e-15
        elif not name.startswith(("robot0:T_WR", "robot0:T_LFJ4")):
            low, high = model.tendon_range[t]
            assert low - 1e-12 <= length <= high + 1e-12, name


_MASS = '<inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>'


def _file(tmp_path: Path, geom: str = 'type="capsule" fromto="0 0 0 0 0 0.03" size="0.008"',
          tendon: str = "", branch: str = "") -> Path:
    finger = """
      <body name="{n}1" pos="{x} 0 0.05">
        <joint name="{n}j1" axis="0 1 0" range="-0.3 0.3"/>{mass}
        <body name="{n}2" pos="0 0.004 0">{mass}
          <joint name="{n}j2" axis="1 0 0" pos="0 0 0.002" range="0 1.5"/>
          <geom {geom}/>{branch}
        </body>
      </body>"""
    path = tmp_path / "hand.xml"
    path.write_text(f"""<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">
      <geom type="box" size="0.03 0.01 0.04"/>
      {finger.format(n="a", x=0.02, geom=geom, branch=branch, mass=_MASS)}
      {finger.format(n="b", x=-0.02, geom=geom, branch="", mass=_MASS)}
    </body>
  </worldbody>
  <tendon>{tendon}</tendon>
</mujoco>
""")
    return path


@pytest.mark.parametrize(("change", "field", "words"), [
    ({"geom": 'type="ellipsoid" size="0.01 0.01 0.02"'}, "hand.mjcf", "body 'a2'"),
    ({"branch": f'<body name="c">{_MASS}</body><body name="d">{_MASS}</body>'}, "hand.mjcf",
     "'a2' branches"),
    ({"tendon": '<fixed name="t" limited="true" range="0.1 0.2"><joint joint="aj1" '
                'coef="1"/><joint joint="bj1" coef="1"/></fixed>'}, "hand.mjcf", "tendon 't'"),
])
def test_what_cannot_be_read_is_named(tmp_path: Path, change: dict[str, str], field: str,
                                      words: str) -> None:
    with pytest.raises(ProblemError) as error:
        serial_hand(_file(tmp_path, **change), "palm")
    assert error.value.field == field and words in error.value.reason


@pytest.mark.parametrize(("fixed", "field"), [
    ({"zz": 0.0}, "hand.fixed.zz"), ({"aj1": 1.0}, "hand.fixed.aj1"),
    ({"aj1": math.nan}, "hand.fixed.aj1")])
def test_bad_fixed_joints_are_named(tmp_path: Path, fixed: dict[str, float], field: str) -> None:
    with pytest.raises(ProblemError) as error:
        serial_hand(_file(tmp_path), "palm", fixed)
    assert error.value.field == field


def test_offset_anchor_and_sphere_geoms_are_mujocos(tmp_path: Path) -> None:
    """A hinge away from its body's origin (``pos``), a joint held, and a sphere."""
    path = _file(tmp_path, geom='type="sphere" pos="0.001 0.002 0.02" size="0.007"')
    hand = serial_hand(path, "palm", {"bj1": 0.2})
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    theta = np.array([0.25, 1.1, 0.7])
    for name, value in zip(hand.names, theta, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    data.qpos[model.joint("bj1").qposadr[0]] = 0.2
    mujoco.mj_kinematics(model, data)
    starts, ends, radii = hand.segments(theta)
    spheres = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    np.testing.assert_allclose(starts[1:], data.geom_xpos[spheres], atol=1e-12)
    np.testing.assert_allclose(ends[1:], data.geom_xpos[spheres], atol=1e-12)
    assert np.all(radii[1:] == 0.007)
