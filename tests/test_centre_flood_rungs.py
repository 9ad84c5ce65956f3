"""The centre flood's rungs (``proofs/centre_flood.py``, "Rungs"): a cube
whose search runs out of one rung's cells is searched again with the next
rung's, and each rung floods afresh from the searches already made.

What a rung's flood sees is what a flood given that rung's cells alone sees:
a search that ends within fewer cells ends the same way within more (its
generations are the same; the limit only cuts them off), so every search the
ladder keeps is the one the rung would make. The tests compare the ladder with
such one-rung floods (the flood as it is with a single rung, another run of
the same argument), on posts under a lid (tests/test_flood_fast.py), with
rungs of tens of cells so that cubes run out of them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from internals import disk_flood
from own_geometry import Body, random_walks
from test_flood_fast import in_component, own, posts

from cageopt.proofs import Reason, Verdict, disk_cubes
from cageopt.proofs import budget as budget_module
from cageopt.proofs import centre_flood as centre_flood_module
from cageopt.proofs import flood as flood_module

UP = np.array([0.0, 0.0, 1.0])
#: Six posts under the lid, a 3 cm disk 5 cm above the palm: a cube beside it
#: needs more than 80 cells to show it blocked and at most 320.
SIX_POSTS = (6, 0.03, 0.05)


class Searches:
    """Every cube search of the flood: the cells each could take and its cubes."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.calls: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        self.limits: set[int] = set()  # of every search begun, those the budget stopped too
        search = centre_flood_module.search_cubes

        def recorded(bodies, centres, side, radius, axis, finest, budget, per_cube):
            self.limits.add(per_cube)
            found = search(bodies, centres, side, radius, axis, finest, budget, per_cube)
            self.calls.append((per_cube, centres.copy(), found.blocked, found.capped))
            return found

        monkeypatch.setattr(centre_flood_module, "search_cubes", recorded)


def flood_with(monkeypatch: pytest.MonkeyPatch, rungs: tuple[int, ...], count: int,
               radius: float, height: float, **options):
    """The flood of ``count`` posts' disk of ``radius`` [m] starting ``height``
    [m] above the palm, on ``rungs`` (``options``: disk_flood's budget)."""
    monkeypatch.setattr(centre_flood_module, "PER_CUBE_RUNGS", rungs)
    hand, theta = posts(True, count)
    return disk_flood(hand, theta, radius, np.array([0.0, 0.0, height]), UP, **options)


def theta_of(count: int) -> list[float]:
    return posts(True, count)[1]


def component(proof) -> set[tuple[int, ...]]:
    return {tuple(o) for o in proof.details.component}


def test_a_later_rung_proves_the_cage_the_first_ones_cannot(monkeypatch) -> None:
    """With 20 or 80 cells a cube the flood leaks past cubes it could not
    decide; the third rung's 320 decide them, and its component is the one
    a flood with 320 cells a cube alone finds."""
    for rungs in [(20,), (20, 80)]:
        proof = flood_with(monkeypatch, rungs, *SIX_POSTS)
        assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.REACHES_OUTSIDE
    searches = Searches(monkeypatch)
    ladder = flood_with(monkeypatch, (20, 80, 320), *SIX_POSTS)
    assert ladder.verdict is Verdict.CAGED and searches.limits == {20, 80, 320}
    alone = flood_with(monkeypatch, (320,), *SIX_POSTS)
    assert alone.verdict is Verdict.CAGED and component(ladder) == component(alone)
    assert ladder.details.per_cube == 320 and alone.details.per_cube == 320
    # Our own escape search: random free motions from the start stay in U.
    count, radius, height = SIX_POSTS
    start, flood = np.array([0.0, 0.0, height]), ladder.details
    walks = random_walks(own(theta_of(count), count), Body("disk", radius), start, UP,
                         walkers=16, steps=60)
    assert not walks.escaped
    assert in_component(flood.component, flood.cube, flood.lift, start, walks.centres).all()


