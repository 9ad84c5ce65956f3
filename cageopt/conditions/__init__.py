"""The paper's sufficient caging conditions, each written once.

Every condition is a :class:`Condition`: it *holds* when its ``bound`` is at
least every one of its smooth ``branches``; its residual ``bound − max(branches)``
[m] is ≥ 0 exactly where it holds. The same code builds conditions from
numbers (for certificates) and from CasADi expressions (for the optimiser,
which turns each branch into one smooth inequality ``bound − branch ≥ t`` — no
max/abs inside a constraint). ``xp`` is ``numpy`` or ``casadi``.

Conditions with ``in_margin=True`` are thresholds on the object's defining
size (sphere/disk radius, ring tube radius): the caging margin of
docs/reference.md is the smallest of their residuals.

The one non-smooth operation left, the radial distance ``|ρ_j|`` in the sphere
conditions, comes in as ``Profile.radial``: ``abs(ρ)`` for numbers; the
optimiser passes ``ρ`` itself and constrains it to be ≥ 0 (see
:data:`NEEDS_NONNEGATIVE_RADIAL`), where the two agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from cageopt.conditions.disk import disk_conditions
from cageopt.conditions.ring import ring_conditions
from cageopt.conditions.sphere import sphere_conditions
from cageopt.hand import Hand, HandGeometry

__all__ = [
    "NEEDS_NONNEGATIVE_RADIAL",
    "Condition",
    "Profile",
    "paper_conditions",
]


@dataclass(frozen=True)
class Condition:
    """One sufficient condition of the paper.

    Attributes:
        name: e.g. ``"eq11_j2"`` (eq. (11) for j = 2), ``"eq17_j1_k3"``.
        equation: the paper's equation number, e.g. ``"(11)"``.
        bound: the quantity compared with the branches [m] (number or expression).
        branches: smooth thresholds; the condition holds when bound ≥ each [m].
        in_margin: whether this is a threshold on the object's defining size.
    """

    name: str
    equation: str
    bound: Any
    branches: tuple[Any, ...]
    in_margin: bool

    def residual(self) -> float:
        """``bound − max(branches)`` [m] for numeric conditions (≥ 0: holds)."""
        return float(self.bound) - max(float(b) for b in self.branches)


@dataclass(frozen=True)
class Profile:
    """One finger's profile: signed radial coordinate ``rho`` [m], height
    ``z`` [m] and radial distance ``radial`` = |ρ| [m] of joints 1 … L+1."""

    rho: Sequence[Any]
    z: Sequence[Any]
    radial: Sequence[Any]

    @classmethod
    def of(cls, hand: Hand, theta: Any) -> Profile:
        """The numeric profile of ``hand`` at θ̄."""
        rho, z = hand.profile(theta)
        return cls(list(rho), list(z), list(np.abs(rho)))


#: Shapes whose conditions use ``Profile.radial`` (the optimiser then needs ρ_j ≥ 0).
NEEDS_NONNEGATIVE_RADIAL = frozenset({"sphere"})

_BUILDERS = {"sphere": sphere_conditions, "disk": disk_conditions, "ring": ring_conditions}


def paper_conditions(
    shape: str, profile: Profile, geometry: HandGeometry, size: Any, xp: ModuleType | Any = np
) -> list[Condition]:
    """The sufficient conditions for ``shape`` (``"sphere"``: (11), (12), (14);
    ``"disk"``: (15), (16), (17); ``"ring"``: (18)) at one finger profile.

    ``size`` is the object's defining size [m]: sphere or disk radius, or the
    ring's tube radius d_ring / 2.
    """
    try:
        builder = _BUILDERS[shape]
    except KeyError:
        raise ValueError(f"no sufficient conditions for shape {shape!r}") from None
    return builder(profile, geometry, size, xp)
