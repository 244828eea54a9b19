"""One simulated NAO's body as built: its seeded tolerances drawn from [robot.body], and the MJCF pieces
scene.py puts into the robot (masses, gravity compensation, link positions, the stance, the camera mount,
servo gains and torque limits).

With the ideal Body every piece is the text scene.py always wrote, so the default world is unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import quaternion_wxyz, rot_x, rot_y, rot_z
from nao_guide.robot.sim import nao_links as nl
from nao_guide.robot.sim.body import Body

TOLERANCE_STREAM = 0xB0D1
"""Mixed into the scenario seed so this robot's tolerances do not repeat another seeded draw."""
SWAY_DAMPING_RATIO = 0.3
"""A standing NAO rings a little after its arms stop: its ankle sway is lightly damped."""
MIN_LEAN_FRACTION = 0.25
"""Each lean axis is drawn between this fraction of torso_lean_deg and all of it."""
ARM_LINKS = ("Shoulder", "Bicep", "Elbow", "ForeArm", "Wrist")


@dataclass(frozen=True)
class ArmBuild:
    """Where one arm's joints and grip really are (nominal plus tolerances), in their parent frames."""

    shoulder: tuple[float, float, float]
    elbow: tuple[float, float, float]
    wrist: tuple[float, float, float]
    grip: tuple[float, float, float]
    beater_length: float


@dataclass(frozen=True)
class BodyBuild:
    """The body of one simulated robot: the scenario's Body plus everything drawn from the seed."""

    body: Body
    arms: dict[nm.Side, ArmBuild]
    lean: tuple[float, float]
    """Torso pitch (about y: + leans forward) and roll (about x: + raises the left shoulder), radians."""
    camera_shift: tuple[float, float, float]
    """Bottom camera's position error in the head frame, m."""
    camera_turn: tuple[float, float, float]
    """Bottom camera's rotation error about the head's x, y, z, radians."""
    inertial_bias: tuple[float, float] = (0.0, 0.0)
    """The inertial unit's error in roll and pitch, radians."""


def _nominal_arm(side: nm.Side) -> ArmBuild:
    x, y, z = (float(v) for v in nm.shoulder_position(side))
    return ArmBuild((x, y, z), nm.ELBOW_FROM_SHOULDER, nm.WRIST_FROM_ELBOW, nm.GRIP_FROM_WRIST, nm.BEATER_LENGTH)


def draw_body(body: Body, seed: int) -> BodyBuild:
    """This robot's tolerances, from the scenario seed (the same seed always builds the same robot)."""
    rng = np.random.default_rng([seed, TOLERANCE_STREAM])
    # Every draw is made whatever the keys, so turning one effect on does not reshuffle the others.
    link = rng.uniform(-1.0, 1.0, (len(nm.SIDES), 4, 3)) * body.link_tolerance_mm / 1000.0
    beater = rng.uniform(-1.0, 1.0, len(nm.SIDES)) * body.beater_length_mm / 1000.0
    lean_size = rng.uniform(MIN_LEAN_FRACTION, 1.0, 2) * rng.choice([-1.0, 1.0], 2)
    lean = lean_size * math.radians(body.torso_lean_deg)
    shift = rng.uniform(-1.0, 1.0, 3) * body.camera_mount_mm / 1000.0
    turn = rng.uniform(-1.0, 1.0, 3) * math.radians(body.camera_mount_deg)
    arms = {}
    for k, side in enumerate(nm.SIDES):
        nominal = _nominal_arm(side)
        if body.link_tolerance_mm == 0.0 and body.beater_length_mm == 0.0:
            arms[side] = nominal
            continue
        shoulder, elbow, wrist, grip = (_moved(p, link[k, j]) for j, p in enumerate(
            (nominal.shoulder, nominal.elbow, nominal.wrist, nominal.grip)))
        arms[side] = ArmBuild(shoulder, elbow, wrist, grip, nominal.beater_length + float(beater[k]))
    imu = rng.uniform(-1.0, 1.0, 2) * math.radians(body.inertial_error_deg)  # drawn last: nothing above moves
    return BodyBuild(body, arms, (float(lean[0]), float(lean[1])),
                     (float(shift[0]), float(shift[1]), float(shift[2])),
                     (float(turn[0]), float(turn[1]), float(turn[2])), (float(imu[0]), float(imu[1])))


def _moved(point: tuple[float, float, float], error: np.ndarray) -> tuple[float, float, float]:
    return (point[0] + float(error[0]), point[1] + float(error[1]), point[2] + float(error[2]))


def ideal_build() -> BodyBuild:
    return draw_body(Body(), 0)


