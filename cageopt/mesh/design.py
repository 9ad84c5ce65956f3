"""A mesh's cage proposed by the optimiser and proven by the prover: the composite
certificate (:func:`cageopt.mesh.composite.certify_composite`) and the mesh's
verify cascade (:mod:`cageopt.mesh.verification`) at one configuration
(:func:`prove_cage`), and the max-margin cage so proven (:func:`optimise_cage`).
``plan`` (:mod:`cageopt.mesh.planning`) and ``sweep`` take their cages from here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from cageopt._validate import FloatArray
from cageopt.mesh.composite import (
    CompositeCertificate,
    CompositeResult,
    certify_composite,
    synthesize_composite,
)
from cageopt.mesh.primitives import FittedPrimitive
from cageopt.mesh.verification import verify_mesh
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs import Budget, Verdict
from cageopt.verify.report import VerifyReport


@dataclass(frozen=True)
class MeshGoal:
    """A mesh's cage at one configuration, certified and proven.

    Attributes:
        certificate: the composite certificate there.
        proof: the mesh's verify cascade there (its verdict, method, capture), or
            None when the certificate fails (nothing to prove).
    """

    certificate: CompositeCertificate
    proof: VerifyReport | None

    @property
    def caged(self) -> bool:
        """The certificate holds and the cascade proves the cage."""
        return (self.certificate.caged and self.proof is not None
                and self.proof.verdict is Verdict.CAGED)

    @property
    def verdict(self) -> Verdict | None:
        """The cascade's verdict (None: not run)."""
        return None if self.proof is None else self.proof.verdict

    @property
    def hints(self) -> tuple[str, ...]:
        return self.certificate.hints

    @property
    def margin(self) -> float:
        """The primitive's caging margin [m]."""
        return self.certificate.margin

    def to_json(self) -> dict[str, Any]:
        """The composite certificate's JSON, ``caged`` as :attr:`caged`, and the
        cascade's report as ``goal_proof`` (``cageopt verify --json``'s object)."""
        payload = self.certificate.to_json()
        payload.update(caged=self.caged,
                       goal_proof=None if self.proof is None else self.proof.to_json())
        return payload


def prove_cage(problem: Problem, theta: FloatArray, pose: Pose,
               fitted: FittedPrimitive | None = None, *, seed: int = 0,
               budget: Budget | None = None,
               certificate: CompositeCertificate | None = None) -> MeshGoal:
    """The composite certificate of the mesh at θ̄ (L,) [rad] and ``pose`` (or
    ``certificate``, already made there), and when it holds the verify cascade
    there (``budget``: its cells, planner iterations and deadline; ``seed``: its
    escape planner's)."""
    if certificate is None:
        certificate = certify_composite(problem, theta, pose, fitted)
    if not certificate.caged:
        return MeshGoal(certificate, None)
    proof = verify_mesh(problem, certificate.theta, pose, None, budget or Budget(), seed,
                        False, None, time.perf_counter())
    return MeshGoal(certificate, proof)


@dataclass(frozen=True)
class ProvenCage:
    """:func:`optimise_cage`'s answer.

    Attributes:
        result: the composite synthesis.
        goal: its cage certified and proven (None without a cage).
        synthesis_time_s, proof_time_s: their wall times [s].
    """

    result: CompositeResult
    goal: MeshGoal | None
    synthesis_time_s: float
    proof_time_s: float

    @property
    def caged(self) -> bool:
        return self.goal is not None and self.goal.caged


def optimise_cage(problem: Problem, *, budget: Budget | None = None, time_limit: float | None
                  = None, **options: Any) -> ProvenCage:
    """The max-margin cage of the mesh problem
    (:func:`cageopt.mesh.composite.synthesize_composite` with ``options``), proven
    by :func:`prove_cage` within ``budget`` and ``time_limit`` [s] (from the
    proof's start)."""
    started = time.perf_counter()
    result = synthesize_composite(problem, **options)
    proving = time.perf_counter()
    if not result.caged or result.theta is None or result.object_pose is None:
        return ProvenCage(result, None, proving - started, 0.0)
    goal = prove_cage(problem, result.theta, result.object_pose, result.fitted,
                      seed=int(options.get("seed", 0)),
                      budget=(budget or Budget()).within(time_limit),
                      certificate=result.certificate)
    return ProvenCage(result, goal, proving - started, time.perf_counter() - proving)


__all__ = ["MeshGoal", "ProvenCage", "optimise_cage", "prove_cage"]
