"""A ball seen by a pinhole camera: its image features (u, v, rho) and their Jacobian, and the ball of known
radius whose silhouette cone is tangent to a set of rays (a linear fit, and RANSAC over cones through three).

Everything is in the camera's optical frame (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.vision.beater_config import BeaterDetectorConfig
from nao_guide.core.vision.calibration import Calibration

MAX_SIN_ALPHA = 0.999
"""A ball nearer than its radius over this is taken as at this distance (the camera is inside it otherwise)."""
MIN_CONE_RAYS = 5
"""Fewest rays a silhouette cone is fitted to (a plane through their tips has three unknowns, with margin)."""
MIN_FIT_RAYS = 6
"""Fewest edge rays that must agree on a silhouette, in RANSAC and after each refit."""
REFITS = 2
"""Refits on the rays that agree with the last fit, before the final one."""
DEGENERATE = 1e-12
"""Three rays in a plane (cross product this small) make no cone."""


def sphere_features(position_camera: np.ndarray, calibration: Calibration, radius: float = nm.BEATER_HEAD_RADIUS
                    ) -> np.ndarray:
    """(u, v, rho) of a ball centred at `position_camera`: ideal-pinhole pixel of the centre and apparent
    radius f tan(alpha), alpha = asin(R / distance) the half-angle of its silhouette cone."""
    x, y, z = (float(c) for c in position_camera)
    distance = math.sqrt(x * x + y * y + z * z)
    f = 0.5 * (calibration.fx + calibration.fy)
    rho = f * math.tan(math.asin(min(radius / distance, MAX_SIN_ALPHA)))
    return np.array([calibration.fx * x / z + calibration.cx, calibration.fy * y / z + calibration.cy, rho])


def feature_jacobian(position_camera: np.ndarray, calibration: Calibration,
                     radius: float = nm.BEATER_HEAD_RADIUS) -> np.ndarray:
    """d(u, v, rho) / d(position in the camera frame): the image Jacobian of a ball (3x3, px per m)."""
    x, y, z = (float(c) for c in position_camera)
    fx, fy = calibration.fx, calibration.fy
    f = 0.5 * (fx + fy)
    d2 = x * x + y * y + z * z
    # rho = f R / sqrt(d^2 - R^2): d rho / d p = -f R (d^2 - R^2)^(-3/2) p
    k = -f * radius * (d2 - radius * radius) ** -1.5
    return np.array([
        [fx / z, 0.0, -fx * x / (z * z)],
        [0.0, fy / z, -fy * y / (z * z)],
        [k * x, k * y, k * z],
    ])


def fit_sphere(rays: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Centre of the ball of `radius` whose silhouette cone is tangent to the unit `rays` (N, 3), and each
    ray's angular residual (rad); None if the rays do not outline a cone.

    Rays tangent to a ball make one angle alpha with the direction c to its centre: d . c = cos(alpha), so
    their tips lie on a plane of the unit sphere. Fitting that plane is linear (smallest eigenvector)."""
    if len(rays) < MIN_CONE_RAYS:
        return None
    mean = rays.mean(axis=0)
    _, vectors = np.linalg.eigh((rays - mean).T @ (rays - mean))
    c = vectors[:, 0]
    if c @ mean < 0:
        c = -c
    cos_alpha = float(mean @ c)
    if not 0.0 < cos_alpha < 1.0:
        return None
    sin_alpha = math.sqrt(1.0 - cos_alpha * cos_alpha)
    residual = (rays @ c - cos_alpha) / max(sin_alpha, 1e-9)
    return c * (radius / sin_alpha), residual


def rays_to(calibration: Calibration, px: np.ndarray) -> np.ndarray:
    ideal = calibration.undistort(px)
    m = np.column_stack([(ideal[:, 0] - calibration.cx) / calibration.fx,
                         (ideal[:, 1] - calibration.cy) / calibration.fy, np.ones(len(ideal))])
    return m / np.linalg.norm(m, axis=1, keepdims=True)


@dataclass
class BallFit:
    centre: np.ndarray
    inliers: np.ndarray
    rms_px: float


def ransac_sphere(rays: np.ndarray, radius: float, f: float, rho_bounds: tuple[float, float],
                   config: BeaterDetectorConfig) -> BallFit | None:
    """The ball whose silhouette most edge rays agree with (RANSAC over cones through three rays, apparent
    radius within `rho_bounds` px), refitted on those rays. Rays off the silhouette (the stick, a shadow,
    a dark band behind the ball) are left out rather than pulling the fit. All hypotheses at once."""
    n = len(rays)
    if n < MIN_FIT_RAYS:
        return None
    rng = np.random.default_rng(config.ransac_seed)
    # Drawn one by one as before (cheap): the same samples give the same fits the servo was measured with;
    # drawn all at once (another stream) they moved lab trial 0's second scale to 22 of 23.
    picks = np.array([rng.choice(n, 3, replace=False) for _ in range(config.ransac_iterations)])
    a, b, c = rays[picks[:, 0]], rays[picks[:, 1]], rays[picks[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    ok = norms >= DEGENERATE
    normals = normals[ok] / norms[ok, None]
    normals *= np.where(np.einsum("ij,ij->i", normals, a[ok]) < 0, -1.0, 1.0)[:, None]
    cosines = np.einsum("ij,ij->i", normals, a[ok])
    ok = (cosines > 0.0) & (cosines < 1.0)
    normals, cosines = normals[ok], cosines[ok]
    sines = np.sqrt(1.0 - cosines ** 2)
    ok = (f * sines >= rho_bounds[0] * cosines) & (f * sines <= rho_bounds[1] * cosines)  # f tan(alpha) in bounds
    if not ok.any():
        return None
    residual = f * (normals[ok] @ rays.T - cosines[ok, None]) / sines[ok, None]  # px
    agree = np.abs(residual) <= config.inlier_px
    best = agree[int(np.argmax(agree.sum(axis=1)))]
    best_count = int(best.sum())
    if best_count < MIN_FIT_RAYS:
        return None
    keep = best
    for _ in range(REFITS):
        fit = fit_sphere(rays[keep], radius)
        if fit is None:
            return None
        centre, _ = fit
        sin_alpha = radius / float(np.linalg.norm(centre))
        cos_alpha = math.sqrt(max(0.0, 1.0 - sin_alpha * sin_alpha))
        residual_px = f * (rays @ (centre / np.linalg.norm(centre)) - cos_alpha) / sin_alpha
        keep = np.abs(residual_px) <= config.inlier_px
        if keep.sum() < MIN_FIT_RAYS:
            return None
    fit = fit_sphere(rays[keep], radius)
    if fit is None:
        return None
    centre, residual = fit
    return BallFit(centre, keep, float(np.sqrt(np.mean((f * residual) ** 2))))
