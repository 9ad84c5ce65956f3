"""The escape-size bracket's bisection (``cageopt.proofs.threshold.bracket``)
against an oracle whose answer is known: sizes below r_e − band escape, above
r_e + band are caged, in between unknown. What the bracket must show: lo the
largest size it saw escape, hi the smallest it saw caged (so r_e ∈ [lo, hi]),
unknown sizes narrowing nothing, both gaps beside them bisected, the budget
of tests, and an interruption keeping what was found. Then the bracket's
largest size on the paper's sphere and ring far from their hands: the size
whose start still fits (by the tests' own hand), and a tube below the core.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from own_geometry import OwnHand

from cageopt import Pose, Problem, load_problem
from cageopt.geometry.tolerances import RELATIVE
from cageopt.proofs import Verdict
from cageopt.proofs.threshold import bracket
from cageopt.verify import verify


class Oracle:
    """A sound test with a known escape size ``escape`` [m] and a band of
    ``band`` [m] on either side where it cannot decide; ``stop`` the call (1, 2,
    …) that answers ``interrupted`` or raises Ctrl-C, when given."""

    def __init__(self, escape: float, band: float = 0.0, stop: int | None = None,
                 ctrl_c: bool = False) -> None:
        self.escape, self.band, self.stop, self.ctrl_c = escape, band, stop, ctrl_c
        self.calls: list[float] = []

    def __call__(self, size: float) -> Verdict:
        self.calls.append(size)
        if self.stop is not None and len(self.calls) == self.stop:
            if self.ctrl_c:
                raise KeyboardInterrupt
            return Verdict.INTERRUPTED
        if size < self.escape - self.band:
            return Verdict.ESCAPES
        if size > self.escape + self.band:
            return Verdict.CAGED
        return Verdict.UNKNOWN


def ends(tests: tuple[tuple[float, Verdict], ...] | list[tuple[float, Verdict]]
         ) -> tuple[float | None, float | None]:
    """The largest escaping and the smallest caged size of ``tests``."""
    escaped = [r for r, v in tests if v is Verdict.ESCAPES]
    caged = [r for r, v in tests if v is Verdict.CAGED]
    return (max(escaped) if escaped else None), (min(caged) if caged else None)


def test_a_decided_bracket_closes_to_the_tolerance_and_stops_there() -> None:
    """r_e = 0.0314 m, top 0.1 m, tolerance 1e-4 m, the start caged at 0.05 m:
    lo < r_e < hi with hi − lo ≤ tolerance, and one test fewer would have left it
    wider (it stops as soon as it may); every trial halves the gap it is in."""
    oracle = Oracle(0.0314)
    found = bracket(oracle, 0.05, Verdict.CAGED, 0.1, tolerance=1e-4)
    assert found.tests[0] == (0.05, Verdict.CAGED) and not found.interrupted
    assert found.interrupted is False
    assert (found.lo, found.hi) == ends(found.tests)
    assert found.lo is not None and found.hi is not None
    assert found.lo < 0.0314 < found.hi and found.hi - found.lo <= 1e-4
    before_lo, before_hi = ends(found.tests[:-1])
    assert (before_hi or 0.1) - (before_lo or 0.0) > 1e-4
    for k, (size, _) in enumerate(found.tests[1:], start=1):
        lo, hi = ends(found.tests[:k])
        assert size == pytest.approx(0.5 * ((lo or 0.0) + (hi if hi is not None else 0.1)))
    assert [size for size, _ in found.tests[1:]] == oracle.calls


def test_the_budget_is_fourteen_tests_after_the_given_one() -> None:
    """A tolerance no bisection reaches in 14 halvings: exactly 14 trials."""
    oracle = Oracle(0.0314)
    found = bracket(oracle, 0.05, Verdict.CAGED, 0.1, tolerance=1e-12)
    assert len(oracle.calls) == 14 and len(found.tests) == 15
    assert len(bracket(Oracle(0.0314), 0.05, Verdict.CAGED, 0.1, tolerance=1e-12,
                       max_tests=3).tests) == 4


def test_unknown_sizes_narrow_nothing_and_both_gaps_beside_them_are_bisected() -> None:
    """A band of ±2 mm about r_e = 0.04 m the test cannot decide: lo ≤ r_e − band
    and hi ≥ r_e + band; every unknown size tried lies strictly between lo and hi
    (each a size it cannot decide), and both gaps beside them close to the
    tolerance (1e-4 m) within the budget."""
    oracle = Oracle(0.04, band=0.002)
    found = bracket(oracle, 0.09, Verdict.CAGED, 0.1, tolerance=1e-4, max_tests=30)
    assert found.lo is not None and found.hi is not None
    assert found.lo <= 0.038 and found.hi >= 0.042
    unknown = sorted(r for r, v in found.tests if v is Verdict.UNKNOWN)
    assert unknown and found.lo < unknown[0] and unknown[-1] < found.hi
    assert unknown[0] - found.lo <= 1e-4 and found.hi - unknown[-1] <= 1e-4
    assert 0.038 - found.lo <= 1e-4 and found.hi - 0.042 <= 1e-4


def test_unknown_sizes_outside_the_bracket_are_not_its_gaps() -> None:
    """An unknown start above the caged sizes found later (the test at 0.09 m was
    unknown, r_e = 0.03 m): the gap is between lo and hi, not beside 0.09 m."""
    oracle = Oracle(0.03)
    found = bracket(oracle, 0.09, Verdict.UNKNOWN, 0.1, tolerance=1e-4)
    assert found.lo is not None and found.hi is not None
    assert found.lo < 0.03 < found.hi and found.hi - found.lo <= 1e-4


def test_without_a_caged_size_the_bracket_runs_up_to_the_top() -> None:
    """Every size escapes (r_e beyond the largest collision-free size 0.1 m):
    hi stays None and lo climbs to within the tolerance of the top."""
    found = bracket(Oracle(1.0), 0.02, Verdict.ESCAPES, 0.1, tolerance=1e-4)
    assert found.hi is None and found.lo is not None and 0.1 - found.lo <= 1e-4


@pytest.mark.parametrize("ctrl_c", [False, True])
def test_an_interruption_keeps_what_was_found(ctrl_c: bool) -> None:
    """The third trial is interrupted (the test says so, or Ctrl-C): the bracket
    ends interrupted with the given size and the two trials before it."""
    oracle = Oracle(0.0314, stop=3, ctrl_c=ctrl_c)
    found = bracket(oracle, 0.05, Verdict.CAGED, 0.1, tolerance=1e-4)
    assert found.interrupted and len(found.tests) == 3
    assert (found.lo, found.hi) == ends(found.tests)


def paper_problem(name: str) -> Problem:
    return load_problem(Path(__file__).resolve().parent.parent / "problems" / f"paper_{name}.toml")


def test_far_from_the_hand_every_size_escapes_up_to_the_largest_free_one() -> None:
    """The paper's sphere 0.2 m above its hand: every size that still fits at the
    start escapes, so hi is None and lo is within two resolutions of the largest
    size whose start is free: the centre's distance to the hand (the tests' own)."""
    problem = paper_problem("sphere")
    theta, pose = [1.063, 0.994, 0.402], Pose(np.array([0.0, 0.0, 0.45]))
    report = verify(problem, theta, pose, threshold=True, resolution=0.005)
    assert report.escape_radius is not None
    lo, hi = report.escape_radius
    hand = problem.hand
    own = OwnHand(hand.fingers, hand.palm_radius, list(hand.link_lengths), hand.finger_radius,
                  theta)
    top = float(own.sphere_clearance(pose.position[None], 0.0)[0])
    assert hi is None and lo is not None
    assert top - 2 * 0.005 <= lo <= top


def test_a_ring_far_away_brackets_its_tube_below_its_core() -> None:
    """The paper's ring far above its hand: the tube could grow by far more than
    the core radius R before the start collides, but a torus' tube stays below R:
    every size escapes, lo within two resolutions of R (1 − RELATIVE), never
    at or above R."""
    problem = paper_problem("ring")
    core = problem.object.core_radius
    theta = [1.2533237814256855, 0.6349440413218076, 1.253325631246345]
    report = verify(problem, theta, Pose(np.array([0.0, 0.0, 1.0])), threshold=True,
                    resolution=0.005)
    assert report.escape_radius is not None
    lo, hi = report.escape_radius
    assert hi is None and lo is not None
    assert core * (1.0 - RELATIVE) - 2 * 0.005 <= lo <= core * (1.0 - RELATIVE)
