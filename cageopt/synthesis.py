"""Max-margin cage synthesis: multi-start SQP (IPOPT as fallback), polish,
independent certificate.

``synthesize(problem)`` solves the program of :mod:`cageopt.nlp` from several
deterministic starts with the fast SQP method, stopping early when a start
reaches the margin's upper bound (the object's size) or, by default, when a
second start reaches the best positive margin so far (:data:`STRATEGIES`); when
the starts so far give no certified cage the remaining ones are solved after
all, so the early stop can only miss a better optimum that one later start
alone reaches (``benchmarks/synthesis_equivalence.py``). Only when that yields
no certified cage, and some SQP start either did not converge or converged to
a positive margin, are the same starts solved again with IPOPT (more robust
from poor starts, and its infeasibility report drives the "no cage"
diagnosis). When every converged SQP optimum has a margin ≤ 0, IPOPT is
skipped: on 2,100 random designs it never found a cage there
(``benchmarks/fallback_study.py``).
It tries the converged ones in order of margin, polishes each one tried (most
clearance at that margin) and reports a cage only when :func:`cageopt.certify`
— which recomputes every requirement with numpy and exact or fcl distances —
accepts it. When no cage is found it says why: the paper's conditions cannot
hold (the object is too small for the hand), or one constraint family makes
the program infeasible (found by relaxing each, with IPOPT unless SQP alone
was asked for).
Both solvers are local: "no cage" means none was found from these starts.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from cageopt import progress as report
from cageopt._validate import (
    FloatArray,
    boolean,
    choice,
    instance,
    integer,
    nonnegative_float,
    optional_callable,
    positive_float,
)
from cageopt.candidates import DISK_PROOF_ATTEMPTS, CandidateCertifier
from cageopt.capture import MARGIN_TOLERANCE, Prefer
from cageopt.capture_choice import choose_by_capture
from cageopt.certificate import Certificate, certify
from cageopt.errors import ProblemError
from cageopt.formulation import Formulation, formulate
from cageopt.geometry.tolerances import SAFETY
from cageopt.hints import unit_hints
from cageopt.nlp import CageProgram, SolveOutcome, SolverStatus, cage_program
from cageopt.nlp.outcome import METHODS, RELAXABLE
from cageopt.objects import Pose, as_pose
from cageopt.problem import Problem
from cageopt.proofs.budget import PROOF_SECONDS
from cageopt.synthesis_result import StartRecord, Status, SynthesisResult

#: ``synthesize``'s ``solver`` choices: "auto" (SQP, then IPOPT) or one method.
SOLVERS = ("auto", *METHODS)

#: When ``solver="auto"`` falls back to IPOPT: "uncertified" — whenever SQP
#: yields no certified cage; "promising" — as that, except when every converged
#: SQP optimum has a margin ≤ the safety margin (then SQP's "no cage" stands).
FALLBACKS = ("uncertified", "promising")

#: ``synthesize``'s ``strategy`` choices. "fast": the starts stop once two
#: converged starts agree on the best margin (> the safety margin, within
#: :data:`AGREE`) or one reaches the margin's upper bound, and SQP polishes
#: with :data:`cageopt.nlp.outcome.POLISH_OPTIONS`; "exhaustive": every start
#: unless one reaches the upper bound, and the polish by the margin solves' SQP.
STRATEGIES = ("fast", "exhaustive")

#: A margin within this of the object's size [m] reached the bound; two
#: margins within this of each other agree [m].
AGREE = 1e-8
_RELAXED = 10.0  # slack that disables a constraint family, in units of the hand's reach


def synthesize(
    problem: Problem,
    *,
    starts: int = 8,
    seed: int = 0,
    polish: bool = True,
    warm_start: tuple[FloatArray, Pose] | None = None,
    progress: Callable[[int, int], None] | None = None,
    solver: str = "auto",
    fallback: str = "promising",
    strategy: str = "fast",
    disk_proof_attempts: int | None = DISK_PROOF_ATTEMPTS,
    margin_tolerance: float | None = MARGIN_TOLERANCE,
    prefer: str = Prefer.OPENING,
    proof_time_limit: float = PROOF_SECONDS,
) -> SynthesisResult:
    """The certified max-margin cage of ``problem``.

    Args:
        problem: hand, object and (optionally) the object's fixed pose.
        starts: number of multi-starts (start 0 is the joint-limit midpoint,
            the others uniform in the joint limits from ``seed``); may be 0
            with a ``warm_start`` (then only the warm start is solved).
        seed: seed of the random starts; the same seed gives the same answer.
        polish: after maximising the margin, maximise the clearance with the
            margin held (a more robust cage at the same margin).
        warm_start: (θ̄ [rad], pose) of a neighbouring design, tried first.
        progress: called as ``progress(done, total)`` after every start.
        solver: ``"auto"`` (SQP, and IPOPT when SQP yields no certified
            cage; see ``fallback``), ``"sqp"`` or ``"ipopt"`` (that method only).
        fallback: when ``"auto"`` runs IPOPT, one of :data:`FALLBACKS`
            (default ``"promising"``: not when every converged SQP optimum has
            margin ≤ 0).
        strategy: one of :data:`STRATEGIES` (default ``"fast"``: stop the
            starts when two agree on the best margin; ``"exhaustive"``: solve
            every start, as before).
        disk_proof_attempts: disks: once this many candidates had a disk
            proof that ran out of cells, the later ones are not proven (and so
            not caged; see :data:`cageopt.candidates.DISK_PROOF_ATTEMPTS`).
            None: no limit (a point whose proof failed is still not proven again).
        proof_time_limit: disks: the deadline of each candidate's disk proof [s]
            (the centre flood, then the cells after an undecided flood;
            :mod:`cageopt.candidates`); a proof still running then is
            ``out_of_time``, never caged.
        margin_tolerance: the second objective (:mod:`cageopt.capture`): among
            the certified cages whose margin is at least (1 − this) × the best,
            the one with the largest proven capture region (translation, then
            rotation); every start is then solved (each takes milliseconds), so
            that the optima the starts reach are compared. None: the max-margin
            cage alone, and ``strategy`` decides when the starts stop.
        prefer: which cage within the tolerance (:class:`~cageopt.capture.Prefer`):
            ``"opening"`` (default: the smallest proven opening threshold, ties
            by the capture) or ``"capture"`` (the largest proven capture).

    An argument of the wrong type or value is a ProblemError naming it.
    """
    warm_start = _check_arguments(problem, starts, seed, polish, warm_start, progress, solver,
                                  fallback, strategy, disk_proof_attempts)
    proof_time_limit = positive_float("proof_time_limit", proof_time_limit)
    if margin_tolerance is not None and not 0.0 <= nonnegative_float(
            "margin_tolerance", margin_tolerance) < 1.0:
        raise ProblemError("margin_tolerance", f"must be in [0, 1), got {margin_tolerance!r}")
    preference = Prefer(choice("prefer", prefer, tuple(Prefer)))
    result = _search(problem, starts=starts, seed=seed, polish=polish, warm_start=warm_start,
                     progress=progress, solver=solver, fallback=fallback, strategy=strategy,
                     disk_proof_attempts=disk_proof_attempts, proof_time_limit=proof_time_limit,
                     objective=None if margin_tolerance is None else (margin_tolerance, preference))
    if result.caged:
        return result
    return replace(result, hints=unit_hints(problem, pose=problem.fixed_pose))


def _search(problem: Problem, *, starts: int, seed: int, polish: bool,
            warm_start: tuple[FloatArray, Pose] | None,
            progress: Callable[[int, int], None] | None, solver: str, fallback: str,
            strategy: str, disk_proof_attempts: int | None, proof_time_limit: float,
            objective: tuple[float, Prefer] | None) -> SynthesisResult:
    """:func:`synthesize`, its arguments checked."""
    methods = METHODS if solver == "auto" else (solver,)
    started = time.perf_counter()
    formulation = formulate(problem)
    program = cage_program(problem.object.shape, problem.hand.fingers, problem.hand.links)
    guesses = initial_guesses(formulation, starts, seed, warm_start)

    certified: dict[tuple[str, int], Certificate] = {}  # (solver, start) → its verdict
    verdicts = CandidateCertifier(problem, formulation, disk_proof_attempts, proof_time_limit)
    # Starts until the best margin cannot be beaten (it is the object's size, an
    # upper bound of every condition's residual) or, "fast", two starts agree on it.
    settled = (None if objective is not None
               else _settled_at(problem.object.size, agree=strategy == "fast"))
    polishing = None if not polish else "polish" if strategy == "fast" else "margin"
    first, interrupted = _solve_starts(program, formulation, guesses, methods[0], progress,
                                       settled)
    best, polish_record = _first_cage(formulation, program, first, methods,
                                      polishing, verdicts, certified)
    if best is None and not interrupted and len(first) < len(guesses):
        # No certified cage among them: the remaining starts after all.
        rest, interrupted = _solve_starts(program, formulation, guesses[len(first):],
                                          methods[0], progress, None, done=len(first))
        first += rest
        best, rest_polish = _first_cage(formulation, program, rest, methods,
                                        polishing, verdicts, certified)
        polish_record = rest_polish or polish_record
    outcomes = list(first)
    if (best is None and len(methods) > 1 and not interrupted
            and _falls_back(first, fallback)):
        # No certified cage from SQP: IPOPT from the same starts decides (it can
        # find what SQP missed, and its infeasibility report drives the diagnosis).
        second, interrupted = _solve_starts(program, formulation, guesses, methods[1], progress)
        outcomes += second
        best, fallback_polish = _first_cage(formulation, program, second,
                                            methods[1:], polishing, verdicts, certified)
        polish_record = fallback_polish or polish_record
    guesses = guesses[:max(len(first), 1)]  # the starts that ran (all, unless Ctrl-C)
    run = (started, interrupted, verdicts.proofs_skipped)

    records = tuple(_record(i, o, None if (o.solver, i) not in certified
                            else certified[o.solver, i].caged) for i, o in outcomes)
    if best is not None:
        certificate, chosen = best[1], None
        if objective is not None and not interrupted:
            certificate, chosen = choose_by_capture(
                outcomes, best, partial(_polished, program, formulation, methods, polishing),
                verdicts, objective, AGREE)
            run = (started, chosen.interrupted, verdicts.proofs_skipped)
        return replace(_result(Status.CAGED, certificate, formulation, records, polish_record,
                               run, blocking=None), capture_choice=chosen)

    ranked = sorted(((i, o) for i, o in outcomes if o.status.converged),
                    key=lambda item: -item[1].margin)
    converged = [o for _, o in ranked]
    if any(o.margin > SAFETY for o in converged):
        index, top = ranked[0]  # tried (and refused) by _first_cage
        return _result(Status.NOT_CERTIFIED, certified[top.solver, index], formulation,
                       records, polish_record, run, blocking=None)
    if converged:  # every optimum has t ≤ 0: the conditions cannot hold
        certificate = certify(problem, converged[0].theta,  # (margin ≤ 0: no proof)
                              formulation.pose(converged[0].placement), prove=False)
        limits = [name for name in _binding(certificate, formulation) if name.startswith("theta")]
        why = (f"within the joint limits ({', '.join(limits)} binding)" if limits
               else "the object is too small for this hand")
        return _result(Status.NO_CAGE, certificate, formulation, records, None, run,
                       blocking=f"sufficient conditions ({certificate.binding}, best margin "
                       f"{certificate.margin:.4g} m): {why}")
    family = _blocking_family(program, formulation, guesses, methods[-1])
    if any(o.status is SolverStatus.INFEASIBLE for _, o in outcomes):
        return _result(Status.NO_CAGE, None, formulation, records, None, run, blocking=family)
    # No start converged: not a proof of infeasibility, but say which family,
    # once relaxed, lets the program converge.
    return _result(Status.SOLVER_FAILED, None, formulation, records, None, run,
                   blocking=f"likely {family} (the program converges once it is relaxed)")


def _check_arguments(problem: Any, starts: Any, seed: Any, polish: Any, warm_start: Any,
                     progress: Any, solver: Any, fallback: Any, strategy: Any,
                     disk_proof_attempts: Any) -> tuple[FloatArray, Pose] | None:
    """Refuse an argument of :func:`synthesize` of the wrong type or value (a
    ProblemError naming it); returns the warm start with its pose as a Pose."""
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if warm_start is not None:
        if not isinstance(warm_start, tuple | list) or len(warm_start) != 2:
            raise ProblemError("warm_start", "expected a (theta, pose) pair or None")
        pose = as_pose(warm_start[1], "warm_start[1]")
        if pose is None:
            raise ProblemError("warm_start[1]", "expected a Pose or a (position, quaternion) pair")
        warm_start = (problem.hand.check_theta(warm_start[0], "warm_start[0]"), pose)
    if integer("starts", starts, minimum=0) < (0 if warm_start is not None else 1):
        raise ProblemError("starts", f"must be >= 1 (>= 0 with a warm start), got {starts}")
    integer("seed", seed, minimum=0)
    boolean("polish", polish)
    optional_callable("progress", progress)
    choice("solver", solver, SOLVERS)
    choice("strategy", strategy, STRATEGIES)
    choice("fallback", fallback, FALLBACKS)
    if disk_proof_attempts is not None:
        integer("disk_proof_attempts", disk_proof_attempts, minimum=0)
    return warm_start


def _falls_back(outcomes: list[tuple[int, SolveOutcome]], fallback: str) -> bool:
    """Whether SQP's uncertified ``outcomes`` go to IPOPT under ``fallback``."""
    if fallback == "uncertified":
        return True
    converged = [o.margin for _, o in outcomes if o.status.converged]
    return not converged or max(converged) > SAFETY


