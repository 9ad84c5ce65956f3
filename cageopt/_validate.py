"""Small validators shared by the core dataclasses and the problem loader.

Each raises :class:`ProblemError` naming the field, so that the message can
be shown to a user as is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cageopt.errors import ProblemError, one_line

FloatArray = NDArray[np.float64]


def frozen_array(field: str, value: Any, shape: tuple[int | None, ...]) -> FloatArray:
    """A finite float array of the given shape (``None`` = any length), copied
    and made read-only."""
    if isinstance(value, str | bytes | bool):
        raise ProblemError(field, f"expected numbers, got {type(value).__name__}")
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ProblemError(field, f"expected numbers, got {one_line(repr(value))}") from None
    # np.array would silently read True as 1.0 and "0.1" as 0.1.
    refused = _not_a_number(value)
    if refused is not None:
        raise ProblemError(field, f"expected numbers, got {refused}")
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        want_text = "x".join("n" if s is None else str(s) for s in shape) or "scalar"
        got_text = "x".join(str(s) for s in array.shape) or "scalar"
        raise ProblemError(field, f"expected shape {want_text}, got {got_text}")
    if not np.isfinite(array).all():
        raise ProblemError(field, "must be finite (no NaN or inf)")
    array.setflags(write=False)
    return array


def _not_a_number(value: Any) -> str | None:
    """What in ``value`` (a number or nested lists, tuples or arrays) is not a
    number — "a boolean" or "a string" — or None."""
    if type(value) is float or type(value) is int:  # the common case, first
        return None
    if isinstance(value, bool | np.bool_):
        return "a boolean"
    if isinstance(value, str | bytes | np.str_ | np.bytes_):
        return "a string"
    if isinstance(value, np.ndarray) or hasattr(value, "__array__"):  # pandas, xarray …
        array = np.asarray(value)
        kind = array.dtype.kind
        if kind == "b":
            return "a boolean"
        if kind in "SU":
            return "a string"
        if kind in "mM":
            return "a date or duration"
        value = array.tolist() if kind == "O" else ()
    if isinstance(value, list | tuple):
        for item in value:
            if type(item) is float or type(item) is int:
                continue
            refused = _not_a_number(item)
            if refused is not None:
                return refused
    return None


def finite_float(field: str, value: Any) -> float:
    """A finite float (ints accepted, booleans and strings refused)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ProblemError(field, f"expected a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ProblemError(field, "must be finite (no NaN or inf)")
    return number


def positive_float(field: str, value: Any) -> float:
    """A finite float > 0."""
    number = finite_float(field, value)
    if number <= 0.0:
        raise ProblemError(field, f"must be positive, got {number:g}")
    return number


def nonnegative_float(field: str, value: Any) -> float:
    """A finite float >= 0."""
    number = finite_float(field, value)
    if number < 0.0:
        raise ProblemError(field, f"must be >= 0, got {number:g}")
    return number


def integer(field: str, value: Any, minimum: int) -> int:
    """An integer >= ``minimum`` (floats and booleans refused)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ProblemError(field, f"expected an integer, got {_shown(value)}")
    if value < minimum:
        raise ProblemError(field, f"must be >= {minimum}, got {value}")
    return int(value)


def boolean(field: str, value: Any) -> bool:
    """True or False (numpy's too); anything else refused (``"no"`` is not False)."""
    if not isinstance(value, bool | np.bool_):
        raise ProblemError(field, f"expected True or False, got {_shown(value)}")
    return bool(value)


def instance(field: str, value: Any, kind: type, what: str) -> Any:
    """``value`` when it is a ``kind`` (described to the user as ``what``)."""
    if not isinstance(value, kind):
        raise ProblemError(field, f"expected {what}, got {_shown(value)}")
    return value


def choice(field: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of the strings ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ProblemError(field, f"expected one of {', '.join(choices)}, got {_shown(value)}")
    return value


def optional_callable(field: str, value: Any) -> Any:
    """A callable, or None."""
    if value is not None and not callable(value):
        raise ProblemError(field, f"expected a function (or None), got {_shown(value)}")
    return value


def _shown(value: Any) -> str:
    """A value in a message: strings quoted (``'8'``), other objects by type."""
    if isinstance(value, str):
        return one_line(repr(value))
    if isinstance(value, bool | int | float):
        return repr(value)
    return f"a {type(value).__name__}"
