"""The performer's moves: waited for in robot time with stop requests still heard, settled before a look,
planned over the bars (not through them), and the ready pose after a stop."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.kinematics.approach import approached
from nao_guide.core.kinematics.bar_move import BarSurface, Head, plan_bar_move
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.performer.records import PlayConfig
from nao_guide.performer.waiting import wait_polling
from nao_guide.robot.base import Robot

HEAD_STRAIGHT = 1e-3
"""Head yaw (rad) within which the head counts as looking straight ahead."""
HEAD_VIA = 0.7
"""A head move passes its approach key (approach.py) at this share of its duration."""


class Motion:
    """Moves of one robot as the performer makes them; `check_stop` raises PerformanceStopped on a stop request."""

    def __init__(self, robot: Robot, config: PlayConfig, check_stop: Callable[[], None]) -> None:
        self.robot = robot
        self.config = config
        self.check_stop = check_stop
        self.tick: Callable[[float], None] | None = None
        """Called at every poll while waiting (None: nothing to do then)..."""
        self.poll = config.poll
        """... which comes this often (s of robot time)."""
        self.head_approached = False
        """The head's last move was ours (arriving from one side): until then its gears' play is unknown."""

    def watch(self, tick: Callable[[float], None] | None, poll: float | None = None) -> None:
        """Call `tick(now)` every `poll` seconds while waiting from now on (None: stop, back to the usual poll)."""
        self.tick = tick
        self.poll = self.config.poll if tick is None or poll is None else poll

    def wait_until(self, t: float) -> None:
        """Wait for robot time `t`, checking for a stop request every `poll` seconds."""
        wait_polling(self.robot, t, self.poll, self.check_stop, self.tick)

    def start(self, names: Sequence[str], times: np.ndarray, angles: np.ndarray) -> float:
        """Begin a motion without waiting for it (NAOqi's post), return its end time."""
        return float(self.robot.start_trajectory(tuple(names), times, angles))

    def move(self, names: Sequence[str], goal: np.ndarray, speed: float, minimum: float = 0.15) -> None:
        """A head move at `speed` of the joints' top speed, arriving from one side (approach.py: the camera
        then sits the same way in its gears' play at every look), waited for (stop requests still heard)."""
        self.wait_until(self._head_move(names, goal, speed, minimum))

    def _head_move(self, names: Sequence[str], goal: np.ndarray, speed: float, minimum: float) -> float:
        """Start a head move arriving from one side; its end time."""
        start = self.robot.commanded_positions(tuple(names))
        goal = np.asarray(goal, float)
        via = nm.clamp_angles(tuple(names), approached(start + HEAD_VIA * (goal - start), goal, np.ones(len(goal))))
        duration = max(minimum, (nm.min_duration(tuple(names), start, via)
                                 + nm.min_duration(tuple(names), via, goal)) / speed)
        self.head_approached = True
        return self.start(names, np.array([HEAD_VIA * duration, duration]), np.vstack([via, goal]))

    def head_straight(self) -> None:
        """Turn the head back to looking straight ahead (where the instrument was perceived from)."""
        yaw = float(self.robot.joint_positions(("HeadYaw",))[0])
        if abs(yaw) > HEAD_STRAIGHT or not self.head_approached:
            self.move(("HeadYaw",), np.zeros(1), self.config.servo_move_speed, minimum=0.2)
            self.settle(("HeadYaw",))

    def settle(self, names: Sequence[str]) -> None:
        """Wait until the joints have stopped creeping toward their command (encoders still), at least
        `settle`, at most `settle_max`."""
        cfg = self.config
        start = self.robot.time()
        self.wait_until(start + cfg.settle)
        last = self.robot.joint_positions(tuple(names))
        while self.robot.time() - start < cfg.settle_max:
            self.wait_until(self.robot.time() + cfg.poll)
            now = self.robot.joint_positions(tuple(names))
            if float(np.max(np.abs(now - last))) < cfg.settle_rate:
                return
            last = now

    def safe_pose(self) -> None:
        """Both beaters lifted clear of the instrument (the ready pose); no stop checks (used after a stop)."""
        pose = nm.mirrored_pose(nm.READY_POSE)
        names = tuple(pose)
        goal = np.array(list(pose.values()))
        start = self.robot.joint_positions(names)
        duration = max(0.3, nm.min_duration(names, start, goal) / self.config.move_speed)
        self.robot.follow_trajectory(names, np.array([duration]), goal[None, :])

    def travel(self, goals: Mapping[Side, np.ndarray], heads: Mapping[Side, Head], speed: float, minimum: float,
               bars: Sequence[BarSurface], normal: np.ndarray, head_yaw: float | None = None) -> list[str]:
        """Arms to the commands `goals` over the `bars` (whose tops face `normal`), not through them (each move
        planned as those between bars are, from `speed` of the joints' top speed, taking at least `minimum`
        seconds), the head turned to `head_yaw` meanwhile; waited for. The joints moved."""
        config = replace(self.config.moves, speed_fraction=speed, shortest=minimum)
        end = self.robot.time()
        names: list[str] = []
        if head_yaw is not None:
            end = max(end, self._head_move(("HeadYaw",), np.array([head_yaw]), speed, minimum))
            names.append("HeadYaw")
        for side, goal in goals.items():
            arm = arm_joint_names(side)
            # From the command, not the angles read: a loaded arm sits a sag below its command (most of a
            # degree at the shoulder), and a move planned from the angles read predicted its path that much
            # high and dipped the head by as much on its way (lab trial 5: dragged over two bars).
            move = plan_bar_move(side, heads[side], self.robot.commanded_positions(arm), goal, bars, normal,
                                 config)
            end = max(end, self.start(arm, move.times, move.angles))
            names.extend(arm)
        self.wait_until(end)
        return names


__all__ = ["HEAD_STRAIGHT", "Motion"]