def test_each_cube_is_searched_again_only_after_it_ran_out_of_cells(monkeypatch) -> None:
    """Over the rungs, a cube's search is repeated only with more cells than
    before, and only when the one before ran out of them."""
    searches = Searches(monkeypatch)
    flood_with(monkeypatch, (20, 80, 320), *SIX_POSTS)
    last: dict[tuple[float, ...], tuple[int, bool]] = {}
    repeats = 0
    for per_cube, centres, _, capped in searches.calls:
        for centre, ran_out in zip(map(tuple, centres), capped, strict=True):
            if centre in last:
                before, before_ran_out = last[centre]
                assert before_ran_out and per_cube > before
                repeats += 1
            last[centre] = (per_cube, bool(ran_out))
    assert repeats >= 1


def test_an_exit_through_cubes_that_never_ran_out_ends_at_the_first_rung(monkeypatch) -> None:
    """Five posts, the disk 1 cm above the palm: the flood reaches the outside
    through cubes each shown passable by a free or a smallest-Δ cell, which
    more cells would show again: no later rung runs."""
    searches = Searches(monkeypatch)
    proof = flood_with(monkeypatch, (20, 80, 320), 5, 0.03, 0.01)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.REACHES_OUTSIDE
    assert searches.limits == {20} and proof.details.per_cube == 20


def test_ctrl_c_in_the_exit_test_ends_the_proof_interrupted(monkeypatch) -> None:
    """Ctrl-C while the exit is flooded again with the undecided cubes as
    walls: the proof is interrupted there, and no later rung runs."""
    searches = Searches(monkeypatch)
    call = disk_cubes.CubeSearches.__call__

    def interrupted_with_walls(self, index):
        if self.walls:
            raise KeyboardInterrupt
        return call(self, index)

    monkeypatch.setattr(disk_cubes.CubeSearches, "__call__", interrupted_with_walls)
    proof = flood_with(monkeypatch, (20, 80, 320), 5, 0.03, 0.01)
    assert proof.verdict is Verdict.INTERRUPTED and searches.limits == {20}


def test_a_deadline_passed_in_the_exit_test_ends_the_proof_out_of_time(monkeypatch) -> None:
    """The exit flooded again with the undecided cubes as walls keeps the
    proof's deadline: once it has passed, the proof is out of time there."""
    searches = Searches(monkeypatch)
    flood_once, late = centre_flood_module._one_flood, []

    def flood_late_with_walls(space, start, exit_gap, deadline):
        if space.blocked.walls:
            late.append(True)
        return flood_once(space, start, exit_gap, deadline)

    monkeypatch.setattr(centre_flood_module, "_one_flood", flood_late_with_walls)
    monkeypatch.setattr(flood_module, "clock", lambda: math.inf if late else 0.0)
    deadline = budget_module.clock() + 600.0  # the cube searches' own clock runs as it is
    proof = flood_with(monkeypatch, (20, 80, 320), 5, 0.03, 0.01, deadline=deadline)
    assert late and proof.reason is Reason.TIME and searches.limits == {20}


def test_a_budget_is_spent_to_its_last_cell(monkeypatch) -> None:
    """A first rung of 2,000 cells out of 2,001, with cubes that ran out of
    theirs: the next rung gets the one cell left, and the proof reports all
    2,001 spent."""
    monkeypatch.setattr(centre_flood_module, "FIRST_RUNG_CELLS", 2000)
    searches = Searches(monkeypatch)
    proof = flood_with(monkeypatch, (20, 80, 320), *SIX_POSTS, max_cells=2001)
    assert proof.reason is Reason.BUDGET and proof.details.cells == 2001
    assert searches.limits == {20, 80}


