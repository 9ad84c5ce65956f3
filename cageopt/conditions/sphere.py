"""Sufficient conditions for caging a sphere (paper, Sec. IV.B, eqs. 11–14).

With ``d_j = 2 |ρ_j| sin(π/N)`` the distance between joint j of adjacent
fingers, every inequality is a threshold on the radius r (docs/reference.md):

* (11), j = 2 … L: ``r > s_j · max(d_j, d_{j+1}) / 2`` with
  ``s_j = sqrt(1 − ((d_j − d_{j+1}) / (2 l_j))²)`` — the cylinder C_ij of
  radius r around a link meets the trapezoid's base at ``r' = r / s_j``.
* (12)–(13): ``r / s_1 > max(d'_1(r), d_2) / 2`` with
  ``d'_1 = (l_1 − r)/l_1 · |d_1 − d_2| + min(d_1, d_2)``. Solved for r this is
  ``r > max(A, B)`` with ``B = s_1 d_2 / 2`` and, when d_1 ≥ d_2,
  ``A = s_1 d_1 / (2 + s_1 (d_1 − d_2) / l_1)``. We use that expression of A
  for d_1 < d_2 as well: there the paper's own threshold is B, and our A is
  ≤ B whenever s_1 d_2 ≤ 2 l_1, so the two agree except on hands whose
  second joints lie more than 2 l_1 apart, where ours is the stricter (still
  sufficient). This keeps (12) a max of smooth branches.
* (14): ``r > r_c = |ρ_{L+1}|``, written as the two branches ±ρ_{L+1}.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cageopt.conditions import Condition, Profile
    from cageopt.hand import HandGeometry


def sphere_conditions(
    profile: Profile, geometry: HandGeometry, radius: Any, xp: ModuleType | Any
) -> list[Condition]:
    """Conditions (12), (11) for j = 2 … L, and (14), for a sphere of ``radius`` [m]."""
    from cageopt.conditions import Condition

    links = geometry.link_lengths
    count = len(links)
    half_angle = math.sin(math.pi / geometry.fingers)
    d = [2.0 * half_angle * a for a in profile.radial]

    def leg_sine(j: int) -> Any:
        """s_j of eq. (11): sine of the trapezoid's base angle at link j (0-based)."""
        return xp.sqrt(1.0 - ((d[j] - d[j + 1]) / (2.0 * links[j])) ** 2)

    s1 = leg_sine(0)
    branch_a = s1 * d[0] / (2.0 + s1 * (d[0] - d[1]) / links[0])
    branch_b = 0.5 * s1 * d[1]
    conditions = [Condition("eq12", "(12)", radius, (branch_a, branch_b), True)]
    for j in range(1, count):
        sj = leg_sine(j)
        branches = (0.5 * sj * d[j], 0.5 * sj * d[j + 1])
        conditions.append(Condition(f"eq11_j{j + 1}", "(11)", radius, branches, True))
    tip = profile.rho[count]
    conditions.append(Condition("eq14", "(14)", radius, (tip, -tip), True))
    return conditions