def _settled_at(size: float, agree: bool
                ) -> Callable[[list[tuple[int, SolveOutcome]]], bool]:
    """Whether the starts so far need no successor: a converged start reached
    a margin of ``size`` [m], which no start can beat (every in-margin residual
    is the object's defining size minus a length ≥ 0), e.g. a ring whose
    fingertips meet (eq. 18); or, with ``agree``, two converged starts reached
    the best positive margin so far (within :data:`AGREE`). The latter is a
    heuristic: a better optimum that only a later start reaches is missed (1
    of the 90 designs of ``benchmarks/synthesis_equivalence.py``, by 0.2 %).
    When the starts so far give no certified cage the rest run anyway."""
    def settled(outcomes: list[tuple[int, SolveOutcome]]) -> bool:
        margins = [o.margin for _, o in outcomes if o.status.converged]
        if not margins:
            return False
        best = max(margins)
        if best >= size - AGREE:
            return True
        return agree and best > SAFETY and sum(m >= best - AGREE for m in margins) >= 2
    return settled


def _solve_starts(program: CageProgram, formulation: Formulation,
                  guesses: list[tuple[int, FloatArray, FloatArray]], method: str,
                  progress: Callable[[int, int], None] | None,
                  settled: Callable[[list[tuple[int, SolveOutcome]]], bool] | None = None,
                  done: int = 0) -> tuple[list[tuple[int, SolveOutcome]], bool]:
    """Solve the starts with ``method`` in order, until ``settled`` says the
    ones so far are enough; on Ctrl-C keep the finished ones (the flag says
    so). ``done``: starts already solved (for ``progress``)."""
    outcomes: list[tuple[int, SolveOutcome]] = []
    total = done + len(guesses)
    try:
        for index, theta0, place0 in guesses:
            outcomes.append((index, program.solve(formulation.parameters, theta0, place0,
                                                  formulation.theta_bounds,
                                                  formulation.placement_bounds, method)))
            report.count(done + len(outcomes), total, f"{method} starts")
            if progress is not None:
                progress(done + len(outcomes), total)
            if settled is not None and settled(outcomes):
                if progress is not None:  # the last call says the work is done
                    progress(done + len(outcomes), done + len(outcomes))
                break
    except KeyboardInterrupt:
        return outcomes, True
    return outcomes, False


