"""``certify``, ``synthesize``, ``verify`` and ``plan`` for every kind of object
(``from cageopt import …``).

Spheres, disks and rings are certified by :func:`cageopt.certificate.certify`
and synthesised by :func:`cageopt.synthesis.synthesize`; a mesh problem
(``shape = "mesh"``) is caged through a primitive it contains
(:mod:`cageopt.mesh.composite`, the paper's Sec. IV.E). The core modules never
import ``mesh/``, which builds on them: the choice is made here, above both.
Both kinds of result read alike: ``status`` (a str-valued Enum), ``caged``,
``margin``, ``theta``, ``object_pose``, ``hints`` and ``to_json()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cageopt import certificate
from cageopt._validate import instance
from cageopt.errors import ProblemError
from cageopt.problem import Problem
from cageopt.proofs import Budget

if TYPE_CHECKING:
    from cageopt.mesh.composite import CompositeCertificate, CompositeResult
    from cageopt.planners import PlanResult
    from cageopt.synthesis import SynthesisResult
    from cageopt.verify.report import VerifyReport

#: ``synthesize`` options a mesh problem takes (the rest apply to the primitive alone).
MESH_OPTIONS = ("starts", "seed", "polish", "solver", "progress", "solves")


def certify(problem: Problem, theta: Any, object_pose: Any = None, *, prove: bool = True,
            budget: Budget | int | None = None, time_limit: float | None = None
            ) -> certificate.Certificate | CompositeCertificate:
    """Check every caging requirement of ``problem`` at θ̄ (L,) [rad].

    ``object_pose`` is a :class:`~cageopt.objects.Pose`, a ``(position,
    quaternion)`` pair ((3,) [m], (4,) [w, x, y, z]) or None (the problem's
    fixed pose, else the object placed on the palm axis). A mesh gets the
    composite certificate (:func:`cageopt.mesh.composite.certify_composite`),
    every other shape :func:`cageopt.certificate.certify`; ``prove`` and
    ``budget`` (its cells: a :class:`~cageopt.proofs.Budget` or an integer) and
    ``time_limit`` (its deadline [s] from now) are the disk proof's (of a disk
    primitive, for a mesh).
    """
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if problem.object.shape == "mesh":
        from cageopt.mesh.composite import certify_composite

        return certify_composite(problem, theta, object_pose, prove=prove,
                                 budget=budget, time_limit=time_limit)
    return certificate.certify(problem, theta, object_pose, prove=prove,
                               budget=budget, time_limit=time_limit)


def synthesize(problem: Problem, **options: Any) -> SynthesisResult | CompositeResult:
    """The certified max-margin cage of ``problem``.

    ``options`` are :func:`cageopt.synthesis.synthesize`'s (``starts``,
    ``seed``, ``polish``, ``solver``, ``progress``, ``strategy``,
    ``fallback``, ``warm_start``, ``disk_proof_attempts``,
    ``proof_time_limit``). A mesh problem is solved through its primitive
    (:func:`cageopt.mesh.composite.synthesize_composite`) and takes
    :data:`MESH_OPTIONS`; another option is a ProblemError naming it.
    """
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if problem.object.shape != "mesh":
        from cageopt.synthesis import synthesize as synthesize_shape  # CasADi: only to solve

        return synthesize_shape(problem, **options)
    for name in options:
        if name not in MESH_OPTIONS:
            raise ProblemError(name, "applies to spheres, disks and rings, not to meshes "
                               f"(a mesh takes {', '.join(MESH_OPTIONS)})")
    from cageopt.mesh.composite import synthesize_composite

    return synthesize_composite(problem, **options)


def verify(problem: Problem, theta: Any, object_pose: Any = None, **options: Any) -> VerifyReport:
    """:func:`cageopt.verify.verify` for every kind of object, meshes included.

    A mesh's verification (:mod:`cageopt.mesh.verification`) builds on the
    certificate, which the ``verify`` package must not import: it is loaded here,
    above both, before the call.
    """
    from cageopt.verify import verify as verify_any

    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if problem.object.shape == "mesh":
        import cageopt.mesh.verification  # noqa: F401  (registers the mesh's verify)
    return verify_any(problem, theta, object_pose, **options)


def plan(problem: Problem, method: str = "optimise", seed: int = 0, **options: Any
         ) -> PlanResult:
    """:func:`cageopt.planners.plan` for every kind of object, meshes included.

    A mesh is planned with its own model (:class:`cageopt.mesh.planning.MeshPlanning`:
    exact mesh collisions, the goal proven by the mesh's verify cascade), which
    builds on the planners: it is chosen here, above both. ``options`` are
    :func:`cageopt.planners.plan`'s.
    """
    from cageopt.planners import plan as plan_any

    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if problem.object.shape == "mesh":
        from cageopt.mesh.planning import MeshPlanning

        options["model"] = MeshPlanning.of
    return plan_any(problem, method, seed, **options)
