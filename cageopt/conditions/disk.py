"""Sufficient conditions for caging a disk (paper, Sec. IV.C, eqs. 15–17).

* (15), thick-finger form (docs/reference.md): adjacent fingertip bodies touch,
  ``2 r_c sin(π/N) ≤ 2 r_f``; residual ``r_f − |ρ_{L+1}| sin(π/N)`` [m], as the
  two branches ±ρ_{L+1} sin(π/N). It reduces to the paper's r_c = 0 for r_f = 0.
* (16): every distance between two joints of one finger is < 2 r.
* (17): every distance between joint j of finger i and joint k of finger i+1 is
  < 2 r. By the hand's mirror symmetry d(p_j^i, p_k^{i+1}) = d(p_k^i, p_j^{i+1}),
  so the pairs j ≤ k cover the paper's j = 1 … L, k = 1 … L+1 (the tip–tip pair
  is (15)).

Residuals of (16)–(17) are ``r − d / 2`` [m], so the margin is
``r − max(d) / 2`` as docs/reference.md defines it.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cageopt.conditions import Condition, Profile
    from cageopt.hand import HandGeometry


def disk_conditions(
    profile: Profile, geometry: HandGeometry, radius: Any, xp: ModuleType | Any
) -> list[Condition]:
    """Conditions (15), (16) and (17) for a disk of ``radius`` [m]."""
    from cageopt.conditions import Condition

    rho, z = profile.rho, profile.z
    tip = len(geometry.link_lengths)
    half_angle = math.sin(math.pi / geometry.fingers)
    cos_between = math.cos(2.0 * math.pi / geometry.fingers)

    conditions = [
        Condition(
            "eq15", "(15)", geometry.finger_radius,
            (rho[tip] * half_angle, -rho[tip] * half_angle), False,
        )
    ]
    for j in range(tip + 1):
        for k in range(j + 1, tip + 1):
            same_finger = xp.sqrt((rho[j] - rho[k]) ** 2 + (z[j] - z[k]) ** 2)
            conditions.append(
                Condition(f"eq16_j{j + 1}_k{k + 1}", "(16)", radius, (0.5 * same_finger,), True)
            )
    for j in range(tip + 1):
        for k in range(j, tip + 1):
            if j == k == tip:
                continue
            adjacent = xp.sqrt(
                rho[j] ** 2 + rho[k] ** 2 - 2.0 * cos_between * rho[j] * rho[k] + (z[j] - z[k]) ** 2
            )
            conditions.append(
                Condition(f"eq17_j{j + 1}_k{k + 1}", "(17)", radius, (0.5 * adjacent,), True)
            )
    return conditions
