"""The scenario's [robot.body] section: how NAO's body and motors differ from the rigid, perfect arm the
robot's own models assume (issue 12, item 1). Every effect is off by default, so the default world is the
one the README was measured in; LAB_BODY holds what a real NAO at a lab table has.

The effects are built from physics and NAO's data sheets (robot/sim/nao_links.py), never from the
estimators' parameters (core/servo/): gravity sag from finite servo stiffness, warming motors, link and
mount tolerances, a leaning and swaying torso, a creeping grip, the DCM cycle and a command latency.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

from nao_guide.core.tomlfile import TomlDoc, get_bool, get_number
from nao_guide.robot.sim.ranges import Range, check_ranges

BODY_RANGES: dict[str, Range] = {
    "full_torque_error_deg": (0.0, 10.0, "degrees"),
    "warm_stiffness_loss": (0.0, 0.6, ""),
    "warm_time_s": (1.0, 3600.0, "s"),
    "link_tolerance_mm": (0.0, 5.0, "mm"),
    "beater_length_mm": (0.0, 10.0, "mm"),
    "grip_creep_deg": (0.0, 1.0, "degrees per strike"),
    "torso_lean_deg": (0.0, 3.0, "degrees"),
    "torso_sway_nm_per_rad": (0.0, 5000.0, "N m/rad"),
    "camera_mount_mm": (0.0, 6.0, "mm"),
    "camera_mount_deg": (0.0, 3.0, "degrees"),
    "head_offset_deg": (0.0, 5.0, "degrees"),
    "inertial_error_deg": (0.0, 3.0, "degrees"),
    "dcm_cycle_ms": (0.0, 20.0, "ms"),
    "command_latency_ms": (0.0, 200.0, "ms"),
}
BODY_FLAGS = ("gravity", "torque_limits")
BODY_KEYS = BODY_FLAGS + tuple(BODY_RANGES)
TORSO_SWAY_MIN = 100.0
"""A sway spring below this cannot hold NAO up (its weight tips it over at about 5.3 kg x g x 0.3 m =
16 N m/rad); 0 welds the torso."""

# --- what a real NAO has (issue 12's `realism = "lab"` turns these on) ----------------------------------
LAB_GRAVITY = True
"""A real NAO's motor boards do not compensate gravity: the servos hold the arms' weight (physics)."""
LAB_FULL_TORQUE_ERROR_DEG = 3.0
"""Position error at which a servo gives its full torque, degrees. Aldebaran does not publish the motor
boards' gain; 3° makes an outstretched arm with a beater droop 1-2° at ShoulderPitch (0.6 N m of 1.33 N m),
which is the droop one sees on a NAO holding its arms out at stiffness 1."""
LAB_TORQUE_LIMITS = True
"""The joints' maximum torques (ros-naoqi URDF `effort`, i.e. Aldebaran's joint table; nao_links.py)."""
LAB_WARM_STIFFNESS_LOSS = 0.2
"""Servo gain lost by a fully warm motor: copper's resistance rises 0.39 %/K, so a winding 45 K above
ambient (NAO's arm motors reach 60-70 °C holding a pose) draws 15 % less current for the same command,
and the magnets lose another 5 % (NdFeB, -0.12 %/K)."""
LAB_WARM_TIME_S = 600.0
"""Thermal time constant of an arm motor, s: a NAO holding its arms up warms them over ten to twenty
minutes (an estimate from experience, not a published figure)."""
LAB_LINK_TOLERANCE_MM = 1.5
"""Manufacturing tolerance of each link length and the shoulder mount, ± mm per coordinate (injection-
moulded shells on machined brackets)."""
LAB_BEATER_LENGTH_MM = 3.0
"""A hand-made beater's length, ± mm from the nominal 160 mm."""
LAB_GRIP_CREEP_DEG = 0.05
"""How far a beater turns in NAO's three-finger hand on each strike, degrees (mean; the head is pushed up
by the bar's reaction). Not measured: a grip that moved much faster would be re-gripped by any visitor."""
LAB_TORSO_LEAN_DEG = 2.0
"""Largest lean of a NAO standing at a table in pitch and roll; each is drawn between a quarter of this
and this, so 0.5-2° (StandInit on a table top is never quite level)."""
LAB_TORSO_SWAY_NM_PER_RAD = 400.0
"""Ankle stiffness of a standing NAO, N m/rad: its legs' servos and flat feet let the torso sway a few
millimetres when the arms swing (about 2.5 N m of reaction over 0.3 m of leg)."""
LAB_CAMERA_MOUNT_MM = 3.0
"""How far the bottom camera sits from its nominal place in the head, ± mm per axis."""
LAB_CAMERA_MOUNT_DEG = 1.5
"""How far the bottom camera is turned from its nominal mount, ± degrees about each axis."""
LAB_HEAD_OFFSET_DEG = 1.0
"""Calibration error of HeadYaw and HeadPitch that the encoders do not report, ± degrees (NAO's
magnetic rotary encoders are zeroed at the factory to about a degree)."""
LAB_INERTIAL_ERROR_DEG = 0.5
"""How far NAO's inertial unit's torso angles (AngleX, AngleY) are off the truth, ± degrees per axis. Not
published by Aldebaran: a MEMS accelerometer's offset after factory calibration is some 10 mg, 0.5°."""
INERTIAL_NOISE_DEG = 0.05
"""Random error of each reading of the inertial unit's angles, degrees (one standard deviation)."""
LAB_DCM_CYCLE_MS = 10.0
"""NAOqi's DCM cycle on a V5, ms (the motor boards take a new command every cycle)."""
LAB_DCM_CYCLE_MS_V6 = 12.0
"""The same on a V6 (NAOqi 2.8's DCM runs at 83 Hz)."""
LAB_COMMAND_LATENCY_MS = 20.0
"""From a motion call to the first DCM command it causes, ms: about two DCM cycles (ALMotion plans a cycle
ahead, the DCM sends it the next); an estimate, a call over the network adds more."""

LAB_BODY: Mapping[str, float | bool] = MappingProxyType({
    "gravity": LAB_GRAVITY,
    "full_torque_error_deg": LAB_FULL_TORQUE_ERROR_DEG,
    "torque_limits": LAB_TORQUE_LIMITS,
    "warm_stiffness_loss": LAB_WARM_STIFFNESS_LOSS,
    "warm_time_s": LAB_WARM_TIME_S,
    "link_tolerance_mm": LAB_LINK_TOLERANCE_MM,
    "beater_length_mm": LAB_BEATER_LENGTH_MM,
    "grip_creep_deg": LAB_GRIP_CREEP_DEG,
    "torso_lean_deg": LAB_TORSO_LEAN_DEG,
    "torso_sway_nm_per_rad": LAB_TORSO_SWAY_NM_PER_RAD,
    "camera_mount_mm": LAB_CAMERA_MOUNT_MM,
    "camera_mount_deg": LAB_CAMERA_MOUNT_DEG,
    "head_offset_deg": LAB_HEAD_OFFSET_DEG,
    "inertial_error_deg": LAB_INERTIAL_ERROR_DEG,
    "dcm_cycle_ms": LAB_DCM_CYCLE_MS,
    "command_latency_ms": LAB_COMMAND_LATENCY_MS,
})
"""Every [robot.body] key at what a real NAO V5 at a lab table has: Body(**LAB_BODY)."""


@dataclass(frozen=True)
class Body:
    """NAO's body and motors as a physical thing; every default is today's ideal (rigid, exact, instant)."""

    gravity: bool = False
    """False: the arms and head are gravity-compensated (weightless); True: the servos carry them."""
    full_torque_error_deg: float = 0.0
    """Position error at which a servo gives its full torque, degrees; 0: today's stiff servos."""
    torque_limits: bool = False
    """True: no joint gives more than its maximum torque."""
    warm_stiffness_loss: float = 0.0
    """Fraction of servo stiffness a motor loses when fully warm; 0: motors never warm."""
    warm_time_s: float = LAB_WARM_TIME_S
    """Thermal time constant of the motors, s."""
    link_tolerance_mm: float = 0.0
    """Each arm link and shoulder mount off by up to this, mm per coordinate (seeded)."""
    beater_length_mm: float = 0.0
    """Each beater longer or shorter by up to this, mm (seeded)."""
    grip_creep_deg: float = 0.0
    """Mean turn of a beater in the hand per strike, degrees; it accumulates."""
    torso_lean_deg: float = 0.0
    """Largest torso lean in pitch and roll, degrees (seeded, each between a quarter of this and this)."""
    torso_sway_nm_per_rad: float = 0.0
    """Ankle spring of the standing robot, N m/rad; 0: the torso is welded to the world."""
    camera_mount_mm: float = 0.0
    """Bottom camera off its nominal mount by up to this, mm per axis (seeded)."""
    camera_mount_deg: float = 0.0
    """Bottom camera turned off its nominal mount by up to this, degrees per axis (seeded)."""
    head_offset_deg: float = 0.0
    """HeadYaw and HeadPitch calibration errors up to this, degrees (seeded); [robot.offsets_deg] wins."""
    inertial_error_deg: float = 0.0
    """The inertial unit's torso angles off by up to this, degrees per axis (seeded); 0: exact."""
    dcm_cycle_ms: float = 0.0
    """Commands reach the motors only every this many ms; 0: continuously."""
    command_latency_ms: float = 0.0
    """A move starts this long after it is commanded, ms."""

    def __post_init__(self) -> None:
        check_ranges(self, BODY_RANGES)
        if 0.0 < self.torso_sway_nm_per_rad < TORSO_SWAY_MIN:
            raise ValueError(f"Body.torso_sway_nm_per_rad = {self.torso_sway_nm_per_rad} cannot hold NAO up; "
                             f"use 0 (welded) or {TORSO_SWAY_MIN:g} to 5000 N m/rad")

    @property
    def stance(self) -> bool:
        """Whether the torso stands on sprung ankles (leans or sways) rather than being welded."""
        return self.torso_lean_deg > 0.0 or self.torso_sway_nm_per_rad > 0.0

    @property
    def dcm_cycle(self) -> float:
        """Seconds (0: continuous)."""
        return self.dcm_cycle_ms / 1000.0

    @property
    def command_latency(self) -> float:
        """Seconds."""
        return self.command_latency_ms / 1000.0

    @property
    def full_torque_error(self) -> float:
        """Radians."""
        return math.radians(self.full_torque_error_deg)


def lab_body() -> Body:
    """The body a real NAO V5 at a lab table has."""
    return Body(**LAB_BODY)  # type: ignore[arg-type]


def parse_body(doc: TomlDoc) -> Body:
    """Read [robot.body]; a key left out keeps its (ideal) default, a bad one names file, line and range."""
    table = "robot.body"
    node = doc.table(table, BODY_KEYS)
    defaults: dict[str, Any] = {f.name: f.default for f in fields(Body)}
    values: dict[str, Any] = {k: get_bool(doc, table, node, k, defaults[k]) for k in BODY_FLAGS}
    for key, (lo, hi, unit) in BODY_RANGES.items():
        values[key] = get_number(doc, table, node, key, defaults[key], lo, hi, unit)
    sway = values["torso_sway_nm_per_rad"]
    if 0.0 < sway < TORSO_SWAY_MIN:
        raise doc.problem(table, "torso_sway_nm_per_rad", f"{sway:g} N m/rad cannot hold NAO up",
                          f"use 0 (welded to the world) or {TORSO_SWAY_MIN:g} to 5000")
    return Body(**values)
