"""The picture of a pareto front: margin against the proven capture region.

Two panels side by side: the capture's translation [mm] and rotation [deg]
against the margin [mm] (the rotation panel only when the object has an
orientation). Built on ``matplotlib.figure.Figure`` (no pyplot), headless.
"""

from __future__ import annotations

import math

from matplotlib.figure import Figure

from cageopt.front import ParetoFront


def plot_front(front: ParetoFront, title: str | None = None) -> Figure:
    """The front's points, margin descending, joined by a line."""
    oriented = any(p.capture.rotation is not None for p in front.points)
    figure = Figure(figsize=(9.0 if oriented else 5.0, 4.0), layout="constrained")
    panels = figure.subplots(1, 2 if oriented else 1, squeeze=False)[0]
    margins = [p.margin * 1e3 for p in front.points]
    series = [("capture translation [mm]", [p.translation * 1e3 for p in front.points])]
    if oriented:
        series.append(("capture rotation [deg]",
                       [math.degrees(p.rotation) for p in front.points]))
    for axes, (label, values) in zip(panels, series, strict=True):
        axes.plot(margins, values, "o-", color="tab:blue")
        axes.set_xlabel("margin [mm]")
        axes.set_ylabel(label)
        axes.grid(True, alpha=0.3)
        if not front.points:
            axes.text(0.5, 0.5, "no proven cage", ha="center", va="center",
                      transform=axes.transAxes)
    if title:
        figure.suptitle(title)
    return figure


__all__ = ["plot_front"]
