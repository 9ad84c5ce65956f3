"""Plots of design sweeps: a heatmap over two fields, a line over one.

Built on ``matplotlib.figure.Figure`` (no pyplot, no GUI backend), so they
work headless. Designs that are not caged are marked: hatched grey cells in
a heatmap, crosses on a line; designs recorded as errors as red crosses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.patheffects import withStroke

from cageopt.errors import ProblemError
from cageopt.sweep.executors import ERROR
from cageopt.sweep.store import smallest_caged

_NO_CAGE = "#d9d9d9"
_HATCH = "///"
_ZERO = "tab:red"
#: Drawing order: the dashed zero level of the margin above the boundary line,
#: which often runs along it, and both above the cells.
_BOUNDARY_Z, _ZERO_Z = 3, 4


def plot_sweep(frame: Any, x: str, y: str | None = None, z: str = "margin", *,
               boundary: bool = False, title: str | None = None,
               group: Sequence[str] = ()) -> Figure:
    """A figure of ``z`` over the sweep's ``x`` (and ``y``) fields.

    Args:
        frame: rows of a sweep (:func:`cageopt.sweep.sweep` or
            :func:`cageopt.sweep.store.read_sweep`).
        x, y: varied fields (columns); without ``y`` a line plot.
        z: the column shown (``margin`` [m], ``clearance`` [m], ``theta_1`` [rad] …),
            only where the design is caged.
        boundary: heatmap only — also draw the smallest caged ``y`` at each ``x``.
        group: line plot only — one line per value of these columns. The
            other varied fields that take several values are added to it, so
            that a line never joins designs that differ in more than ``x``.
    """
    checked = [("--x", x), ("--y", y), ("--z", z), *(("--group", g) for g in group)]
    for flag, column in checked:
        if column is not None and column not in frame.columns:
            shown = ", ".join(c for c in frame.columns if not c.startswith("_"))
            raise ProblemError(flag, f"no column {column!r} in the sweep; columns: {shown}")
    for flag, column in (("--x", x), ("--y", y), ("--z", z)):
        if column is not None and not _numeric(frame[column]):
            raise ProblemError(flag, f"column {column!r} is not numeric")
    if len(frame) == 0:
        raise ProblemError("sweep", "has no rows")
    figure = Figure(figsize=(6.4, 4.8), layout="constrained")
    axes = figure.add_subplot()
    if y is None:
        _line(axes, frame, x, z, _line_groups(frame, x, group))
    elif _is_grid(frame, x, y):
        _heatmap(figure, axes, frame, x, y, z, boundary)
    else:
        _scatter(figure, axes, frame, x, y, z)
    if title:
        axes.set_title(title)
    return figure


def save_figure(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` (format from the suffix: .png, .pdf, .svg)."""
    target = Path(path)
    try:
        figure.savefig(target, dpi=150)
    except (OSError, ValueError) as error:
        raise ProblemError("-o", f"cannot write {target} ({error})") from None
    return target


def _numeric(column: Any) -> bool:
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    return bool(is_numeric_dtype(column) or is_bool_dtype(column))


def _label(name: str) -> str:
    units = {"margin": " [m]", "clearance": " [m]", "time_s": " [s]"}
    if name.startswith("theta_"):
        return f"θ{name[6:]} [rad]"
    if any(name.endswith(k) for k in ("radius", "side", "length", "lengths", "diameter",
                                      "circumradius")) or "link_lengths" in name:
        return f"{name} [m]"
    return name + units.get(name, "")


def _is_grid(frame: Any, x: str, y: str) -> bool:
    xs, ys = frame[x].nunique(), frame[y].nunique()
    pairs = len(frame[[x, y]].drop_duplicates())
    return bool(pairs == len(frame) == xs * ys and xs > 1 and ys > 1)


def _edges(centres: Any) -> Any:
    """Cell edges around sorted cell centres."""
    c = np.asarray(centres, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    middle = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (middle[0] - c[0])], middle, [c[-1] + (c[-1] - middle[-1])]])


