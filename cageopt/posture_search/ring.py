"""Ring postures of a hand read from an MJCF file: two fingers pinched into a
closed loop with the palm face, the torus threaded on one of the loop's links
(docs/hands.md, "A ring on a pinch").

A torus held this way is caged by the linking argument
(:mod:`cageopt.proofs.serial_linking`) once the loop's bridges are narrower
than the tube: the pinch's tip gap and the gaps where the fingers meet the
palm face. For every pair of fingers, a compass search over the coordinates
that move them brings their tips to :data:`TIP_GAP` apart; the torus is then
placed around each capsule of the two fingers (centred on its axis at a few
fractions of its length, the ring's axis along it); the placements clear of
the hand's real bodies (:func:`cageopt.collision.real_growth`) for which the
linking argument holds (the screen) go to the prover
(:func:`cageopt.verify.verify`), the clearest first. The problem's
``object.position`` and ``quaternion`` are not used: the search places the ring.
"""

from __future__ import annotations

import itertools
import time
from typing import TYPE_CHECKING

import numpy as np

from cageopt import progress
from cageopt._validate import FloatArray
from cageopt.collision import bodies_at, clearance, real_growth, segment_distances
from cageopt.geometry.rotations import rotation_between
from cageopt.objects import Pose, Torus
from cageopt.problem import Problem
from cageopt.proofs import Verdict
from cageopt.proofs.serial_linking import capsule_fingers, prove_serial_linking
from cageopt.serial_hand import SerialHand
from cageopt.verify import verify

if TYPE_CHECKING:
    from cageopt.posture_search import SearchResult

#: The fingertips' surface gap the pinch aims at [m].
TIP_GAP = 0.002
#: Where along a capsule the ring is tried (fractions of its axis).
FRACTIONS = (0.3, 0.5, 0.7)
#: First and last compass step [rad].
FIRST_STEP, LAST_STEP = 0.2, 1e-3


def _moving(hand: SerialHand, fingers: tuple[int, int]) -> list[int]:
    """The coordinates that move the joints of ``fingers``."""
    joint_finger = np.concatenate([np.full(f.joints, i) for i, f in enumerate(hand.digits)])
    rows = np.isin(joint_finger, fingers)
    if hand.coupling is None:
        return [int(k) for k in np.flatnonzero(rows)]
    return [int(k) for k in np.flatnonzero(np.any(hand.coupling[rows] != 0.0, axis=0))]


def _tip_gap(hand: SerialHand, theta: FloatArray, tips: tuple[int, int]) -> float:
    """The surface gap [m] between two capsules (the fingertips) at θ̄."""
    starts, ends, radii = hand.segments(theta)
    a, b = tips
    gap = segment_distances(starts[[a]], ends[[a]], starts[[b]], ends[[b]])[0]
    return float(gap - radii[a] - radii[b])


def pinch(hand: SerialHand, start: FloatArray, fingers: tuple[int, int]
          ) -> tuple[FloatArray, int]:
    """θ̄ with the two fingers' tips :data:`TIP_GAP` apart, by a compass search
    from ``start`` with their coordinates at their lower limits, and the number
    of gaps measured."""
    owner = capsule_fingers(hand)
    first, second = (max(k for k, f in enumerate(owner) if f == finger) for finger in fingers)
    tips = (first, second)
    lo, hi = hand.coordinate_limits.T
    moving = _moving(hand, fingers)
    best = np.array(start, dtype=float)
    best[moving] = lo[moving]
    miss, step, evaluations = abs(_tip_gap(hand, best, tips) - TIP_GAP), FIRST_STEP, 1
    while step >= LAST_STEP:
        improved = False
        for k, sign in itertools.product(moving, (1.0, -1.0)):
            trial = best.copy()
            trial[k] = np.clip(trial[k] + sign * step, lo[k], hi[k])
            evaluations += 1
            value = abs(_tip_gap(hand, trial, tips) - TIP_GAP)
            if value < miss:
                best, miss, improved = trial, value, True
        if not improved:
            step *= 0.5
    return best, evaluations


def placements(problem: Problem, theta: FloatArray, fingers: tuple[int, int]
               ) -> list[tuple[float, Pose]]:
    """The ring around each capsule of ``fingers``: (clearance [m] from the real
    bodies, pose) of the placements clear of them, the clearest first."""
    hand = problem.hand
    assert isinstance(hand, SerialHand)
    owner = capsule_fingers(hand)
    starts, ends, _ = hand.segments(theta)
    bodies = bodies_at(hand, theta, real_growth(hand))
    found = []
    for k, finger in enumerate(owner):
        length = float(np.linalg.norm(ends[k] - starts[k]))
        if finger not in fingers or length == 0.0:
            continue
        axis = (ends[k] - starts[k]) / length
        quaternion = rotation_between(np.array([0.0, 0.0, 1.0]), axis)
        for fraction in FRACTIONS:
            pose = Pose(starts[k] + fraction * (ends[k] - starts[k]), quaternion)
            gap = clearance(hand, np.zeros((0, 1, 3)), problem.object, pose, bodies)[0]
            if gap > 0.0:
                found.append((gap, pose))
    return sorted(found, key=lambda item: -item[0])


def search_ring(problem: Problem, *, seed: int = 0, proofs: int = 8) -> SearchResult:
    """A proven ring posture of ``problem``'s hand (module docstring): a
    :class:`~cageopt.posture_search.SearchResult` (``seed`` is unused: the
    search is deterministic)."""
    from cageopt.posture_search import Candidate, SearchResult, SearchStatus  # its types

    hand = problem.hand
    assert isinstance(hand, SerialHand) and isinstance(problem.object, Torus)
    began, evaluations, proven = time.perf_counter(), 0, 0
    best: Candidate | None = None
    ranked: list[Candidate] = []
    try:
        pairs = list(itertools.combinations(range(hand.fingers), 2))
        for n, pair in enumerate(pairs):
            progress.count(n, len(pairs), "finger pairs")
            theta, used = pinch(hand, problem.start_theta, pair)
            evaluations += used
            ranked += [Candidate(theta, pose, gap, gap)
                       for gap, pose in placements(problem, theta, pair)]
        ranked.sort(key=lambda c: -c.score)
        best = ranked[0] if ranked else None
        # The linking screen: the argument itself, cheap; the cells would spend
        # their deadline on a placement it does not hold for.
        # Lazily: only the first ``proofs`` placements it holds for are used.
        screened = (c for c in ranked if prove_serial_linking(problem, c.theta, c.pose).verdict
                    is Verdict.CAGED)
        for candidate in itertools.islice(screened, proofs):
            proven += 1
            report = verify(problem, candidate.theta, candidate.pose, time_limit=PROOF_TIME)
            if report.verdict is Verdict.CAGED:
                return SearchResult(SearchStatus.CAGED, candidate, report, proven, evaluations,
                                    time.perf_counter() - began, "search")
            if report.verdict is Verdict.INTERRUPTED:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        return SearchResult(SearchStatus.INTERRUPTED, best, None, proven, evaluations,
                            time.perf_counter() - began)
    return SearchResult(SearchStatus.NOT_PROVEN, best, None, proven, evaluations,
                        time.perf_counter() - began)


#: The deadline of each candidate's proof [s].
PROOF_TIME = 20.0

__all__ = ["FRACTIONS", "PROOF_TIME", "TIP_GAP", "pinch", "placements", "search_ring"]
