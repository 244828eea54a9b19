"""Motion blur from things moving in front of the camera during the exposure: a swinging arm and its beater.

The camera's own turning is a homography of one rendering (camera_motion.py). A beater swinging past a still
camera is not: it moves against the bars behind it. So the frame is rendered at a few instants of the
exposure, with every joint that does not carry the camera set back along its velocity, and the renderings
are averaged. A still scene (the arms at rest, as when the robot looks) costs nothing: one rendering.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

SAMPLE_SPACING_PX = 2.0
"""Renderings are made this far apart (at most) along the fastest moving point's image path."""
MAX_SAMPLES = 4
"""Renderings of one exposure at most (each one costs a whole render). A strike's flick (8 rad/s at WristYaw)
smears the head over about 30 px in 10 ms: four renderings show it as overlapping copies about 10 px apart,
a coarser trail than a real camera's, at four times the cost of a still frame."""
MIN_BLUR_PX = 0.75
"""A point moving less than this over the exposure leaves the frame as one rendering."""
DEPTH_FLOOR = 0.05
"""Nearest depth (m) used for the image speed of a moving point, so a point at the lens cannot blow it up."""


def camera_chain_dofs(model: mujoco.MjModel, camera_id: int) -> np.ndarray:
    """The degrees of freedom that move the camera (head, torso): their motion is the camera's own."""
    dofs: list[int] = []
    body = int(model.cam_bodyid[camera_id])
    while body > 0:
        start, count = int(model.body_dofadr[body]), int(model.body_dofnum[body])
        dofs.extend(range(start, start + count))
        body = int(model.body_parentid[body])
    return np.array(sorted(dofs), dtype=int)


class ObjectMotion:
    """Which instants of an exposure to render, for the bodies that move on their own (not the camera)."""

    def __init__(self, model: mujoco.MjModel, camera_id: int, watched_sites: list[int], focal_px: float) -> None:
        self.model, self.camera_id = model, camera_id
        self.sites = watched_sites
        """Points whose image speed decides the blur: the beater heads, the fastest things in view."""
        self.focal_px = focal_px
        self._mask = np.ones(model.nv)
        self._mask[camera_chain_dofs(model, camera_id)] = 0.0
        self._scratch = [mujoco.MjData(model) for _ in range(MAX_SAMPLES - 1)]
        """The earlier instants' states, made once (a frame is rendered from them before they are reused)."""

    def blur_px(self, data: mujoco.MjData, exposure_s: float) -> float:
        """How far the fastest watched point moves across the image during the exposure, pixels."""
        cam_pos = data.cam_xpos[self.camera_id]
        fastest = 0.0
        v = np.zeros(6)
        for site in self.sites:
            mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_SITE, site, v, 0)
            depth = max(float(np.linalg.norm(data.site_xpos[site] - cam_pos)), DEPTH_FLOOR)
            fastest = max(fastest, float(np.linalg.norm(v[3:])) / depth)
        return fastest * exposure_s * self.focal_px

    def earlier_states(self, data: mujoco.MjData, exposure_s: float) -> list[mujoco.MjData]:
        """States at the other instants of the exposure (ending now), each to be rendered; [] when nothing in
        view moves enough to blur."""
        blur = self.blur_px(data, exposure_s)
        if blur < MIN_BLUR_PX:
            return []
        n = int(min(math.ceil(blur / SAMPLE_SPACING_PX) + 1, MAX_SAMPLES))
        states = []
        qvel = data.qvel * self._mask
        for k in range(1, n):
            d = self._scratch[k - 1]
            d.qpos[:] = data.qpos
            d.mocap_pos[:], d.mocap_quat[:] = data.mocap_pos, data.mocap_quat
            mujoco.mj_integratePos(self.model, d.qpos, qvel, -exposure_s * k / (n - 1))
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_camlight(self.model, d)
            states.append(d)
        return states


__all__ = ["MAX_SAMPLES", "MIN_BLUR_PX", "SAMPLE_SPACING_PX", "ObjectMotion", "camera_chain_dofs"]
