"""cageopt — optimisation-based synthesis of 3D multifingered caging configurations.

Implements Makita & Maeda, "3D Multifingered Caging: Basic Formulation and
Planning": the symmetric hand, the sufficient conditions for caging a sphere,
a disk and a ring-like object, plus the enclosure requirement the paper
leaves out, all re-checked by :func:`certify`.
"""

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from cageopt.errors import CageoptError, ProblemError, UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.problem import Problem, load_problem, problem_from_dict

if TYPE_CHECKING:
    from cageopt.certificate import Certificate, certify

#: Names imported when first used: ``certify`` needs python-fcl, which importing
#: a light part of the package (``cageopt.proofs``, ``cageopt.problem``) must not load.
_LAZY = {"Certificate": "cageopt.certificate", "certify": "cageopt.certificate"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cageopt' has no attribute {name!r}")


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
