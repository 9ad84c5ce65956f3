"""Property: over random hand designs, synthesis never reports a false cage,
and never fails silently (hypothesis over the geometry)."""

from __future__ import annotations

import copy
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cageopt import certify, load_problem, problem_from_dict
from cageopt.synthesis import Status, synthesize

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


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    shape=st.sampled_from(["sphere", "disk", "ring"]),
    palm=st.floats(0.06, 0.24),
    link=st.floats(0.05, 0.14),
    size=st.floats(0.03, 0.2),
    finger=st.floats(0.004, 0.02),
)
def test_a_cage_is_reported_only_when_certified(shape, palm, link, size, finger):
    problem = design(shape, palm, link, size, finger)
    result = synthesize(problem, starts=2, seed=1)
    if result.status is Status.CAGED:
        again = certify(problem, result.theta, result.object_pose)
        assert again.caged, again.failures
        assert again.margin > 0.0
        assert again.margin == result.margin
    elif result.status is Status.NO_CAGE:
        assert result.blocking
    else:  # not_certified / solver_failed are honest outcomes, never a cage
        assert not result.caged
