"""Second proofs of ``cageopt verify``: for a disk the centre flood, for a torus
the linking argument. Both only ever say *caged*; when they fail,
``verify`` goes on with (or keeps) the cell decomposition's verdict.

**Disk — the centre flood** (:func:`cageopt.disk_proof.prove_disk_cage`,
reused as it is; its module docstring has the proof). Cubes of disk centres
of side h are *blocked* when the disk collides at every centre in the cube and
at every axis; U, the start's 26-connected component of cubes not blocked, is
complete and stays inside the ball that holds every hand body grown by the
disk's radius. A collision-free motion moves the centre only through cubes
that are not blocked, each touching the previous one, so from any cube of U
it stays in U: every collision-free pose with its centre in U is caged,
whatever its axis. The capture region follows:

* ``translation`` [m]: the distance from the start centre to the nearest
  cube not in U (cubes are closed; every cube outside U's bounding box is
  farther than one in the box's outer layer, which holds no cube of U). Every
  displacement shorter than it keeps the centre in U.
* ``rotation`` = π/2: U does not depend on the axis, so every tilt of the
  axis line (at most π/2) is covered.
* ``position_volume`` = |U| h³ [m³] (an outer bound of the reachable
  centres), ``orientation_solid_angle`` = 2π [sr] (every axis line).

**Torus — the linking argument.** For a two-fingered hand the hand loop is
finger 1's link segments from base to tip, the *virtual tip segment* from
tip 1 to tip 2, finger 2's links back to its base and the palm segment b₂b₁
(a body: the palm of a two-fingered hand is that segment). Suppose (checked
here, with verify's own code)

1. the start pose is collision-free (:func:`.se3_escape.clearance_bound` > 0);
2. the linking number lk of the core circle with the hand loop is not 0
   (:func:`.linking.ring_linking_number`, counted by plane crossings, not
   :mod:`cageopt.enclosure`'s Gauss integral);
3. the tip gap g (between the tip centres) satisfies g/2 ≤ a + r_f − 10⁻⁹ m
   (a the tube radius, r_f the finger radius).

The linking number of two disjoint closed curves is constant under a motion
that keeps them disjoint, and 0 once they lie in disjoint balls. So if the
ring escaped, its core would at some moment meet a point x of the loop. On a
link or the palm segment, x is a hand-body point inside the tube: a
collision. On the virtual tip segment, the nearer tip centre t is within g/2
of x, hence within a + r_f of the core: the tip's ball of radius r_f and the
solid torus meet: a collision. So no collision-free motion frees the ring: it
is caged (docs/ring-certificate.md gives the same argument for ``certify``,
with the paper's stricter g ≤ 2a).

*Capture.* Let D be a lower bound on the distance between the core circle and
the hand loop (all its segments, the virtual one included), less 10⁻⁹ m. A
rigid motion that moves every core point by less than D is joined to the
identity by the straight-line homotopy p ↦ p + s (g(p) − p), s ∈ [0, 1],
whose curves all stay farther than 0 from the loop; so lk is unchanged, and
any collision-free pose so reached is caged by the same argument. A
translation by t moves every core point by t: ``translation`` = D. A rotation
by φ about an axis through the ring's centre moves a core point (at most R
from that axis) by at most 2 R sin(φ/2), below D when
φ < 2 asin(D / (2R)): ``rotation`` = that angle (at most π/2, the largest tilt
of an axis line), and a tilt of the axis by φ is such a rotation. Motions
combining both are covered when t + 2 R sin(φ/2) < D. The argument gives no
component, so ``position_volume`` and ``orientation_solid_angle`` are None.
D comes from :func:`.cspace_bounds.segment_circle_bounds`: the distance along
a segment to a circle is |b − a|-Lipschitz, so samples bound it from below.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.objects import Disk, Pose, Torus
from cageopt.problem import Problem
from cageopt.verify.cspace import Capture
from cageopt.verify.cspace_bounds import SAFETY, segment_circle_bounds
from cageopt.verify.geometry import HandShape
from cageopt.verify.linking import ring_linking_number
from cageopt.verify.se3_escape import clearance_bound

#: Accuracy [m] of the core-to-loop distance D (its lower bound is within this).
LOOP_TOLERANCE = 1e-6


@dataclass(frozen=True)
class SecondProof:
    """The outcome of :func:`centre_flood` or :func:`linking`.

    Attributes:
        proven: True only for a proof of the cage.
        capture: the capture region (proven only).
        stats: the method's numbers (JSON-ready), ``reason`` saying why not
            proven when it is not.
        time_s: wall time [s].
    """

    proven: bool
    capture: Capture | None
    stats: dict[str, Any] = field(default_factory=dict)
    time_s: float = 0.0

    def __post_init__(self) -> None:
        if self.proven != (self.capture is not None):
            raise ValueError("a capture region is given exactly when proven")
        object.__setattr__(self, "stats", dict(self.stats))


# --- disk: the centre flood -----------------------------------------------------------------

def flood_capture(component: np.ndarray, side: float, lift: float = 0.0) -> Capture:
    """The capture region of a proven centre flood (module docstring): U as
    (C, 3) int offsets of cubes of side ``side`` [m] from the start's cube,
    which is centred ``lift`` [m] above the start centre (the flood's palm wall
    shifts its grid along z by at most side/2)."""
    component = np.asarray(component, dtype=np.int64)
    low, high = component.min(axis=0) - 1, component.max(axis=0) + 1
    dense = np.zeros(tuple(high - low + 1), dtype=bool)
    dense[tuple((component - low).T)] = True
    missing = np.argwhere(~dense) + low
    # Distance from the start centre (the origin) to the closed cube about
    # (0, 0, lift) + side · o.
    centres = side * missing.astype(float) + np.array([0.0, 0.0, lift])
    gap = np.maximum(np.abs(centres) - 0.5 * side, 0.0)
    translation = float(np.linalg.norm(gap, axis=1).min())
    return Capture(translation, 0.5 * math.pi, float(len(component)) * side ** 3, 2.0 * math.pi)


def centre_flood(problem: Problem, theta: Any, pose: Pose, *, budget: int) -> SecondProof:
    """The centre-flood proof for a disk at θ̄ (L,) [rad] starting at ``pose``
    (collision-free: the caller checks it), with at most ``budget`` cells."""
    from cageopt.disk_proof import prove_disk_cage  # lazy: it imports .geometry

    began = time.perf_counter()
    obj = problem.object
    if not isinstance(obj, Disk):
        raise TypeError(f"the centre flood is for disks, not {type(obj).__name__}")
    proof = prove_disk_cage(problem.hand, theta, obj.radius, pose.position,
                            pose.rotation[:, 2], max_cells=budget)
    stats = proof.to_json()
    if not proof.proven or proof.component is None:
        return SecondProof(False, None, stats, time.perf_counter() - began)
    return SecondProof(True, flood_capture(proof.component, proof.cube, proof.lift), stats,
                       time.perf_counter() - began)


# --- torus: the linking argument ------------------------------------------------------------

def hand_loop_segments(problem: Problem, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(K, 3) starts and ends [m] of the hand loop of a two-fingered hand: the
    links of both fingers, the virtual tip segment and the palm segment."""
    joints = problem.hand.joint_positions(theta)
    starts = [joints[0, :-1], joints[1, :-1], joints[0, -1:], joints[1, :1]]
    ends = [joints[0, 1:], joints[1, 1:], joints[1, -1:], joints[0, :1]]
    return np.concatenate(starts), np.concatenate(ends)


