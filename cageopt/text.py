"""How results read in the commands' reports: verdict words and objects.

Every report writes a status or verdict the same way (``no_cage`` →
``NO CAGE``) and an object by its defining sizes (``sphere, radius 0.1 m``).
"""

from __future__ import annotations

from enum import Enum

from cageopt.objects import CageObject


def verdict_words(status: Enum) -> str:
    """A status or verdict as the reports write it: upper case, words apart."""
    return str(status.value).replace("_", " ").upper()


def describe(obj: CageObject) -> str:
    """The object's shape and defining sizes, e.g. ``sphere, radius 0.1 m``
    (sizes [m] to four significant digits)."""
    fields = [f"{key.replace('_', ' ')} {value:.4g} m" if isinstance(value, float | int)
              else f"{key} {value}" for key, value in obj.to_json().items() if key != "shape"]
    return ", ".join([obj.shape, *fields])
