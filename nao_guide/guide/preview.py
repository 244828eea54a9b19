"""What the camera view shows: the green cross where the instrument's centre should be, the blue cross where
it is seen, the beater heads during the aim check."""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.placement import AcceptedRegion, Advice
from nao_guide.core.vision.beater import HeadSighting
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.detector import Detection
from nao_guide.core.vision.pose import project_plane
from nao_guide.guide.events import HeadMark, Preview
from nao_guide.robot.base import CameraImage


def _px(p: np.ndarray | None) -> tuple[float, float] | None:
    return None if p is None else (float(p[0]), float(p[1]))


def head_marks(sightings: dict[Side, HeadSighting]) -> tuple[HeadMark, ...]:
    return tuple(HeadMark(s.side, cast(tuple[float, float], _px(s.expected_px)), _px(s.centre_px) if s.found else None,
                          float(s.radius_px)) for s in sightings.values())


def placement_preview(frame: CameraImage, det: Detection, pose: np.ndarray | None, advice: Advice | None,
                      region: AcceptedRegion, calibration: Calibration, corners: np.ndarray) -> Preview:
    """A placement look as the camera view shows it (`pose`: the detection's pose, or its rough estimate;
    `corners`: the instrument's corner key-points, for the target outline)."""
    blue: tuple[float, float] | None = None
    if det.keypoints_px is not None and len(det.keypoints_px) >= 5:
        blue = _px(det.keypoints_px[4])  # the fifth key-point is the centre (the instrument frame's origin)
    elif pose is not None and det.T_torso_camera is not None:
        blue = project_centre(pose, det.T_torso_camera, calibration)
    green = target_px(frame.bgr, frame.T_torso_camera, region, calibration)
    outline = target_outline(frame.T_torso_camera, region, calibration, corners)
    return Preview(frame.time, frame.bgr, green, blue, advice, det.keypoints_px, found=det.found,
                   target_outline=outline)


def target_outline(T_torso_camera: np.ndarray, region: AcceptedRegion, calibration: Calibration,
                   corners: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The instrument's outline where the robot wants it: its four corner key-points at the region's nominal
    pose, in this frame, in the order that goes round it; () if one is behind the camera."""
    T_camera_instrument = np.linalg.inv(T_torso_camera) @ region.nominal_pose()
    px = project_plane(T_camera_instrument, np.asarray(corners)[:, :2], calibration)
    if not np.isfinite(px).all():
        return ()
    return tuple((float(u), float(v)) for u, v in px[list(OUTLINE_ORDER)])


OUTLINE_ORDER = (0, 1, 3, 2)
"""The corner key-points in the order that goes round the instrument (Instrument.corners: far-left, near-left,
far-right, near-right)."""


def target_px(bgr: np.ndarray, T_torso_camera: np.ndarray, region: AcceptedRegion,
              calibration: Calibration) -> tuple[float, float]:
    """The green cross: the accepted region's nominal instrument centre in this frame (the image centre if
    it cannot be projected)."""
    target = project_centre(region.nominal_pose(), T_torso_camera, calibration)
    if target is None or not all(math.isfinite(v) for v in target):
        h, w = bgr.shape[:2]
        return (w / 2, h / 2)
    return target


def project_centre(T_torso_instrument: np.ndarray, T_torso_camera: np.ndarray,
                   calibration: Calibration) -> tuple[float, float] | None:
    """Pixel of the instrument frame's origin (None: behind the camera)."""
    T_camera_instrument = np.linalg.inv(T_torso_camera) @ T_torso_instrument
    if T_camera_instrument[2, 3] <= 1e-6:
        return None
    px = project_plane(T_camera_instrument, np.zeros((1, 2)), calibration)
    return _px(px[0])
