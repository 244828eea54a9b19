"""The torso's lean, as NAO's inertial unit reports it, and the level frame it leans from.

A NAO standing at a table is never quite upright: it leans a degree or two on its ankles, so everything in
the torso frame -- the table, the instrument on it -- is tilted and shifted by that lean. Perception that
knows only the torso frame cannot tell a leaning robot from a tilted table; the inertial unit (on a NAO,
ALMemory's InertialSensor AngleX and AngleY) can. The level frame is the torso frame of the same robot
standing upright on the same ankles: a table of the right height is level in it, at the height the robot
expects.
"""

from __future__ import annotations

import math

import numpy as np

from nao_guide.core.frames import rot_x, rot_y, transform
from nao_guide.core.nao_model import ANKLE_BELOW_TORSO

Tilt = tuple[float, float]
"""(roll about the torso's x axis: + raises the left shoulder, pitch about its y axis: + leans forward), radians."""
UPRIGHT: Tilt = (0.0, 0.0)


def tilt_rotation(tilt: Tilt) -> np.ndarray:
    """R_level_torso: the torso's orientation in the level frame (pitch after roll, as NAO's angles are)."""
    roll, pitch = tilt
    return rot_y(pitch) @ rot_x(roll)


def tilt_of(R_level_torso: np.ndarray) -> Tilt:
    """The (roll, pitch) of a torso orientation; the inverse of `tilt_rotation` (yaw, which gravity cannot
    show, is dropped)."""
    R = np.asarray(R_level_torso, float)
    pitch = math.asin(float(np.clip(-R[2, 0], -1.0, 1.0)))
    return math.atan2(float(R[2, 1]), float(R[2, 2])), pitch


def T_level_torso(tilt: Tilt) -> np.ndarray:
    """The torso in the level frame: turned by `tilt` about the ankles, which stay where they are."""
    R = tilt_rotation(tilt)
    ankle = np.array([0.0, 0.0, -ANKLE_BELOW_TORSO])
    return transform(R, ankle - R @ ankle)


def describe(tilt: Tilt) -> str:
    """'leaning 1.2° forward and 0.8° to the left', as a person would say it."""
    roll, pitch = (math.degrees(a) for a in tilt)
    ahead = f"{abs(pitch):.1f}° {'forward' if pitch >= 0 else 'back'}"
    side = f"{abs(roll):.1f}° to the {'right' if roll >= 0 else 'left'}"
    return f"leaning {ahead} and {side}"
