"""What the detector says about one frame: a `Detection` (found or not, why, how well), and the frame it needs.

Kept apart from the detector itself so that whoever only reads detections (the tracker, the guide, the
performer, previews) depends on these types, not on the matching machinery.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal, Protocol

import numpy as np

DetectionMode = Literal["detect", "track"]
"""How a pose was found: a full detection against the key-frames, or following the last one (tracking)."""


class CameraFrame(Protocol):
    """What the detector needs of a frame (robot.base.CameraImage is one)."""

    @property
    def bgr(self) -> np.ndarray: ...

    @property
    def time(self) -> float: ...

    @property
    def T_torso_camera(self) -> np.ndarray: ...


class Reason(StrEnum):
    """Why the instrument was not found."""

    WRONG_SIZE = "wrong_size"
    TOO_DARK = "too_dark"
    TOO_BRIGHT = "too_bright"
    TOO_FEW_MATCHES = "too_few_matches"
    OUT_OF_VIEW = "out_of_view"
    IMPLAUSIBLE = "implausible"
    ROUGH = "rough"
    """Seen by its bars' colours only (too far, turned or to a side for the key-frames): an estimate to
    guide by, not a pose to play from."""


@dataclass(frozen=True)
class Quality:
    keyframe: str = ""
    """Image of the key-frame matched (tracking: the one it started from)."""
    matches: int = 0
    inliers: int = 0
    rms_px: float = math.nan
    visible: float = 0.0
    tilt_deg: float = math.nan
    spread: float = 0.0


@dataclass(frozen=True)
class Support:
    """The matched points a pose rests on: where they are in the frame and on the instrument."""

    image_px: np.ndarray
    plane_xy: np.ndarray


@dataclass(frozen=True)
class Detection:
    found: bool
    time: float
    """Capture time of the frame."""
    T_torso_instrument: np.ndarray | None = None
    T_camera_instrument: np.ndarray | None = None
    T_torso_camera: np.ndarray | None = None
    quality: Quality = field(default_factory=Quality)
    reason: Reason | None = None
    message: str = ""
    """For people: why it was not found and what to do ("" when found)."""
    keypoints_px: np.ndarray | None = None
    """The five key-points where the pose puts them in the frame (for a live preview)."""
    estimate: np.ndarray | None = None
    """A rough T_torso_instrument when it was seen but not accepted (partly out of view): for guidance."""
    support: Support | None = None
    mode: DetectionMode = "detect"
    elapsed_s: float = 0.0

    def __bool__(self) -> bool:
        return self.found


def not_found(frame: CameraFrame, reason: Reason, message: str, t0: float, quality: Quality | None = None,
              estimate: np.ndarray | None = None) -> Detection:
    """A Detection saying why the instrument is not in `frame` (timed from `t0`, a perf_counter reading)."""
    return Detection(False, frame.time, T_torso_camera=frame.T_torso_camera, quality=quality or Quality(),
                     reason=reason, message=message, estimate=estimate, elapsed_s=time.perf_counter() - t0)