def _first_cage(formulation: Formulation, program: CageProgram,
                outcomes: list[tuple[int, SolveOutcome]], methods: tuple[str, ...],
                polish: str | None, verdicts: CandidateCertifier,
                certified: dict[tuple[str, int], Certificate]
                ) -> tuple[tuple[SolveOutcome, Certificate] | None, StartRecord | None]:
    """Try the converged ``outcomes`` with a positive margin, best first: polish
    each (with ``methods``; ``polish`` None: not, "margin": SQP with the margin
    solves' options), certify it (the unpolished point too, if the polished
    one fails, unless it repeats a failed disk proof: see
    :meth:`~cageopt.candidates.CandidateCertifier.certify_candidate`) and
    stop at the first certified cage.
    Records every verdict in ``certified``; returns (solution, certificate) or
    None, and the last polish."""
    polish_record: StartRecord | None = None
    ranked = sorted((o for o in outcomes if o[1].status.converged), key=lambda o: -o[1].margin)
    for rank, (index, outcome) in enumerate(ranked, 1):
        if outcome.margin <= SAFETY:
            break
        points = [outcome]
        if polish is not None:
            polished = _polish(program, formulation, outcome, methods, polish == "margin")
            polish_record = _record(-2, polished)
            if polished.status.converged:
                points.insert(0, polished)
        with report.step(f"certifying candidate {rank} (margin {outcome.margin:.4g} m)"):
            tried, certificate = verdicts.certify_candidate(points)
        certified[outcome.solver, index] = certificate
        if certificate.caged:
            return (tried, certificate), polish_record
    return None, polish_record


