"""The provers' internals that the soundness tests call, imported in one place.

When the prover code moves, update the imports here (and nothing else in the
tests that use this module): every name is re-exported as it is.
"""

from __future__ import annotations

from cageopt.disk_depth import DiskBodies, palm_depth, pierce_depth
from cageopt.disk_proof import ProofStatus, _split_axes, _upper_hemisphere, prove_disk_cage
from cageopt.verify.cspace import levels
from cageopt.verify.cspace_bounds import ObjectModel, PoseBounds
from cageopt.verify.geometry import HandShape
from cageopt.verify.se3_escape import recheck_poses, slerp

__all__ = ["DiskBodies", "HandShape", "ObjectModel", "PoseBounds", "ProofStatus", "levels",
           "palm_depth", "pierce_depth",
           "prove_disk_cage", "recheck_poses", "slerp", "split_axes", "upper_hemisphere"]

#: The flood's axis cells: the four upper faces of the octahedron, and their split.
upper_hemisphere, split_axes = _upper_hemisphere, _split_axes
