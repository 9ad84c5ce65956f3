"""cageopt — optimisation-based synthesis of 3D multifingered caging configurations.

Implements Makita & Maeda, "3D Multifingered Caging: Basic Formulation and
Planning": the symmetric hand, the sufficient conditions for caging a sphere,
a disk and a ring-like object, plus the enclosure requirement the paper
leaves out, all re-checked by :func:`certify`.
"""

__version__ = "0.1.0"

from cageopt.certificate import Certificate, certify
from cageopt.errors import CageoptError, ProblemError, UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.problem import Problem, load_problem, problem_from_dict

__all__ = [
    "CageoptError",
    "Certificate",
    "Disk",
    "Hand",
    "Pose",
    "Problem",
    "ProblemError",
    "Sphere",
    "SweptCircleRing",
    "Torus",
    "UnsupportedProblemError",
    "__version__",
    "certify",
    "load_problem",
    "problem_from_dict",
]
