"""The thesis' own visual servo, as a baseline for ours (`nao-guide bench play`, `PlayConfig.servo_method`).

What the thesis does (section 3.3.1, "Visual-servoing approach", and its sub-sections "Detection of the
beater", "Fixing the error in the z-axis", "Fixing the error in the y-axis"): both beaters are sent by the
inverse kinematics to 2 cm above the two red E bars (the instrument's hover points); the desired place is
projected into the image (projectPoints) and the head is found with HoughCircles in a search window
around where it is expected. Then, per arm, first the height: "in a while loop" the shoulder motor in
pitch is moved by one degree up or down per look until the pixel error is "smaller than a set threshold";
then sideways: 1 mm is added to or taken from the y coordinate of the inverse kinematics per look, until
the error is below the threshold. The correction found (a shoulder-pitch offset and a sideways shift) is
then applied to every bar of that arm. Depth is assumed right ("Assuming that the beaters are in the
appropriate depth"). Its section 4.3.3: it coped with grip offsets up to about ±1.5 cm.

The text gives no number for the threshold nor a limit on the loops (the thesis' code is not at hand
here); where it is silent, `ThesisServoConfig` says what is used and why. The detector is the executor's
(the performer looks with HoughCircles for this servo: `vision.beater.HOUGH`); this module, like
`loop.VisualServo`, is pure: steps out, sightings in, a `ServoResult` at the end, so the performer runs it
through the same loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from nao_guide.core.frames import apply, inverse
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import Correction, ReachTable, Unreachable
from nao_guide.core.kinematics.bar_move import SHOULDER_PITCH
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.servo.estimate import MM_PER_M, N_PARAMS, ArmEstimate
from nao_guide.core.servo.geometry import corrected_solution, servo_bars
from nao_guide.core.servo.report import (
    ArmCommand,
    ArmReport,
    ArmStatus,
    ServoMessage,
    ServoResult,
    ServoStep,
    given_up,
)
from nao_guide.core.vision.beater import HeadSighting, sphere_features
from nao_guide.core.vision.calibration import Calibration

SIDEWAYS = np.array([0.0, 1.0, 0.0])
"""The torso's y axis (to the robot's left): the thesis' "y axis of the inverse kinematics"."""


@dataclass(frozen=True)
class ThesisServoConfig:
    """The thesis' servo in numbers. Angles in radians, lengths in metres, image sizes in pixels."""

    pitch_step: float = math.radians(1.0)
    """ShoulderPitch moved per look while fixing the height (section 3.3.1, "Fixing the error in the
    z-axis": "In each loop the robot adjust its motor by one degree")."""
    sideways_step: float = 0.001
    """The IK target's y moved per look while fixing the side (section 3.3.1, "Fixing the error in the
    y-axis": "adds or subtract 1 mm in the y axis of the inverse kinematics")."""
    tolerance_px: float = 6.0
    """"A set threshold" (section 3.3.1), whose value the text does not give. Ours (`ServoConfig.
    tolerance_px`), so that both servos stop on the same image criterion; it is also more than half the
    image motion of one 1 degree step over the E bars (about 10 px at 640x480), without which the height
    loop would bounce between two postures for ever."""
    max_looks: int = 30
    """Looks per arm before giving up. The thesis' loops have no limit ("in a while loop"); a benchmark
    needs one. 30 (12 s at the thesis' 2.5 frames a second) covers what it tolerated (section 4.3.3: about
    ±1.5 cm of grip offset, i.e. up to 15 looks sideways plus a few of height)."""
    max_misses: int = 3
    """Looks in a row without a circle before the arm is given up (the text does not say: ours)."""
    search_radius: float = 0.035
    """The search window around the expected head (section 3.3.1, "Detection of the beater": "we create a
    search window in the 2D image, around the position that we expect to find the beaters"); its size is
    not given: our detector's first-look window."""

    def __post_init__(self) -> None:
        if self.max_looks < 1:
            raise ValueError("max_looks must be at least 1")


DEFAULT_THESIS_SERVO = ThesisServoConfig()


