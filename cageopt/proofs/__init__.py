"""The prover: proofs that an object is caged or escapes, for every object kind.

One typed result (:class:`Proof`: verdict, method, resolution, path, capture,
the method's own numbers), one budget (:class:`Budget`), one cell engine with
one flood (:mod:`.flood`, :mod:`.cells`) used by the cell decomposition, the
disk's centre flood (:mod:`.centre_flood`) and the sphere's voxels
(:mod:`.voxels`), the linking argument (:mod:`.linking`), one dense re-check of
escape paths (:mod:`.paths`), one RRT-Connect (:mod:`.rrt_connect`) under the
SE(3) escape planner (:mod:`.se3_escape`), the escape-size bracket
(:mod:`.threshold`), and the order in which they decide each object kind
(:mod:`.cascade`). It imports only the model and :mod:`cageopt.geometry`:
neither fcl nor scipy nor numba (the escape planner's collision test is
handed in by the caller).
"""

from cageopt.proofs.budget import Budget
from cageopt.proofs.cascade import CASCADES, Outcome, Task, decide
from cageopt.proofs.centre_flood import prove_disk_cage
from cageopt.proofs.paths import ClearanceBound, clearance_bound, recheck_poses
from cageopt.proofs.result import Capture, Method, Proof, Reason, Verdict

__all__ = ["CASCADES", "Budget", "Capture", "ClearanceBound", "Method", "Outcome", "Proof",
           "Reason", "Task", "Verdict", "clearance_bound", "decide", "prove_disk_cage",
           "recheck_poses"]
