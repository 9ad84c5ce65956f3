"""cageopt — optimisation-based synthesis of 3D multifingered caging configurations.

Implements Makita & Maeda, "3D Multifingered Caging: Basic Formulation and
Planning": the symmetric hand, the sufficient conditions for caging a sphere,
a disk and a ring-like object, plus the enclosure requirement the paper
leaves out, all re-checked by :func:`certify`::

    from cageopt import certify, load_problem, pareto, plan, synthesize, verify

``import cageopt`` loads the problem model only; :func:`certify`,
:func:`synthesize`, :func:`verify`, :func:`plan` and :func:`pareto` (and their result types)
load on first use, with what they need (fcl, CasADi, the prover, the planners).
"""

__version__ = "0.1.0"

import importlib
import sys
import types
from typing import Any

from cageopt.errors import CageoptError, MissingFileError, ProblemError, UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.problem import Problem, load_problem, problem_from_dict

#: The names loaded on first use, and their modules.
_LAZY = {
    "certify": "cageopt.api",
    "synthesize": "cageopt.api",
    "Certificate": "cageopt.certificate",
    "CertificateStatus": "cageopt.certificate",
    "Verdict": "cageopt.proofs",
    "SynthesisResult": "cageopt.synthesis",
    "Status": "cageopt.synthesis",
    "plan": "cageopt.api",
    "PlanResult": "cageopt.planners",
    "PlanStatus": "cageopt.planners",
    "pareto": "cageopt.front",
    "ParetoFront": "cageopt.front",
    "FrontPoint": "cageopt.front",
}

__all__ = [
    "CageoptError",
    "Disk",
    "Hand",
    "MissingFileError",
    "Pose",
    "Problem",
    "ProblemError",
    "Sphere",
    "SweptCircleRing",
    "Torus",
    "UnsupportedProblemError",
    "__version__",
    "load_problem",
    "problem_from_dict",
    "verify",
    *_LAZY,
]


class _CallableVerify(types.ModuleType):
    """The package ``cageopt.verify``, callable as its :func:`~cageopt.verify.verify`.

    ``cageopt.verify`` names both the package of the second opinion and its
    function; Python binds the attribute to the package as soon as anything
    imports it, so ``from cageopt import verify`` returns the package, made
    callable here: the call goes to :func:`cageopt.api.verify`, which takes
    every object kind (meshes too).
    """

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return importlib.import_module("cageopt.api").verify(*args, **kwargs)


class _Package(types.ModuleType):
    """``cageopt`` itself: the ``verify`` package is made callable when it is bound."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "verify" and type(value) is types.ModuleType:
            value.__class__ = _CallableVerify
        super().__setattr__(name, value)


def __getattr__(name: str) -> Any:
    if name == "verify":  # importing the package binds it (callable) to cageopt.verify
        importlib.import_module("cageopt.verify")
        return sys.modules["cageopt.verify"]
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cageopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


sys.modules[__name__].__class__ = _Package