@dataclass(frozen=True)
class ThesisEstimate(ArmEstimate):
    """The thesis' correction of one arm as an `ArmEstimate`, so that every bar is targeted with it as
    with ours: ShoulderPitch turned by `pitch` and the IK target moved by `sideways` along the torso's y.

    The command for a head wanted at p is IK(p + sideways y) with `pitch` added to ShoulderPitch; as an
    estimate, the real head of command q is the model's at q - pitch (a joint offset of -pitch) moved by
    -sideways y (in the torso frame, at every posture: the thesis shifts the target, not the hand)."""

    pitch: float = 0.0
    sideways: float = 0.0

    @property
    def torso_offset(self) -> np.ndarray:
        return -self.sideways * SIDEWAYS

    def head(self, q: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        return super().head(q, theta) + self.torso_offset

    def correction(self, q: np.ndarray, lower_by: float = 0.0) -> Correction:
        return Correction(self.joint_offsets.copy(), self.torso_offset + np.array([0.0, 0.0, lower_by]))

    def describe(self) -> str:
        return (f"{self.side.value}: shoulder pitch {math.degrees(self.pitch):+.0f} degrees, "
                f"{self.sideways * MM_PER_M:+.0f} mm sideways (the thesis' steps)")


def thesis_estimate(side: Side, pitch: float = 0.0, sideways: float = 0.0) -> ThesisEstimate:
    """The estimate for a ShoulderPitch turn of `pitch` (rad) and a sideways shift of `sideways` (m)."""
    theta = np.zeros(N_PARAMS)
    theta[SHOULDER_PITCH] = -pitch
    return ThesisEstimate(side, theta, pitch=pitch, sideways=sideways)


class ThesisAxis(StrEnum):
    """Which error an arm's loop is fixing: the height first, then the side (section 3.3.1)."""

    HEIGHT = "height"
    SIDEWAYS = "sideways"


@dataclass
class ThesisArm:
    """One arm in the thesis' loops."""

    side: Side
    axis: ThesisAxis = ThesisAxis.HEIGHT
    pitch: float = 0.0
    sideways: float = 0.0
    looks: int = 0
    misses: int = 0
    """Looks in a row that found no circle."""
    seen: bool = False
    error_px: float = math.nan
    status: ArmStatus | None = None
    message: ServoMessage | None = None
    reason: str = ""
    moves: list[tuple[ThesisAxis, int]] = field(default_factory=list)
    """Each move made: the axis and its sign (+1: pitch or y increased)."""

    @property
    def estimate(self) -> ThesisEstimate:
        return thesis_estimate(self.side, self.pitch, self.sideways)


class ThesisServo:
    """The thesis' servo as a state machine without I/O, with `VisualServo`'s interface: `first()` gives a
    step, `update(step, T_torso_camera, sightings)` the next step or a `ServoResult`. Both arms are looked
    at in the same frames, each going through its own loops (the looks per arm are as if one at a time)."""

    def __init__(self, T_torso_instrument: np.ndarray, instrument: Instrument, calibration: Calibration,
                 table: ReachTable | None = None, config: ThesisServoConfig = DEFAULT_THESIS_SERVO,
                 sides: Sequence[Side] = SIDES) -> None:
        self.T = T_torso_instrument
        self.instrument = instrument
        self.calibration = calibration
        self.table = table
        self.config = config
        self.sides = tuple(sides)
        self.arms = {s: ThesisArm(s) for s in self.sides}
        self.points = servo_bars(instrument)

    @property
    def estimates(self) -> dict[Side, ArmEstimate]:
        return {s: arm.estimate for s, arm in self.arms.items()}

    def hover(self, side: Side) -> np.ndarray:
        """Where the arm's head is wanted: 2 cm (the instrument's hover height) above its E bar."""
        return apply(self.T, self.instrument.hover_point(self.points[side]))

    def _command(self, arm: ThesisArm) -> ArmCommand | None:
        """IK to the hover point with the arm's correction so far; None if it cannot get there."""
        hover = self.hover(arm.side)
        try:
            q = corrected_solution(arm.estimate, hover, self.table)[0].q
        except Unreachable:
            return None
        return ArmCommand(arm.side, self.points[arm.side], q, hover, hover)

    def _step(self) -> ServoStep | ServoResult:
        commands: dict[Side, ArmCommand] = {}
        for side, arm in self.arms.items():
            if arm.status is not None:
                continue
            command = self._command(arm)
            if command is None:
                arm.status = ArmStatus.REGRIP
                arm.message = ServoMessage("regrip", side, "unreachable")
            else:
                commands[side] = command
        if not commands:
            return self.result()
        return ServoStep("servo", commands, self.config.search_radius)

    def first(self) -> ServoStep | ServoResult:
        return self._step()

    def update(self, step: ServoStep, T_torso_camera: np.ndarray, sightings: dict[Side, HeadSighting],
               joints: dict[Side, np.ndarray] | None = None) -> ServoStep | ServoResult:
        """Take in one look; `joints` is accepted for `VisualServo`'s interface and not used (the thesis
        compares pixels only)."""
        for side, command in step.commands.items():
            self._take_in(self.arms[side], command, T_torso_camera, sightings.get(side))
        return self._step()

    def _take_in(self, arm: ThesisArm, command: ArmCommand, T_torso_camera: np.ndarray,
                 sighting: HeadSighting | None) -> None:
        cfg = self.config
        arm.looks += 1
        if sighting is None or not sighting.found or sighting.features is None:
            arm.misses += 1
            arm.reason = sighting.message if sighting is not None else "no frame"
            if arm.misses >= cfg.max_misses:
                self._give_up(arm)
        else:
            arm.misses = 0
            arm.seen = True
            wanted = sphere_features(apply(inverse(T_torso_camera), command.wanted_head), self.calibration)
            error = sighting.features[:2] - wanted[:2]
            arm.error_px = float(np.hypot(error[0], error[1]))
            self._correct(arm, command.q, T_torso_camera, error)
        if arm.status is None and arm.looks >= cfg.max_looks:
            self._give_up(arm)

    def _correct(self, arm: ThesisArm, q: np.ndarray, T_torso_camera: np.ndarray, error: np.ndarray) -> None:
        """One pass of the loop being run: within the threshold, go on to the next axis (height, then side,
        then done); else one step against the error."""
        cfg = self.config
        height, side = self._split(arm, q, T_torso_camera, error)
        if arm.axis is ThesisAxis.HEIGHT:
            if abs(height) > cfg.tolerance_px:
                sign = -1 if height > 0 else 1
                arm.pitch += sign * cfg.pitch_step
                arm.moves.append((ThesisAxis.HEIGHT, sign))
                return
            arm.axis = ThesisAxis.SIDEWAYS  # the same frame starts the sideways loop
        if abs(side) > cfg.tolerance_px:
            sign = -1 if side > 0 else 1
            arm.sideways += sign * cfg.sideways_step
            arm.moves.append((ThesisAxis.SIDEWAYS, sign))
            return
        arm.status = ArmStatus.OK

    def _split(self, arm: ThesisArm, q: np.ndarray, T_torso_camera: np.ndarray, error: np.ndarray
               ) -> tuple[float, float]:
        """The image error (px) as the part a height step moves and the part a sideways step moves: the
        thesis' "up or down" and "left or right" pixel errors, with the directions in which one step of
        each moves the head in the image taken from the arm and camera models (about the image's v and u)."""
        estimate = arm.estimate
        T_camera_torso = inverse(T_torso_camera)
        head = estimate.head(q)
        pitched = q.copy()
        pitched[SHOULDER_PITCH] += self.config.pitch_step
        moved = (estimate.head(pitched), head + self.config.sideways_step * SIDEWAYS)
        at = sphere_features(apply(T_camera_torso, head), self.calibration)[:2]
        directions = np.column_stack([sphere_features(apply(T_camera_torso, m), self.calibration)[:2] - at
                                      for m in moved])
        steps = np.linalg.solve(directions, error)  # the error in steps of each axis
        lengths = np.linalg.norm(directions, axis=0)
        return float(steps[0] * lengths[0]), float(steps[1] * lengths[1])

    def _give_up(self, arm: ThesisArm) -> None:
        arm.status, arm.message = given_up(arm.side, arm.seen, arm.error_px, arm.looks)

    def result(self) -> ServoResult:
        reports = {s: ArmReport(a.status or ArmStatus.NOT_CONVERGED, a.looks, a.error_px, a.message, a.reason)
                   for s, a in self.arms.items()}
        return ServoResult(self.estimates, reports)


__all__ = ["DEFAULT_THESIS_SERVO", "ThesisArm", "ThesisAxis", "ThesisEstimate", "ThesisServo", "ThesisServoConfig",
           "thesis_estimate"]
