"""The robot shows the way as well as telling it: while it asks for the instrument to be slid a long way to
one side, the arm on that side points there (core/nao_model.py's POINT_POSE) and comes back to where it was
when the sentence has been said.

Only from the ready pose (never from a hover over the bars, never with the head searching), only for a
sideways move of at least `point_from_cm`, and with the arm on the side the instrument goes toward: the
visitor's hands are on the instrument, on the other side, and the hand stays high above the table and out of
the camera's view. Every key goes through the trajectory planner, which clamps it to the joints' limits and
speeds."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nao_guide.core.nao_model import POINT_POSE, Side, arm_joint_names, arm_pose
from nao_guide.core.placement import Advice, AdviceKind
from nao_guide.guide.events import GuideEvent, Pointed
from nao_guide.performer.motion import at_ready
from nao_guide.robot.base import Robot

SIDE_OF = {AdviceKind.LEFT: Side.LEFT, AdviceKind.RIGHT: Side.RIGHT}
"""The arm that shows a sideways move: the robot's left for "to my left"."""


@dataclass(frozen=True)
class PointingConfig:
    """When and how briskly the arm shows a move."""

    point_from_cm: float = 5.0
    """A sideways move this long or longer is shown (a shorter one is a nudge: words are enough)."""
    out_seconds: float = 1.0
    """Ready pose to pointing, and back: a calm gesture, a quarter of the joints' top speed or less."""
    hold_seconds: float = 0.5
    """Held at least this long, and as long as the sentence lasts."""
    settle_seconds: float = 0.1
    """Counted after the motion's end: the motors start a command some tens of milliseconds after it is sent
    (more over Wi-Fi), before the robot has measured how long."""


DEFAULT_POINTING = PointingConfig()


def pointing_side(advice: Advice, config: PointingConfig = DEFAULT_POINTING) -> Side | None:
    """The arm that shows `advice`: the side of its sideways part, if that part is long enough; else None."""
    for part in advice.parts():
        if part.kind in SIDE_OF and part.amount >= config.point_from_cm:
            return SIDE_OF[part.kind]
    return None


class Pointing:
    """Points an arm for a Guide (telling the UI: Pointed); `until` is when the arm is back where it
    was."""

    def __init__(self, robot: Robot, emit: Callable[[GuideEvent], None],
                 config: PointingConfig = DEFAULT_POINTING) -> None:
        self.robot = robot
        self.config = config
        self._emit = emit
        self.until = -math.inf

    def moving(self, now: float) -> bool:
        return now < self.until

    def show(self, advice: Advice, speech_seconds: float) -> Side | None:
        """Point with the arm `advice` calls for while it is said (`speech_seconds`), then back to where
        it was; nothing when no arm should move. Returns the arm that moved."""
        side = pointing_side(advice, self.config)
        now = self.robot.time()
        if side is None or self.moving(now) or not at_ready(self.robot, side):
            return None
        c = self.config
        names = arm_joint_names(side)
        back, point = self.robot.commanded_positions(names), arm_pose(POINT_POSE, side)
        hold_end = c.out_seconds + max(c.hold_seconds, speech_seconds - c.out_seconds)
        times = np.array([c.out_seconds, hold_end, hold_end + c.out_seconds])
        end = self.robot.start_trajectory(names, times, np.array([point, point, back]))
        self.until = end + c.settle_seconds
        self._emit(Pointed(now, side))
        return side


__all__ = ["DEFAULT_POINTING", "Pointing", "PointingConfig", "pointing_side"]