def test_the_rungs_cells(monkeypatch) -> None:
    """The first rung takes at most FIRST_RUNG_CELLS, a middle rung half of
    what is left, the last all of it."""
    first = centre_flood_module.FIRST_RUNG_CELLS
    cells = centre_flood_module._rung_cells
    assert cells(0, 4 * first) == first and cells(0, first - 1) == first - 1
    last = len(centre_flood_module.PER_CUBE_RUNGS) - 1
    assert cells(1, 1001) == 500 and cells(1, 1) == 1
    assert cells(last, 1001) == 1001
    monkeypatch.setattr(centre_flood_module, "PER_CUBE_RUNGS", (2000,))  # first and last
    assert cells(0, 4 * first) == 4 * first


def test_a_single_rung_out_of_cells_ends_the_proof(monkeypatch) -> None:
    """One rung, out of its cells with cubes that ran out of theirs: the proof
    is out of cells, after all of them."""
    monkeypatch.setattr(centre_flood_module, "FIRST_RUNG_CELLS", 1000)
    proof = flood_with(monkeypatch, (20,), *SIX_POSTS, max_cells=5000)
    assert proof.reason is Reason.BUDGET and proof.details.cells == 5000


def test_a_budget_within_the_first_rungs_cells_runs_the_first_rung_alone(monkeypatch) -> None:
    """All its cells go to the first rung: nothing is left for another."""
    searches = Searches(monkeypatch)
    proof = flood_with(monkeypatch, (20, 80, 320), *SIX_POSTS, max_cells=30_000)
    assert proof.verdict is Verdict.UNKNOWN and searches.limits == {20}


def test_a_rung_out_of_cells_with_cubes_that_ran_out_hands_on_to_the_next(monkeypatch) -> None:
    """The first rung's 2,000 cells run out while cubes it could not decide
    are in its component: the next rungs go on and prove the cage."""
    monkeypatch.setattr(centre_flood_module, "FIRST_RUNG_CELLS", 2000)
    searches = Searches(monkeypatch)
    proof = flood_with(monkeypatch, (20, 80, 320), *SIX_POSTS)
    assert proof.verdict is Verdict.CAGED and proof.details.per_cube == 320
    assert searches.limits == {20, 80, 320}


def test_a_rung_out_of_cells_without_such_cubes_is_the_last(monkeypatch) -> None:
    """With 2,000 cells a cube no cube runs out of them; the first rung's
    1,000 cells run out: more cells a cube would change nothing, so the flood
    ends there, out of cells."""
    monkeypatch.setattr(centre_flood_module, "FIRST_RUNG_CELLS", 1000)
    searches = Searches(monkeypatch)
    proof = flood_with(monkeypatch, (2000, 8000, 32000), *SIX_POSTS)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.BUDGET
    assert searches.limits == {2000} and not any(capped.any() for *_, capped in searches.calls)


def test_the_ladder_decides_as_its_last_rung_alone() -> None:
    """Whatever the hand, the ladder's verdict is that of a flood with its
    deciding rung's cells alone, and a cage has the same component. At least a
    quarter of the cases are decided by a later rung, and a quarter caged."""
    reached = reach.counter("test_centre_flood_rungs: the ladder against its last rung alone")

    @settings(max_examples=12, deadline=None)
    @given(count=st.integers(3, 8), radius=st.sampled_from([0.02, 0.03, 0.045, 0.062]),
           height=st.sampled_from([0.01, 0.03, 0.05]), base=st.sampled_from([10, 20, 40]))
    def check(count: int, radius: float, height: float, base: int) -> None:
        with pytest.MonkeyPatch.context() as monkeypatch:
            searches = Searches(monkeypatch)
            ladder = flood_with(monkeypatch, (base, 4 * base, 16 * base), count, radius, height)
            if ladder.verdict is Verdict.ESCAPES:  # a straight slide: no flood ran
                return
            reached["cases"] += 1
            per_cube = ladder.details.per_cube
            assert per_cube == max(searches.limits)
            alone = flood_with(monkeypatch, (per_cube,), count, radius, height)
        reached["later rung"] += per_cube > base
        assert alone.verdict is ladder.verdict
        if ladder.verdict is Verdict.CAGED:
            reached["caged"] += 1
            assert component(alone) == component(ladder)

    check()
    reach.require(reached, "later rung", "caged")
