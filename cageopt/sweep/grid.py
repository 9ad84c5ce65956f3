"""The designs of a sweep: dotted fields of a problem, their values, and an order.

A *grid* maps a dotted field of the problem file (``hand.palm_side``,
``object.radius``, ``hand.link_lengths``, ``hand.link_lengths[0]``,
``hand.joint_limits[2][1]`` …) to a sequence of values. The designs are either
the full product of the values, or ``samples`` points of a Latin hypercube: a
:class:`Span` ``(low, high, count)`` (``--vary FIELD=lo:hi:count``) is then the
continuous range [low, high], and a list of values (``FIELD=v1,v2,…``) is drawn
from. Every design is validated up front (a bad value is a
:class:`ProblemError` naming the field before any solve), keyed by a stable hash
of its problem and solver settings, grouped by structure (shape, N, L) and
ordered so that consecutive designs are neighbours (they warm-start each other).

Values of list fields may be scalars, applied to every element:
``hand.link_lengths = 0.09`` is ``[0.09, 0.09, 0.09]``; ``hand.joint_limits = 2.0``
sets every joint's *upper* limit; ``[0.0, 2.0]`` sets every joint's limits.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import integer
from cageopt.errors import CageoptError, ProblemError, one_line
from cageopt.problem import Problem, problem_from_dict

_FIELD = re.compile(r"^([a-z_]+)\.([a-z_]+)((?:\[\d+\])*)$")
#: A field of one finger of a hand written finger by finger: ``hand.finger.2.link_lengths.0``
#: (or ``hand.finger[2].link_lengths[0]``).
_FINGER_FIELD = re.compile(
    r"^hand\.finger(?:\.(\d+)|\[(\d+)\])\.([a-z_]+)((?:\.\d+|\[\d+\])*)$")
#: The depth of the numbers of a finger's list fields.
_FINGER_LISTS = {"base": 1, "direction": 1, "normal": 1, "link_lengths": 1, "joint_limits": 2}
_PALM_KEYS = ("palm_side", "palm_circumradius", "palm_length")
_INTEGER_FIELDS = {"hand.fingers"}
#: List fields and the depth of their numbers (1: a vector, 2: rows of pairs).
_LIST_FIELDS = {"hand.link_lengths": 1, "hand.joint_limits": 2, "start.theta": 1,
                "object.position": 1, "object.quaternion": 1}
#: Version of the design key; bump when the meaning of a row changes.
KEY_VERSION = 1
#: Designs checked between two calls of :func:`expand`'s ``checked``.
CHECKED_EVERY = 256


#: Most designs a sweep runs without ``force=True`` (``--force``): about 15 s
#: of design checks and 6 min of solving per 100,000 designs on 2 cores.
MAX_DESIGNS = 100_000


@dataclass(frozen=True)
class Span:
    """``count`` evenly spaced values from ``low`` to ``high`` (both included),
    as ``numpy.linspace``; for a sampled sweep, the continuous range between.
    The values are made only when read, so a huge count costs nothing until
    the sweep's design cap (:data:`MAX_DESIGNS`) has been checked."""

    low: float
    high: float
    count: int

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number) \
                    or not math.isfinite(value):
                raise ProblemError(f"span.{name}", f"expected a finite number, got {value!r}")
        integer("span.count", self.count, 1)

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, index: Any) -> Any:
        return self.tolist()[index]

    def tolist(self) -> list[float]:
        return [float(v) for v in np.linspace(self.low, self.high, self.count)]