def _polished(program: CageProgram, formulation: Formulation, methods: tuple[str, ...],
              polish: str | None, outcome: SolveOutcome) -> SolveOutcome:
    """``outcome`` polished by the ``polish`` mode (None: as it is), or itself
    when no method converges."""
    if polish is None:
        return outcome
    polished = _polish(program, formulation, outcome, methods, polish == "margin")
    return polished if polished.status.converged else outcome


def _polish(program: CageProgram, formulation: Formulation, outcome: SolveOutcome,
            methods: tuple[str, ...], margin_solver: bool) -> SolveOutcome:
    """The polish stage with each method in turn until one converges."""
    polished = outcome
    for method in methods:
        polished = program.polish(formulation.parameters, outcome, formulation.theta_bounds,
                                  formulation.placement_bounds, method,
                                  margin_solver=margin_solver)
        if polished.status.converged:
            break
    return polished


def initial_guesses(formulation: Formulation, starts: int, seed: int,
                    warm_start: tuple[FloatArray, Pose] | None
                    ) -> list[tuple[int, FloatArray, FloatArray]]:
    """The ``starts`` starting points of the multi-start, in the order they are
    solved: (start index, θ̄ (n,) [rad], placement variables): the warm start
    (index −1, clipped into the bounds) when given, then the middle of the joint
    box, then uniform samples of it (``seed``)."""
    lower, upper = formulation.theta_bounds
    guesses = [(0, 0.5 * (lower + upper), formulation.placement_guess)] if starts else []
    if starts > 1:  # (a generator costs as much as the rest: a warm design has none)
        rng = np.random.default_rng(seed)
        for index in range(1, starts):
            guesses.append((index, rng.uniform(lower, upper), formulation.placement_guess))
    if warm_start is not None:
        theta, pose = warm_start
        place = np.clip(formulation.placement_of(pose), *formulation.placement_bounds)
        guesses.insert(0, (-1, np.clip(np.asarray(theta, float), lower, upper), place))
    return guesses


