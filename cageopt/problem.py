"""Caging problems and their TOML files (docs/reference.md, "Problem files").

A file has ``[hand]``, ``[object]`` and ``[start]`` tables, and optionally
``[options]``. Every key is checked: a misspelt or missing key, a wrong type,
a non-positive length, an impossible finger count for the shape, NaN or inf,
or inverted joint limits is a :class:`ProblemError` naming the field and file.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from cageopt._validate import (
    FloatArray,
    frozen_array,
    integer,
    nonnegative_float,
    positive_float,
)
from cageopt.errors import MissingFileError, ProblemError, UnsupportedProblemError, install_hint
from cageopt.finger_tables import finger_hand, finger_tables
from cageopt.hand import AnyHand, Hand
from cageopt.hand_model import HandModel
from cageopt.objects import IDENTITY_QUATERNION, CageObject, Disk, Pose, Sphere, Torus
from cageopt.serial_hand import SerialHand

_HAND_KEYS = {"fingers", "link_lengths", "palm_side", "palm_circumradius", "palm_length",
              "finger_radius", "joint_limits"}
_OBJECT_KEYS = {
    "sphere": {"shape", "radius", "position", "quaternion"},
    "disk": {"shape", "radius", "position", "quaternion"},
    "ring": {"shape", "outer_diameter", "inner_diameter", "position", "quaternion"},
    # A mesh file (relative to the problem file), caged through a primitive it
    # contains (cageopt.mesh_objects.load, cageopt.mesh.composite).
    "mesh": {"shape", "path", "primitive", "scale", "position", "quaternion"},
}
_TABLES = {"hand", "object", "start", "options"}
_OPTION_KEYS = {"clearance_min"}


@dataclass(frozen=True)
class Problem:
    """A hand, an object and a start configuration.

    Attributes:
        hand: the paper's symmetric hand, or a hand written finger by finger.
        object: the object to cage.
        start_theta: (C,) the open-hand configuration planners start from [rad].
        position: (3,) fixed object position in the palm frame [m], or None
            (the optimiser places the object).
        quaternion: (4,) fixed object orientation [w, x, y, z], or None
            (identity: disk parallel to the palm, ring lying flat).
        clearance_min: smallest distance the optimiser keeps between object and
            hand [m].
        name: a label, by default the file's stem.
        source: the file it was read from ("" when built in code); errors
            found later (a sweep's designs) name it.
    """

    hand: AnyHand
    object: CageObject
    start_theta: FloatArray
    position: FloatArray | None = None
    quaternion: FloatArray | None = None
    clearance_min: float = 0.0
    name: str = field(default="problem")
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        shape = self.object.shape
        if shape in ("sphere", "disk") and self.hand.fingers < 3:
            raise ProblemError("hand.fingers", f"caging a {shape} needs N >= 3 fingers")
        if shape == "ring" and isinstance(self.hand, Hand) and self.hand.fingers != 2:
            raise ProblemError("hand.fingers", "caging a ring needs N = 2 fingers")
        start = self.hand.check_theta(self.start_theta, "start.theta")
        if not self.hand.within_limits(start):
            raise ProblemError("start.theta", "outside the joint limits")
        object.__setattr__(self, "start_theta", start)
        if self.position is not None:
            object.__setattr__(self, "position",
                               frozen_array("object.position", self.position, (3,)))
        if self.quaternion is not None:
            pose = Pose(np.zeros(3), self.quaternion)  # validates and normalises
            object.__setattr__(self, "quaternion", pose.quaternion)
        object.__setattr__(self, "clearance_min",
                           nonnegative_float("options.clearance_min", self.clearance_min))

    @property
    def orientation(self) -> FloatArray:
        """(4,) the object's orientation [w, x, y, z] (identity unless fixed)."""
        if self.quaternion is not None:
            return self.quaternion
        return np.array(IDENTITY_QUATERNION)

    def paper_hand(self, what: str) -> Hand:
        """The paper's symmetric hand of this problem, for ``what`` needs it (its
        conditions, its planners); UnsupportedProblemError for another hand."""
        if isinstance(self.hand, Hand):
            return self.hand
        raise UnsupportedProblemError(
            f"hand.finger: {what} takes the paper's symmetric hand; a hand written finger by "
            "finger is solved by the posture search (solve), proven by verify and checked by "
            "check")

    @property
    def fixed_pose(self) -> Pose | None:
        """The object pose the problem fixes, or None when the position is free."""
        if self.position is None:
            return None
        return Pose(self.position, self.orientation)

    def to_dict(self) -> dict[str, Any]:
        """The problem as a plain dict in the file's layout (round-trips)."""
        obj = dict(self.object.to_json())
        if self.position is not None:
            obj["position"] = self.position.tolist()
        if self.quaternion is not None:
            obj["quaternion"] = self.quaternion.tolist()
        return {
            "hand": _hand_table(self.hand),
            "object": obj,
            "start": {"theta": self.start_theta.tolist()},
            "options": {"clearance_min": self.clearance_min},
        }


def _hand_table(hand: AnyHand) -> dict[str, Any]:
    """The ``[hand]`` table of ``hand``."""
    if isinstance(hand, HandModel):
        return finger_tables(hand)
    if isinstance(hand, SerialHand):
        if hand.table is None:
            raise UnsupportedProblemError("hand: a serial hand built in code has no [hand] table")
        return dict(hand.table)
    if hand.fingers == 2:
        palm = {"palm_length": 2.0 * hand.palm_radius}
    else:
        palm = {"palm_side": 2.0 * hand.palm_radius * math.sin(math.pi / hand.fingers)}
    return {"fingers": hand.fingers, "link_lengths": hand.link_lengths.tolist(), **palm,
            "finger_radius": hand.finger_radius, "joint_limits": hand.joint_limits.tolist()}


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file; errors name the field and the file."""
    path = Path(path)
    source = str(path)
    if path.is_dir():
        raise ProblemError("problem", "is a folder, not a problem file", source)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MissingFileError("problem", "file not found", source) from None
    except OSError as error:
        raise ProblemError("problem", f"cannot read it ({error.strerror})", source) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as error:
        line = raw[:error.start].count(b"\n") + 1
        raise ProblemError("problem", f"not UTF-8 text (byte 0x{raw[error.start]:02x} on line "
                           f"{line}); a problem file is TOML{_not_toml_hint(path)}",
                           source) from None
    except tomllib.TOMLDecodeError as error:
        raise ProblemError("problem", f"cannot read TOML ({error}){_not_toml_hint(path)}",
                           source) from None
    try:
        return problem_from_dict(data, name=path.stem, base=path.parent, source=source)
    except ProblemError as error:
        raise error.in_file(source) from None


def _not_toml_hint(path: Path) -> str:
    """A hint for a file that is not TOML: a mesh passed where its problem goes."""
    if path.suffix.lower() in ("", ".toml"):
        return ""
    return (f" (a {path.suffix} file given as the problem? A mesh is named by a problem file: "
            "[object] shape = \"mesh\", path = …)")


def problem_from_dict(data: Mapping[str, Any], name: str = "problem",
                      base: str | Path | None = None, source: str = "") -> Problem:
    """Build and validate a problem from the file's layout as a dict; a mesh
    ``object.path`` is relative to ``base`` (the problem file's folder);
    ``source`` is the file it came from, if any."""
    _check_keys("", data, _TABLES, required={"hand", "object", "start"})
    hand = _hand(_table(data, "hand"), base)
    obj_table = _table(data, "object")
    if "shape" not in obj_table:
        # Without a shape, name a misspelt key (e.g. "shap") before "missing shape".
        _check_keys("object", obj_table, set().union(*_OBJECT_KEYS.values()),
                    required={"shape"})
    shape = obj_table.get("shape")
    if not isinstance(shape, str) or shape not in _OBJECT_KEYS:
        raise ProblemError("object.shape",
                           f"expected one of sphere, disk, ring, mesh; got {shape!r}")
    obj = _object(shape, obj_table, base)
    start = _table(data, "start")
    _check_keys("start", start, {"theta"}, required={"theta"})
    options = _table(data, "options") if "options" in data else {}
    _check_keys("options", options, _OPTION_KEYS, required=set())
    return Problem(
        hand=hand,
        object=obj,
        start_theta=frozen_array("start.theta", start["theta"], (hand.coordinates,)),
        position=obj_table.get("position"),
        quaternion=obj_table.get("quaternion"),
        clearance_min=options.get("clearance_min", 0.0),
        name=name,
        source=source,
    )


def _table(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = data[key]
    if not isinstance(value, Mapping):
        raise ProblemError(key, "expected a table")
    return value


def _check_keys(prefix: str, table: Mapping[str, Any], allowed: set[str], required: set[str]
                ) -> None:
    dotted = (lambda key: f"{prefix}.{key}") if prefix else (lambda key: key)
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ProblemError(dotted(key), f"unknown key{hint}")
    for key in sorted(required):
        if key not in table:
            raise ProblemError(dotted(key), "missing")


def _mjcf_hand(table: Mapping[str, Any], base: str | Path | None) -> HandModel | SerialHand:
    """A hand read from an MJCF file (relative to the problem file's folder, or
    to an installed package's folder, ``package``): flat capsule fingers, or with
    ``palm_face`` any chain-of-bodies hand (:mod:`cageopt.mjcf.serial`)."""
    from cageopt.mjcf import mjcf_hand  # lazy: mujoco only for such hands

    _check_keys("hand", table, {"mjcf", "palm", "package", "palm_face", "palm_normal", "fixed"},
                required={"mjcf", "palm"})
    path, palm = table["mjcf"], table["palm"]
    for key, value in (("hand.mjcf", path), ("hand.palm", palm)):
        if not isinstance(value, str) or not value:
            raise ProblemError(key, f"expected a name, got {value!r}")
    folder = Path(base or ".") if "package" not in table else package_folder(table["package"])
    if "palm_face" not in table:
        for key in ("palm_normal", "fixed"):
            if key in table:
                raise ProblemError(f"hand.{key}", "needs hand.palm_face (a serial hand)")
        return mjcf_hand(folder / path, palm)
    from cageopt.mjcf.serial import PalmFace, serial_hand

    face, normal = table["palm_face"], table.get("palm_normal", [0.0, 0.0, 1.0])
    if not isinstance(face, str) or not face:
        raise ProblemError("hand.palm_face", f"expected a geom's name, got {face!r}")
    normal = frozen_array("hand.palm_normal", normal, (3,))
    fixed = table.get("fixed", {})
    if not isinstance(fixed, Mapping):
        raise ProblemError("hand.fixed", "expected a table of joint names and angles [rad]")
    hand = serial_hand(folder / path, palm, dict(fixed),
                       face=PalmFace(face, (float(normal[0]), float(normal[1]), float(normal[2]))))
    return replace(hand, table=dict(table))


def package_folder(name: Any) -> Path:
    """The folder of the installed Python package ``name``, found without
    importing it; a ProblemError naming ``hand.package`` when it is absent."""
    import importlib.util

    if not isinstance(name, str) or not name.isidentifier():
        raise ProblemError("hand.package", f"expected a package's name, got {name!r}")
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise ProblemError("hand.package", f"{name!r} is not installed (it comes with the test "
                           f"extra: {install_hint('test')})")
    return Path(next(iter(spec.submodule_search_locations)))


def _hand(table: Mapping[str, Any], base: str | Path | None = None) -> AnyHand:
    if "finger" in table:
        return finger_hand(table, _check_keys)
    if "mjcf" in table:
        return _mjcf_hand(table, base)
    _check_keys("hand", table, _HAND_KEYS,
                required={"fingers", "link_lengths", "finger_radius", "joint_limits"})
    # Checked first so that a bad N is named as such, not as a bad palm size.
    fingers = integer("hand.fingers", table["fingers"], minimum=2)
    palm_keys = [k for k in ("palm_side", "palm_circumradius", "palm_length") if k in table]
    if len(palm_keys) != 1:
        raise ProblemError("hand.palm_side",
                           "give exactly one of palm_side, palm_circumradius, palm_length")
    key = palm_keys[0]
    size = positive_float(f"hand.{key}", table[key])
    if key == "palm_side":
        if fingers < 3:
            raise ProblemError("hand.palm_side", "is for N >= 3; use palm_length for N = 2")
        palm_radius = Hand.palm_radius_from_side(fingers, size)
    elif key == "palm_length":
        if fingers != 2:
            raise ProblemError("hand.palm_length", "is for N = 2; use palm_side for N >= 3")
        palm_radius = 0.5 * size
    else:
        palm_radius = size
    return Hand(fingers=fingers, link_lengths=table["link_lengths"], palm_radius=palm_radius,
                finger_radius=table["finger_radius"], joint_limits=table["joint_limits"])


def _object(shape: str, table: Mapping[str, Any], base: str | Path | None = None
            ) -> CageObject:
    allowed = _OBJECT_KEYS[shape]
    if shape == "mesh":
        from cageopt.mesh_objects.load import mesh_object  # lazy: trimesh only for mesh problems

        _check_keys("object", table, allowed, required={"path"})
        return mesh_object(table["path"], table.get("primitive", "auto"), base,
                           table.get("scale", 1.0))
    if shape == "ring":
        _check_keys("object", table, allowed, required={"outer_diameter", "inner_diameter"})
        return Torus(table["outer_diameter"], table["inner_diameter"])
    _check_keys("object", table, allowed, required={"radius"})
    return Sphere(table["radius"]) if shape == "sphere" else Disk(table["radius"])
