"""Where the robot points its head while it looks for the instrument, and to keep it in view.

At the head's home posture (zero yaw and pitch: where the key-frames were taken, the servo looks and the
robot plays) the bottom camera sees the accepted region whole, but a visitor's first put-down (26-36 cm
away, up to 12 cm to a side, 25 degrees turned) lies wholly in view in only three of five cases. Raised a
little and turned 17 degrees to either side, three postures see every such put-down whole (checked against
the nominal camera in tests/test_gaze.py); lowered, it sees one slid too close. The search goes through them
until the instrument is seen; once it is, the head takes the posture that sees it whole, home as soon as home
does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import CameraModel, T_torso_camera
from nao_guide.core.frames import apply

HeadPosture = tuple[float, float]
"""(HeadYaw, HeadPitch), radians."""
HOME: HeadPosture = (0.0, 0.0)
LOOK_DOWN: HeadPosture = (0.0, 0.3)
"""Lowered: an instrument slid too close (12-18 cm from the torso) shows its near bars from here; from home
it leaves the view below 16-18 cm."""


@dataclass(frozen=True)
class GazeConfig:
    """The search postures and how the head moves between them."""

    search: tuple[HeadPosture, ...] = (HOME, (0.0, -0.15), (0.3, -0.15), (-0.3, -0.15), LOOK_DOWN)
    """Home, then raised a little (the far part of the table), then turned to the left and the right, then
    down..."""
    down_first_within: float = 0.19
    """... or down first when it went out of view last seen nearer than this (m along torso x: the region's
    near edge): visitors slide it toward the robot more often than anywhere else, and overshoot."""
    margin_px: float = 12.0
    """Corners nearer the image's edge than this do not count as in view."""
    move_seconds: float = 0.4
    """A gentle head move between postures (HeadYaw's top speed would take a tenth of that)."""


DEFAULT_GAZE = GazeConfig()


def clamp_posture(posture: HeadPosture) -> HeadPosture:
    """Within the head joints' limits."""
    yaw, pitch = nm.clamp_angles(nm.HEAD_JOINTS, np.array(posture, float))
    return float(yaw), float(pitch)


def corners_in_view(T_torso_instrument: np.ndarray, corners: np.ndarray, posture: HeadPosture,
                    camera: CameraModel | None = None, margin_px: float = DEFAULT_GAZE.margin_px) -> int:
    """How many of the instrument's corner key-points (instrument frame, N x 3) the bottom camera sees with
    the head at `posture` (the nominal camera on the head's kinematics)."""
    camera = camera or CameraModel()
    uv = camera.project(T_torso_camera(*posture), apply(T_torso_instrument, corners))
    return int(np.sum(np.isfinite(uv).all(axis=1) & camera.inside(np.nan_to_num(uv, nan=-1e9), margin_px)))


def posture_for(T_torso_instrument: np.ndarray, corners: np.ndarray, config: GazeConfig = DEFAULT_GAZE,
                camera: CameraModel | None = None) -> HeadPosture:
    """The search posture that sees the instrument whole (home first, as the search goes), else the one
    that sees most of its corners."""
    seen = [corners_in_view(T_torso_instrument, corners, p, camera, config.margin_px) for p in config.search]
    whole = [p for p, n in zip(config.search, seen, strict=True) if n == len(corners)]
    return whole[0] if whole else config.search[int(np.argmax(seen))]


def next_search(current: HeadPosture | None, config: GazeConfig = DEFAULT_GAZE,
                last_seen: np.ndarray | None = None) -> HeadPosture:
    """The search posture after `current` (round the list; home's successor when `current` is none of them);
    `LOOK_DOWN` first when the instrument has just gone out of view near the robot (`last_seen`, its last
    T_torso_instrument, nearer than `down_first_within`)."""
    postures: Sequence[HeadPosture] = config.search
    if last_seen is not None and float(last_seen[0, 3]) < config.down_first_within and LOOK_DOWN in postures \
            and current != LOOK_DOWN:
        return LOOK_DOWN
    k = postures.index(current) if current in postures else -1
    return postures[(k + 1) % len(postures)]


__all__ = ["DEFAULT_GAZE", "HOME", "LOOK_DOWN", "GazeConfig", "HeadPosture", "clamp_posture", "corners_in_view",
           "next_search", "posture_for"]
