"""The servo's looks as the performer makes them: each step's moves (planned over the bars), a frame, the
heads found in it, fed back to the servo until it has a result. The servo itself is pure (core/servo)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from nao_guide.core.kinematics.bar_move import Head
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.core.servo import ArmEstimate, ArmStatus, ServoMessage, ServoResult, ServoStep, VisualServo
from nao_guide.core.servo.thesis import ThesisServo
from nao_guide.core.vision.beater import HOUGH, BeaterMethod
from nao_guide.performer.creep import Creep
from nao_guide.performer.events import PlayEvent, ServoProgress
from nao_guide.performer.motion import Motion
from nao_guide.performer.watching import Eyes, HeadsSeen

Travel = Callable[[Mapping[Side, np.ndarray], Mapping[Side, Head], float, float, float], list[str]]
"""Arms to their goals over the bars (goals, heads, speed, shortest move, head yaw): the joints moved."""


def drive(servo: VisualServo | ThesisServo, motion: Motion, eyes: Eyes, travel: Travel, speed: float,
          minimum: float, on_heads: HeadsSeen | None) -> tuple[ServoResult, int]:
    """Run `servo` to its result on the robot: each step's moves (at `speed` of the joints' top speed, at
    least `minimum` s), settled, then a frame and the heads in it (the thesis' servo finds them as the thesis
    did, with HoughCircles). The result and the looks taken."""
    method: BeaterMethod | None = HOUGH.method if isinstance(servo, ThesisServo) else None
    looks = 0
    step: ServoStep | ServoResult = servo.first()
    while isinstance(step, ServoStep):
        heads = {s: servo.estimates[s].head for s in step.commands}
        goals = {s: c.q for s, c in step.commands.items()}
        motion.settle(travel(goals, heads, speed, minimum, step.head_yaw))
        image = eyes.look()
        looks += 1
        expected = {s: c.expected_head for s, c in step.commands.items()}
        joints = {s: motion.robot.joint_positions(arm_joint_names(s)) for s in step.commands}
        sightings = eyes.heads(image, expected, expected, step.search_radius, on_heads, method)
        step = servo.update(step, image.T_torso_camera, sightings, joints)
    return step, looks


def tell_result(result: ServoResult, estimates: Mapping[Side, ArmEstimate], now: float,
                tell: Callable[[PlayEvent], None], say: Callable[[str], None]) -> None:
    """What the servo found, arm by arm, as events (with the estimate), and said aloud when a person must help."""
    for side, report in result.reports.items():
        described = estimates[side].describe() if side in estimates else "no estimate"
        tell(ServoProgress(now, f"{side.value} beater: {report.status.value} after {report.iterations} looks "
                                f"({described})", side=side))
    for side, report in result.reports.items():  # the details are in the servo events above
        if report.status is ArmStatus.REGRIP:
            say(f"beater_wrong.{side.value}")
        elif report.status is ArmStatus.NOT_SEEN:
            say(f"beater_lost.{side.value}")


def kept_aim(result: ServoResult, before: Mapping[Side, ArmEstimate]) -> ServoResult:
    """A servo that checked arms already playing, with each whose head it did not see this time going on with
    the estimate it had (`before`): the beater was seen and played with until now, and a head lost in dim
    light is not a beater gone (bench play, a worn robot in the dark: its song stopped to ask for the beater
    it held). Reported as not converged, with the "not over its bar" message, not the call for the beater."""
    kept = {s for s, r in result.reports.items() if r.status is ArmStatus.NOT_SEEN and s in before}
    if not kept:
        return result
    reports = {s: (replace(r, status=ArmStatus.NOT_CONVERGED, message=ServoMessage("not_over_bar", s))
                   if s in kept else r) for s, r in result.reports.items()}
    estimates = {**result.estimates, **{s: before[s] for s in kept}}
    return replace(result, estimates=estimates, reports=reports)


def adopt(result: ServoResult, sides: Sequence[Side], estimates: dict[Side, ArmEstimate], again: bool, creep: Creep,
          now: float) -> ServoResult:
    """Take a servo of `sides` into `estimates`: what it learnt, or nothing (a stale estimate must not aim the
    arm), an arm already playing whose head it did not see keeping its aim (`again`: `kept_aim`); each arm
    seen starts its creep count (creep.py) at `now`. Returns the result as taken."""
    if again:
        result = kept_aim(result, estimates)
    usable = result.usable()
    for side in sides:
        if side in usable:
            if usable[side] is not estimates.get(side):  # seen again: the creep counts from here
                creep.servoed(side, now)
            estimates[side] = usable[side]
        else:
            estimates.pop(side, None)
    return result


__all__ = ["Travel", "adopt", "drive", "kept_aim", "tell_result"]
