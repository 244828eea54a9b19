"""The performer's moves: waited for in robot time with stop requests still heard, settled before a look,
planned over the bars (not through them), and the ready pose after a stop."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.kinematics.approach import approached
from nao_guide.core.kinematics.bar_move import BarSurface, Head, plan_bar_move
from nao_guide.core.kinematics.model import WRIST_YAW
from nao_guide.core.kinematics.sag import SagMap
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.performer.records import PlayConfig
from nao_guide.performer.waiting import wait_polling
from nao_guide.robot.base import Robot

HEAD_STRAIGHT = 1e-3
"""Head yaw (rad) within which the head counts as looking straight ahead."""
HEAD_VIA = 0.7
"""A head move passes its approach key (approach.py) at this share of its duration."""
READY_TOLERANCE = 0.1
"""Radians: an arm this close to the ready pose on every joint is at it (a robot's own ready pose is a few
hundredths off the nominal one: its joint offsets)."""
STOP_LIFT = 0.15
"""After the stop key an arm away from the ready pose is raised by this much shoulder pitch (rad): 2-3 cm
at the beater head, clear of the bars from wherever a strike left it ..."""
STOP_LIFT_SECONDS = 0.06
"""... this fast (a third of the joint's top speed), ..."""
STOP_TRAVELLING = 0.05
"""Radians: an arm commanded to the ready pose whose encoders are farther than this from it is still on its
way there (at rest, a loaded shoulder sags about 0.02 below its command)."""
STOP_HOLD_SECONDS = 0.01
"""... after its command was first set to where it is (a strike's command lies below the bar, and the
servo would go on there)."""


def at_ready(robot: Robot, side: Side, tolerance: float = READY_TOLERANCE) -> bool:
    """Whether one arm is commanded to (about) the ready pose."""
    gap = robot.commanded_positions(arm_joint_names(side)) - nm.arm_pose(nm.READY_POSE, side)
    return bool(np.all(np.abs(gap) <= tolerance))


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
        self.sag = SagMap(config.sag)
        """Each arm's sag under gravity, learnt from its encoders whenever it is still: every arm key sent is
        the posture planned minus its sag (core/kinematics/sag.py)."""
        self._moving_until: dict[Side, float] = {}
        self.wrist_turn: dict[Side, float] = {}
        """Added to each arm's WristYaw in every key sent (rad): its beater's creep in the hand taken off
        (creep.py); the postures planned leave it out."""

    def watch(self, tick: Callable[[float], None] | None, poll: float | None = None) -> None:
        """Call `tick(now)` every `poll` seconds while waiting from now on (None: stop, back to the usual poll)."""
        self.tick = tick
        self.poll = self.config.poll if tick is None or poll is None else poll

    def wait_until(self, t: float) -> None:
        """Wait for robot time `t`, checking for a stop request every `poll` seconds."""
        wait_polling(self.robot, t, self.poll, self.check_stop, self.tick)

    def start(self, names: Sequence[str], times: np.ndarray, angles: np.ndarray) -> float:
        """Begin a motion through the postures `angles` without waiting for it (NAOqi's post), return its end
        time. Arm keys are sent as commands that hold those postures (their learnt sag taken off)."""
        names = tuple(names)
        angles = np.array(angles, float, ndmin=2)
        now = self.robot.time()
        arms = [(side, [names.index(n) for n in arm_joint_names(side)]) for side in nm.SIDES
                if all(n in names for n in arm_joint_names(side))]
        for side, cols in arms:
            angles[:, cols] = self.sag.command(side, angles[:, cols], now)
            angles[:, cols[WRIST_YAW]] += self.wrist_turn.get(side, 0.0)
        clamped = np.array([nm.clamp_angles(names, row) for row in angles])
        end = float(self.robot.start_trajectory(names, times, clamped))
        for side, _ in arms:
            self._moving_until[side] = end
        return end

    def posture(self, side: Side) -> np.ndarray:
        """Where `side`'s arm holds still for its present command (the command plus its sag): where the
        moves and strikes planned from here start."""
        posture = self.sag.posture(side, self.robot.commanded_positions(arm_joint_names(side)), self.robot.time())
        posture[WRIST_YAW] -= self.wrist_turn.get(side, 0.0)
        return posture

    def learn_sag(self, sides: Sequence[Side], settled: bool = False) -> None:
        """Read the encoders of the arms among `sides` that are still (`settled`: seen to have stopped; else
        ended their last move long enough ago), and learn their sag."""
        now = self.robot.time()
        for side in sides:
            if not settled and now < self._moving_until.get(side, -np.inf) + self.config.sag.still_after:
                continue
            names = arm_joint_names(side)
            self.sag.observe(side, now, self.robot.commanded_positions(names), self.robot.joint_positions(names))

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

    def _head_to_move(self, yaw: float) -> bool:
        """Must the head turn to `yaw`? Not if our last move left it there: every move of a joint lands it
        a little differently (a worn robot's 0.4 degrees turn the image by 4 px, the heads seen by 2 mm),
        so a head left still keeps the camera where the looks before saw from."""
        now = float(self.robot.commanded_positions(("HeadYaw",))[0])
        return abs(now - yaw) > HEAD_STRAIGHT or not self.head_approached

    def head_straight(self) -> None:
        """Turn the head back to looking straight ahead (where the instrument was perceived from)."""
        if self._head_to_move(0.0):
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
                break
            last = now
        self.learn_sag([side for side in nm.SIDES if set(arm_joint_names(side)) <= set(names)], settled=True)

    def stop_clear(self) -> None:
        """The stop key: every move stopped, each arm away from the ready pose held where it is and raised
        clear of the bars (one still on its way to the ready pose only held), waited for until the encoders
        are still, without stop checks (it is the answer to one). The arms then stay still; the next
        placement takes them to the ready pose."""
        self.robot.stop()
        end = self.robot.time()
        moved: list[str] = []
        for side in nm.SIDES:
            names = arm_joint_names(side)
            here = self.robot.joint_positions(names)
            lifted = here - STOP_LIFT * (np.array(names) == side.prefix + "ShoulderPitch")
            keys = np.array([here, lifted])
            if at_ready(self.robot, side):
                if float(np.max(np.abs(here - self.robot.commanded_positions(names)))) <= STOP_TRAVELLING:
                    continue  # resting at the ready pose
                keys = keys[:1]  # on its way there, above the bars: held where it is
            times = np.array([STOP_HOLD_SECONDS, STOP_HOLD_SECONDS + STOP_LIFT_SECONDS])[:len(keys)]
            end = max(end, self.robot.start_trajectory(names, times, keys))
            moved.extend(names)
        self.robot.wait_until(end)
        deadline, last = end + self.config.settle_max, self.robot.joint_positions(moved)
        while moved and self.robot.time() < deadline:  # until the encoders say the arms are still
            self.robot.wait_until(self.robot.time() + self.poll)
            now = self.robot.joint_positions(moved)
            if float(np.max(np.abs(now - last))) < self.config.settle_rate:
                return
            last = now

    def _to_ready(self) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
        """Both arms' joints, their key time and the ready pose: a calm move at the performer's move speed."""
        pose = nm.mirrored_pose(nm.READY_POSE)
        names = tuple(pose)
        goal = np.array(list(pose.values()))
        start = self.robot.joint_positions(names)
        duration = max(0.3, nm.min_duration(names, start, goal) / self.config.move_speed)
        return names, np.array([duration]), goal[None, :]

    def safe_pose(self) -> None:
        """Both beaters lifted clear of the instrument (the ready pose); no stop checks."""
        self.robot.follow_trajectory(*self._to_ready())

    def start_to_ready(self) -> float:
        """Begin the move to the ready pose without waiting (the caller waits, hearing stop requests); its end."""
        return self.robot.start_trajectory(*self._to_ready())

    def travel(self, goals: Mapping[Side, np.ndarray], heads: Mapping[Side, Head], speed: float, minimum: float,
               bars: Sequence[BarSurface], normal: np.ndarray, head_yaw: float | None = None) -> list[str]:
        """Arms to the commands `goals` over the `bars` (whose tops face `normal`), not through them (each move
        planned as those between bars are, from `speed` of the joints' top speed, taking at least `minimum`
        seconds), the head turned to `head_yaw` meanwhile; waited for. The joints moved."""
        config = replace(self.config.moves, speed_fraction=speed, shortest=minimum)
        end = self.robot.time()
        names: list[str] = []
        if head_yaw is not None and self._head_to_move(head_yaw):
            end = max(end, self._head_move(("HeadYaw",), np.array([head_yaw]), speed, minimum))
            names.append("HeadYaw")
        for side, goal in goals.items():
            arm = arm_joint_names(side)
            # From the posture the present command holds (the command plus its learnt sag), where the keys
            # are planned too: a move planned from where the arm is told to be while it is sent as postures,
            # or from the angles read of an arm still creeping, predicts its path off by the sag and dips the
            # head by as much on its way (lab trial 5: dragged over two bars).
            move = plan_bar_move(side, heads[side], self.posture(side), goal, bars, normal, config)
            end = max(end, self.start(arm, move.times, move.angles))
            names.extend(arm)
        self.wait_until(end)
        return names


__all__ = ["HEAD_STRAIGHT", "Motion"]
