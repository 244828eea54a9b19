"""Moves over the bars are planned from where the arm's command holds it, and sent with the arm's sag (learnt
from its encoders once it has settled) taken off every key."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics import arm_model, bar_targets
from nao_guide.core.kinematics.bar_move import BarSurface, plan_bar_move
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.core.placement import ACCEPTED
from nao_guide.performer import DEFAULT_PLAY
from nao_guide.performer.motion import Motion

SAG = np.radians([0.9, -0.4, 0.1, 0.4, 0.2])
"""How far the fake arm sits from its command (a loaded NAO arm: most of a degree at the shoulder)."""


class SaggingArm:
    """Just enough of a robot: commands are kept, the encoders read them plus a sag, time jumps."""

    def __init__(self, command: np.ndarray) -> None:
        self.command = np.asarray(command, float)
        self.now = 0.0
        self.sent: list[tuple[np.ndarray, np.ndarray]] = []

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        return self.command + SAG

    def commanded_positions(self, names: tuple[str, ...]) -> np.ndarray:
        return self.command.copy()

    def start_trajectory(self, names: tuple[str, ...], times: np.ndarray, angles: np.ndarray) -> float:
        self.sent.append((np.asarray(times).copy(), np.asarray(angles).copy()))
        return self.now + float(times[-1])

    def time(self) -> float:
        return self.now

    def wait_until(self, t: float) -> None:
        self.now = t


def setting(instrument, T):  # type: ignore[no-untyped-def]
    targets = bar_targets(T, instrument)
    bars = [BarSurface(targets[b.index].surface, T[:3, 2].copy(), T[:3, 0].copy(), 0.5 * b.width)
            for b in instrument.bars]
    return targets, bars


def test_before_its_sag_is_known_a_move_is_planned_from_the_command() -> None:
    instrument = load_instrument()
    T = ACCEPTED.nominal_pose()
    targets, bars = setting(instrument, T)
    start, goal = targets[1].q(Side.LEFT), targets[4].q(Side.LEFT)
    robot = SaggingArm(start)
    head = arm_model(Side.LEFT).head
    Motion(robot, DEFAULT_PLAY, lambda: None).travel({Side.LEFT: goal}, {Side.LEFT: head}, 0.3, 0.3, bars, T[:3, 2])
    (times, angles), = robot.sent
    config = replace(DEFAULT_PLAY.moves, speed_fraction=0.3, shortest=0.3)
    from_command = plan_bar_move(Side.LEFT, head, start, goal, bars, T[:3, 2], config)
    from_encoders = plan_bar_move(Side.LEFT, head, start + SAG, goal, bars, T[:3, 2], config)
    np.testing.assert_allclose(times, from_command.times)
    np.testing.assert_allclose(angles, from_command.angles)
    assert float(np.max(np.abs(from_encoders.angles[0] - angles[0]))) > math.radians(0.1)


def test_a_settled_arm_has_its_sag_taken_off_every_key() -> None:
    """Once the arm has settled (its encoders read), the move starts from where it hangs (command plus sag)
    and every key is sent that much higher, so the arm ends where the plan wants it, not a sag below."""
    instrument = load_instrument()
    T = ACCEPTED.nominal_pose()
    targets, bars = setting(instrument, T)
    start, goal = targets[1].q(Side.LEFT), targets[4].q(Side.LEFT)
    robot = SaggingArm(start - SAG)  # commanded so that it hangs at `start`
    motion = Motion(robot, DEFAULT_PLAY, lambda: None)
    motion.settle(arm_joint_names(Side.LEFT))
    np.testing.assert_allclose(motion.posture(Side.LEFT), start, atol=1e-9)
    head = arm_model(Side.LEFT).head
    motion.travel({Side.LEFT: goal}, {Side.LEFT: head}, 0.3, 0.3, bars, T[:3, 2])
    (times, angles), = robot.sent
    config = replace(DEFAULT_PLAY.moves, speed_fraction=0.3, shortest=0.3)
    planned = plan_bar_move(Side.LEFT, head, start, goal, bars, T[:3, 2], config)
    np.testing.assert_allclose(times, planned.times)
    np.testing.assert_allclose(angles, planned.angles - SAG, atol=1e-9)
    np.testing.assert_allclose(angles[-1] + SAG, goal, atol=1e-9)  # where the arm will hang: the goal


class StillHead:
    """Just enough of a robot for head moves: each joint keeps its last command, time jumps."""

    def __init__(self) -> None:
        self.command = {"HeadYaw": 0.0}
        self.now = 0.0
        self.moves = 0

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self.command[n] for n in names])

    commanded_positions = joint_positions

    def start_trajectory(self, names: tuple[str, ...], times: np.ndarray, angles: np.ndarray) -> float:
        self.moves += 1
        self.command.update(zip(names, np.asarray(angles, float)[-1], strict=True))
        return self.now + float(times[-1])

    def time(self) -> float:
        return self.now

    def wait_until(self, t: float) -> None:
        self.now = t


def test_a_head_already_where_a_look_wants_it_is_left_still() -> None:
    """Every move lands a joint a little differently (a worn robot's 0.4 degrees turn the image by 4 px), so
    the head is turned only when a look wants it elsewhere, or when it was not moved by us before (its
    gears' play unknown)."""
    robot = StillHead()
    motion = Motion(robot, DEFAULT_PLAY, lambda: None)  # type: ignore[arg-type]
    instrument = load_instrument()
    _, bars = setting(instrument, ACCEPTED.nominal_pose())
    normal = np.array([0.0, 0.0, 1.0])

    def look(yaw: float) -> bool:
        return "HeadYaw" in motion.travel({}, {}, 0.5, 0.1, bars, normal, yaw)

    assert look(0.0)  # straight already, but from where? Arrive from one side first
    assert not look(0.0) and not look(0.0)
    assert look(0.3) and not look(0.3)
    moves = robot.moves
    motion.head_straight()
    assert robot.moves == moves + 1 and not look(0.0)
