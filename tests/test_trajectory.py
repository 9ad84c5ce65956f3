"""``plan --trajectory``: the path as named joint positions over time.

Checked here by hand: the names are the joints of the MJCF scene (loaded in
MuJoCo), no joint moves faster than the limit (differences over time steps),
the ends are the plan's own, and every state (and points between them) is
collision-free in MuJoCo with the object where the plan put it.
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output

from cageopt.cli import main
from cageopt.objects import Pose
from cageopt.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent


def _read(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    if path.suffix == ".csv":
        with path.open() as handle:
            rows = list(csv.reader(handle))
        values = np.array(rows[1:], dtype=float)
        return rows[0][1:], values[:, 0], values[:, 1:]
    data = json.loads(path.read_text())
    return data["joint_names"], np.array(data["times"]), np.array(data["positions"])


@pytest.mark.parametrize(("name", "suffix"), [("paper_sphere", ".csv"), ("paper_ring", ".json")])
def test_trajectory_runs_in_mujoco(tmp_path: Path, capsys: Any, name: str, suffix: str) -> None:
    mujoco = pytest.importorskip("mujoco")
    from cageopt.sim.scene import ContactModel, scene_xml

    problem = load_problem(ROOT / "problems" / f"{name}.toml")
    out = tmp_path / f"motion{suffix}"
    code, plan, _ = main_output(capsys, "plan", str(ROOT / "problems" / f"{name}.toml"),
                                "--json", "--trajectory", str(out), "--velocity-limit", "0.5")
    assert code == 0
    names, times, positions = _read(out)
    path = np.array(plan["path"])
    n = problem.hand.fingers
    np.testing.assert_allclose(positions, np.tile(path, (1, n)), atol=0)
    assert np.all(np.diff(times) >= 0.0) and times[0] == 0.0
    speeds = np.abs(np.diff(positions, axis=0)) / np.maximum(np.diff(times), 1e-300)[:, None]
    assert speeds.max() <= 0.5 * (1 + 1e-12)
    assert np.isclose(speeds.max(), 0.5)  # the limit is used, not undershot
    pose = Pose(np.array(plan["object_pose"]["position"]),
                np.array(plan["object_pose"]["quaternion"]))
    xml = scene_xml(problem.hand, problem.object, path[-1], pose,
                    ContactModel.for_speed(problem.hand, 1.0))
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("cage").id)
    addresses = [model.joint(joint).qposadr[0] for joint in names]  # KeyError if unknown
    assert sorted(addresses) == list(range(len(names)))
    deepest = np.inf
    for a, b in itertools.pairwise(positions):
        for s in np.linspace(0.0, 1.0, 9):
            data.qpos[addresses] = a + s * (b - a)
            mujoco.mj_forward(model, data)
            for contact in data.contact[:data.ncon]:
                deepest = min(deepest, float(contact.dist))
    assert deepest > 0.0 or deepest == np.inf


@pytest.mark.parametrize(("argv", "field"), [
    (["--trajectory", "motion.txt"], "--trajectory"),
    (["--trajectory", "motion.csv", "--velocity-limit", "0"], "--velocity-limit"),
])
def test_bad_trajectory_flags(capsys: Any, argv: list[str], field: str) -> None:
    message = main_exit_2(capsys, main(["plan", str(ROOT / "problems" / "paper_sphere.toml"),
                                        *argv]))
    assert field in message
