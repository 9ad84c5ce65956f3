"""The pictures, checked on the image or the figure's artists: the sweep
plot's legend keys are all visible and the margin's zero level is not hidden
under the boundary line; C-obstacles stay inside the panels; the GIF's frames
are large enough; no two tick labels of a panel overlap, for 4-, 5- and
6-finger hands, in the PNG and the GIF."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb

from cageopt.problem import load_problem, problem_from_dict
from cageopt.viz import plot_sweep
from cageopt.viz import render as viz_render
from cageopt.viz.scene import scene_from_problem, scene_parts

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def pixels(figure: Any) -> tuple[np.ndarray, Any]:
    """The figure drawn by Agg: (H, W, 3) RGB in [0, 1], and its renderer."""
    canvas = figure.canvas if isinstance(figure.canvas, FigureCanvasAgg) else \
        FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3] / 255.0, canvas.get_renderer()


def inside(image: np.ndarray, box: Any) -> np.ndarray:
    """(H, W) mask of the pixels in a display-space bounding box (origin bottom left)."""
    height, width = image.shape[:2]
    rows, columns = np.mgrid[0:height, 0:width]
    up = height - 1 - rows
    return (columns >= box.x0) & (columns <= box.x1) & (up >= box.y0) & (up <= box.y1)


def boundary_frame() -> Any:
    """A made-up sweep whose smallest caged y at each x lies exactly on the
    margin's zero level (margin = y − x, caged where it is ≥ 0)."""
    import pandas as pd

    values = np.linspace(0.1, 0.2, 6)
    return pd.DataFrame([{"key": f"{x}-{y}", "design": i, "margin": y - x, "x": x, "y": y,
                          "caged": bool(y >= x), "status": "caged" if y >= x else "no_cage"}
                         for i, (x, y) in enumerate(itertools.product(values, values))])


def red_outside_legend(boundary: bool) -> int:
    figure = plot_sweep(boundary_frame(), "x", "y", boundary=boundary)
    image, renderer = pixels(figure)
    legend = figure.axes[0].get_legend().get_window_extent(renderer)
    red = np.linalg.norm(image - np.array(to_rgb("tab:red")), axis=2) < 0.15
    return int((red & ~inside(image, legend)).sum())


def test_the_zero_level_is_not_hidden_under_the_boundary_line() -> None:
    alone = red_outside_legend(boundary=False)
    assert alone > 100  # the dashed zero level is drawn
    assert red_outside_legend(boundary=True) >= 0.6 * alone  # and stays in sight


def test_every_legend_key_of_the_boundary_plot_is_visible() -> None:
    figure = plot_sweep(boundary_frame(), "x", "y", boundary=True)
    image, renderer = pixels(figure)
    legend = figure.axes[0].get_legend()
    labels = [text.get_text() for text in legend.get_texts()]
    assert labels == ["no cage", "margin = 0", "smallest caged y"]
    background = np.median(image[inside(image, legend.get_window_extent(renderer))], axis=0)
    for label, handle in zip(labels, legend.legend_handles, strict=True):
        key = image[inside(image, handle.get_window_extent(renderer).padded(2.0))]
        contrast = np.linalg.norm(key - background, axis=1)
        assert np.sum(contrast > 0.35) >= 5, label  # a key one can see on the legend


def sphere_hand(fingers: int) -> Any:
    """The paper's sphere problem with ``fingers`` fingers (the same palm side)."""
    data = load_problem(PROBLEMS / "paper_sphere.toml").to_dict()
    data["hand"]["fingers"] = fingers
    return problem_from_dict(data, f"sphere_{fingers}")


def test_c_obstacles_stay_inside_the_panels() -> None:
    scene = scene_from_problem(sphere_hand(4), [1.469, 0.1018, 0.416])
    figure = viz_render.scene_figure(scene, cobstacles=True)
    drawn = np.concatenate([part.mesh.vertices
                            for part in scene_parts(scene, cobstacles=True)])
    inflated = 0.01 + 0.1  # the finger radius plus the sphere's
    tip = 0.1 * sum(np.sin(np.cumsum([1.469, 0.1018, 0.416])))  # the fingertips' height [m]
    assert drawn[:, 2].max() >= tip + inflated - 1e-3  # the fingertips' C-obstacles are drawn
    for ax in figure.axes[:3]:
        for axis, limits in enumerate((ax.get_xlim(), ax.get_ylim(), ax.get_zlim())):
            assert limits[0] <= drawn[:, axis].min() and drawn[:, axis].max() <= limits[1]


def crowded_tick_labels(figure: Any, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """``label / label`` for every two tick labels of one axis closer than
    half a label's height (they read as one): boxes taken as each is drawn
    (a 3-D axis places its labels while it draws)."""
    import matplotlib.text

    drawn: dict[int, Any] = {}
    draw = matplotlib.text.Text.draw

    def recording(text: Any, renderer: Any) -> None:
        draw(text, renderer)
        if text.get_visible() and text.get_text():
            drawn[id(text)] = text.get_window_extent(renderer)

    monkeypatch.setattr(matplotlib.text.Text, "draw", recording)
    pixels(figure)
    monkeypatch.undo()
    found, labels = [], 0
    for ax in figure.axes:
        if ax.name != "3d":
            continue
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            shown = [(t.get_text(), drawn[id(t)]) for t in axis.get_ticklabels()
                     if id(t) in drawn]
            labels += len(shown)
            for (a, box_a), (b, box_b) in itertools.combinations(shown, 2):
                gap = 0.25 * max(box_a.height, box_b.height)
                if box_a.padded(gap).overlaps(box_b.padded(gap)):
                    found.append(f"{a} / {b}")
    assert labels >= 10  # the labels were found
    return found


@pytest.mark.parametrize("fingers", [4, 5, 6])
def test_no_tick_labels_run_together_in_the_png(fingers: int,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    scene = scene_from_problem(sphere_hand(fingers), [1.2, 0.3, 0.5])
    figure = viz_render.scene_figure(scene)
    figure.set_dpi(110)  # render's default
    assert crowded_tick_labels(figure, monkeypatch) == []


def test_the_cuboid_render_has_its_tick_labels_apart(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = load_problem(PROBLEMS / "cuboid.toml")
    scene = scene_from_problem(problem, [1.4297, 0.1411, 0.5608])
    figure = viz_render.scene_figure(scene)
    figure.set_dpi(110)
    assert crowded_tick_labels(figure, monkeypatch) == []


def test_gif_frames_are_large_and_their_ticks_apart(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    from PIL import Image

    scene = scene_from_problem(sphere_hand(6), [1.2, 0.3, 0.5])
    out = viz_render.render_gif(scene, tmp_path / "a.gif", frames=2)
    with Image.open(out) as gif:
        width, height = gif.size
    assert width >= 800 and height >= 400  # two panels of at least 400 × 400 pixels
    parts = scene_parts(scene)
    centre, half = viz_render._bounds(parts)
    figure, _ = viz_render.gif_figure(centre, 1.7 * half)  # the open hand widens the cube
    assert tuple(figure.canvas.get_width_height()) == (width, height)
    assert crowded_tick_labels(figure, monkeypatch) == []
