"""NAO body facts: the one source for the simulation, the kinematics and the camera model.

Numbers come from Aldebaran's documentation, the ros-naoqi URDF and the thesis' code (DESIGN.md section 4).
Everything is in SI units (metres, radians, seconds).

The arm chain follows the thesis' DH model (its tables 3.1/3.2, after Kofinas et al.): ElbowOffsetY is
applied at the shoulder rather than after ShoulderRoll as in NAO's URDF. The difference on a real robot
(at most 15 mm times |ShoulderRoll|) is one of the model errors that visual servoing absorbs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

# --- link lengths (Aldebaran documentation), metres -------------------------------------------------
SHOULDER_OFFSET_Y = 0.098
ELBOW_OFFSET_Y = 0.015
UPPER_ARM_LENGTH = 0.105
LOWER_ARM_LENGTH = 0.05595
SHOULDER_OFFSET_Z = 0.100
HAND_OFFSET_X = 0.05775
HAND_OFFSET_Z = 0.01231
NECK_OFFSET_Z = 0.1265
HIP_OFFSET_Z = 0.085
THIGH_LENGTH = 0.100
TIBIA_LENGTH = 0.1029
ANKLE_BELOW_TORSO = HIP_OFFSET_Z + THIGH_LENGTH + TIBIA_LENGTH
"""The ankles' pitch axis below the torso origin with the legs straight (StandInit's knees are nearly so):
what a standing NAO leans about."""


class Side(StrEnum):
    """An arm. The right arm is the left arm mirrored in the torso's x-z plane."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def sign(self) -> int:
        """+1 for the left arm, -1 for the right: multiplies every y offset and mirrored angle."""
        return 1 if self is Side.LEFT else -1

    @property
    def prefix(self) -> str:
        return "L" if self is Side.LEFT else "R"

    @property
    def other(self) -> Side:
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


SIDES = (Side.LEFT, Side.RIGHT)

# --- joints -------------------------------------------------------------------------------------------
ARM_JOINTS = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw")
HEAD_JOINTS = ("HeadYaw", "HeadPitch")

AXIS_X = (1.0, 0.0, 0.0)
AXIS_Y = (0.0, 1.0, 0.0)
AXIS_Z = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint: its axis in the parent link frame, its limits and its top speed."""

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    max_speed: float

    def clamp(self, angle: float) -> float:
        return min(max(angle, self.lower), self.upper)


# Left-arm limits (rad) and speeds (rad/s); the right arm mirrors the roll joints.
_LEFT_ARM_LIMITS: dict[str, tuple[tuple[float, float, float], float, float, float]] = {
    "ShoulderPitch": (AXIS_Y, -2.08567, 2.08567, 8.26797),
    "ShoulderRoll": (AXIS_Z, -0.314159, 1.32645, 7.19407),
    "ElbowYaw": (AXIS_X, -2.08567, 2.08567, 8.26797),
    "ElbowRoll": (AXIS_Z, -1.54462, -0.0349066, 7.19407),
    "WristYaw": (AXIS_X, -1.82387, 1.82387, 24.6229),
}
_MIRRORED = ("ShoulderRoll", "ElbowRoll")
_HEAD_LIMITS = {
    "HeadYaw": (AXIS_Z, -2.08567, 2.08567, 8.26797),
    "HeadPitch": (AXIS_Y, -0.671952, 0.514872, 7.19407),
}


def _build_joints() -> dict[str, JointSpec]:
    joints: dict[str, JointSpec] = {}
    for side in SIDES:
        for joint, (axis, lo, hi, speed) in _LEFT_ARM_LIMITS.items():
            if side is Side.RIGHT and joint in _MIRRORED:
                lo, hi = -hi, -lo
            name = side.prefix + joint
            joints[name] = JointSpec(name, axis, lo, hi, speed)
    for name, (axis, lo, hi, speed) in _HEAD_LIMITS.items():
        joints[name] = JointSpec(name, axis, lo, hi, speed)
    return joints


JOINTS: dict[str, JointSpec] = _build_joints()


def arm_joint_names(side: Side) -> tuple[str, ...]:
    """NAOqi names of one arm's five joints, shoulder to wrist."""
    return tuple(side.prefix + j for j in ARM_JOINTS)


def hand_name(side: Side) -> str:
    return side.prefix + "Hand"


# --- arm geometry (the DH model above), metres ---------------------------------------------------
def shoulder_position(side: Side) -> np.ndarray:
    """Where the shoulder joints sit in the torso frame."""
    return np.array([0.0, side.sign * (SHOULDER_OFFSET_Y + ELBOW_OFFSET_Y), SHOULDER_OFFSET_Z])


ELBOW_FROM_SHOULDER = (UPPER_ARM_LENGTH, 0.0, 0.0)
WRIST_FROM_ELBOW = (LOWER_ARM_LENGTH, 0.0, 0.0)
GRIP_FROM_WRIST = (HAND_OFFSET_X, 0.0, 0.0)
"""The grip point: where the hand holds the beater, on the forearm axis (the DH end of the arm)."""

# --- beater (thesis: about 160 mm from grip to head, the head a ball) ------------------------------
BEATER_LENGTH = 0.160
BEATER_HEAD_RADIUS = 0.0125
BEATER_STICK_RADIUS = 0.004
BEATER_GRIP_MARK_FROM_GRIP = 0.0
"""The yellow line on the grip lines up with the middle finger when the beater is held right."""
BEATER_MASS = 0.030