@dataclass(frozen=True)
class Field:
    """A dotted field, parsed: ``table.key[i][j]``."""

    name: str
    table: str
    key: str
    index: tuple[int, ...]

    @property
    def base(self) -> str:
        return f"{self.table}.{self.key}"

    @property
    def integer(self) -> bool:
        return self.base in _INTEGER_FIELDS and not self.index

    @property
    def depth(self) -> int:
        """How deep the numbers of the whole field lie (0: a number)."""
        if self.key.startswith("finger."):
            return _FINGER_LISTS.get(self.key.rsplit(".", 1)[1], 0)
        return _LIST_FIELDS.get(self.base, 0)

    @property
    def scalar_only(self) -> bool:
        """True when a value must be one number (not a list)."""
        return self.depth == 0 or len(self.index) >= self.depth

    def container(self, data: Mapping[str, Any]) -> Any:
        """The table of ``data`` (a problem dict) holding the field's key: its
        ``[hand]``, ``[object]``, …, or a finger's table."""
        table = data[self.table]
        if self.key.startswith("finger."):
            _, number, _ = self.key.split(".")
            return table["finger"][int(number)]
        return table

    @property
    def leaf(self) -> str:
        """The key within :meth:`container`."""
        return self.key.rsplit(".", 1)[-1]


@dataclass(frozen=True)
class Design:
    """One design of a sweep.

    Attributes:
        index: its position in the sweep (grid or sample order).
        key: stable hash of its problem and the solver settings (16 hex digits).
        values: varied field → value (float, int, or list of numbers).
        problem: the full problem, as a plain dict in the file's layout.
        structure: (shape, N, L) — designs of one structure share a program.
        unit: its coordinates in [0, 1]^d (for ordering neighbours).
    """

    index: int
    key: str
    values: dict[str, Any]
    problem: dict[str, Any]
    structure: tuple[str, int, int]
    unit: tuple[float, ...]


