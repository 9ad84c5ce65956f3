"""Sufficient condition for caging a ring-like object (paper, Sec. IV.D, eq. 18).

For the two-fingered hand the fingertip gap is ``d_{L+1} = 2 |ρ_{L+1}| sin(π/N)``
(= 2 |ρ_{L+1}| for N = 2), and (18) asks ``d_{L+1} < d_ring``. The residual is
``(d_ring − d_{L+1}) / 2`` [m] — the margin of docs/reference.md — as the two
branches ±ρ_{L+1} sin(π/N) against the tube radius d_ring / 2. The topological
half of the argument (the "Hopf link") is the enclosure requirement, checked
separately by the linking number.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cageopt.conditions import Condition, Profile
    from cageopt.hand import HandGeometry


def ring_conditions(
    profile: Profile, geometry: HandGeometry, tube_radius: Any, xp: ModuleType | Any
) -> list[Condition]:
    """Condition (18) for a ring of tube radius ``tube_radius`` = d_ring / 2 [m]."""
    from cageopt.conditions import Condition

    tip = profile.rho[len(geometry.link_lengths)]
    half_gap = tip * math.sin(math.pi / geometry.fingers)
    return [Condition("eq18", "(18)", tube_radius, (half_gap, -half_gap), True)]