def _record(index: int, outcome: SolveOutcome, certified: bool | None = None) -> StartRecord:
    return StartRecord(index, outcome.solver, outcome.status, outcome.solver_status,
                       outcome.iterations, outcome.time_s, outcome.margin, certified)


def _binding(certificate: Certificate, formulation: Formulation, tol: float = 1e-6
             ) -> tuple[str, ...]:
    names = [name for name, value in certificate.conditions.items()
             if name != "eq7" and abs(value - certificate.margin) <= tol]
    lower, upper = formulation.theta_bounds
    for j, value in enumerate(certificate.theta):
        if value <= lower[j] + tol:
            names.append(f"theta{j + 1}_lower")
        elif value >= upper[j] - tol:
            names.append(f"theta{j + 1}_upper")
    required = formulation.parameters.clearance
    if certificate.clearance <= required + 1e-4:
        names.append("clearance")
    return tuple(names)


def _result(status: Status, certificate: Certificate | None, formulation: Formulation,
            records: tuple[StartRecord, ...], polish: StartRecord | None,
            run: tuple[float, bool, int], blocking: str | None) -> SynthesisResult:
    """The result; ``run``: (start time [s], interrupted, proofs skipped)."""
    started, interrupted, proofs_skipped = run
    return SynthesisResult(
        status=status,
        theta=None if certificate is None else certificate.theta,
        object_pose=None if certificate is None else certificate.object_pose,
        margin=float("nan") if certificate is None else certificate.margin,
        clearance=float("nan") if certificate is None else certificate.clearance,
        certificate=certificate,
        binding=() if certificate is None else _binding(certificate, formulation),
        blocking=blocking, starts=records, polish=polish,
        time_s=time.perf_counter() - started, interrupted=interrupted,
        proofs_skipped=proofs_skipped,
    )


def _blocking_family(program: CageProgram, formulation: Formulation,
                     guesses: list[tuple[int, FloatArray, FloatArray]], method: str) -> str:
    """The first constraint family whose relaxation makes the program feasible
    (solved with ``method``)."""
    base = formulation.parameters
    trials: list[tuple[str, Any]] = []
    for k, family in enumerate(RELAXABLE):
        relax = np.zeros(len(RELAXABLE))
        relax[k] = _RELAXED * (float(np.sum(base.link_lengths)) + base.palm_radius + base.size)
        trials.append((family, replace(base, relax=relax)))
    for family, parameters in trials:
        for _, theta0, place0 in guesses[:3]:
            outcome = program.solve(parameters, theta0, place0, formulation.theta_bounds,
                                    formulation.placement_bounds, method)
            if outcome.status.converged:
                return family
    wide = (np.full_like(formulation.theta_bounds[0], -np.pi),
            np.full_like(formulation.theta_bounds[1], np.pi))
    for _, theta0, place0 in guesses[:3]:
        if program.solve(base, theta0, place0, wide, formulation.placement_bounds,
                         method).status.converged:
            return "joint_limits"
    if formulation.placement_fixed:
        return "object placement (fixed by the problem)"
    return "several constraint families together"
