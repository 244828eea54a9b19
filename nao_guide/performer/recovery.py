"""The performer's recovery after a pause: arms up, the instrument found again (asking for it to be put back
and waiting if it left the region), and which beaters to check again (one look each: did it slip?)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from nao_guide.core.kinematics.bar_move import BarSurface
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.servo import ArmEstimate, ServoStep, VisualServo, slipped
from nao_guide.performer.motion import Motion
from nao_guide.performer.records import Perception, PlayConfig
from nao_guide.performer.watching import Eyes, HeadsSeen

IN_FLIGHT = 0.1
"""After a pause, this long (s) for a strike in flight to finish before the arms go up."""
PUT_BACK_POLL = 1.0
"""While waiting for the instrument to be put back, one look this often (s)."""
MOVED = 1e-3
"""The instrument found again this far (m) from where it was counts as moved."""
SLIP_CHECK_MINIMUM = 0.4
"""The shortest move (s) to a beater's E bar for the slip check (as the servo's)."""


class Recovery:
    """Recovery steps on one robot; `perceive` finds the instrument (the performer's), `say` says a prompt."""

    def __init__(self, motion: Motion, eyes: Eyes, config: PlayConfig, perceive: Callable[[], Perception],
                 say: Callable[[str], None]) -> None:
        self.motion = motion
        self.eyes = eyes
        self.config = config
        self.perceive = perceive
        self.say = say

    def find_again(self) -> bool:
        """Arms up, then find the instrument again, waiting for it to be put back if needed (asked once);
        False (said so) if it was not back in the region within `wait_for_instrument`."""
        robot = self.motion.robot
        robot.wait_until(robot.time() + IN_FLIGHT)  # let a strike in flight finish
        self.motion.safe_pose()
        deadline = robot.time() + self.config.wait_for_instrument
        asked = False
        while True:
            perception = self.perceive()
            if perception.found and perception.in_region:
                break
            if robot.time() > deadline:
                self.say("cannot_play_here")
                return False
            if not asked:
                self.say("put_back")
                asked = True
            self.motion.wait_until(robot.time() + PUT_BACK_POLL)
        return True

    def slipped(self, servo: VisualServo, estimates: Mapping[Side, ArmEstimate], bars: Sequence[BarSurface],
                normal: np.ndarray, on_heads: HeadsSeen | None) -> list[Side]:
        """One look at both beaters over their E bars (the first step of `servo`, built on `estimates`): the
        arms whose head is not where the estimate says."""
        step = servo.first()
        if not isinstance(step, ServoStep):
            return list(SIDES)
        heads = {s: servo.estimates[s].head for s in step.commands}
        goals = {s: c.q for s, c in step.commands.items()}
        self.motion.settle(self.motion.travel(goals, heads, self.config.servo_move_speed, SLIP_CHECK_MINIMUM,
                                              bars, normal))
        image = self.eyes.look()
        expected = {s: c.expected_head for s, c in step.commands.items()}
        sightings = self.eyes.heads(image, expected, expected, self.config.servo.search_radius, on_heads)
        out = [s for s in SIDES if s not in step.commands]
        for side, command in step.commands.items():
            estimate = estimates.get(side)
            if estimate is None or slipped(estimate, command.q, sightings[side], self.config.servo) is not None \
                    or not sightings[side].found:
                out.append(side)
        self.motion.safe_pose()
        return out


def moved_since(old: np.ndarray | None, new: np.ndarray) -> bool:
    """The instrument, found again at `new`, is not where it was (`old`; None: not known)."""
    return old is None or float(np.linalg.norm(new[:3, 3] - old[:3, 3])) > MOVED


__all__ = ["IN_FLIGHT", "MOVED", "PUT_BACK_POLL", "SLIP_CHECK_MINIMUM", "Recovery", "moved_since"]
