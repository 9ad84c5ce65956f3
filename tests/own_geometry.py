"""The tests' own geometry and escape search, for checking the provers'
verdicts (cageopt.verify, cageopt.proofs) without their distance code.

Nothing here imports cageopt: the hand is rebuilt from the paper's kinematics
(docs/reference.md, eqs. 9–10), distances are written out below, and motions
are proven collision-free by the argument every prover here uses, applied
with these distances: an object whose clearance lower bound at a pose is c
stays collision-free while none of its points moves by c or more.

* Sphere: exact clearance (point–segment and point–polygon distances).
* Disk: a lower bound. Links: the point–disk distance of samples along each
  link axis, less the Lipschitz slack of their spacing. Palm: zero when the
  disk's chord in the palm's plane has a point inside the polygon; otherwise
  the closest pair of two disjoint planar convex sets has a palm-edge point or
  a rim point, so the edges (sampled as the links) and the rim (sampled, less
  its covering radius) bound it, and so does the height of the disk's point
  nearest the palm's plane.
* Torus: samples of the core circle, less their covering radius and the tube.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FloatArray = np.ndarray

#: The disk counterexample of docs/reference.md ("What the paper leaves out",
#: item 4; problems/disk_counterexample.toml): the posture θ̄ [rad], the disk's
#: centre [m] and orientation (w, x, y, z) at which every paper condition holds
#: yet the disk slides out, and its hand: links [m], palm circumradius [m],
#: finger radius [m] (four fingers).
CEX_THETA = [1.0764007221582028, 1.7004945138587988]
CEX_POSITION = [0.060811183182043094, 0.06081118318204309, 0.095]
CEX_QUATERNION = [0.7071067811865476, -0.5, -0.5, 0.0]
CEX_LINKS = [0.1192835277815005, 0.1362616967456372]
CEX_PALM_RADIUS, CEX_FINGER_RADIUS = 0.0707, 0.002


def hand_joints(fingers: int, palm_radius: float, links: list[float], theta: list[float]
                ) -> FloatArray:
    """(N, L+1, 3) joint positions [m]: finger i in the plane of u_i = (cos φ_i,
    sin φ_i, 0), φ_i = 2π i / N, with ρ_j = R_p + Σ l_k cos ψ_k and z_j = Σ l_k sin ψ_k,
    ψ the cumulative joint angles."""
    phi = 2.0 * math.pi * np.arange(fingers) / fingers
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(fingers)], axis=1)
    psi = np.cumsum(theta)
    rho = palm_radius + np.concatenate([[0.0], np.cumsum(np.array(links) * np.cos(psi))])
    z = np.concatenate([[0.0], np.cumsum(np.array(links) * np.sin(psi))])
    return rho[None, :, None] * u[:, None, :] + z[None, :, None] * np.array([0.0, 0.0, 1.0])


def point_segment(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """(P,) distances [m] from (P, 3) points to the segment a–b."""
    d = b - a
    t = np.clip((points - a) @ d / float(d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def point_disk(points: FloatArray, centres: FloatArray, normals: FloatArray,
               radius: float) -> FloatArray:
    """(M, P) distances [m] from (P, 3) points to M filled disks ((M, 3) centres,
    unit normals): height above the plane and radial excess beyond the rim."""
    rel = points[None] - centres[:, None]
    height = np.einsum("mpk,mk->mp", rel, normals)
    radial = np.sqrt(np.maximum(np.einsum("mpk,mpk->mp", rel, rel) - height ** 2, 0.0))
    return np.hypot(height, np.maximum(radial - radius, 0.0))


def plane_basis(normals: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two (M, 3) unit vectors spanning the planes of (M, 3) unit normals."""
    helper = np.where((np.abs(normals[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(normals, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(normals, e1)


@dataclass
class OwnHand:
    """A hand at θ̄ as plain geometry: capsule links and the palm polygon in z = 0
    (a segment for two fingers)."""

    fingers: int
    palm_radius: float
    links: list[float]
    finger_radius: float
    theta: list[float]

    def __post_init__(self) -> None:
        self.joints = hand_joints(self.fingers, self.palm_radius, self.links, self.theta)
        self.segments = [(f[j], f[j + 1]) for f in self.joints for j in range(len(f) - 1)]
        self.corners = self.joints[:, 0, :]  # counter-clockwise seen from +z
        self.reach = float(np.linalg.norm(self.joints, axis=2).max()) + self.finger_radius
        self._t = np.linspace(0.0, 1.0, 241)

    # --- points ---------------------------------------------------------------------

    def palm_distance(self, points: FloatArray) -> FloatArray:
        """(P,) distances [m] from points to the palm (filled polygon, or segment)."""
        if self.fingers == 2:
            return point_segment(points, self.corners[0], self.corners[1])
        inside = np.ones(len(points), dtype=bool)
        edges = []
        for i in range(self.fingers):
            a, b = self.corners[i], self.corners[(i + 1) % self.fingers]
            inside &= ((b[0] - a[0]) * (points[:, 1] - a[1])
                       - (b[1] - a[1]) * (points[:, 0] - a[0])) >= 0.0
            edges.append(point_segment(points, a, b))
        return np.where(inside, np.abs(points[:, 2]), np.min(edges, axis=0))

    def solid_distance(self, points: FloatArray) -> FloatArray:
        """(P,) distances [m] from points to the hand's bodies (≤ 0 inside a capsule)."""
        links = np.min([point_segment(points, a, b) for a, b in self.segments], axis=0)
        return np.minimum(links - self.finger_radius, self.palm_distance(points))

    def in_palm(self, points: FloatArray) -> FloatArray:
        """(P,) whether points of the plane z = 0 lie strictly inside the palm polygon."""
        inside = np.ones(len(points), dtype=bool)
        for i in range(self.fingers):
            a, b = self.corners[i], self.corners[(i + 1) % self.fingers]
            inside &= ((b[0] - a[0]) * (points[:, 1] - a[1])
                       - (b[1] - a[1]) * (points[:, 0] - a[0])) > 0.0
        return inside

    # --- objects ----------------------------------------------------------------------

    def sphere_clearance(self, centres: FloatArray, radius: float) -> FloatArray:
        """(M,) exact clearances [m] of spheres (1-Lipschitz in the centre)."""
        return self.solid_distance(centres) - radius

    def _segments_to_disks(self, segments: list[tuple[FloatArray, FloatArray]],
                           centres: FloatArray, normals: FloatArray, radius: float
                           ) -> FloatArray:
        """(M,) lower bounds on the distance from any of the segments to each disk."""
        best = np.full(len(centres), np.inf)
        for a, b in segments:
            points = a + self._t[:, None] * (b - a)
            slack = 0.5 * float(np.linalg.norm(b - a)) / (len(self._t) - 1)
            best = np.minimum(best, point_disk(points, centres, normals, radius).min(axis=1)
                              - slack)
        return best

    def chord_in_palm(self, centres: FloatArray, normals: FloatArray, radius: float
                      ) -> FloatArray:
        """(M,) whether each disk's chord in z = 0 has a sampled point strictly
        inside the palm polygon: a certain collision with the zero-thickness palm."""
        if self.fingers == 2:
            return np.zeros(len(centres), dtype=bool)
        w = np.array([0.0, 0.0, 1.0])[None] - normals[:, 2:3] * normals  # e_z in the plane
        size = np.linalg.norm(w, axis=1)
        ok = (size > 1e-12) & (np.abs(centres[:, 2]) < radius)
        w = w / np.where(ok, size, 1.0)[:, None]
        # The chord's point nearest the centre, and its half length.
        foot = centres - (centres[:, 2] / np.where(ok, w[:, 2], 1.0))[:, None] * w
        half = np.sqrt(np.maximum(radius ** 2 - np.sum((foot - centres) ** 2, axis=1), 0.0))
        along = np.cross(normals, w)
        s = np.linspace(-1.0, 1.0, 401)
        chord = foot[:, None] + (half[:, None] * s[None])[..., None] * along[:, None]
        inside = self.in_palm(chord.reshape(-1, 3)).reshape(len(centres), -1).any(axis=1)
        return ok & (half > 0.0) & inside

    def disk_clearance(self, centres: FloatArray, normals: FloatArray, radius: float
                       ) -> FloatArray:
        """(M,) lower bounds [m] on the clearances of zero-thickness disks."""
        links = self._segments_to_disks(self.segments, centres, normals, radius)
        best = links - self.finger_radius
        if self.fingers == 2:
            palm = self._segments_to_disks([(self.corners[0], self.corners[1])], centres,
                                           normals, radius)
            return np.minimum(best, palm)
        edges = [(self.corners[i], self.corners[(i + 1) % self.fingers])
                 for i in range(self.fingers)]
        palm = self._segments_to_disks(edges, centres, normals, radius)
        count = 360
        e1, e2 = plane_basis(normals)
        angles = 2.0 * math.pi * np.arange(count) / count
        rim = centres[:, None] + radius * (np.cos(angles)[None, :, None] * e1[:, None]
                                           + np.sin(angles)[None, :, None] * e2[:, None])
        cover = 2.0 * radius * math.sin(math.pi / (2 * count))
        rim_d = self.palm_distance(rim.reshape(-1, 3)).reshape(len(centres), -1).min(axis=1)
        palm = np.minimum(palm, rim_d - cover)
        # Never nearer than the palm's plane: the disk's lowest (highest) point.
        tilt = np.linalg.norm(normals[:, :2], axis=1)
        palm = np.maximum(palm, np.abs(centres[:, 2]) - radius * tilt)
        palm = np.where(self.chord_in_palm(centres, normals, radius), 0.0, palm)
        return np.minimum(best, palm)

    def torus_clearance(self, centres: FloatArray, normals: FloatArray, core: float,
                        tube: float, count: int = 720) -> FloatArray:
        """(M,) lower bounds [m] on the clearances of tori (core radius, tube radius)."""
        e1, e2 = plane_basis(normals)
        angles = 2.0 * math.pi * np.arange(count) / count
        ring = centres[:, None] + core * (np.cos(angles)[None, :, None] * e1[:, None]
                                          + np.sin(angles)[None, :, None] * e2[:, None])
        cover = 2.0 * core * math.sin(math.pi / (2 * count))
        near = self.solid_distance(ring.reshape(-1, 3)).reshape(len(centres), -1).min(axis=1)
        return near - cover - tube


@dataclass(frozen=True)
class Body:
    """An object as the checks here see it: ``kind`` "sphere", "disk" or
    "torus"; ``size`` its radius (the torus' core radius), ``tube`` the torus'
    tube radius [m]."""

    kind: str
    size: float
    tube: float = 0.0

    @property
    def rho(self) -> float:
        """The largest distance of an object point from its centre [m]."""
        return self.size + self.tube

    def clearance(self, hand: OwnHand, centres: FloatArray, axes: FloatArray) -> FloatArray:
        """(M,) clearance lower bounds [m] at (M, 3) centres and (M, 3) unit axes."""
        if self.kind == "sphere":
            return hand.sphere_clearance(centres, self.size)
        if self.kind == "disk":
            return hand.disk_clearance(centres, axes, self.size)
        return hand.torus_clearance(centres, axes, self.size, self.tube)


def axis_angle(a: FloatArray, b: FloatArray) -> FloatArray:
    """(M,) angles [rad] between (M, 3) unit axes, as oriented vectors."""
    return np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))


def motion_free(hand: OwnHand, body: Body, start: tuple[FloatArray, FloatArray],
                end: tuple[FloatArray, FloatArray], depth: int = 22) -> bool:
    """Whether the motion from ``start`` to ``end`` ((position, unit axis) each;
    position linear, axis turned along the great circle) is proven
    collision-free: bounds c_a + c_b above the largest point motion
    |Δp| + ρ φ of each piece, halving pieces that fail down to ``depth``."""
    (pa, na), (pb, nb) = start, end
    s = np.linspace(0.0, 1.0, 65)
    angle = float(axis_angle(na[None], nb[None])[0])
    if angle < 1e-12:
        axes = np.repeat(na[None], len(s), axis=0)
    else:
        perp = nb - math.cos(angle) * na
        perp /= np.linalg.norm(perp)
        axes = (np.cos(s * angle)[:, None] * na + np.sin(s * angle)[:, None] * perp)
    positions = pa + s[:, None] * (pb - pa)
    lower = body.clearance(hand, positions, axes)
    if np.any(lower <= 0.0):
        return False
    step = (float(np.linalg.norm(pb - pa)) + body.rho * angle) / (len(s) - 1)
    bad = np.nonzero(lower[:-1] + lower[1:] <= step)[0]
    if not bad.size:
        return True
    if depth == 0:
        return False
    return all(motion_free(hand, body, (positions[k], axes[k]), (positions[k + 1], axes[k + 1]),
                           depth - 1) for k in bad)


#: The paper's sphere hand (problems/paper_sphere.toml): four fingers of three
#: 10 cm links and radius 1 cm on a square palm of side 14.12 cm [m].
PAPER_SPHERE_PALM_RADIUS = 0.1412 / math.sqrt(2.0)
PAPER_SPHERE_LINKS, PAPER_SPHERE_FINGER_RADIUS = [0.1, 0.1, 0.1], 0.01


def paper_sphere_hand(theta: list[float]) -> OwnHand:
    """The paper's sphere hand at θ̄ (3,) [rad]."""
    return OwnHand(4, PAPER_SPHERE_PALM_RADIUS, PAPER_SPHERE_LINKS, PAPER_SPHERE_FINGER_RADIUS,
                   list(theta))


def sphere_moves_free(hand: OwnHand, radius: float, a: FloatArray, b: FloatArray) -> bool:
    """Whether a sphere of ``radius`` [m] moved straight from centre ``a`` to ``b``
    (3,) [m] is proven collision-free (:func:`motion_free`; a sphere's axis is
    never read)."""
    up = np.array([0.0, 0.0, 1.0])
    return motion_free(hand, Body("sphere", radius), (np.asarray(a, dtype=float), up),
                       (np.asarray(b, dtype=float), up))


#: The counterexample's hand at its posture (:data:`CEX_THETA`).
CEX_HAND = OwnHand(4, CEX_PALM_RADIUS, CEX_LINKS, CEX_FINGER_RADIUS, CEX_THETA)


def clearance_upper(hand: OwnHand, body: Body, centres: FloatArray, axes: FloatArray
                    ) -> FloatArray:
    """(M,) upper bounds [m] on the clearances: the distance of points of the
    object (samples of the disk, of the torus' core less its tube) from the hand,
    0 where a disk's chord in z = 0 lies inside the palm (< 0 or 0 there: a
    collision for sure)."""
    if body.kind == "sphere":
        return hand.sphere_clearance(centres, body.size)
    e1, e2 = plane_basis(axes)
    angles = 2.0 * math.pi * np.arange(120) / 120
    radii = [body.size] if body.kind == "torus" else np.linspace(0.0, body.size, 8)
    points = np.concatenate([
        centres[:, None] + r * (np.cos(angles)[None, :, None] * e1[:, None]
                                + np.sin(angles)[None, :, None] * e2[:, None])
        for r in radii], axis=1)
    near = hand.solid_distance(points.reshape(-1, 3)).reshape(len(centres), -1).min(axis=1)
    if body.kind == "torus":
        return near - body.tube
    return np.where(hand.chord_in_palm(centres, axes, body.size), np.minimum(near, 0.0), near)


def gauss_linking(loop_a: np.ndarray, loop_b: np.ndarray, per_a: int = 200, per_b: int = 4
                  ) -> float:
    """Gauss's double integral on two closed polylines by the midpoint rule
    (resampled finely; accurate to well below 0.5 for curves far apart)."""
    def resample(loop: np.ndarray, per_edge: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = loop, np.roll(loop, -1, axis=0)
        t = (np.arange(per_edge) + 0.5) / per_edge
        mid = (a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
        step = np.repeat((b - a) / per_edge, per_edge, axis=0)
        return mid, step
    pa, da = resample(loop_a, per_a)
    pb, db = resample(loop_b, per_b)
    r = pa[:, None, :] - pb[None, :, :]
    integrand = np.einsum("ijk,ijk->ij", r, np.cross(da[:, None, :], db[None, :, :]))
    return float((integrand / np.linalg.norm(r, axis=2) ** 3).sum() / (4.0 * math.pi))


@dataclass(frozen=True)
class Walks:
    """What :func:`random_walks` saw: every pose reached by a proven-free motion
    from the start ((K, 3) centres [m], (K, 3) axes), and whether one left the
    hand's reach (the object beyond it cannot touch the hand: an escape)."""

    centres: FloatArray
    axes: FloatArray
    escaped: bool


def random_walks(hand: OwnHand, body: Body, centre: FloatArray, axis: FloatArray, *,
                 walkers: int = 48, steps: int = 150, seed: int = 0,
                 outward: float = 0.5) -> Walks:
    """An escape search of our own, stronger than straight slides: ``walkers``
    random walks in position × axis from the start, each step turning the axis
    and moving the centre so that no object point moves by more than 0.9 of the
    clearance lower bound c (so every pose of the motion is free), biased away
    from the hand's centre by ``outward``. A walker whose bound falls below
    1e-5 m restarts from a pose visited before (a random tree)."""
    rng = np.random.default_rng(seed)
    centres = np.repeat(np.asarray(centre, float)[None], walkers, axis=0)
    axes = np.repeat(np.asarray(axis, float)[None] / np.linalg.norm(axis), walkers, axis=0)
    seen_c, seen_a = [centres.copy()], [axes.copy()]
    limit = hand.reach + body.rho
    hub = np.array([0.0, 0.0, 0.5 * float(hand.joints[..., 2].max())])
    for _ in range(steps):
        c = body.clearance(hand, centres, axes)
        stuck = c < 1e-5
        if stuck.any():
            pool_c, pool_a = np.concatenate(seen_c), np.concatenate(seen_a)
            pick = rng.integers(0, len(pool_c), int(stuck.sum()))
            centres[stuck], axes[stuck] = pool_c[pick], pool_a[pick]
            c[stuck] = body.clearance(hand, centres[stuck], axes[stuck])
        budget = 0.9 * np.maximum(c, 0.0)
        share = rng.uniform(0.0, 1.0, walkers) if body.kind != "sphere" else np.ones(walkers)
        away = centres - hub
        away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-12)
        direction = rng.normal(size=(walkers, 3)) + outward * away
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        centres = centres + (share * budget)[:, None] * direction
        # Turn each axis by φ ≤ (1 − share) budget / ρ about a random perpendicular.
        turn = (1.0 - share) * budget / body.rho
        perp = np.cross(axes, rng.normal(size=(walkers, 3)))
        perp /= np.maximum(np.linalg.norm(perp, axis=1, keepdims=True), 1e-12)
        axes = np.cos(turn)[:, None] * axes + np.sin(turn)[:, None] * perp
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        ok = c > 0.0
        seen_c.append(centres[ok].copy())
        seen_a.append(axes[ok].copy())
        if np.any(ok & (np.linalg.norm(centres, axis=1) > limit)):
            return Walks(np.concatenate(seen_c), np.concatenate(seen_a), True)
    return Walks(np.concatenate(seen_c), np.concatenate(seen_a), False)
