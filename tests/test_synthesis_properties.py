"""Property: over random hand designs, synthesis never reports a false cage,
and never fails silently (hypothesis over the geometry).

A reported cage is re-checked by certify and by arguments that share no code
with it: sphere — the cell prover (cageopt.verify) must not prove an escape,
and the random walks of tests/own_geometry.py must not get out; disk — those
walks must stay in the disk proof's component U; ring — the linking argument
redone with this file's geometry (start free, Gauss's linking number of the
core with the hand loop not 0, the tip gap within 2 (tube + finger radius)).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import reach
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from internals import prove
from own_geometry import Body, OwnHand, gauss_linking, random_walks

from cageopt import certify, load_problem, problem_from_dict
from cageopt.synthesis import Status, synthesize
from cageopt.verify import Verdict

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
BASE = {shape: load_problem(PROBLEMS / f"paper_{shape}.toml").to_dict()
        for shape in ("sphere", "disk", "ring")}


def design(shape, palm, link, size, finger):
    data = copy.deepcopy(BASE[shape])
    hand = data["hand"]
    hand["link_lengths"] = [link] * 3
    hand["finger_radius"] = finger
    if shape == "ring":
        hand["palm_length"] = palm
        data["object"]["outer_diameter"] = 3 * size
        data["object"]["inner_diameter"] = size
    else:
        hand["palm_side"] = palm
        data["object"]["radius"] = size
    return problem_from_dict(data, name=f"{shape}_design")


def own_hand(problem, theta) -> OwnHand:
    hand = problem.hand
    return OwnHand(hand.fingers, float(hand.palm_radius), [float(v) for v in hand.link_lengths],
                   float(hand.finger_radius), [float(v) for v in theta])


def independent_check(problem, result) -> None:
    """The re-check of a reported cage that does not go through certify."""
    shape, theta, pose = problem.object.shape, result.theta, result.object_pose
    own = own_hand(problem, theta)
    axis = np.asarray(pose.rotation[:, 2])
    if shape == "sphere":
        assert prove(problem, theta, pose, budget=50_000).verdict is not Verdict.ESCAPES
        walks = random_walks(own, Body("sphere", problem.object.size), pose.position, axis,
                             walkers=12, steps=50)
        assert not walks.escaped
    elif shape == "disk":
        proof = result.certificate.disk_proof.details
        walks = random_walks(own, Body("disk", problem.object.size), pose.position, axis,
                             walkers=12, steps=50)
        assert not walks.escaped
        cubes = {tuple(o) for o in proof.component}
        scaled = (walks.centres - pose.position - [0.0, 0.0, proof.lift]) / proof.cube + 0.5
        assert all(any(tuple(np.floor(x + e).astype(int)) in cubes for e in (-1e-9, 1e-9))
                   for x in scaled)
    else:
        ring = problem.object
        core, tube = ring.core_radius, 0.5 * ring.tube_diameter
        # Free at the start (finer core samples where the cage is tight).
        assert max(own.torus_clearance(pose.position[None], axis[None], core, tube, count)[0]
                   for count in (720, 16384)) > 0.0
        angles = 2.0 * math.pi * np.arange(256) / 256
        circle = pose.apply(core * np.stack([np.cos(angles), np.sin(angles),
                                             np.zeros_like(angles)], axis=1))
        loop = np.concatenate([own.joints[0], own.joints[1][::-1]])
        assert round(gauss_linking(loop, circle, 60, 2)) != 0
        gap = float(np.linalg.norm(own.joints[0, -1] - own.joints[1, -1]))
        assert gap <= 2.0 * (tube + own.finger_radius)


def test_a_cage_is_reported_only_when_certified():
    reached = reach.counter("test_synthesis_properties: reported cages re-checked")

    @settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(
        shape=st.sampled_from(["sphere", "disk", "ring"]),
        palm=st.floats(0.06, 0.24),
        link=st.floats(0.05, 0.14),
        size=st.floats(0.03, 0.2),
        finger=st.floats(0.004, 0.02),
    )
    def check(shape, palm, link, size, finger):
        problem = design(shape, palm, link, size, finger)
        result = synthesize(problem, starts=2, seed=1)
        reached["cases"] += 1
        if result.status is Status.CAGED:
            reached["caged"] += 1
            again = certify(problem, result.theta, result.object_pose)
            assert again.caged, again.failures
            assert again.margin > 0.0
            assert again.margin == result.margin
            independent_check(problem, result)
        elif result.status is Status.NO_CAGE:
            assert result.blocking
        else:  # not_certified / solver_failed are honest outcomes, never a cage
            assert not result.caged

    check()
    reach.require(reached, "caged")
