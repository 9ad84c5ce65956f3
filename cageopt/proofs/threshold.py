"""The true escape size of a cage, bracketed with a sound test (the cascade
of provers, for the sphere's or the disk's radius and the ring's tube radius).

With the hand and the object's centre fixed, the free space only shrinks as
the size grows (a smaller sphere, a concentric smaller disk, a thinner tube
about the same core lie inside the larger one), so the sizes that escape
form an interval [0, r_e) and those that are caged lie above it. Each proof
therefore moves one end of a bracket: ``lo`` is the largest size proven to
escape, ``hi`` the smallest proven caged, and r_e ∈ [lo, hi]. Sizes the test
leaves unknown (near r_e, at the finest resolution) narrow nothing; the search
then bisects the gaps on either side of them. Set beside r* = r − margin of
the paper's conditions, the bracket shows how conservative those are.

The same bisection brackets a cage's **opening threshold** (:func:`opening_bracket`):
the hand at s·θ̄, s ∈ [0, 1], the object's size and pose fixed; ``hi`` is the
smallest scale proven caged, ``lo`` the largest proven to escape. Each end is
a proof about its own scale; that the scales in between change verdict once
is what the bisection assumes (opening a curled hand widens its gaps).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from cageopt import progress as reporting
from cageopt.errors import UnsupportedProblemError
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import RELATIVE, START_ACCURACY
from cageopt.objects import CageObject, Disk, Sphere, Torus
from cageopt.proofs.cascade import Task, decide, resized
from cageopt.proofs.paths import clearance_bound
from cageopt.proofs.result import Verdict


@dataclass(frozen=True)
class Bracket:
    """The escape radius bracket.

    Attributes:
        lo: largest size proven to escape [m], or None.
        hi: smallest size proven caged [m], or None.
        tests: every (size [m], verdict) tried, in order.
        interrupted: stopped by Ctrl-C (the bracket so far is kept).
    """

    lo: float | None
    hi: float | None
    tests: tuple[tuple[float, Verdict], ...]
    interrupted: bool = False


def bracket(test: Callable[[float], Verdict], size: float, verdict: Verdict, top: float, *,
            tolerance: float, max_tests: int = 14,
            progress: Callable[[str], None] | None = None) -> Bracket:
    """Bracket the escape size by bisection with ``test`` (a sound prover's verdict
    for a size [m]), given the verdict at ``size`` and the largest size ``top`` [m]
    whose start pose is still collision-free.

    Sizes the test leaves unknown narrow nothing; the gaps on either side of them
    are bisected (module docstring). A test that says ``interrupted`` (or Ctrl-C
    between tests) ends the bracket with what it has."""
    tests: list[tuple[float, Verdict]] = [(size, verdict)]
    interrupted = False

    def bounds() -> tuple[float | None, float | None, list[float]]:
        lo = max((r for r, v in tests if v is Verdict.ESCAPES), default=None)
        hi = min((r for r, v in tests if v is Verdict.CAGED), default=None)
        unknown = sorted(r for r, v in tests if v is Verdict.UNKNOWN
                         and (lo is None or r > lo) and (hi is None or r < hi))
        return lo, hi, unknown

    try:
        while len(tests) <= max_tests:
            lo, hi, unknown = bounds()
            low, high = (lo or 0.0), (hi if hi is not None else top)
            gaps = ([(low, unknown[0]), (unknown[-1], high)] if unknown else [(low, high)])
            a, b = max(gaps, key=lambda gap: gap[1] - gap[0])
            if b - a <= tolerance:
                break
            trial = 0.5 * (a + b)
            found = test(trial)
            if found is Verdict.INTERRUPTED:
                interrupted = True
                break
            tests.append((trial, found))
            if progress is not None:
                progress(f"threshold: size = {trial:.5f} m -> {found.value}")
    except KeyboardInterrupt:
        interrupted = True
    lo, hi, _ = bounds()
    return Bracket(lo, hi, tuple(tests), interrupted)


def resized_object(obj: CageObject, size: float) -> CageObject:
    """The object with its defining size [m] set to ``size`` about the same centre
    (sphere, disk: radius; torus: tube radius d_ring/2, core radius kept)."""
    if isinstance(obj, Sphere):
        return Sphere(size)
    if isinstance(obj, Disk):
        return Disk(size)
    if isinstance(obj, Torus):
        core = obj.core_radius
        return Torus(2.0 * (core + size), 2.0 * (core - size))
    raise UnsupportedProblemError(f"no size to bracket for {obj.shape!r}")


def bracketable(obj: CageObject) -> bool:
    """Whether the escape size of ``obj`` can be bracketed (spheres, disks, tori)."""
    return isinstance(obj, Sphere | Disk | Torus)


def escape_size_bracket(task: Task, verdict: Verdict,
                        progress: Callable[[str], None] | None = None) -> Bracket:
    """The bracket of the task's escape size (module docstring), given the
    verdict at its own size: every test is the same cascade on a resized object."""
    problem, obj = task.problem, task.problem.object
    start_c = clearance_bound(HandShape.of(problem.hand, task.theta), obj, task.pose,
                              START_ACCURACY)
    top = obj.size + max(start_c, 0.0)
    if isinstance(obj, Torus):
        top = min(top, obj.core_radius * (1.0 - RELATIVE))

    def test(size: float) -> Verdict:
        trial = dataclasses.replace(problem, object=resized_object(obj, size))
        return decide(resized(task, trial)).verdict

    with reporting.step("threshold"):
        return bracket(test, obj.size, verdict, top, tolerance=task.resolution,
                       progress=progress)


#: The opening bracket's width [a fraction of θ̄]: 1/64, six tests from [0, 1].
OPENING_WIDTH = 1.0 / 64.0


def opening_bracket(task: Task, width: float = OPENING_WIDTH,
                    least: float | None = None) -> Bracket:
    """The bracket of the scale s at which the task's cage, caged at s = 1,
    opens (module docstring): every test is the cascade at s·θ̄ with the task's
    budget. A scale at which the start pose touches the hand proves nothing
    (unknown).

    ``least``: the smallest threshold of the cages compared so far. The cage
    is first tested at ``least + width``; not proven caged there, it can
    neither beat nor tie them, and its bracket stops (``hi`` = 1)."""
    problem, theta, pose = task.problem, task.theta, task.pose

    def test(scale: float) -> Verdict:
        opened = scale * theta
        if clearance_bound(HandShape.of(problem.hand, opened), problem.object, pose,
                           START_ACCURACY) <= 0.0:
            return Verdict.UNKNOWN
        return decide(dataclasses.replace(resized(task, problem), theta=opened)).verdict

    top = 1.0
    if least is not None and least + width < 1.0:
        top = least + width
        found = test(top)
        if found is not Verdict.CAGED:
            return Bracket(top if found is Verdict.ESCAPES else None, 1.0,
                           ((1.0, Verdict.CAGED), (top, found)),
                           interrupted=found is Verdict.INTERRUPTED)
    return bracket(test, top, Verdict.CAGED, top, tolerance=width)


__all__ = ["OPENING_WIDTH", "Bracket", "bracket", "bracketable", "escape_size_bracket",
           "opening_bracket", "resized_object"]
