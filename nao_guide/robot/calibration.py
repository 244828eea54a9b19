"""Calibrating a robot's camera from checkerboard views: the robot raises its head, a person shows the board
(9 x 6 inner corners, 15 mm squares) at varied poses, and OpenCV finds the intrinsics and lens distortion from
the pictures. For any Robot: `nao-guide calibrate` on a NAO, and the simulated owner who calibrates a simulated
robot (robot/sim/self_calibration.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from nao_guide.core.vision.calibration import CalibrationResult
    from nao_guide.robot.base import Robot

DEFAULT_VIEWS = 20
CALIBRATION_HEAD_PITCH = -0.45
"""The robot raises its head this much (rad; NAO's negative pitch is up) to look at a board held in front of
it, above the table, and lowers it again afterwards."""
MAX_MISSED = 10
"""Pictures in a row without a board in view before giving up."""


def collect_board_views(robot: Robot, count: int, inner_corners: tuple[int, int],
                        before_view: Callable[[int], None] | None = None,
                        progress: Callable[[str], None] | None = None) -> tuple[list[np.ndarray], tuple[int, int]]:
    """Take pictures until `count` show the whole board; returns their corners and the image size."""
    from nao_guide.core.vision.calibration import find_board

    say = progress or (lambda _m: None)
    views: list[np.ndarray] = []
    size = (0, 0)
    k = missed = 0
    while len(views) < count:
        if before_view is not None:
            before_view(k)
        image = robot.camera_image()
        size = image.size
        corners = find_board(image.bgr, inner_corners)
        k += 1
        if corners is None:
            missed += 1
            say(f"picture {k}: the whole board is not in view")
            if missed >= MAX_MISSED:
                raise RuntimeError(f"{missed} pictures in a row without the whole checkerboard "
                                   f"({inner_corners[0]}x{inner_corners[1]} inner corners): hold it fully in view, "
                                   "in good light, and not too steeply")
            continue
        missed = 0
        views.append(corners)
        say(f"view {len(views)}/{count}")
    return views, size


def look_up(robot: Robot, pitch: float = CALIBRATION_HEAD_PITCH) -> np.ndarray:
    """Raise the head toward a board held in front of the robot; returns the head angles to go back to."""
    from nao_guide.core.nao_model import HEAD_JOINTS

    before = robot.joint_positions(HEAD_JOINTS)
    robot.set_stiffness("Head", 1.0)
    robot.move_joints(HEAD_JOINTS, np.array([0.0, pitch]), 1.0)
    return before


def calibrate_robot(robot: Robot, count: int, inner_corners: tuple[int, int], square: float,
                    before_view: Callable[[int], None] | None = None,
                    progress: Callable[[str], None] | None = None, name: str = "calibrated") -> CalibrationResult:
    """Views of the board (`before_view(k)` gets the board into its k-th pose), then the calibration.
    Call `look_up` first when the board is held above the table."""
    from nao_guide.core.vision.calibration import calibrate

    views, size = collect_board_views(robot, count, inner_corners, before_view, progress)
    return calibrate(views, inner_corners, square, size, name)


__all__ = ["CALIBRATION_HEAD_PITCH", "DEFAULT_VIEWS", "MAX_MISSED", "calibrate_robot", "collect_board_views", "look_up"]