def beater_direction(side: Side) -> np.ndarray:
    """Unit vector of the stick, grip to head, in the hand (wrist) frame: perpendicular to the forearm,
    pointing inward at zero angles, as in the thesis' DH tables."""
    return np.array([0.0, -side.sign * 1.0, 0.0])


# --- approximate link masses, kg (Aldebaran's mass table, rounded) -------------------------------
LINK_MASSES = {"shoulder": 0.09, "bicep": 0.16, "elbow": 0.065, "forearm": 0.078, "hand": 0.19}

# --- head and bottom camera ---------------------------------------------------------------------------
NECK_POSITION = (0.0, 0.0, NECK_OFFSET_Z)
BOTTOM_CAMERA_POSITION = (0.05071, 0.0, 0.01774)
"""Bottom camera in the head frame (head V4 and later)."""
BOTTOM_CAMERA_PITCH = 0.6929
"""Bottom camera looks down this much (rad) from the head's x axis."""

IMAGE_WIDTH = 640
IMAGE_HEIGHT = 480
CAMERA_HFOV = math.radians(60.9)
CAMERA_VFOV = math.radians(47.6)
CAMERA_FPS = 30.0


def nominal_intrinsics(width: int = IMAGE_WIDTH, height: int = IMAGE_HEIGHT) -> np.ndarray:
    """Pinhole camera matrix of an ideal V5 bottom camera (field of view from the datasheet)."""
    fx = (width / 2) / math.tan(CAMERA_HFOV / 2)
    fy = (height / 2) / math.tan(CAMERA_VFOV / 2)
    return np.array([[fx, 0.0, width / 2], [0.0, fy, height / 2], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraCalibration:
    """Intrinsics at 640x480, principal point at the image centre (thesis' measurements)."""

    fx: float
    fy: float
    distortion: tuple[float, float, float, float, float]

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, IMAGE_WIDTH / 2], [0.0, self.fy, IMAGE_HEIGHT / 2], [0, 0, 1.0]])


THESIS_CALIBRATIONS = {
    "v5": CameraCalibration(598.908, 563.512, (-0.03725, -0.01690, 0.00336, -0.00064, 0.11641)),
    "v6": CameraCalibration(644.218, 602.708, (0.16252, -0.66618, -0.00306, 0.00565, 0.68224)),
}


# --- postures -----------------------------------------------------------------------------------------
READY_POSE = {
    "ShoulderPitch": 0.35, "ShoulderRoll": 0.15, "ElbowYaw": -1.2, "ElbowRoll": -1.2, "WristYaw": 0.0,
}
"""Left-arm angles of the pose the robot starts and rests in: hands in front of the chest, beaters clear
of the instrument and the table. The right arm mirrors it."""

POINT_POSE = {
    "ShoulderPitch": 0.0, "ShoulderRoll": 0.6, "ElbowYaw": -1.2, "ElbowRoll": -0.05, "WristYaw": 0.0,
}
"""Left-arm angles of "this way": the arm stretched out level, forward and 34 degrees to the side, the hand
about 12 cm above the bars and 23 cm out from the middle, on the side the instrument is to go toward (the
visitor's hands are on the other): out of the bottom camera's view at every search posture
(tests/test_pointing.py). The right arm mirrors it."""


def mirrored_pose(left: dict[str, float]) -> dict[str, float]:
    """Full joint-name -> angle map for both arms from left-arm values (roll and yaw joints mirrored)."""
    pose: dict[str, float] = {}
    for side in SIDES:
        for joint, value in left.items():
            mirror = joint in ("ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw")
            pose[side.prefix + joint] = value * (side.sign if mirror else 1.0)
    return pose


def arm_pose(left: dict[str, float], side: Side) -> np.ndarray:
    """One arm's angles, in `arm_joint_names` order, of a pose given by its left-arm values."""
    pose = mirrored_pose(left)
    return np.array([pose[name] for name in arm_joint_names(side)])


# --- safety -------------------------------------------------------------------------------------------
def clamp_angles(names: tuple[str, ...] | list[str], angles: np.ndarray) -> np.ndarray:
    """Every joint command goes through here: angles outside a joint's range are cut to the range."""
    return np.array([JOINTS[n].clamp(float(a)) for n, a in zip(names, angles, strict=True)])


def min_duration(names: tuple[str, ...] | list[str], start: np.ndarray, goal: np.ndarray) -> float:
    """Shortest time a move can take without any joint exceeding its top speed."""
    travel = np.abs(np.asarray(goal, float) - np.asarray(start, float))
    speeds = np.array([JOINTS[n].max_speed for n in names])
    return float(np.max(travel / speeds)) if len(names) else 0.0


def safe_command(
    names: tuple[str, ...] | list[str], start: np.ndarray, goal: np.ndarray, duration: float
) -> tuple[np.ndarray, float]:
    """Clamp a move to the joint limits and stretch its duration so no joint goes faster than allowed."""
    for n in names:
        if n not in JOINTS:
            raise ValueError(f"unknown joint {n!r}; known joints: {', '.join(JOINTS)}")
    goal = clamp_angles(names, goal)
    return goal, max(float(duration), min_duration(names, start, goal))
