"""The simulated camera's lens: this robot's own intrinsics (which differ from the datasheet's) and its lens
distortion. The renderer draws with these; the robot knows them only from its own calibration."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.vision.calibration import Calibration
from nao_guide.robot.sim.camera_settings import CameraEffects

RENDER_PIXEL_CENTRE = 0.5
"""MuJoCo puts the optical axis on the corner between the four middle pixels: at (319.5, 239.5) in OpenCV's
convention, where pixel centres are whole numbers (measured: rendered checkerboard corners sit 0.5 px up
and left of nominal_intrinsics' projections)."""
MUJOCO_PRINCIPAL_SIGN = -1.0
"""MuJoCo's camera `principal` offset moves the image the other way from OpenCV's cx, cy (measured: +10 px
of principal offset puts the rendered checkerboard 10 px left and up)."""
LENS_STREAM = 12
"""Seed stream of this robot's intrinsics (other streams seed clutter, motors, noise, ...)."""


def true_intrinsics(effects: CameraEffects, seed: int) -> np.ndarray:
    """This robot's camera matrix (in nominal_intrinsics' convention): the datasheet's, with the focal length
    and principal point moved by seeded amounts up to the scenario's spread."""
    K = nm.nominal_intrinsics()
    if not effects.own_intrinsics:
        return K
    focal, dx, dy = np.random.default_rng([seed, LENS_STREAM]).uniform(-1.0, 1.0, 3)
    K[0, 0] *= 1.0 + focal * effects.focal_error_pct / 100.0
    K[1, 1] *= 1.0 + focal * effects.focal_error_pct / 100.0
    K[0, 2] += dx * effects.principal_error_px
    K[1, 2] += dy * effects.principal_error_px
    return K


def set_renderer_intrinsics(model: mujoco.MjModel, camera_id: int, K: np.ndarray) -> None:
    """Make the renderer's camera draw with K (the camera is declared with sensorsize 1 x 1)."""
    w, h = model.cam_resolution[camera_id]
    sw, sh = model.cam_sensorsize[camera_id]
    nominal = nm.nominal_intrinsics(int(w), int(h))
    model.cam_intrinsic[camera_id] = [
        K[0, 0] * sw / w, K[1, 1] * sh / h,
        MUJOCO_PRINCIPAL_SIGN * (K[0, 2] - nominal[0, 2]) * sw / w,
        MUJOCO_PRINCIPAL_SIGN * (K[1, 2] - nominal[1, 2]) * sh / h,
    ]


def distortion_coefficients(effects: CameraEffects) -> np.ndarray:
    c = effects.calibration
    return np.zeros(5) if c is None else np.array(c.distortion)


def rendered_calibration(effects: CameraEffects, seed: int) -> Calibration:
    """What the simulated camera truly is (ground truth: for tests, benchmarks and checking a calibration),
    in OpenCV's pixel convention. With no intrinsics spread it is the datasheet's matrix with the lens."""
    K = true_intrinsics(effects, seed)
    K[0, 2] -= RENDER_PIXEL_CENTRE
    K[1, 2] -= RENDER_PIXEL_CENTRE
    label = "no distortion" if effects.calibration is None else f"{effects.distortion} distortion"
    return Calibration(K, distortion_coefficients(effects), name=f"simulated camera ({label})")


def distortion_maps(K: np.ndarray, distortion: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of the distorted image, where it lies in the ideal (pinhole) rendering."""
    w, h = size
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(pts, K, distortion, P=K).reshape(h, w, 2)
    return ideal[..., 0].astype(np.float32), ideal[..., 1].astype(np.float32)
