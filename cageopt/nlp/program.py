"""The max-margin caging NLP for one structure (shape, N, L), and its two solvers.

Two CasADi solvers share one program: ``"sqp"`` (CasADi's ``sqpmethod`` with
an L-BFGS Hessian and the dense active-set QP solver DAQP; about 40 µs per
iteration on these 15–40-variable programs) and ``"ipopt"`` (interior point;
about 5–10× slower per solve, dominated by IPOPT's fixed cost per call and per
iteration, but more robust from poor starts). :mod:`cageopt.synthesis` solves
with SQP and falls back to IPOPT only when SQP yields no certified cage.

Decision variables ``x = [θ̄ (L), t, s, placement, elastic slacks, separation
variables]``:

* ``t`` [m] — the caging margin (docs/reference.md), maximised;
* ``s`` [m] — extra clearance, 0 while the margin is maximised, then
  maximised at the optimal margin (the polish stage);
* elastic slacks [m] — one per :data:`RELAXABLE` family, added to its rows
  and penalised by :data:`ELASTIC_PENALTY`: with SQP they keep the QPs of
  those families feasible far from a cage (a converged point with a positive slack is a
  local minimum of infeasibility, reported infeasible); IPOPT fixes them at 0;
* placement — sphere/disk: the centre's height h on the palm axis; ring: the
  centre (c_x, c_z) of its core circle in the hand plane y = 0 (the core's
  plane is perpendicular to the hand plane, the crossing direction e is a
  parameter). A problem that fixes the position fixes these through bounds.
* separation variables — for every (hand body, object part) pair a unit
  normal (and an offset) of a separating line in the finger plane. Distance
  between convex sets ≥ D ⇔ some unit n separates them by D, so each
  clearance constraint is *exact* and smooth (no point–segment clamping).

Constraints (all ``g ≥ 0``, smooth; no max/abs/min):

* every branch of every paper condition: ``bound − branch − t ≥ 0`` for the
  size thresholds (eqs. 11, 12, 14, 16, 17, 18), ``bound − branch ≥ PAD`` for (15);
* enclosure — sphere/disk: the finger profile is star-shaped about the
  centre (every cage face has a non-negative solid angle seen from it, so the
  winding number is ≥ 1); ring: the hand loop is star-shaped about the inner
  crossing of the core with the hand plane and the outer crossing lies beyond
  every loop vertex along e (linking number ±1);
* clearance — object to every hand body ≥ ``clearance`` (a parameter that
  includes the certification tolerance);
* self-collision — joints 2 … L at radial distance ≥ k_N r_f
  (:func:`joint_radius_factor`: then no two fingers' capsules overlap except
  last links whose tips touch), fingertip at
  ρ ≥ −r_f (all tips then touch when they cross the axis; ρ ≥ 0 for the
  sphere), joints above the palm by r_f, and non-adjacent links of one finger
  separated by 2 r_f;
* joint limits as bounds.

For the sphere, the conditions use |ρ_j|; the program passes ρ_j and adds
ρ_j ≥ 0 (implied by the self-collision constraints), where the two agree.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from cageopt._validate import FloatArray
from cageopt.conditions import NEEDS_NONNEGATIVE_RADIAL, Profile, paper_conditions
from cageopt.hand import finger_profile
from cageopt.nlp.outcome import (
    ELASTIC_PENALTY,
    ELASTIC_TOL,
    IPOPT_OPTIONS,
    PAD,
    POLISH_OPTIONS,
    RELAXABLE,
    SQP_OPTIONS,
    STATUS_MAPS,
    STRICT,
    ProgramParameters,
    SolveOutcome,
    SolverStatus,
)

#: The CasADi functions of a program: its two solvers, the SQP of the polish
#: stage (:data:`POLISH_OPTIONS`) and the separators' first guess.
_FUNCTIONS = ("sqp", "ipopt", "polish", "guess")


@dataclass(frozen=True)
class _SymbolicHand:
    fingers: int
    link_lengths: Sequence[Any]
    palm_radius: Any
    finger_radius: Any


class _Constraints:
    """Collects ``expr ≥ 0`` rows, their family and name."""

    def __init__(self) -> None:
        self.rows: list[Any] = []
        self.family: list[str] = []
        self.name: list[str] = []

    def geq(self, expression: Any, family: str, name: str) -> None:
        self.rows.append(expression)
        self.family.append(family)
        self.name.append(name)


def _dot(a: Sequence[Any], b: Sequence[Any]) -> Any:
    return a[0] * b[0] + a[1] * b[1]


def _sub(a: Sequence[Any], b: Sequence[Any]) -> tuple[Any, Any]:
    return (a[0] - b[0], a[1] - b[1])


def _unit_guess(v: Sequence[Any]) -> list[Any]:
    norm = ca.sqrt(v[0] ** 2 + v[1] ** 2) + 1e-12
    return [v[0] / norm, v[1] / norm]


class CageProgram:
    """The NLP of one structure, built once; :meth:`solve` with new numbers.

    ``families`` and ``row_names`` label every constraint row (``g ≥ 0``), for
    inspecting a solve.
    """

    def __init__(self, shape: str, fingers: int, links: int) -> None:
        self.shape, self.fingers, self.links = shape, fingers, links
        p_lengths = ca.SX.sym("l", links)
        palm_radius, finger_radius = ca.SX.sym("R_p"), ca.SX.sym("r_f")
        size, clearance, core_radius = ca.SX.sym("size"), ca.SX.sym("c"), ca.SX.sym("R_core")
        direction, relax = ca.SX.sym("e", 2), ca.SX.sym("relax", len(RELAXABLE))
        weights = ca.SX.sym("w", 2)
        params = ca.vertcat(p_lengths, palm_radius, finger_radius, size, clearance, core_radius,
                            direction, relax, weights)
        # Elastic slacks, one per relaxable family: free (≥ 0, penalised) for
        # SQP so that every linearisation is a feasible QP far from a cage,
        # fixed at 0 for IPOPT. A solution with a positive slack is infeasible.
        elastic = ca.SX.sym("elastic", len(RELAXABLE))
        slack = dict(zip(RELAXABLE, ca.vertsplit(relax + elastic), strict=True))
        geometry = _SymbolicHand(fingers, ca.vertsplit(p_lengths), palm_radius, finger_radius)

        theta, margin = ca.SX.sym("theta", links), ca.SX.sym("t")
        # Extra clearance beyond the required one [m]: fixed at 0 while the
        # margin is maximised, then maximised itself with the margin held
        # (the "polish" stage), which picks the most robust of the max-margin
        # configurations.
        extra = ca.SX.sym("s")
        placement = ca.SX.sym("place", 2 if shape == "ring" else 1)
        rho, z = finger_profile(ca.vertsplit(theta), geometry, ca)
        joints = list(zip(rho, z, strict=True))
        cons = _Constraints()
        separation: list[Any] = []
        guesses: list[Any] = []
        offsets: list[bool] = []  # per separation variable: an offset (else a normal)

        def new_separator(name: str, with_offset: bool, guess: list[Any]) -> list[Any]:
            n = ca.SX.sym(name, 3 if with_offset else 2)
            separation.append(n)
            guesses.extend(guess)
            offsets.extend([False, False, True][:n.numel()])
            cons.geq(1.0 - n[0] ** 2 - n[1] ** 2, "separation", f"{name}_unit")
            return ca.vertsplit(n)

        def keep_apart(name: str, family: str, bodies: Sequence[Sequence[Any]],
                       others: Sequence[Sequence[Any]], gap: Any) -> None:
            """Convex hulls of ``bodies`` and ``others`` (2-D points) at least ``gap`` apart."""
            mid_a = [sum(p[k] for p in bodies) / len(bodies) for k in range(2)]
            mid_b = [sum(p[k] for p in others) / len(others) for k in range(2)]
            n_guess = _unit_guess(_sub(mid_a, mid_b))
            if len(others) == 1:  # a point: the line through it
                n = new_separator(name, False, n_guess)
                for k, p in enumerate(bodies):
                    cons.geq(_dot(n, _sub(p, others[0])) - gap + slack[family], family,
                             f"{name}_{k}")
                return
            offset_guess = ca.mmax(ca.vertcat(*[_dot(n_guess, q) for q in others]))
            n0, n1, beta = new_separator(name, True, [*n_guess, offset_guess])
            for k, p in enumerate(bodies):
                cons.geq(n0 * p[0] + n1 * p[1] - beta - gap + slack[family], family,
                         f"{name}_a{k}")
            for k, q in enumerate(others):
                cons.geq(beta - n0 * q[0] - n1 * q[1], family, f"{name}_b{k}")

        # The paper's sufficient conditions, each branch one smooth inequality.
        profile = Profile(rho, z, rho)  # radial = ρ, constrained ≥ 0 below
        for condition in paper_conditions(shape, profile, geometry, size, ca):
            for k, branch in enumerate(condition.branches):
                row = condition.bound - branch - (margin if condition.in_margin else PAD)
                cons.geq(row, "condition", f"{condition.name}_{k}")

        # Self-collision (and the sphere's ρ ≥ 0 domain).
        apart = joint_radius_factor(fingers) * finger_radius + STRICT
        for j in range(1, links):
            cons.geq(rho[j] - apart + slack["self_collision"], "self_collision", f"rho{j + 1}")
        # Fingertips may cross the axis while all of them still touch (|ρ| ≤ r_f):
        # then every pair of last links meets only where tips meet. The sphere's
        # conditions use |ρ|, so there the tip stays on its own side.
        if shape in NEEDS_NONNEGATIVE_RADIAL:
            cons.geq(rho[links], "self_collision", "rho_tip")
        else:
            cons.geq(rho[links] + finger_radius - STRICT, "self_collision", "rho_tip")
        for j in range(1, links + 1):
            cons.geq(z[j] - finger_radius - STRICT + slack["self_collision"], "self_collision",
                     f"z{j + 1}")
        for j in range(links):
            for k in range(j + 2, links):
                keep_apart(f"self_{j + 1}_{k + 1}", "self_collision",
                           [joints[j], joints[j + 1]], [joints[k], joints[k + 1]],
                           2.0 * finger_radius + STRICT)

        links_2d = [(joints[j], joints[j + 1]) for j in range(links)]
        required = clearance + extra  # every object-hand row keeps the polish's extra too
        if shape == "ring":
            self._ring(cons, keep_apart, joints, links_2d, placement, geometry, size, required,
                       core_radius, direction, slack)
        else:
            self._axis_object(cons, keep_apart, rho, z, links_2d, placement[0], geometry, size,
                              required, slack, shape)

        x = ca.vertcat(theta, margin, extra, placement, elastic, *separation)
        g = ca.vertcat(*cons.rows)
        self.families = tuple(cons.family)
        self.row_names = tuple(cons.name)
        self._n_place = placement.numel()
        self._offsets = np.array(offsets, dtype=bool)
        objective = -(weights[0] * margin + weights[1] * extra) + ELASTIC_PENALTY * ca.sum1(elastic)
        nlp = {"x": x, "p": params, "f": objective, "g": g}
        name = f"cage_{shape}_{fingers}_{links}"
        self._functions: dict[str, Any] = {
            "sqp": ca.nlpsol(f"{name}_sqp", "sqpmethod", nlp, SQP_OPTIONS),
            "ipopt": ca.nlpsol(f"{name}_ipopt", "ipopt", nlp, IPOPT_OPTIONS),
            "polish": ca.nlpsol(f"{name}_polish", "sqpmethod", nlp, POLISH_OPTIONS),
            "guess": ca.Function("guess", [theta, placement, params], [ca.vertcat(*guesses)]),
        }
        #: "built" here, or "cache" when loaded by :func:`cage_program`.
        self.origin = "built"

    def to_record(self) -> dict[str, Any]:
        """Everything a solve needs, as JSON-able data (CasADi's serialisation
        of the solvers), for :mod:`cageopt.nlp.cache`."""
        return {"families": list(self.families), "row_names": list(self.row_names),
                "n_place": self._n_place, "offsets": [bool(v) for v in self._offsets],
                "functions": {name: self._function(name).serialize() for name in _FUNCTIONS}}

    @classmethod
    def from_record(cls, shape: str, fingers: int, links: int,
                    record: dict[str, Any]) -> CageProgram:
        """The program of :meth:`to_record`; ``ValueError`` (or ``KeyError``,
        ``TypeError``) when the record is not one."""
        program = cls.__new__(cls)
        program.shape, program.fingers, program.links = shape, fingers, links
        program.families = tuple(str(v) for v in record["families"])
        program.row_names = tuple(str(v) for v in record["row_names"])
        program._n_place = int(record["n_place"])
        program._offsets = np.array(record["offsets"], dtype=bool)
        functions = record["functions"]
        if (len(program.families) != len(program.row_names) or program._n_place not in (1, 2)
                or sorted(functions) != sorted(_FUNCTIONS)
                or not all(isinstance(v, str) for v in functions.values())):
            raise ValueError("not a program record")
        # Solvers are deserialised on first use (IPOPT, the fallback, rarely is).
        program._functions = dict(functions)
        program.origin = "cache"
        program._function("sqp")  # fails here, not in a solve, on a damaged record
        return program

    def _function(self, name: str) -> Any:
        function = self._functions[name]
        if isinstance(function, str):
            try:
                function = self._functions[name] = ca.Function.deserialize(function)
            except RuntimeError as error:  # CasADi's own error for a bad string
                raise ValueError(f"cannot deserialise {name}: {error}") from None
        return function

    @staticmethod
    def _axis_object(cons: _Constraints, keep_apart: Any, rho: list[Any], z: list[Any],
                     links_2d: list[Any], height: Any, geometry: _SymbolicHand, size: Any,
                     clearance: Any, slack: dict[str, Any], shape: str) -> None:
        """Sphere or disk centred on the palm axis at ``height``."""
        links = len(links_2d)
        # Enclosure: every trapezoid's plane has the centre on its inner side,
        # i.e. the profile turns counter-clockwise about (0, h); tip cap above it.
        for j in range(links):
            turn = rho[j] * (z[j + 1] - height) - rho[j + 1] * (z[j] - height)
            cons.geq(turn / geometry.link_lengths[j] + slack["enclosure"], "enclosure",
                     f"star{j + 1}")
        cons.geq(z[links] - height + slack["enclosure"], "enclosure", "tip_above")
        if shape == "sphere":
            parts: list[tuple[Any, Any]] = [(0.0, height)]
            gap = size + geometry.finger_radius + clearance
            cons.geq(height - size - clearance + slack["clearance"], "clearance", "palm")
        else:  # the disk's diameter in the finger plane holds its points nearest the finger
            parts = [(-size, height), (size, height)]
            gap = geometry.finger_radius + clearance
            cons.geq(height - clearance + slack["clearance"], "clearance", "palm")
        for j, (a, b) in enumerate(links_2d):
            keep_apart(f"obj_link{j + 1}", "clearance", [a, b], parts, gap)

    @staticmethod
    def _ring(cons: _Constraints, keep_apart: Any, joints: list[Any], links_2d: list[Any],
              centre: Any, geometry: _SymbolicHand, tube_radius: Any, clearance: Any,
              core_radius: Any, direction: Any, slack: dict[str, Any]) -> None:
        """A ring whose core circle crosses the hand plane at c ∓ R e."""
        e = (direction[0], direction[1])
        c = (centre[0], centre[1])
        inner = (c[0] - core_radius * e[0], c[1] - core_radius * e[1])
        outer = (c[0] + core_radius * e[0], c[1] + core_radius * e[1])
        right = joints
        left = [(-p[0], p[1]) for p in joints]
        loop = right + left[::-1]  # counter-clockwise in (x, z); closes along the palm
        scale = geometry.link_lengths[0]
        for k in range(len(loop)):
            a, b = _sub(loop[k], inner), _sub(loop[(k + 1) % len(loop)], inner)
            cons.geq((a[0] * b[1] - a[1] * b[0]) / scale + slack["enclosure"], "enclosure",
                     f"loop{k}")
        for k, v in enumerate(loop):
            cons.geq(_dot(e, _sub(outer, v)) + slack["enclosure"], "enclosure", f"beyond{k}")
        segments = [("right", s) for s in links_2d] + [
            ("left", ((-a[0], a[1]), (-b[0], b[1]))) for a, b in links_2d]
        for label, crossing in (("in", inner), ("out", outer)):
            for k, (side, (a, b)) in enumerate(segments):
                keep_apart(f"{label}_{side}{k % len(links_2d) + 1}", "clearance", [a, b],
                           [crossing], tube_radius + geometry.finger_radius + clearance)
            keep_apart(f"{label}_palm", "clearance", [left[0], right[0]], [crossing],
                       tube_radius + clearance)

    def solve(
        self,
        parameters: ProgramParameters,
        theta0: FloatArray,
        placement0: FloatArray,
        theta_bounds: tuple[FloatArray, FloatArray],
        placement_bounds: tuple[FloatArray, FloatArray],
        method: str = "sqp",
    ) -> SolveOutcome:
        """Maximise the margin from one initial guess with ``method`` (one of
        :data:`METHODS`); never raises on non-convergence (the status says
        what happened)."""
        p = parameters.vector()
        separation0 = np.asarray(self._function("guess")(theta0, placement0, p)).ravel()
        x0 = np.concatenate([theta0, [0.0, 0.0], placement0, np.zeros(len(RELAXABLE)),
                             separation0])
        lbx, ubx = self._bounds(parameters, theta_bounds, placement_bounds, None, method)
        return self._run(method, x0, p, lbx, ubx)

    def polish(
        self,
        parameters: ProgramParameters,
        outcome: SolveOutcome,
        theta_bounds: tuple[FloatArray, FloatArray],
        placement_bounds: tuple[FloatArray, FloatArray],
        method: str = "sqp",
        margin_tolerance: float = 1e-7,
        margin_solver: bool = False,
    ) -> SolveOutcome:
        """From a max-margin solution, maximise the clearance while keeping the
        margin within ``margin_tolerance`` [m] of it. SQP polishes with its own
        options (:data:`POLISH_OPTIONS`); ``margin_solver=True`` uses the
        margin solves' SQP instead (the behaviour before them)."""
        lbx, ubx = self._bounds(parameters, theta_bounds, placement_bounds,
                                outcome.margin - margin_tolerance, method)
        x0 = np.array(outcome.x)
        x0[self.links + 1] = 0.0
        function = "polish" if method == "sqp" and not margin_solver else method
        return self._run(method, x0, parameters.vector(polish=True), lbx, ubx, function)

    def _bounds(self, parameters: ProgramParameters,
                theta_bounds: tuple[FloatArray, FloatArray],
                placement_bounds: tuple[FloatArray, FloatArray], polish: float | None,
                method: str) -> tuple[FloatArray, FloatArray]:
        """Variable bounds. Besides the joint limits and the placement, boxes
        that no optimum reaches keep every QP of the SQP bounded: every branch
        of every condition is a length within the hand, so t ≥ size − 2·reach is
        always attainable and t ≤ size always holds (the boxes are at −4·reach
        and 2·size); normals are unit vectors and offsets are projections of
        points within reach. ``polish`` is the
        margin floor of the polish stage (None: maximise the margin)."""
        reach = (float(np.sum(parameters.link_lengths)) + parameters.palm_radius
                 + parameters.size + parameters.ring_core_radius + parameters.clearance)
        box = np.where(self._offsets, 4.0 * reach, 2.0)
        margin_low, extra_high = (-4.0 * reach, 0.0) if polish is None else (polish, 4.0 * reach)
        elastic = np.full(len(RELAXABLE), 4.0 * reach if method == "sqp" else 0.0)
        lbx = np.concatenate([theta_bounds[0], [margin_low, 0.0], placement_bounds[0],
                              np.zeros(len(RELAXABLE)), -box])
        ubx = np.concatenate([theta_bounds[1], [2.0 * parameters.size, extra_high],
                              placement_bounds[1], elastic, box])
        return lbx, ubx

    def _run(self, method: str, x0: FloatArray, p: FloatArray, lbx: FloatArray,
             ubx: FloatArray, function: str | None = None) -> SolveOutcome:
        links, solver = self.links, self._function(function or method)
        started = time.perf_counter()
        try:
            solution = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=np.inf)
            stats = solver.stats()
            word = str(stats.get("return_status", "unknown"))
            iterations = int(stats.get("iter_count", 0))
            x = np.asarray(solution["x"]).ravel()
        except RuntimeError as error:  # CasADi raises on evaluation or QP failures
            word, iterations, x = f"exception: {error}".splitlines()[0], 0, x0
        except SystemError as error:  # Ctrl-C inside CasADi's conversion to numpy
            if isinstance(error.__cause__ or error.__context__, KeyboardInterrupt):
                raise KeyboardInterrupt from None
            raise
        elapsed = time.perf_counter() - started
        start = links + 2
        status = STATUS_MAPS[method].get(word, SolverStatus.ERROR)
        elastic = x[start + self._n_place:start + self._n_place + len(RELAXABLE)]
        if status.converged and elastic.max() > ELASTIC_TOL:  # a local minimum of infeasibility
            status, word = SolverStatus.INFEASIBLE, f"{word} (elastic slack {elastic.max():.2g} m)"
        return SolveOutcome(
            status=status, solver_status=word, solver=method, iterations=iterations,
            time_s=elapsed,  # solvers may overshoot a bound by ~1e-12 (a fixed
            # placement by ~1e-21 after the polish's single backtrack)
            theta=np.clip(x[:links], lbx[:links], ubx[:links]),
            margin=float(x[links]), x=x,
            placement=np.clip(x[start:start + self._n_place], lbx[start:start + self._n_place],
                              ubx[start:start + self._n_place]),
        )