def camera_mount(build: BodyBuild, position: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The camera's true pose in the head frame, given its nominal one (exactly it when mounted right)."""
    if build.body.camera_mount_mm == 0.0 and build.body.camera_mount_deg == 0.0:
        return position, R
    rx, ry, rz = build.camera_turn
    return position + np.array(build.camera_shift), rot_z(rz) @ rot_y(ry) @ rot_x(rx) @ R


def gravcomp(build: BodyBuild) -> str:
    """MuJoCo's gravcomp for the robot's moving bodies: 1 (weightless) unless the servos carry them."""
    return "0" if build.body.gravity else "1"


def _inertial(inertia: nl.LinkInertia) -> str:
    pos = " ".join(f"{v:.6g}" for v in inertia.com)
    full = " ".join(f"{v:.6g}" for v in inertia.inertia)
    return f'<inertial pos="{pos}" mass="{inertia.mass}" fullinertia="{full}"/>'


def arm_inertial(build: BodyBuild, side: nm.Side, link: str, ideal: str) -> str:
    """`ideal` (today's rounded masses) unless gravity is on: then the URDF's mass, centre and inertia."""
    return _inertial(nl.arm_link(side, link)) if build.body.gravity else ideal


def head_inertial(build: BodyBuild, ideal: str) -> str:
    return _inertial(nl.HEAD) if build.body.gravity else ideal


def servo_gain(build: BodyBuild, joint: str, ideal_kp: float) -> float:
    """Position gain, N m/rad: the joint's maximum torque at `full_torque_error`, or today's gain."""
    if build.body.full_torque_error_deg == 0.0:
        return ideal_kp
    return nl.MAX_TORQUE[joint] / build.body.full_torque_error


def torque_limit_xml(build: BodyBuild, joint: str) -> str:
    """The actuator's forcerange attribute (leading space), or nothing when torques are unlimited."""
    if not build.body.torque_limits:
        return ""
    limit = nl.MAX_TORQUE[joint]
    return f' forcerange="{-limit} {limit}"'


def stance_open(build: BodyBuild) -> str:
    """The sprung ankles the torso stands on (empty when the torso is welded to the world): a body at the
    ankle axis, leaned by this robot's lean, with pitch and roll springs, carrying the legs' mass."""
    body = build.body
    if not body.stance:
        return ""
    pitch, roll = build.lean
    quat = " ".join(f"{v:.8g}" for v in quaternion_wxyz(rot_y(pitch) @ rot_x(roll)))
    lines = [f'<body name="stance" pos="0 0 {-nl.ANKLE_BELOW_TORSO}" quat="{quat}">']
    if body.torso_sway_nm_per_rad > 0.0:
        k = body.torso_sway_nm_per_rad
        inertia = _standing_inertia()
        damping = 2.0 * SWAY_DAMPING_RATIO * math.sqrt(k * inertia)
        for name, axis in (("AnklePitch", "0 1 0"), ("AnkleRoll", "1 0 0")):
            lines.append(f'<joint name="{name}" type="hinge" axis="{axis}" stiffness="{k:.6g}" '
                         f'damping="{damping:.6g}"/>')
    lx, ly, lz = nl.LEGS_COM
    lines.append(f'<inertial pos="{lx} {ly} {lz + nl.ANKLE_BELOW_TORSO:.6g}" mass="{nl.LEGS_MASS}" '
                 f'diaginertia="0.02 0.02 0.005"/>')
    lines.append(f'<body name="torso" pos="0 0 {nl.ANKLE_BELOW_TORSO}">')
    lines.append(_inertial(nl.TORSO))
    return "\n".join(lines)


def torso_open(build: BodyBuild) -> str:
    """The torso's opening tag: today's welded one, or the stance and the torso standing on it."""
    return stance_open(build) or '<body name="torso" pos="0 0 0">'


def torso_close(build: BodyBuild) -> str:
    return "</body>\n</body>" if build.body.stance else "</body>"


def _standing_inertia() -> float:
    """Moment of inertia of the whole standing robot about its ankles, kg m² (point masses, enough for
    choosing the sway's damping)."""
    up = nl.ANKLE_BELOW_TORSO
    arms = 2 * sum(link.mass for link in nl.ARM_LINKS.values())
    return (nl.LEGS_MASS * (up + nl.LEGS_COM[2]) ** 2 + nl.TORSO.mass * up ** 2
            + arms * (up + nm.SHOULDER_OFFSET_Z) ** 2 + nl.HEAD.mass * (up + nm.NECK_OFFSET_Z) ** 2)


__all__ = ["ARM_LINKS", "ArmBuild", "BodyBuild", "arm_inertial", "camera_mount", "draw_body", "gravcomp",
           "head_inertial", "ideal_build", "servo_gain", "torque_limit_xml", "torso_close", "torso_open"]