def parse_field(name: str, base: Mapping[str, Any]) -> Field:
    """Check that ``name`` is a numeric field of the problem ``base`` (its dict)."""
    field = _parsed(name)
    known = _numeric_fields(base)
    if field.base not in known:
        close = difflib.get_close_matches(field.base, sorted(known), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ProblemError(field.name, f"unknown field; {hint}the problem's numeric fields are "
                           f"{', '.join(sorted(known))}")
    depth = field.depth
    if len(field.index) > depth:
        raise ProblemError(field.name, f"{field.base} has {depth} index level(s)")
    node: Any = field.container(base).get(field.leaf)
    for level, i in enumerate(field.index):
        if not isinstance(node, list) or i >= len(node):
            size = len(node) if isinstance(node, list) else 0
            raise ProblemError(field.name, f"index {i} out of range at level {level + 1} "
                               f"(size {size})")
        node = node[i]
    return field


def _parsed(name: str) -> Field:
    text = name.strip()
    finger = _FINGER_FIELD.match(text)
    if finger is not None:
        dotted, bracketed, key, rest = finger.groups()
        index = tuple(int(i) for i in re.findall(r"\d+", rest))
        return Field(text, "hand", f"finger.{dotted or bracketed}.{key}", index)
    match = _FIELD.match(text)
    if match is None:
        raise ProblemError(name, "expected a dotted field like hand.palm_side, "
                           "hand.link_lengths[0] or hand.finger.2.link_lengths.0")
    table, key, brackets = match.groups()
    return Field(text, table, key, tuple(int(i) for i in re.findall(r"\[(\d+)\]", brackets)))


def _numeric_fields(base: Mapping[str, Any]) -> set[str]:
    names: set[str] = set()
    for i, finger in enumerate(base.get("hand", {}).get("finger", [])):
        names.update(f"hand.finger.{i}.{key}" for key, value in finger.items()
                     if isinstance(value, int | float | list) and not isinstance(value, bool))
    for table, entries in base.items():
        if isinstance(entries, Mapping):
            for key, value in entries.items():
                if isinstance(value, int | float | list) and not isinstance(value, bool):
                    names.add(f"{table}.{key}")
    hand = base.get("hand", {})
    if any(k in hand for k in _PALM_KEYS):  # the palm can be sized by any of its keys
        names.update(f"hand.{k}" for k in _PALM_KEYS)
    shape = base.get("object", {}).get("shape")
    if shape in ("sphere", "disk", "ring"):
        names.update({"object.position", "object.quaternion"})
    if shape == "mesh":  # the file's scale, 1 unless it says
        names.add("object.scale")
    return names


def check_values(field: Field, values: Any) -> list[Any]:
    """The values of ``field`` as Python numbers / lists, or ProblemError."""
    if isinstance(values, int | float | np.number) and not isinstance(values, bool):
        values = [values]
    if isinstance(values, str | bytes | Mapping) or not isinstance(values, Sequence | np.ndarray
                                                                  | Span):
        raise ProblemError(field.name, f"expected a sequence of values, got {values!r}")
    checked = [_value(field, v) for v in (values.tolist() if isinstance(values, np.ndarray | Span)
                                          else values)]
    if not checked:
        raise ProblemError(field.name, "no values (empty range)")
    if len({isinstance(v, list) for v in checked}) > 1:
        raise ProblemError(field.name, "give either numbers or lists, not both")
    return checked


def _value(field: Field, value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        if field.scalar_only:
            raise ProblemError(field.name, f"expected a number, got {list(value)!r}")
        return _numbers(field.name, value)
    number = _number(field.name, value)
    if field.integer:
        if number != math.floor(number):
            raise ProblemError(field.name, f"expected an integer, got {value!r}")
        return int(number)
    return number


def _numbers(name: str, value: Any) -> Any:
    """Nested lists of numbers as lists of floats (their shape is checked later)."""
    if isinstance(value, list | tuple | np.ndarray):
        return [_numbers(name, v) for v in value]
    return _number(name, value)


def _number(name: str, value: Any) -> float:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProblemError(name, f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ProblemError(name, f"expected a finite number, got {value!r}")
    return float(value)


def apply(base: Mapping[str, Any], values: Mapping[Field, Any]) -> dict[str, Any]:
    """The problem dict ``base`` with the fields set to ``values``."""
    data = _tree_copy(base)
    for field, value in sorted(values.items(), key=lambda item: len(item[0].index)):
        table = field.container(data)
        if field.key in _PALM_KEYS:
            for other in _PALM_KEYS:
                table.pop(other, None)
        if field.index:
            node = table[field.leaf]
            for i in field.index[:-1]:
                node = node[i]
            node[field.index[-1]] = value
        else:
            table[field.leaf] = _broadcast(field, value, table.get(field.leaf))
    _fit_links(data, {f.base for f in values})
    return data


def _tree_copy(node: Any) -> Any:
    """A copy of the dicts and lists of a problem dict, as ``copy.deepcopy`` but
    without its bookkeeping (the leaves, numbers and strings, are immutable)."""
    if isinstance(node, dict):
        return {key: _tree_copy(value) for key, value in node.items()}
    if isinstance(node, list):
        return [_tree_copy(value) for value in node]
    return node


def _broadcast(field: Field, value: Any, current: Any) -> Any:
    if isinstance(value, list) or field.depth == 0:
        return value
    if field.leaf == "joint_limits":
        return [[row[0], value] for row in current]  # a scalar is every upper limit
    return [value] * len(current)


def _fit_links(data: dict[str, Any], varied: set[str]) -> None:
    """Keep joint limits and start θ̄ consistent when L changes with the link lengths."""
    if "finger" in data["hand"]:  # each finger's lengths and limits are its own
        return
    hand, links = data["hand"], len(data["hand"]["link_lengths"])
    limits = hand["joint_limits"]
    if len(limits) != links and "hand.joint_limits" not in varied:
        if any(row != limits[0] for row in limits):
            raise ProblemError("hand.joint_limits", f"differ by joint; with {links} links "
                               "vary hand.joint_limits too")
        hand["joint_limits"] = [list(limits[0]) for _ in range(links)]
    theta = data["start"]["theta"]
    if len(theta) != links and "start.theta" not in varied:
        data["start"]["theta"] = [min(max(0.0, lo), hi) for lo, hi in hand["joint_limits"]]


def design_key(problem: Mapping[str, Any], settings: Mapping[str, Any]) -> str:
    """A stable hash of a design's problem and the solver settings (16 hex digits)."""
    text = json.dumps({"v": KEY_VERSION, "problem": problem, "settings": settings},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def design_count(grid: Mapping[str, Any], samples: int | None) -> int | None:
    """How many designs ``grid`` (and ``samples``) make at most, before any check
    (None when that cannot be told yet; :func:`expand` then says what is wrong)."""
    if samples is not None:
        return samples if isinstance(samples, int) and samples >= 1 else None
    count = 1
    for values in grid.values():
        if isinstance(values, int | float | np.number):
            continue  # one value
        try:
            count *= len(values)
        except TypeError:
            return None
    return count if count >= 1 else None


def expand(problem: Problem, grid: Mapping[str, Any], settings: Mapping[str, Any], *,
           samples: int | None = None, seed: int = 0,
           check: Callable[[Problem], None] | None = None,
           checked: Callable[[int], None] | None = None) -> list[Design]:
    """Every design of the sweep, validated, in sweep order.

    Fields that write the same entry of the problem (two palm keys; a list
    field and one of its elements) are refused, and so are two grid points
    that make the same problem (a repeated value, or samples of integer
    fields): every design of a sweep is one row, labelled by its own values.
    ``check(problem)`` is called on every design (e.g. "can the solver handle
    it?"); its :class:`CageoptError` becomes a ProblemError naming the design.
    ``checked(n)`` is told every :data:`CHECKED_EVERY` designs (and at the end)
    how many more have been checked (a progress bar).
    """
    if not grid:
        raise ProblemError("grid", "no field to vary")
    base = problem.to_dict()
    fields = [parse_field(name, base) for name in grid]
    _refuse_overlaps(fields)
    values = [check_values(f, grid[name]) for f, name in zip(fields, grid, strict=True)]
    if samples is None:
        points = _full_grid(values)
    else:
        integer("samples", samples, 1)
        ranges = [isinstance(grid[name], Span) for name in grid]
        points = _latin_hypercube(fields, values, ranges, samples, seed)
    designs: list[Design] = []
    seen: dict[str, dict[str, Any]] = {}
    for count, (chosen, unit) in enumerate(points, start=1):
        if checked is not None and count % CHECKED_EVERY == 0:
            checked(CHECKED_EVERY)
        data = apply(base, dict(zip(fields, chosen, strict=True)))
        named = {f.name: v for f, v in zip(fields, chosen, strict=True)}
        try:
            built = problem_from_dict(data, name=problem.name)
            if check is not None:
                check(built)
        except ProblemError as error:
            raise ProblemError(error.field, f"{error.reason} (design {_shown(named)})") from None
        except CageoptError as error:  # e.g. UnsupportedProblemError("object.shape: …")
            field, _, reason = one_line(str(error)).partition(": ")
            if not reason or " " in field:
                field, reason = "grid", one_line(str(error))
            raise ProblemError(field, f"{reason} (design {_shown(named)})") from None
        key = design_key(data, settings)
        if key in seen:
            hint = ("fewer samples than distinct designs of these fields"
                    if samples is not None else "a value is repeated")
            raise ProblemError("samples" if samples is not None else "grid",
                               f"designs {_shown(seen[key])} and {_shown(named)} are the same "
                               f"problem ({hint}); every design must be distinct")
        seen[key] = named
        structure = (built.object.shape, built.hand.fingers, built.hand.links)
        designs.append(Design(len(designs), key, named, data, structure, unit))
    if checked is not None and len(points) % CHECKED_EVERY:
        checked(len(points) % CHECKED_EVERY)
    return designs


def _refuse_overlaps(fields: Sequence[Field]) -> None:
    """Two fields writing one entry would make one of them a false label."""
    for k, field in enumerate(fields):
        for other in fields[:k]:
            if field.base == other.base and field.index == other.index:
                raise ProblemError(field.name, f"given twice (also as {other.name})")
            if field.table == other.table == "hand" and {field.key, other.key} <= set(
                    _PALM_KEYS):
                raise ProblemError(field.name, f"sizes the palm as {other.name} does; vary "
                                   "only one of them")
            short, long = sorted((field, other), key=lambda f: len(f.index))
            if short.base == long.base and long.index[:len(short.index)] == short.index:
                raise ProblemError(field.name, f"overlaps {other.name} ({long.name} is part "
                                   f"of {short.name}); vary only one of them")


def _shown(named: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in named.items())


def _full_grid(values: list[list[Any]]) -> list[tuple[tuple[Any, ...], tuple[float, ...]]]:
    sizes = [len(v) for v in values]
    points = []
    for index in itertools.product(*(range(n) for n in sizes)):
        unit = tuple(i / (n - 1) if n > 1 else 0.0 for i, n in zip(index, sizes, strict=True))
        points.append((tuple(v[i] for v, i in zip(values, index, strict=True)), unit))
    return points


def _latin_hypercube(fields: list[Field], values: list[list[Any]], ranges: list[bool],
                     samples: int, seed: int
                     ) -> list[tuple[tuple[Any, ...], tuple[float, ...]]]:
    """``samples`` designs spread over the fields (scipy's Latin hypercube).

    A field given as a :class:`Span` (``ranges``) ranges over [min, max] of its
    values (an integer field over the integers in between); a field given
    values (numbers or lists) picks among them, each stratum of the hypercube
    one value.
    """
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(fields), rng=np.random.default_rng(seed)).random(samples)
    points = []
    for row in unit:
        chosen = []
        for field, options, span, u in zip(fields, values, ranges, row, strict=True):
            if not span:
                chosen.append(options[min(int(u * len(options)), len(options) - 1)])
            elif field.integer:
                lo, hi = int(min(options)), int(max(options))
                chosen.append(min(lo + int(u * (hi - lo + 1)), hi))
            else:
                lo, hi = min(options), max(options)
                chosen.append(float(lo + u * (hi - lo)))
        points.append((tuple(chosen), tuple(float(u) for u in row)))
    return points


def neighbour_order(designs: Sequence[Design]) -> list[Design]:
    """Designs grouped by structure, each group in a path through neighbours.

    A full grid is walked boustrophedon (the reflected mixed-radix Gray code:
    consecutive designs differ by one step of one field); samples by a greedy
    nearest-neighbour path in the unit cube from the corner nearest the origin.
    """
    groups: dict[tuple[str, int, int], list[Design]] = {}
    for design in designs:
        groups.setdefault(design.structure, []).append(design)
    ordered: list[Design] = []
    for structure in sorted(groups):
        ordered.extend(_path(groups[structure]))
    return ordered


def _path(group: list[Design]) -> list[Design]:
    if len(group) <= 2:
        return list(group)
    points = np.array([d.unit for d in group])
    levels = [np.unique(points[:, k]) for k in range(points.shape[1])]
    sizes = [len(v) for v in levels]
    if math.prod(sizes) == len(group):  # a full grid: boustrophedon
        rank = {index: r for r, index in enumerate(_snake(sizes))}
        return sorted(group, key=lambda d: rank[tuple(
            int(np.searchsorted(level, u)) for u, level in zip(d.unit, levels, strict=True))])
    left = np.ones(len(group), bool)
    current = int(np.argmin(points.sum(axis=1)))
    path = [current]
    left[current] = False
    for _ in range(len(group) - 1):
        distance = np.where(left, ((points - points[current]) ** 2).sum(axis=1), np.inf)
        current = int(np.argmin(distance))
        path.append(current)
        left[current] = False
    return [group[i] for i in path]


def _snake(sizes: Sequence[int]) -> list[tuple[int, ...]]:
    """Grid indices in boustrophedon order: each step changes one index by one."""
    if not sizes:
        return [()]
    inner = _snake(sizes[1:])
    order: list[tuple[int, ...]] = []
    for i in range(sizes[0]):
        order.extend((i, *rest) for rest in (inner if i % 2 == 0 else inner[::-1]))
    return order
