"""Pictures of a cage (matplotlib 3-D PNG, GIF of a path) and its GLB export.

Views follow the paper's Figs. 11–14: a perspective view, the *front* view
(looking along +y at the hand's x–z plane, where finger 1 and, for N = 2,
finger 2 move) and the *side* view (looking along −x at the y–z plane); front
and side are orthographic, with a scale bar. The scene's parts come from
:mod:`.scene`.

matplotlib is imported inside the functions only (``cageopt.viz`` rule).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from cageopt._validate import FloatArray
from cageopt.viz.scene import COLOURS, Part, Scene, hand_parts, scene_parts

# --- matplotlib -------------------------------------------------------------------------------

#: (title, elevation, azimuth, orthographic) of the three panels [deg].
VIEWS = (("3-D", 22.0, -58.0, False), ("front (x–z)", 0.0, -90.0, True),
         ("side (y–z)", 0.0, 0.0, True))
#: Most ticks per axis: more run together at the labels' size whatever the hand's size.
TICKS = 4
#: The GIF's figure size [in] and resolution [dpi]: 960 × 480 pixel frames.
GIF_SIZE, GIF_DPI = (9.6, 4.8), 100


def _view_direction(elev: float, azim: float) -> FloatArray:
    """Unit vector from the scene towards the camera (matplotlib's convention)."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _shaded(parts: Sequence[Part], light: FloatArray) -> tuple[FloatArray, FloatArray]:
    """All triangles (T, 3, 3) and their shaded RGBA colours (T, 4)."""
    triangles, colours = [], []
    for part in parts:
        tri = np.asarray(part.mesh.triangles)
        normals = np.asarray(part.mesh.face_normals)
        lit = 0.45 + 0.55 * np.abs(normals @ light)
        rgba = np.tile(np.asarray(part.colour, float), (len(tri), 1))
        rgba[:, :3] *= lit[:, None]
        triangles.append(tri)
        colours.append(rgba)
    return np.concatenate(triangles), np.concatenate(colours)


def _bounds(parts: Sequence[Part]) -> tuple[FloatArray, float]:
    """Centre (3,) and half-size [m] of a cube around every part drawn (3-D
    axes do not clip: a part outside the cube would spill out of the panel)."""
    points = np.concatenate([p.mesh.vertices for p in parts])
    lo, hi = points.min(axis=0), points.max(axis=0)
    return 0.5 * (lo + hi), 0.55 * float((hi - lo).max())


def _scale_length(half: float) -> float:
    """A round scale-bar length [m] about a fifth of the view."""
    target = 0.4 * half
    for length in (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0):
        if length >= target:
            return length
    return 1.0


def _light(view: tuple[str, float, float, bool]) -> FloatArray:
    """The direction the parts are lit from in ``view`` (unit (3,))."""
    _, elev, azim, ortho = view
    return _view_direction(elev, azim + 25.0 if ortho else azim)


def _triangles(ax: Any, triangles: FloatArray, colours: FloatArray) -> Any:
    """Add (T, 3, 3) shaded triangles to ``ax`` as one collection (matplotlib
    depth-sorts the polygons within it); returns the collection."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    collection = Poly3DCollection(triangles, facecolors=colours, edgecolors="none",
                                  linewidths=0.0)
    ax.add_collection3d(collection)
    return collection


def draw(ax: Any, parts: Sequence[Part], view: tuple[str, float, float, bool],
         centre: FloatArray, half: float) -> None:
    """Draw the parts on a 3-D axes from one of :data:`VIEWS`."""
    _triangles(ax, *_shaded(parts, _light(view)))
    dress(ax, view, centre, half)


def dress(ax: Any, view: tuple[str, float, float, bool], centre: FloatArray,
          half: float) -> None:
    """Everything of a panel but the parts: limits, camera, labels, scale bar."""
    from matplotlib.ticker import MaxNLocator

    name, elev, azim, ortho = view
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.view_init(elev=elev, azim=azim)
    if ortho:
        ax.set_proj_type("ortho")
    ax.set_title(name, fontsize=10)
    labels = {"x": "x [m]", "y": "y [m]", "z": "z [m]"}
    ax.set_xlabel(labels["x"], fontsize=8)
    ax.set_ylabel(labels["y"], fontsize=8)
    ax.set_zlabel(labels["z"], fontsize=8)
    ax.tick_params(labelsize=6)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(TICKS))
    length = _scale_length(half)
    base = centre - 0.9 * half
    direction = {-90.0: np.array([1.0, 0.0, 0.0]), 0.0: np.array([0.0, 1.0, 0.0])}.get(
        azim, np.array([1.0, 0.0, 0.0]))
    end = base + length * direction
    ax.plot(*np.stack([base, end]).T, color="black", linewidth=2.5)
    ax.text(*(0.5 * (base + end) + np.array([0.0, 0.0, 0.06 * half])),
            f"{length * 100:g} cm", fontsize=7, ha="center")
    if ortho:  # a flat view: the axis across the line of sight carries no information
        if azim == -90.0:
            ax.set_yticks([])
            ax.set_ylabel("")
        else:
            ax.set_xticks([])
            ax.set_xlabel("")


def render_png(scene: Scene, out: str | Path, *, cobstacles: bool = False,
               surface: bool = False, dpi: int = 110) -> Path:
    """Write the three views of ``scene`` to a picture (PNG, or the format of
    the suffix); returns its path."""
    out = Path(out)
    scene_figure(scene, cobstacles=cobstacles, surface=surface).savefig(out, dpi=dpi)
    return out


def scene_figure(scene: Scene, *, cobstacles: bool = False, surface: bool = False) -> Any:
    """The three views of ``scene`` as a matplotlib Figure (no pyplot)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    parts = scene_parts(scene, cobstacles=cobstacles, surface=surface)
    centre, half = _bounds(parts)
    fig = Figure(figsize=(13.5, 5.0))
    for k, view in enumerate(VIEWS):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        draw(ax, parts, view, centre, half)
    heading = scene.title + ("\n" + "   ".join(scene.notes) if scene.notes else "")
    fig.suptitle(heading, fontsize=10)
    legend = [("hand", COLOURS["finger"]), ("object", COLOURS["object"])]
    if scene.primitive is not None:
        legend.append(("primitive", COLOURS["primitive"]))
    if cobstacles:
        legend.append(("C-obstacles", (*COLOURS["cobstacle"][:3], 0.5)))
    if surface:
        legend.append(("cage surface" if scene.hand.fingers >= 3 else "hand loop",
                       (*COLOURS["surface"][:3], 0.6)))
    handles = [Rectangle((0, 0), 1, 1, color=colour) for _, colour in legend]
    fig.legend(handles, [label for label, _ in legend], loc="lower center",
               ncol=len(legend), fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.08, top=0.86, wspace=0.02)
    return fig


def render_gif(scene: Scene, out: str | Path, *, frames: int = 30, fps: int = 10,
               dpi: int = GIF_DPI, progress: Callable[[int, int], None] | None = None) -> Path:
    """An animation (GIF, pillow) of the hand along ``scene.path`` (or, without
    one, the straight joint-space line from the open hand to ``scene.theta``),
    front and 3-D views, the object fixed at its pose; ``progress(done, total)``
    is called after every frame.

    The panels (panes, ticks, labels, scale bars) do not move: they are drawn
    once and every frame restores that picture and draws only the triangles
    (hand and object, depth-sorted together) and the heading. Redrawing whole
    3-D axes for every frame, twice (matplotlib's animation writer draws, then
    saves), cost 38–73 s for 30 frames; the object's mesh, also fixed, is built
    and shaded once.
    """
    from PIL import Image

    path = scene.path
    if path is None or len(path) < 2:
        start = scene.extra.get("start_theta", np.zeros_like(scene.theta))
        path = np.linspace(np.asarray(start, float), scene.theta, frames)
    path = np.asarray(path, float)
    # Resample by arc length so that the motion has an even pace.
    steps = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    at = np.linspace(0.0, steps[-1], frames) if steps[-1] > 0 else np.zeros(frames)
    states = np.stack([np.interp(at, steps, path[:, j]) for j in range(path.shape[1])], axis=1)
    first, last = hand_parts(scene.hand, states[0]), hand_parts(scene.hand, states[-1])
    fixed = scene_parts(scene, states[0])[len(first):]  # object (and primitive): never move
    centre, half = _bounds([*first, *last, *fixed])
    views = VIEWS[:2]
    fig, axes = gif_figure(centre, half, dpi)
    canvas = fig.canvas
    heading = fig.suptitle("", fontsize=9)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    shaded_fixed = [_shaded(fixed, _light(view)) for view in views]
    renderer = canvas.get_renderer()
    images = []
    for k, theta in enumerate(states):
        canvas.restore_region(background)
        hand = hand_parts(scene.hand, theta)
        for ax, view, (tri, rgba) in zip(axes, views, shaded_fixed, strict=True):
            moving, colours = _shaded(hand, _light(view))
            collection = _triangles(ax, np.concatenate([moving, tri]),
                                    np.concatenate([colours, rgba]))
            collection.do_3d_projection()  # project and depth-sort, as Axes3D.draw does
            collection.draw(renderer)
            collection.remove()
        heading.set_text(f"{scene.title}\nθ = [{', '.join(f'{v:.3f}' for v in theta)}] rad"
                         f"   ({k + 1}/{frames})")
        heading.draw(renderer)
        images.append(Image.frombuffer("RGBA", canvas.get_width_height(),
                                       bytes(canvas.buffer_rgba()), "raw", "RGBA", 0, 1))
        if progress is not None:
            progress(k + 1, frames)
    out = Path(out)
    # As matplotlib's PillowWriter writes them: every frame 1/fps s, looping.
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0)
    return out


