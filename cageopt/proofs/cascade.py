"""Which provers decide an object, in which order: one ordered table per kind.

A :class:`Prover` says which problems it ``handles`` and ``decide``s a
:class:`Task`. The cascade of an object kind (:data:`CASCADES`) is an
ordered tuple of steps; a step runs when its condition holds of the attempts
so far, and the first attempt that proves ``caged`` or ``escapes`` ends it.
When none does, the answer is the last attempt of a *principal* step (the
method that stands for the kind), with every other attempt kept beside it.
Ctrl-C ends the cascade at once: the verdict is then ``interrupted``.

The order is chosen by cost, measured on the paper's cages:

* **sphere**: the uniform levels of cells; when they run out of budget or
  resolution, the cells refined only where the component leaks (the leaks
  of a hand opened until the sphere nearly escapes: the uniform levels end
  at the finest cells, the refinement proves the way out); when still
  unknown, the voxel test (finer cells of the centre alone).
* **disk**: the cells with at most :data:`FIRST_DISK_CELLS` (they decide
  jammed cages and escapes in about a second); when undecided, the escape
  planner (1–1.5 s; on hands opened from the paper's disk it proves escapes
  the cells leave unknown within their budget); when it finds none, the
  centre flood; when that fails too, the planner again with
  :data:`DISK_PLANNER` iterations in :data:`DISK_RESTARTS` runs of the next
  seeds (3–6 s where the disk falls out between two fingers, about 20 s when
  it finds nothing); and when the first cells ran
  out of their budget, the cells again with :data:`DISK_CELLS` (a disk's
  component at the second level holds millions of cells: 8.9 M for the
  optimiser's disk hand opened to 0.8 θ̄, 90 s of CPU; 14.3 M for the
  paper's opened to 0.85; the paper's at 0.8 and the optimiser's at 0.75
  leak there after 17.7 M and 18.6 M, beyond the budget, and the third level
  would hold about eight times as many). The leak-directed refinement is not a
  disk step: on the optimiser's hand at 0.8 θ̄ it visited 10 M cells in 230 s
  without a verdict (the first level's component, 300 k cells, is mostly
  mixed and leaks below the palm edge; each refinement cuts off and floods
  again the cells reached through the refined ones, about 100 k a round),
  where the uniform second level proves the cage with 8.9 M.
* **torus**: the linking argument (milliseconds); when it does not hold, the
  cells with the whole budget; when undecided, the escape planner.
* **ring** (not a torus): the escape planner, whose ``unknown`` proves nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

from cageopt import progress
from cageopt._validate import FloatArray
from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.problem import Problem
from cageopt.proofs import budget as budgets
from cageopt.proofs.adaptive import prove_adaptive
from cageopt.proofs.bounds import bounded
from cageopt.proofs.cells import prove_cells
from cageopt.proofs.centre_flood import prove_disk_cage
from cageopt.proofs.linking import prove_linking
from cageopt.proofs.result import Method, Proof, Reason, Verdict
from cageopt.proofs.se3_escape import CollisionTest, plan_escape, restarted
from cageopt.proofs.serial_linking import prove_serial_linking
from cageopt.proofs.voxels import prove_voxels

#: The cells' first budget for a disk, before the escape planner and the centre flood.
FIRST_DISK_CELLS = 20_000
#: The disk's last cells, unless the task's budget says otherwise: the paper's
#: disk hand opened to 0.85 θ̄ is proven caged at the second level (2.9 mm ×
#: 1.3°) with 14.3 M cells over both levels (1.4 GB resident).
DISK_CELLS = 16_000_000
#: RRT-Connect iterations of the disk's second escape search, unless the task's
#: budget gives iterations or cells.
DISK_PLANNER = 30_000
#: Runs the disk's second escape search splits its iterations into, each with
#: the next seed: the iterations RRT-Connect needs are heavy-tailed over seeds
#: (on the paper's disk hand opened to 0.75 θ̄ seeds 1–3 escape within 3.4–4.8 k
#: iterations, seed 0 not within 30 k), so restarts find what one long run misses.
DISK_RESTARTS = 3


@dataclass(frozen=True)
class Task:
    """What to decide: the object of ``problem`` at ``pose`` with the hand at θ̄.

    Attributes:
        problem: the hand and the object.
        theta: (L,) joint angles [rad].
        pose: the object's start pose.
        resolution: the finest cell edge [m] (or the planner's point motion
            between collision checks, for a ring that is not a torus).
        budget: cells and planner iterations (None fields: each prover's default).
        seed: of the escape planner's sampler.
        want_path: build (and re-check) escape paths; a bracket's tests need none.
        progress: called with lines of progress text, or None.
        collision: the escape planner's collision test (None: no planner).
    """

    problem: Problem
    theta: FloatArray
    pose: Pose
    resolution: float
    budget: budgets.Budget = field(default_factory=budgets.Budget)
    seed: int = 0
    want_path: bool = True
    progress: Callable[[str], None] | None = None
    collision: CollisionTest | None = None


class Prover(Protocol):
    """One method of proof."""

    @property
    def method(self) -> Method: ...

    @property
    def needs_collision(self) -> bool:
        """Whether it needs the task's collision test (it does not run without)."""

    def handles(self, problem: Problem) -> bool:
        """Whether the method applies to the problem's object."""

    def decide(self, task: Task) -> Proof: ...


def planner_resolution(problem: Problem) -> float:
    """The escape planner's ε [m]: half the finger radius (a finger of radius
    r_f ≥ 2ε cannot be jumped over, :mod:`.se3_escape`)."""
    return 0.5 * problem.hand.finger_radius


class _Handles:
    """A prover for the objects of ``kinds`` (types), which may need the collision test."""

    kinds: tuple[type, ...] = ()
    needs_collision = False

    def handles(self, problem: Problem) -> bool:
        return isinstance(problem.object, self.kinds)


@dataclass(frozen=True)
class CellProver(_Handles):
    """The cell decomposition (:mod:`.cells`), with at most ``limit`` cells, and
    ``cells`` when the task's budget leaves them to the prover."""

    limit: int | None = None
    cells: int = budgets.CELLS
    method = Method.CSPACE_CELLS

    def handles(self, problem: Problem) -> bool:
        return bounded(problem.object)

    def decide(self, task: Task) -> Proof:
        cells = task.budget.cells_or(self.cells)
        return prove_cells(task.problem, task.theta, task.pose,
                           budget=cells if self.limit is None else min(cells, self.limit),
                           resolution=task.resolution, progress=task.progress,
                           deadline=task.budget.deadline)


@dataclass(frozen=True)
class AdaptiveProver(_Handles):
    """The cells refined where the component leaks (:mod:`.adaptive`), with the
    whole cell budget."""

    method = Method.CSPACE_CELLS

    def handles(self, problem: Problem) -> bool:
        return bounded(problem.object)

    def decide(self, task: Task) -> Proof:
        return prove_adaptive(task.problem, task.theta, task.pose,
                              budget=task.budget.cells_or(budgets.CELLS),
                              resolution=task.resolution, progress=task.progress,
                              deadline=task.budget.deadline)


class VoxelProver(_Handles):
    """The sphere's voxel test (:mod:`.voxels`)."""

    method, kinds = Method.SPHERE_VOXELS, (Sphere,)

    def decide(self, task: Task) -> Proof:
        return prove_voxels(task.problem, task.theta, task.pose, resolution=task.resolution,
                            budget=task.budget.cells_or(budgets.VOXELS),
                            want_path=task.want_path, progress=task.progress)


class CentreFloodProver(_Handles):
    """The disk's centre flood (:mod:`.centre_flood`), with the task's cells,
    else the flood's own (:data:`~.budget.CENTRE_FLOOD_CELLS`)."""

    method, kinds = Method.CENTRE_FLOOD, (Disk,)

    def decide(self, task: Task) -> Proof:
        cells = task.budget.cells_or(budgets.CENTRE_FLOOD_CELLS)
        proof = prove_disk_cage(task.problem, task.theta, task.pose,
                                budget=budgets.Budget(cells, deadline=task.budget.deadline))
        if task.progress is not None:
            task.progress(f"centre flood: {proof.summary}")
        return proof


class LinkingProver(_Handles):
    """The torus' linking argument (:mod:`.linking`; another hand's:
    :mod:`.serial_linking`)."""

    method, kinds = Method.LINKING, (Torus,)

    def decide(self, task: Task) -> Proof:
        # The paper's two-fingered hand has its own loop (palm segment, virtual tip
        # segment); any other hand's loop runs through two fingers and the palm face.
        if isinstance(task.problem.hand, Hand):
            return prove_linking(task.problem, task.theta, task.pose)
        return prove_serial_linking(task.problem, task.theta, task.pose)


@dataclass(frozen=True)
class PlannerProver(_Handles):
    """The SE(3) escape planner (:mod:`.se3_escape`): as a ``try`` for an escape
    its own resolution (:func:`planner_resolution`) and default iterations;
    as a ``search`` that resolution and the task's iterations, else ``search``
    of them when the task leaves the cells to the provers too (a caller who
    bounds the cells gets the try's iterations); else the task's resolution
    and iterations. The proof of ``restarts`` runs counts them all
    (:func:`.se3_escape.restarted`)."""

    try_: bool = False
    search: int | None = None
    restarts: int = 1
    method, kinds, needs_collision = Method.SE3_RRT_CONNECT, (Disk, SweptCircleRing), True

    def decide(self, task: Task) -> Proof:
        assert task.collision is not None
        problem = task.problem
        own = self.try_ or self.search is not None
        resolution = planner_resolution(problem) if own else task.resolution
        searched = self.search if self.search and task.budget.cells is None else None
        iterations = (budgets.PLANNER if self.try_
                      else task.budget.planner_or(searched or budgets.PLANNER))
        # The search's own iterations are split into restarts (DISK_RESTARTS);
        # iterations the caller gives are one run.
        runs = self.restarts if searched and task.budget.planner is None else 1
        proofs: list[Proof] = []
        for run in range(runs):
            proofs.append(plan_escape(problem.hand, problem.hand.check_theta(task.theta),
                                      problem.object, task.pose, resolution=resolution,
                                      budget=iterations // runs, collision=task.collision,
                                      seed=task.seed + run, progress=task.progress,
                                      deadline=task.budget.deadline))
            # Another seed helps only a search that ran through its iterations.
            if proofs[-1].reason is not Reason.NOT_FOUND:
                break
        return restarted(proofs)


#: The disk cascade's last cells (module docstring), which ``certify`` also
#: runs after an undecided centre flood (:mod:`cageopt.certificate`).
LAST_DISK_CELLS = CellProver(cells=DISK_CELLS)

#: A step's condition on the attempts so far.
Condition = Callable[[Task, Sequence[Proof]], bool]


def _always(task: Task, attempts: Sequence[Proof]) -> bool:
    return True


def _last_cells(attempts: Sequence[Proof]) -> Proof | None:
    return next((p for p in reversed(attempts) if p.method is Method.CSPACE_CELLS), None)


def cells_undecided(task: Task, attempts: Sequence[Proof]) -> bool:
    """The cells ran out of budget or resolution (not a colliding start)."""
    cells = _last_cells(attempts)
    return cells is not None and cells.reason in (Reason.BUDGET, Reason.RESOLUTION)


def unknown(task: Task, attempts: Sequence[Proof]) -> bool:
    return bool(attempts) and attempts[-1].verdict is Verdict.UNKNOWN


def _second_proof_failed(task: Task, attempts: Sequence[Proof]) -> bool:
    """The cells ran out of budget or resolution, and what ran after them is unknown."""
    return cells_undecided(task, attempts) and unknown(task, attempts)


def _first_cells_ran_out(task: Task, attempts: Sequence[Proof]) -> bool:
    """The disk's first cells ran out of their budget, and the whole one is larger."""
    cells = _last_cells(attempts)
    return (cells is not None and cells.reason is Reason.BUDGET
            and FIRST_DISK_CELLS < task.budget.cells_or(DISK_CELLS))


@dataclass(frozen=True)
class Step:
    """A prover of a cascade, run when ``when`` holds; a ``principal`` step's
    proof is the answer when nothing decides."""

    prover: Prover
    when: Condition = _always
    principal: bool = False


#: The cascade of each object kind (module docstring).
CASCADES: dict[str, tuple[Step, ...]] = {
    "sphere": (Step(CellProver(), principal=True),
               Step(AdaptiveProver(), cells_undecided, principal=True),
               Step(VoxelProver(), unknown)),
    "disk": (Step(CellProver(FIRST_DISK_CELLS), principal=True),
             Step(PlannerProver(try_=True), cells_undecided),
             Step(CentreFloodProver(), cells_undecided),
             Step(PlannerProver(search=DISK_PLANNER, restarts=DISK_RESTARTS), _second_proof_failed),
             Step(LAST_DISK_CELLS, _first_cells_ran_out, principal=True)),
    "torus": (Step(LinkingProver()), Step(CellProver(), principal=True),
              Step(PlannerProver(try_=True), cells_undecided)),
    "ring": (Step(PlannerProver(), principal=True),),
}


def register(kind_name: str, steps: tuple[Step, ...]) -> None:
    """The cascade of an object kind whose provers need more than the model and
    numpy (a mesh's, registered by :mod:`cageopt.verify`)."""
    CASCADES[kind_name] = steps


def kind(problem: Problem) -> str:
    """The cascade an object goes to: ``"torus"`` for a torus ring, else its shape."""
    return "torus" if isinstance(problem.object, Torus) else problem.object.shape


@dataclass(frozen=True)
class Outcome:
    """Every attempt of a cascade, in order, and, when Ctrl-C ended it outside a
    prover's own guard, the method that was running (``stopped_in``; the
    cascade itself, between provers: None, with ``stopped``)."""

    attempts: tuple[Proof, ...]
    principal: tuple[bool, ...]
    stopped: bool = False
    stopped_in: Method | None = None

    @property
    def proof(self) -> Proof | None:
        """The deciding attempt, else the last principal one (None when none ran)."""
        decided = [p for p in self.attempts if p.verdict.decided]
        if decided:
            return decided[0]
        chosen = [p for p, main in zip(self.attempts, self.principal, strict=True) if main]
        return chosen[-1] if chosen else (self.attempts[-1] if self.attempts else None)

    @property
    def interrupted(self) -> bool:
        return self.stopped or any(p.interrupted for p in self.attempts)

    @property
    def interrupted_method(self) -> Method | None:
        """The method Ctrl-C stopped (None when it stopped between provers, or not at all)."""
        stopped = [p.method for p in self.attempts if p.interrupted]
        return stopped[0] if stopped else self.stopped_in

    @property
    def verdict(self) -> Verdict:
        if self.interrupted:
            return Verdict.INTERRUPTED
        proof = self.proof
        return Verdict.UNKNOWN if proof is None else proof.verdict


def handled(problem: Problem) -> bool:
    """Whether a cascade knows the problem's object."""
    return kind(problem) in CASCADES


def decide(task: Task) -> Outcome:
    """Run the cascade of the task's object kind (module docstring)."""
    attempts: list[Proof] = []
    principal: list[bool] = []
    running: Method | None = None
    try:
        for step in CASCADES[kind(task.problem)]:
            prover = step.prover
            if not (step.when(task, attempts) and prover.handles(task.problem)
                    and (task.collision is not None or not prover.needs_collision)):
                continue
            running = prover.method
            with progress.step(prover.method.value):
                proof = prover.decide(task)
            running = None
            attempts.append(proof)
            principal.append(step.principal)
            if proof.verdict.decided or proof.interrupted:
                break
    except KeyboardInterrupt:
        return Outcome(tuple(attempts), tuple(principal), True, running)
    return Outcome(tuple(attempts), tuple(principal))


def resized(task: Task, problem: Problem) -> Task:
    """The task for another problem (a resized object), without its path and progress."""
    return replace(task, problem=problem, want_path=False, progress=None)


__all__ = ["CASCADES", "DISK_CELLS", "DISK_PLANNER", "DISK_RESTARTS", "FIRST_DISK_CELLS",
           "LAST_DISK_CELLS",
           "AdaptiveProver", "CellProver", "CentreFloodProver", "LinkingProver", "Outcome",
           "PlannerProver", "Prover", "Step", "Task", "VoxelProver",
           "cells_undecided", "decide", "handled", "kind", "planner_resolution", "register",
           "resized", "unknown"]
