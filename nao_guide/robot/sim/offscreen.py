"""MuJoCo's offscreen renderer on a thread of its own.

An OpenGL context is current in one thread at a time, and MuJoCo's renderer leaves its context current in
the thread that last rendered. The app renders the simulation from the guide's worker and from the screen,
and closes it from the main thread when the museum's staff quit; closing from there raised EGL_BAD_ACCESS
(a traceback instead of a goodbye, and the context never freed). Every call into the renderer therefore
runs on one thread made for it, which also keeps two threads from rendering at once.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np


class OffscreenRenderer:
    """`render(state, camera, option)` -> RGB uint8, from any thread; `close()` from any thread too."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int) -> None:
        self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mujoco-gl")
        self._renderer: mujoco.Renderer | None = self._thread.submit(mujoco.Renderer, model, height, width).result()

    def render(self, state: mujoco.MjData, camera: int | mujoco.MjvCamera,
               option: mujoco.MjvOption) -> np.ndarray:
        """The scene of `state` seen from `camera` (an id, or a free camera), drawn with `option`."""
        return self._thread.submit(self._render, state, camera, option).result()

    def _render(self, state: mujoco.MjData, camera: int | mujoco.MjvCamera, option: mujoco.MjvOption) -> np.ndarray:
        if self._renderer is None:
            raise RuntimeError("the simulation's renderer was closed")
        self._renderer.update_scene(state, camera=camera, scene_option=option)
        return self._renderer.render()

    def close(self) -> None:
        """Free the context on its own thread, then end the thread (a second close does nothing)."""
        if self._renderer is not None:
            renderer, self._renderer = self._renderer, None
            self._thread.submit(renderer.close).result()
        self._thread.shutdown()


__all__ = ["OffscreenRenderer"]