def gif_figure(centre: FloatArray, half: float, dpi: int = GIF_DPI) -> tuple[Any, list[Any]]:
    """The GIF's figure (:data:`GIF_SIZE` at ``dpi``, an Agg canvas, no
    pyplot) and its two dressed panels (the first two :data:`VIEWS`) around
    the cube of ``centre`` (3,) and ``half`` [m]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=GIF_SIZE, dpi=dpi)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]
    for ax, view in zip(axes, VIEWS[:2], strict=True):
        dress(ax, view, centre, half)
    return fig, axes


def export_glb(scene: Scene, out: str | Path, *, cobstacles: bool = False,
               surface: bool = False) -> Path:
    """Export the scene (coloured meshes, palm frame [m]) as binary glTF."""
    glb = trimesh.Scene()
    for k, part in enumerate(scene_parts(scene, cobstacles=cobstacles, surface=surface)):
        mesh = part.mesh.copy()
        mesh.visual = trimesh.visual.ColorVisuals(
            mesh, face_colors=np.tile(np.round(np.asarray(part.colour) * 255), (len(mesh.faces),
                                                                                  1)))
        glb.add_geometry(mesh, node_name=f"{part.name}_{k}", geom_name=f"{part.name}_{k}")
    out = Path(out)
    out.write_bytes(glb.export(file_type="glb"))
    return out


def image_formats() -> tuple[str, ...]:
    """File suffixes (without the dot) that :func:`render_png` can write: the
    formats of matplotlib's own backends, less pgf (which needs LaTeX)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(set(FigureCanvasBase.get_supported_filetypes()) - {"pgf"}))
