"""The max-margin program of a hand written finger by finger about a sphere:
the paper's gap conditions generalised to neighbouring fingers, as smooth
CasADi constraints on the forward kinematics of every finger
(:meth:`cageopt.hand_model.Finger.chain`).

Variables: the coordinates θ̄ (C,) [rad] within their limits, the sphere's
height h [m] on the vertical through the palm's centroid, and the margin t
[m], maximised subject to, for a sphere of radius r,

* between neighbouring fingers i, k = i + 1 (cyclically), at every joint level
  j = 2 … L+1: |p_ij − p_kj| − r_i − r_k ≤ 2 (r − t) (the paper's (11):
  joints of adjacent fingers closer than the sphere's diameter);
* at the fingertips: |p_i,L+1 − tips' centroid| − r_i ≤ r − t (its (14));
* clear of the hand: the centre farther than r + r_i + clearance from every
  link axis (:data:`LINK_SAMPLES` points of it, each with the slack that
  covers the axis between them), and r + clearance above the palm's plane
  z = 0;
* inside the hand: no higher than the fingertips' centroid.

These are sufficient for nothing by themselves: the prover judges every
candidate (:mod:`cageopt.posture_search`). ``sqrt(· + EPSILON)`` keeps the
norms smooth where two points meet.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cageopt._validate import FloatArray
from cageopt.hand_model import HandModel
from cageopt.nlp.outcome import IPOPT_OPTIONS

#: Points along each link axis the sphere's centre is kept clear of.
LINK_SAMPLES = 5
#: Smoothing of the norms [m²].
EPSILON = 1e-12


@dataclass(frozen=True)
class GapSolution:
    """One solve: θ̄ (C,) [rad], the sphere's centre (3,) [m], the margin t [m],
    and whether IPOPT reported success."""

    theta: FloatArray
    centre: FloatArray
    margin: float
    converged: bool


def _norm(v: list[ca.SX]) -> ca.SX:
    return ca.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2 + EPSILON)


class GapProgram:
    """The program of one hand and sphere radius, built once, solved from many starts."""

    def __init__(self, hand: HandModel, radius: float, clearance: float) -> None:
        theta = ca.SX.sym("theta", hand.coordinates)
        height, margin = ca.SX.sym("h"), ca.SX.sym("t")
        axis = hand.palm.mean(axis=0)
        centre = [float(axis[0]), float(axis[1]), height]
        joints = theta if hand.coupling is None else ca.mtimes(ca.DM(hand.coupling), theta)
        chains, first = [], 0
        for finger in hand.digits:
            chains.append(finger.chain([joints[first + k] for k in range(finger.joints)], ca))
            first += finger.joints
        radii = [f.radius for f in hand.digits]
        g = []
        count = len(chains)
        for i in range(count):
            k = (i + 1) % count
            for a, b in zip(chains[i][1:], chains[k][1:], strict=True):
                g.append(2.0 * (radius - margin) + radii[i] + radii[k]
                         - _norm([a[m] - b[m] for m in range(3)]))
        tips = [c[-1] for c in chains]
        mean = [sum(t[m] for t in tips) / count for m in range(3)]
        for tip, r in zip(tips, radii, strict=True):
            g.append(radius - margin + r - _norm([tip[m] - mean[m] for m in range(3)]))
        for finger, chain, r in zip(hand.digits, chains, radii, strict=True):
            for a, b, length in zip(chain[:-1], chain[1:], finger.link_lengths, strict=True):
                # Within half a spacing of two samples both at distance D or more,
                # the axis is at least sqrt(D² − (spacing / 2)²) away.
                half = 0.5 * float(length) / (LINK_SAMPLES - 1)
                clear = float(np.hypot(radius + r + clearance, half))
                for s in np.linspace(0.0, 1.0, LINK_SAMPLES):
                    point = [a[m] + s * (b[m] - a[m]) for m in range(3)]
                    g.append(_norm([centre[m] - point[m] for m in range(3)]) - clear)
        g.append(height - radius - clearance)
        g.append(mean[2] - height)  # below the fingertips: inside the hand, not above it
        x = ca.vertcat(theta, height, margin)
        self.solver = ca.nlpsol("finger_gaps", "ipopt", {"x": x, "f": -margin, "g": ca.vertcat(*g)},
                                IPOPT_OPTIONS)
        limits = hand.coordinate_limits
        top = hand.reach + 2.0 * radius
        self.lower = np.concatenate([limits[:, 0], [0.0, -radius]])
        self.upper = np.concatenate([limits[:, 1], [top, radius]])
        self.constraints = len(g)
        self.axis = axis

    def solve(self, theta: FloatArray, height: float) -> GapSolution:
        """The program from θ̄ (C,) [rad] and the sphere at ``height`` [m]."""
        x0 = np.clip(np.concatenate([theta, [height, 0.0]]), self.lower, self.upper)
        out = self.solver(x0=x0, lbx=self.lower, ubx=self.upper, lbg=0.0, ubg=np.inf)
        x = np.asarray(out["x"], dtype=float).ravel()
        x = np.clip(x, self.lower, self.upper)
        converged = bool(self.solver.stats()["success"])
        centre = np.array([self.axis[0], self.axis[1], x[-2]])
        return GapSolution(x[:-2], centre, float(x[-1]), converged)


__all__ = ["GapProgram", "GapSolution"]
