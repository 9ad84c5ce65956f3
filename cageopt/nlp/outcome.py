"""The numbers in and out of one NLP solve, and the solvers' status words.

* :class:`ProgramParameters` — the geometry of one design, as the CasADi
  parameter vector;
* :class:`SolveOutcome` — one solve's result;
* :class:`SolverStatus` with the explicit maps :data:`SQP_STATUS` and
  :data:`IPOPT_STATUS` from each solver's own ``return_status`` word;
* the options both solvers are built with (:mod:`.program`).

Nothing here imports CasADi: the data types are shared with
:mod:`cageopt.synthesis` and :mod:`cageopt.formulation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from cageopt._validate import FloatArray

#: Strictness margin for inequalities that must hold strictly when certified [m].
STRICT = 1e-5

#: Kept on the paper's conditions outside the margin (eq. 15's thick-finger
#: form), which the certificate needs ≥ 0: SQP ends within ``tol_pr`` (1e-9) of
#: its rows, possibly on the wrong side [m].
PAD = 1e-8

#: Constraint families (besides the paper's conditions) that can be relaxed to
#: find which one makes a problem infeasible.
RELAXABLE = ("enclosure", "clearance", "self_collision")

#: Cost of one metre of elastic slack, against one metre of margin: well above
#: the multipliers of these families at a max-margin cage (O(1)), so the
#: penalty is exact there.
ELASTIC_PENALTY = 100.0

#: A converged solution with an elastic slack above this is infeasible [m].
ELASTIC_TOL = 1e-9



class SolverStatus(StrEnum):
    """Outcome of one NLP solve, independent of the solver used."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    ERROR = "error"

    @property
    def converged(self) -> bool:
        return self in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE)


#: IPOPT's ``return_status`` strings → :class:`SolverStatus` (explicit, total:
#: anything unlisted is an error).
IPOPT_STATUS: dict[str, SolverStatus] = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Solved_To_Acceptable_Level": SolverStatus.OPTIMAL_INACCURATE,
    "Feasible_Point_Found": SolverStatus.OPTIMAL_INACCURATE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Search_Direction_Becomes_Too_Small": SolverStatus.ERROR,
    "Diverging_Iterates": SolverStatus.ERROR,
    "Restoration_Failed": SolverStatus.ERROR,
    "Error_In_Step_Computation": SolverStatus.ERROR,
    "Invalid_Number_Detected": SolverStatus.ERROR,
    "Not_Enough_Degrees_Of_Freedom": SolverStatus.ERROR,
    "Invalid_Problem_Definition": SolverStatus.ERROR,
    "User_Requested_Stop": SolverStatus.ERROR,
}

#: sqpmethod's ``return_status`` strings → :class:`SolverStatus`. Only a met
#: KKT tolerance counts as converged: "search direction too small" leaves the
#: point unproven, so it counts as not converged.
SQP_STATUS: dict[str, SolverStatus] = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Maximum_Iterations_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Search_Direction_Becomes_Too_Small": SolverStatus.ERROR,
    "Non_Regular_Sensitivities": SolverStatus.ERROR,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "User_Requested_Stop": SolverStatus.ERROR,
}

STATUS_MAPS = {"sqp": SQP_STATUS, "ipopt": IPOPT_STATUS}

#: The solvers a program can be solved with (see the module docstring).
METHODS = tuple(STATUS_MAPS)

# The elastic slacks keep the QPs of those families feasible. A QP that DAQP
# still fails on (at degenerate points) is not raised: CasADi would print its data on
# every raise; its step is judged by the NLP's own residuals and at worst ends
# in a non-converged status. DAQP's own feasibility tolerance (1e-6 by
# default) would stall the SQP at 3e-7 infeasibility, short of ``tol_pr``.
SQP_OPTIONS: dict[str, Any] = {
    "qpsol": "daqp",
    "qpsol_options": {"error_on_fail": False, "daqp": {"primal_tol": 1e-12, "dual_tol": 1e-12}},
    "hessian_approximation": "limited-memory",
    "max_iter": 100,
    "tol_pr": 1e-9,
    "tol_du": 1e-6,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "print_time": 0,
    "error_on_fail": False,
    "show_eval_warnings": False,  # NaNs after a failed QP end in a non-converged status
}

#: The polish stage's SQP (:meth:`~cageopt.nlp.program.CageProgram.polish`):
#: from a max-margin optimum, at most one backtrack of the line search (a step
#: it rejects once is then taken; the merit decides the next one) and 20
#: L-BFGS pairs instead of 10. On the paper's ring (whose polish maximises
#: the clearance with the fingertips held together) that is 21 iterations
#: instead of 53, to the same clearance to 1e-9 m; on the sphere and disk
#: (clearance binding) 2 as before. The margin solves keep
#: :data:`SQP_OPTIONS`: there fewer backtracks change which optimum a start
#: reaches.
POLISH_OPTIONS: dict[str, Any] = {**SQP_OPTIONS, "max_iter_ls": 1, "lbfgs_memory": 20}

IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": 0,
    "ipopt.max_iter": 200,
    "ipopt.tol": 1e-9,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.mu_strategy": "adaptive",
}


@dataclass(frozen=True)
class ProgramParameters:
    """The numbers one solve needs (the geometry of one design).

    Attributes:
        link_lengths: (L,) [m].
        palm_radius: R_p [m].
        finger_radius: r_f [m].
        size: object's defining size [m] (radius, or ring tube radius).
        clearance: smallest object–hand distance to keep [m].
        ring_core_radius: radius of a ring's core circle [m] (0 otherwise).
        ring_direction: (2,) unit crossing direction e in the hand's (x, z) plane.
        relax: (3,) slack given to the :data:`RELAXABLE` families [m] (0: none).
    """

    link_lengths: FloatArray
    palm_radius: float
    finger_radius: float
    size: float
    clearance: float
    ring_core_radius: float = 0.0
    ring_direction: FloatArray = field(default_factory=lambda: np.array([0.0, 1.0]))
    relax: FloatArray = field(default_factory=lambda: np.zeros(len(RELAXABLE)))

    def vector(self, polish: bool = False) -> FloatArray:
        """The CasADi parameter vector; ``polish`` switches the objective from
        the margin to the extra clearance."""
        return np.concatenate([
            self.link_lengths,
            [self.palm_radius, self.finger_radius, self.size, self.clearance,
             self.ring_core_radius],
            self.ring_direction,
            self.relax,
            [0.0, 1.0] if polish else [1.0, 0.0],
        ])


@dataclass(frozen=True)
class SolveOutcome:
    """One NLP solve.

    Attributes:
        status: normalised solver status; ``solver_status`` is the solver's own word.
        solver: the method used, one of :data:`METHODS`.
        iterations: solver iterations.
        time_s: wall time of the solve [s].
        theta: (L,) joint angles [rad], clipped to the bounds of the solve.
        margin: the optimal t [m] (the certificate recomputes it).
        placement: (1,) height h [m] (sphere, disk) or (2,) core centre (c_x, c_z) [m] (ring).
    """

    status: SolverStatus
    solver_status: str
    solver: str
    iterations: int
    time_s: float
    theta: FloatArray
    margin: float
    placement: FloatArray
    x: FloatArray