def _heatmap(figure: Figure, axes: Any, frame: Any, x: str, y: str, z: str,
             boundary: bool) -> None:
    xs, ys = np.sort(frame[x].unique()), np.sort(frame[y].unique())
    shown = frame[z].where(frame["caged"].astype(bool)).astype(float)
    values = frame.assign(_z=shown).pivot(index=y, columns=x, values="_z").reindex(
        index=ys, columns=xs).to_numpy()
    xe, ye = _edges(xs), _edges(ys)
    axes.add_patch(_background(xe, ye))
    mesh = axes.pcolormesh(xe, ye, np.ma.masked_invalid(values), cmap="viridis", shading="flat")
    figure.colorbar(mesh, ax=axes, label=_label(z) + " (caged designs)")
    handles: list[Any] = [Patch(facecolor=_NO_CAGE, hatch=_HATCH, edgecolor="grey",
                                label="no cage")]
    if z == "margin" and frame["margin"].notna().sum() >= 4 and min(len(xs), len(ys)) >= 2:
        # The zero level of the best margin, caged or not: where cages stop.
        margins = frame.pivot(index=y, columns=x, values="margin").reindex(
            index=ys, columns=xs).to_numpy(dtype=float)
        if np.nanmin(margins) < 0 < np.nanmax(margins):
            axes.contour(xs, ys, margins, levels=[0.0], colors=_ZERO, linewidths=1.2,
                         linestyles="--", zorder=_ZERO_Z)
            handles.append(Line2D([], [], color=_ZERO, linestyle="--", label="margin = 0"))
    errors = frame[frame["status"] == ERROR]
    if len(errors):
        (handle,) = axes.plot(errors[x], errors[y], "x", color="red", label="error")
        handles.append(handle)
    if boundary:
        line = smallest_caged(frame, x, y)
        if len(line):
            # White with a black edge: seen on dark cells and on the light legend alike.
            (handle,) = axes.plot(line[x], line[y], "o-", color="white", markersize=3,
                                  markeredgecolor="black", label=f"smallest caged {y}",
                                  zorder=_BOUNDARY_Z,
                                  path_effects=[withStroke(linewidth=3.0, foreground="black")])
            handles.append(handle)
    axes.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.8)
    axes.set_xlim(xe[0], xe[-1])
    axes.set_ylim(ye[0], ye[-1])
    axes.set_xlabel(_label(x))
    axes.set_ylabel(_label(y))


def _background(xe: Any, ye: Any) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((xe[0], ye[0]), xe[-1] - xe[0], ye[-1] - ye[0], facecolor=_NO_CAGE,
                     hatch=_HATCH, edgecolor="grey", linewidth=0, zorder=0)


def _scatter(figure: Figure, axes: Any, frame: Any, x: str, y: str, z: str) -> None:
    caged = frame["caged"].astype(bool)
    other = frame[~caged]
    axes.scatter(other[x], other[y], marker="x", color="grey", label="no cage", s=18)
    points = axes.scatter(frame[caged][x], frame[caged][y], c=frame[caged][z], cmap="viridis",
                          s=24)
    figure.colorbar(points, ax=axes, label=_label(z) + " (caged designs)")
    axes.legend(loc="upper left", fontsize="small")
    axes.set_xlabel(_label(x))
    axes.set_ylabel(_label(y))


def varied_fields(frame: Any) -> list[str]:
    """The sweep's varied fields: its columns that are not results (nor θ_j)."""
    from cageopt.sweep.store import RESULT_COLUMNS

    return [c for c in frame.columns if c not in RESULT_COLUMNS
            and not c.startswith(("theta_", "_"))]


def _line_groups(frame: Any, x: str, group: Sequence[str]) -> list[str]:
    """``group`` plus every other varied field with several values in ``frame``."""
    chosen = list(dict.fromkeys(group))
    for name in varied_fields(frame):
        if name != x and name not in chosen and _hashable(frame[name]).nunique() > 1:
            chosen.append(name)
    return chosen


def _hashable(column: Any) -> Any:
    """List values (a varied ``hand.link_lengths``) as tuples, so they can be grouped."""
    return column.map(lambda v: tuple(v) if isinstance(v, list | np.ndarray) else v)


def _line(axes: Any, frame: Any, x: str, z: str, group: list[str]) -> None:
    keyed = frame.assign(**{f"_group{k}": _hashable(frame[g]) for k, g in enumerate(group)})
    columns = [f"_group{k}" for k in range(len(group))]
    groups = keyed.groupby(columns, sort=True, dropna=False) if group else [((), frame)]
    for values, rows in groups:
        rows = rows.sort_values(x)
        label = ", ".join(f"{g}={_short(v)}" for g, v in zip(group, _tuple(values),
                                                              strict=True)) or None
        caged = rows["caged"].astype(bool)
        (line,) = axes.plot(rows[x], rows[z].where(caged), "o-", markersize=3, label=label)
        failed = rows[~caged]
        if len(failed):
            shown = failed[z].fillna(0.0) if z == "margin" else failed[z]
            axes.plot(failed[x], shown, "x", color=line.get_color())
    if z == "margin":
        axes.axhline(0.0, color="grey", linewidth=0.8)
    axes.plot([], [], "x", color="black", label="no cage")
    axes.legend(fontsize="small")
    axes.set_xlabel(_label(x))
    axes.set_ylabel(_label(z))


def _tuple(values: Any) -> tuple[Any, ...]:
    return values if isinstance(values, tuple) else (values,)


def _short(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return f"{value:.4g}" if isinstance(value, float) and math.isfinite(value) else str(value)
