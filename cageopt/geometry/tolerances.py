"""Every tolerance of the geometry and the prover, named once.

The prover's comparisons are sound only with a margin for rounding: the
largest rounding error seen in its distances is about 6e-17 m, so every
comparison of a distance carries :data:`SAFETY`, and two things closer than
it count as touching.
"""

from __future__ import annotations

#: [m] The margin every sound comparison of distances carries; closer than
#: this, two bodies (or a point and a curve) count as touching.
SAFETY = 1e-9

#: [-] A sine (or a cosine's distance from 1) below this makes two directions
#: parallel: a plane crossing at a smaller angle is no crossing.
PARALLEL = 1e-9

#: [-] A relative slack for comparing sizes that are computed two ways (a cell
#: edge against the resolution it was halved towards).
RELATIVE = 1e-9

#: [m] The finest accuracy a distance bound is asked for (a tolerance shrunk to
#: the start's clearance stops here).
FINEST = 1e-8

#: [m] The accuracy a start pose's clearance is bounded to.
START_ACCURACY = 1e-7

#: [m] The accuracy a re-check's clearance bounds tighten to near contact, and
#: the accuracy of the linking argument's distance from the core to the hand loop.
CONTACT_ACCURACY = 1e-6

#: [m] The coarsest accuracy an escape path's bounds are computed to.
PATH_ACCURACY = 1e-4

#: [-] A vector (or a coordinate of a unit vector) shorter than this has no
#: direction: the equator of the axis sphere, a degenerate cross product, the
#: rounding a cap radius is grown by.
DEGENERATE = 1e-12


__all__ = ["CONTACT_ACCURACY", "DEGENERATE", "FINEST", "PARALLEL", "PATH_ACCURACY", "RELATIVE",
           "SAFETY", "START_ACCURACY"]