def loop_distance(problem: Problem, theta: FloatArray, ring: Torus, pose: Pose) -> float:
    """A lower bound [m] on the distance between the ring's core circle and the
    hand loop (:func:`hand_loop_segments`), within :data:`LOOP_TOLERANCE`."""
    a, b = hand_loop_segments(problem, theta)
    centre = np.asarray(pose.position, dtype=float)[None]
    axis = pose.rotation[:, 2][None]
    lower, _ = segment_circle_bounds(a, b, centre, axis, ring.core_radius, LOOP_TOLERANCE)
    return float(lower.min())


def linking(problem: Problem, theta: Any, pose: Pose) -> SecondProof:
    """The linking argument (module docstring) for a torus at θ̄ (L,) [rad] and
    ``pose``; not proven, with the reason, when a hypothesis fails."""
    began = time.perf_counter()
    hand, ring = problem.hand, problem.object
    if not isinstance(ring, Torus):
        raise TypeError(f"the linking argument is for tori, not {type(ring).__name__}")
    theta = hand.check_theta(theta)
    stats: dict[str, Any] = {}

    def fail(reason: str) -> SecondProof:
        stats["reason"] = reason
        return SecondProof(False, None, stats, time.perf_counter() - began)

    if hand.fingers != 2:
        return fail("the hand loop is defined for two-fingered hands")
    shape = HandShape.of(hand, theta)
    joints = hand.joint_positions(theta)
    palm = np.asarray(shape.palm, dtype=float)
    # The loop's closing edge must be the palm body itself (a segment for N = 2).
    if len(palm) != 2 or not (np.allclose(palm, joints[:, 0], rtol=0.0, atol=1e-12)
                              or np.allclose(palm[::-1], joints[:, 0], rtol=0.0, atol=1e-12)):
        return fail("the palm is not the segment between the finger bases")
    for tolerance in (1e-4, 1e-6, 1e-8):  # coarse first: the bound only has to be > 0
        start = clearance_bound(shape, ring, pose, tolerance)
        if start > 0.0:
            break
    stats["start_clearance"] = start
    if not start > 0.0:
        return fail("the start pose is not collision-free")
    number = ring_linking_number(hand, theta, ring, pose)
    stats["linking_number"] = number
    if not number:
        return fail("the core is not linked with the hand loop")
    tube, finger = 0.5 * ring.tube_diameter, float(hand.finger_radius)
    gap = float(np.linalg.norm(joints[0, -1] - joints[1, -1]))
    limit = 2.0 * (tube + finger) - 2.0 * SAFETY
    stats.update({"tip_gap": gap, "tip_gap_limit": limit})
    if not gap <= limit:
        return fail("the fingertip gap exceeds 2 (tube radius + finger radius)")
    distance = loop_distance(problem, theta, ring, pose) - SAFETY
    stats["loop_distance"] = distance
    if not distance > 0.0:  # cannot happen for a collision-free start; kept as a guard
        return fail("the core comes within 1e-9 m of the hand loop")
    ratio = min(distance / (2.0 * ring.core_radius), 1.0)
    rotation = min(2.0 * math.asin(ratio), 0.5 * math.pi)
    return SecondProof(True, Capture(distance, rotation, None, None), stats,
                       time.perf_counter() - began)


__all__ = ["LOOP_TOLERANCE", "SecondProof", "centre_flood", "flood_capture",
           "hand_loop_segments", "linking", "loop_distance"]
