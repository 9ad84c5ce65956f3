"""Hands written finger by finger in problem files: ``[[hand.finger]]`` tables
(docs/reference.md, "Hands finger by finger").

Each table gives one finger's ``base`` [m], ``direction`` and ``normal`` (unit
vectors: where the straight finger points, and towards which it curls),
``link_lengths`` [m], ``finger_radius`` [m] and ``joint_limits`` [rad], and
optionally ``abduction = true`` (a first joint turning the finger about its
normal, its limits first) and a ``name``. ``[hand]`` may add ``palm``, the
palm polygon's vertices in order (by default the finger bases), and
``coupling``: ``"independent"`` (every joint a coordinate of θ̄, finger by
finger), ``"shared"`` (every finger the same joint angles, as the paper's) or
a matrix from the coordinates to every joint (a synergy; then with
``coordinate_limits``), and ``joint_names``.

A table of fingers that *is* the paper's hand (shared angles, equal fingers
at the vertices of a regular polygon about the palm axis, pointing away from
it and curling towards +z, no abduction, the default palm) is read as that
hand (:class:`cageopt.hand.Hand`), so it is solved and proven by the paper's
own conditions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cageopt._validate import boolean, choice, frozen_array
from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.hand_model import Finger, HandModel

FINGER_KEYS = {"base", "direction", "normal", "link_lengths", "finger_radius",
               "joint_limits", "abduction"}
FINGER_REQUIRED = {"base", "direction", "normal", "link_lengths", "finger_radius",
                   "joint_limits"}
HAND_KEYS = {"finger", "palm", "coupling", "coordinate_limits", "joint_names"}
COUPLINGS = ("independent", "shared")
#: How closely a table of fingers must match the paper's hand to be read as it
#: (relative to the palm radius, and in unit-vector components).
PAPER_TOLERANCE = 1e-9


def finger_hand(table: Mapping[str, Any], check_keys: Any) -> Hand | HandModel:
    """The hand of a ``[hand]`` table with ``[[hand.finger]]`` tables;
    ``check_keys(prefix, table, allowed, required)`` names unknown and missing keys."""
    check_keys("hand", table, HAND_KEYS, required={"finger"})
    rows = table["finger"]
    if not isinstance(rows, Sequence) or isinstance(rows, str) or len(rows) < 2:
        raise ProblemError("hand.finger", "expected at least two [[hand.finger]] tables")
    fingers = []
    for i, row in enumerate(rows):
        field = f"hand.finger.{i}"
        if not isinstance(row, Mapping):
            raise ProblemError(field, "expected a table")
        check_keys(field, row, FINGER_KEYS, FINGER_REQUIRED)
        fingers.append(Finger(row["base"], 0.0, _unit(f"{field}.direction", row["direction"]),
                              _unit(f"{field}.normal", row["normal"]), row["link_lengths"],
                              row["finger_radius"], row["joint_limits"],
                              boolean(f"{field}.abduction", row.get("abduction", False)),
                              name=field))
    names = _names(table.get("joint_names"), sum(f.joints for f in fingers))
    for f in fingers[1:]:
        if f.link_lengths.size != fingers[0].link_lengths.size:
            raise ProblemError(f"{f.name}.link_lengths", "every finger needs the same number "
                               f"of links ({fingers[0].link_lengths.size} in the first)")
    if not isinstance(table.get("coupling", ""), str):  # a synergy: joints = matrix @ θ̄
        matrix = frozen_array("hand.coupling", table["coupling"], (None, None))
        if "coordinate_limits" not in table:
            raise ProblemError("hand.coordinate_limits", "missing (a coupling matrix needs "
                               "its coordinates' limits)")
        return HandModel(tuple(fingers), palm_polygon(
            table.get("palm", [f.base.tolist() for f in fingers]), "hand.palm"), matrix,
            table["coordinate_limits"], names)
    if "coordinate_limits" in table:
        raise ProblemError("hand.coordinate_limits", "is for a coupling matrix")
    coupling = choice("hand.coupling", table.get("coupling", "independent"), COUPLINGS)
    palm = palm_polygon(table["palm"] if "palm" in table else [f.base.tolist() for f in fingers],
                        "hand.palm" if "palm" in table else "hand.finger")
    if coupling == "independent":
        return HandModel(tuple(fingers), palm, names=names)
    first = fingers[0]
    for f in fingers[1:]:
        if f.joints != first.joints:
            raise ProblemError(f"{f.name}.joint_limits", "shared angles need every finger to "
                               f"have the same joints ({first.joints} in the first)")
    paper = None if "palm" in table else _paper_hand(fingers)
    if paper is not None:
        return paper
    shared = np.tile(np.eye(first.joints), (len(fingers), 1))
    lower = np.max([f.limits[:, 0] for f in fingers], axis=0)
    upper = np.min([f.limits[:, 1] for f in fingers], axis=0)
    if np.any(lower > upper):
        raise ProblemError("hand.finger", "shared angles: the fingers' joint limits do not "
                           "overlap")
    return HandModel(tuple(fingers), palm, shared, np.stack([lower, upper], axis=1), names)


def palm_polygon(vertices: Any, field: str) -> np.ndarray:
    """The palm polygon: vertices in the plane z = 0, convex, counter-clockwise seen
    from +z (the side the fingers curl to, as the paper's palm), or a segment."""
    palm = frozen_array(field, vertices, (None, 3))
    if len(palm) < 2 or np.any(palm[:, 2] != 0.0):
        raise ProblemError(field, "the palm needs at least two vertices, all in the plane z = 0"
                           + (" (the finger bases, unless hand.palm is given)"
                              if field == "hand.finger" else ""))
    if len(palm) > 2:
        edges = np.roll(palm, -1, axis=0) - palm
        turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(
            edges, -1, axis=0)[:, 0]
        if not np.all(turns > 0.0):
            raise ProblemError(field, "the palm's vertices must make a convex polygon, "
                               "counter-clockwise seen from +z"
                               + (" (the finger bases, unless hand.palm is given)"
                                  if field == "hand.finger" else ""))
    return palm


def _names(value: Any, count: int) -> tuple[str, ...] | None:
    """The joints' names (``hand.joint_names``), or None."""
    if value is None:
        return None
    if (not isinstance(value, Sequence) or isinstance(value, str) or len(value) != count
            or not all(isinstance(n, str) and n for n in value) or len(set(value)) != count):
        raise ProblemError("hand.joint_names", f"expected {count} distinct names")
    return tuple(value)


def _unit(field: str, value: Any) -> np.ndarray:
    vector = frozen_array(field, value, (3,))
    norm = float(np.linalg.norm(vector))
    if norm == 0.0:
        raise ProblemError(field, "must not be zero")
    return vector / norm


def _paper_hand(fingers: list[Finger]) -> Hand | None:
    """The paper's hand the fingers are, or None (module docstring)."""
    first, count = fingers[0], len(fingers)
    radius = float(np.linalg.norm(first.base))
    if first.abduction or radius == 0.0:
        return None
    for i, f in enumerate(fingers):
        phi = 2.0 * math.pi * i / count
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        same = (f.link_lengths.shape == first.link_lengths.shape
                and np.array_equal(f.link_lengths, first.link_lengths)
                and f.radius == first.radius and np.array_equal(f.limits, first.limits))
        placed = (np.abs(f.base - radius * u).max() <= PAPER_TOLERANCE * radius
                  and np.abs(f.direction - u).max() <= PAPER_TOLERANCE
                  and np.abs(f.normal - np.array([0.0, 0.0, 1.0])).max() <= PAPER_TOLERANCE)
        if f.abduction or not same or not placed:
            return None
    return Hand(count, first.link_lengths, radius, first.radius, first.limits)


def finger_tables(hand: HandModel) -> dict[str, Any]:
    """``hand`` as the ``[hand]`` table of a problem file (round-trips)."""
    coupling: dict[str, Any] = {"coupling": "independent"}
    if hand.coupling is not None:
        first = hand.digits[0].joints
        shared = (all(f.joints == first for f in hand.digits)
                  and np.array_equal(hand.coupling, np.tile(np.eye(first), (hand.fingers, 1))))
        coupling = {"coupling": "shared"} if shared else {
            "coupling": hand.coupling.tolist(), "coordinate_limits": hand.joint_limits.tolist()}
    names = {} if hand.names is None else {"joint_names": list(hand.names)}
    return {
        **coupling, **names,
        "palm": hand.palm.tolist(),
        "finger": [{"base": f.base.tolist(), "direction": f.direction.tolist(),
                    "normal": f.normal.tolist(), "link_lengths": f.link_lengths.tolist(),
                    "finger_radius": f.radius, "joint_limits": f.limits.tolist(),
                    "abduction": f.abduction} for f in hand.digits],
    }


__all__ = ["finger_hand", "finger_tables", "palm_polygon"]
