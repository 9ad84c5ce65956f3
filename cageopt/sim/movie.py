"""A GIF of one recorded shake test, drawn by MuJoCo's offscreen renderer.

The renderer needs an OpenGL context without a display: EGL (``MUJOCO_GL=egl``)
works on this machine; OSMesa does not. The backend is chosen when mujoco is
first imported, so set ``MUJOCO_GL`` before that (``cageopt simulate --gif``
does; :func:`write_gif` sets it only when mujoco is not imported yet). The
frames are written with Pillow.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError

#: Frames per second, and the most frames drawn.
FPS, MAX_FRAMES = 25, 60


def write_gif(model: Any, path: FloatArray, out: str | Path, *, width: int = 480,
              height: int = 360) -> int:
    """Write the (K, 7) recorded object poses ``path`` (position [m], quaternion
    [w, x, y, z]) of ``model`` (a compiled ``mujoco.MjModel`` whose only joint
    is the object's free joint) as a GIF; returns the number of frames."""
    if "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    from PIL import Image

    data = mujoco.MjData(model)
    picks = np.unique(np.linspace(0, len(path) - 1, min(MAX_FRAMES, len(path))).astype(int))
    camera = mujoco.MjvCamera()
    # Framed on the model at its start (MuJoCo's own centre and extent of the scene).
    camera.lookat[:] = model.stat.center
    camera.distance = 2.0 * float(model.stat.extent)
    camera.azimuth, camera.elevation = 60.0, -25.0
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as error:  # any GL failure means the same to the user
        raise ProblemError("--gif", f"MuJoCo's offscreen renderer is unavailable "
                           f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {error}") from None
    frames = []
    try:
        for k in picks:
            data.qpos[:7] = path[k]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            frames.append(Image.fromarray(renderer.render()))
    finally:
        renderer.close()
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / FPS),
                   loop=0)
    return len(frames)
