"""The golden-section search, vectorised over many independent intervals.

On [lo, hi] a unimodal function keeps its extremum inside the bracket that
the search shrinks by the golden ratio 0.618… per step; a convex function's
minimum (a distance along a segment) or a concave function's maximum (a
depth along a chord). The callers turn the final bracket into their own
bounds (Lipschitz constants × the bracket's width).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray

#: The golden ratio's inverse, (√5 − 1) / 2: the bracket shrinks by it per step.
RATIO = 0.5 * (math.sqrt(5.0) - 1.0)


@dataclass(frozen=True)
class Bracket:
    """The final bracket [lo, hi] (each (P,)) and its two interior points x1 < x2
    with their values f1, f2."""

    lo: FloatArray
    hi: FloatArray
    x1: FloatArray
    x2: FloatArray
    f1: FloatArray
    f2: FloatArray

    @property
    def middle(self) -> FloatArray:
        return 0.5 * (self.lo + self.hi)


def golden_section(f: Callable[[FloatArray], FloatArray], lo: FloatArray, hi: FloatArray,
                   steps: int, *, maximum: bool = False) -> Bracket:
    """Shrink the brackets [lo, hi] ((P,) each) of ``f``'s minimum (``maximum``:
    its maximum) ``steps`` times; ``f`` maps (P,) points to (P,) values."""
    x1, x2 = hi - RATIO * (hi - lo), lo + RATIO * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(steps):
        left = f1 >= f2 if maximum else f1 <= f2  # the extremum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new = np.where(left, hi - RATIO * (hi - lo), lo + RATIO * (hi - lo))
        fn = f(new)
        x1, x2, f1, f2 = (np.where(left, new, x2), np.where(left, x1, new),
                          np.where(left, fn, f2), np.where(left, f1, fn))
    return Bracket(lo, hi, x1, x2, f1, f2)


__all__ = ["RATIO", "Bracket", "golden_section"]
