"""Pictures of cageopt results (matplotlib, imported lazily).

``cageopt.viz`` is the only package that imports matplotlib, and only inside
its functions, so ``import cageopt`` works without it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["plot_front", "plot_sweep", "save_figure"]


def __getattr__(name: str) -> Any:
    # Lazy: importing cageopt.viz must not import matplotlib.
    if name == "plot_front":
        from cageopt.viz import pareto_plot

        return pareto_plot.plot_front
    if name in __all__:
        from cageopt.viz import sweep_plots

        return getattr(sweep_plots, name)
    raise AttributeError(f"module 'cageopt.viz' has no attribute {name!r}")