@cache
def joint_radius_factor(fingers: int) -> float:
    """k_N such that joints 2 … L at radial distance ≥ k_N r_f keep every two
    fingers' capsules apart, except last links whose tips touch.

    Two links in the half-planes of fingers at angle φ = 2πm/N, at radial
    distances ρ_a, ρ_b, are at least ``sqrt(ρ_a² + ρ_b² − 2 ρ_a ρ_b cos φ)``
    apart (their horizontal separation). With both ≥ r_f / sin(π/N) that is
    ≥ 2 r_f. A last link, though, reaches the tip, down to ρ_a = −r_f (tips
    crossing the axis, all touching); k_N is the smallest joint radius (in r_f)
    that keeps such a point 2 r_f from any other finger's non-last link. Found
    numerically on a fine grid of ρ_a and refined by bisection.
    """
    half = 1.0 / math.sin(math.pi / fingers)
    rho_a = np.linspace(-1.0, half, 4001)
    cosines = np.cos(2.0 * math.pi * np.arange(1, fingers) / fingers)[:, None]

    def clear(k: float) -> bool:
        # Closest ρ_b ≥ k to each ρ_a along the other half-plane: max(k, ρ_a cos φ).
        rho_b = np.maximum(k, rho_a[None, :] * cosines)
        gap2 = rho_a ** 2 + rho_b ** 2 - 2.0 * rho_a * rho_b * cosines
        return bool(gap2.min() >= 4.0)

    low, high = half, max(half, 2.0)
    while not clear(high):
        high *= 2.0
    if clear(low):
        return low
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (low, mid) if clear(mid) else (mid, high)
    return high * (1.0 + 1e-6)


@cache
def cage_program(shape: str, fingers: int, links: int) -> CageProgram:
    """The program for one structure: kept for the process, and across
    processes in the user's cache folder (:mod:`cageopt.nlp.cache`) — loaded
    from there when a file of this key is whole, else built and stored."""
    from cageopt.nlp import cache as disk

    folder = disk.cache_dir()
    if folder is None:
        return CageProgram(shape, fingers, links)
    key = disk.cache_key(shape, fingers, links)
    path = disk.cache_path(folder, key)
    record = disk.read_record(path, key)
    if record is not None:
        try:
            return CageProgram.from_record(shape, fingers, links, record)
        except (KeyError, TypeError, ValueError):
            pass  # a record of the right key that is not a program: rebuilt below
    program = CageProgram(shape, fingers, links)
    disk.write_record(path, key, program.to_record())
    return program
