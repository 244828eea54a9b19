"""Where the robot was when it took a key-frame: the camera's pose in the torso frame and the torso's lean.

Both are what the robot itself reported (the head's kinematics, the inertial unit), saved with the key-frame
in the set's index -- and, for a picture taken on a robot and marked later, beside the picture in
`<name>.pose.json` until `keyframes annotate` moves them into the index. Measuring an instrument from a
key-frame needs them (core/vision/measure.py); finding it does not.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nao_guide.core.atomic import write_text_atomic
from nao_guide.core.stance import Tilt

POSE_SUFFIX = ".pose.json"


@dataclass(frozen=True)
class TakenFrom:
    T_torso_camera: np.ndarray | None = None
    torso_tilt: Tilt | None = None
    """The inertial unit's (roll, pitch), radians, or None if the robot did not say."""

    def to_json(self) -> dict[str, object]:
        node: dict[str, object] = {}
        if self.T_torso_camera is not None:
            node["camera_pose"] = [[round(float(x), 6) for x in row] for row in self.T_torso_camera]
        if self.torso_tilt is not None:
            node["torso_tilt_deg"] = [round(math.degrees(a), 4) for a in self.torso_tilt]
        return node


def parse_taken_from(node: dict[str, object]) -> tuple[TakenFrom, str]:
    """The pose and lean in a key-frame's JSON entry, and what is wrong with them ('' if nothing)."""
    T = None
    pose = node.get("camera_pose")
    if pose is not None:
        try:
            T = np.array(pose, np.float64)
        except (ValueError, TypeError):  # rows of different lengths, or words among the numbers
            return TakenFrom(), "'camera_pose' must be a 4x4 matrix of numbers"
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            return TakenFrom(), "'camera_pose' must be a 4x4 matrix"
    tilt = None
    raw = node.get("torso_tilt_deg")
    if raw is not None:
        if not (isinstance(raw, list) and len(raw) == 2 and all(isinstance(a, int | float) for a in raw)):
            return TakenFrom(T), "'torso_tilt_deg' must be [roll, pitch] in degrees"
        tilt = (math.radians(raw[0]), math.radians(raw[1]))
    return TakenFrom(T, tilt), ""


def pose_path(image: Path) -> Path:
    return image.with_name(image.stem + POSE_SUFFIX)


def write_taken_from(image: Path, taken: TakenFrom) -> Path:
    """Save where the robot was beside a picture it took (atomically)."""
    path = pose_path(image)
    write_text_atomic(path, json.dumps(taken.to_json(), indent=1) + "\n")
    return path


def read_taken_from(image: Path) -> TakenFrom:
    """What `write_taken_from` saved beside `image`; nothing known if there is no such file or it is broken
    (a picture from elsewhere is measured as if the robot stood upright with its head straight)."""
    path = pose_path(image)
    try:
        node = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return TakenFrom()
    taken, problem = parse_taken_from(node) if isinstance(node, dict) else (TakenFrom(), "not an object")
    return TakenFrom() if problem else taken
