"""The instrument's 6-DoF pose from points on its plane and where the camera sees them.

Two solvers, both measured by `nao-guide bench vision`:
- `pose_from_plane_points`: every inlier match, placed on the instrument plane, into IPPE (the exact
  solution for a plane), then Levenberg-Marquardt refinement of the reprojection error with the lens model.
- `pose_from_keypoints`: the thesis' five key-points into solvePnP ITERATIVE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.core.frames import transform
from nao_guide.core.vision.calibration import Calibration

REFINE_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 1e-10)


@dataclass(frozen=True)
class PlanePose:
    """T_camera_instrument with how well it explains the points it was solved from."""

    T_camera_instrument: np.ndarray
    rms_px: float
    """Root-mean-square reprojection error of the points used, pixels."""
    used: np.ndarray
    """Boolean mask over the input points that the final pose was fitted to."""

    @property
    def rvec(self) -> np.ndarray:
        return cv2.Rodrigues(np.ascontiguousarray(self.T_camera_instrument[:3, :3]))[0].ravel()

    @property
    def tvec(self) -> np.ndarray:
        return self.T_camera_instrument[:3, 3].copy()


def to_transform(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3, 1))
    return transform(R, np.asarray(tvec, np.float64).ravel())


def _object(points_xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(points_xy, np.float64).reshape(-1, 2)
    return np.column_stack([xy, np.zeros(len(xy))])


def reprojection_errors(T_camera_instrument: np.ndarray, points_xy: np.ndarray, image_px: np.ndarray,
                        calibration: Calibration) -> np.ndarray:
    """Pixel distance between where the pose puts each plane point and where it was seen (N,)."""
    if len(points_xy) == 0:
        return np.zeros(0)
    rvec, _ = cv2.Rodrigues(np.ascontiguousarray(T_camera_instrument[:3, :3]))
    proj, _ = cv2.projectPoints(_object(points_xy), rvec, T_camera_instrument[:3, 3], calibration.K,
                                calibration.distortion)
    return np.linalg.norm(proj.reshape(-1, 2) - np.asarray(image_px, np.float64).reshape(-1, 2), axis=1)


def project_plane(T_camera_instrument: np.ndarray, points_xy: np.ndarray, calibration: Calibration) -> np.ndarray:
    """Pixels (N, 2) of plane points; NaN for points behind the camera."""
    obj = _object(points_xy)
    cam = obj @ T_camera_instrument[:3, :3].T + T_camera_instrument[:3, 3]
    rvec, _ = cv2.Rodrigues(np.ascontiguousarray(T_camera_instrument[:3, :3]))
    proj, _ = cv2.projectPoints(obj, rvec, T_camera_instrument[:3, 3], calibration.K, calibration.distortion)
    uv = proj.reshape(-1, 2)
    uv[cam[:, 2] <= 1e-6] = np.nan
    return uv


def intersect_plane(T_camera_instrument: np.ndarray, calibration: Calibration, px: np.ndarray) -> np.ndarray:
    """Plane (x, y) of the instrument seen at pixels `px` (N, 2); NaN where a ray misses the plane (the inverse
    of `project_plane`)."""
    ideal = calibration.undistort(px)
    rays = np.column_stack([(ideal[:, 0] - calibration.cx) / calibration.fx,
                            (ideal[:, 1] - calibration.cy) / calibration.fy, np.ones(len(ideal))])
    R, t = T_camera_instrument[:3, :3], T_camera_instrument[:3, 3]
    # In instrument coordinates the camera is at c = -R^T t and the rays are R^T r; the plane is z = 0.
    c = -R.T @ t
    d = rays @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -c[2] / d[:, 2]
    pts = c[None, :] + s[:, None] * d
    pts[~(s > 0)] = np.nan
    return pts[:, :2]


def pose_from_plane_points(points_xy: np.ndarray, image_px: np.ndarray, calibration: Calibration,
                           inlier_px: float = 2.0, guess: np.ndarray | None = None) -> PlanePose | None:
    """IPPE on all points, then LM refinement on those within `inlier_px` of the solution (twice)."""
    n = len(points_xy)
    if n < 4:
        return None
    obj = _object(points_xy)
    img = np.asarray(image_px, np.float64).reshape(-1, 1, 2)
    if guess is not None:
        rvec, _ = cv2.Rodrigues(np.ascontiguousarray(guess[:3, :3]))
        tvec = guess[:3, 3].reshape(3, 1).copy()
    else:
        ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, calibration.K, calibration.distortion,
                                                  flags=cv2.SOLVEPNP_IPPE)
        if not ok or not len(rvecs):
            return None
        rvec, tvec = rvecs[0], tvecs[0]
    used = np.ones(n, bool)
    for _ in range(2):
        if used.sum() < 4:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj[used], img[used], calibration.K, calibration.distortion,
                                          rvec.copy(), tvec.copy(), REFINE_CRITERIA)
        err = reprojection_errors(to_transform(rvec, tvec), points_xy, image_px, calibration)
        used = err < inlier_px
    if used.sum() < 4:
        return None
    T = to_transform(rvec, tvec)
    err = reprojection_errors(T, points_xy, image_px, calibration)
    return PlanePose(T, float(np.sqrt(np.mean(err[used] ** 2))), used)


FAR_OFF_PX = 1e5
"""Key-points a homography maps this far off the image are no view of the instrument (a degenerate fit)."""


def pose_from_keypoints(keypoints_xyz: np.ndarray, image_px: np.ndarray, calibration: Calibration) -> PlanePose | None:
    """The thesis' solver: solvePnP ITERATIVE on the five key-points."""
    obj = np.asarray(keypoints_xyz, np.float64).reshape(-1, 3)
    img = np.asarray(image_px, np.float64).reshape(-1, 1, 2)
    if not np.all(np.isfinite(img)) or np.abs(img).max() > FAR_OFF_PX:
        return None
    try:
        ok, rvec, tvec = cv2.solvePnP(obj, img, calibration.K, calibration.distortion, flags=cv2.SOLVEPNP_ITERATIVE)
    except cv2.error:  # a degenerate homography's points (e.g. all on a line): no pose, as the thesis would fail
        return None
    if not ok:
        return None
    T = to_transform(rvec, tvec)
    err = reprojection_errors(T, obj[:, :2], img.reshape(-1, 2), calibration) if np.allclose(obj[:, 2], 0) else \
        np.zeros(len(obj))
    return PlanePose(T, float(np.sqrt(np.mean(err ** 2))), np.ones(len(obj), bool))


def tilt_deg(T_torso_instrument: np.ndarray) -> float:
    """How far the instrument's plane is from level in the torso frame, degrees."""
    z = T_torso_instrument[:3, 2]
    return math.degrees(math.acos(max(-1.0, min(1.0, float(z[2])))))
