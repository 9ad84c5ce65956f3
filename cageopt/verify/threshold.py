"""The true escape size of a cage, bracketed with a sound test (the
configuration-space prover, for the sphere's or the disk's radius and the
ring's tube diameter).

With the hand and the object's centre fixed, the free space only shrinks as
the size grows (a smaller sphere, a concentric smaller disk, a thinner tube
about the same core lie inside the larger one), so the sizes that escape
form an interval [0, r_e) and those that are caged lie above it. Each proof
therefore moves one end of a bracket: ``lo`` is the largest size proven to
escape, ``hi`` the smallest proven caged, and r_e ∈ [lo, hi]. Sizes the test
leaves unknown (near r_e, at the finest resolution) narrow nothing; the search
then bisects the gaps on either side of them. Set beside r* = r − margin of
the paper's conditions, the bracket shows how conservative those are.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cageopt.verify.report import Verdict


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
    are bisected (module docstring)."""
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
            tests.append((trial, found))
            if progress is not None:
                progress(f"threshold: size = {trial:.5f} m -> {found.value}")
    except KeyboardInterrupt:
        interrupted = True
    lo, hi, _ = bounds()
    return Bracket(lo, hi, tuple(tests), interrupted)
