"""Moves between bars: planned through the joints' servo models, they clear the bars they pass over."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics import head_position, load_reach_table
from nao_guide.core.kinematics.bar_move import (
    ARM_SERVOS,
    DEFAULT_MOVE,
    BarMove,
    BarSurface,
    MoveConfig,
    clearance,
    follow,
    lift_by_shoulder,
    plan_bar_move,
)
from nao_guide.core.kinematics.targets import BarTarget, bar_targets
from nao_guide.core.kinematics.trajectory import Trajectory
from nao_guide.core.nao_model import Side, arm_joint_names, min_duration
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation

LONG_MOVES = [(Side.LEFT, 0, 4), (Side.LEFT, 1, 3), (Side.LEFT, 5, 1), (Side.RIGHT, 11, 7), (Side.RIGHT, 6, 9)]


def head(side: Side):  # type: ignore[no-untyped-def]
    return lambda q: head_position(side, q)


def surfaces(T: np.ndarray, targets: tuple[BarTarget, ...], a: int, b: int) -> list[BarSurface]:
    instrument = load_instrument()
    return [BarSurface(targets[k].surface, targets[k].normal, T[:3, 0], instrument.bars[k].width / 2)
            for k in range(min(a, b), max(a, b) + 1)]


def plan(T: np.ndarray, targets: tuple[BarTarget, ...], side: Side, a: int, b: int) -> BarMove:
    return plan_bar_move(side, head(side), targets[a].q(side), targets[b].q(side), surfaces(T, targets, a, b),
                         targets[b].normal)


@pytest.fixture(scope="module")
def nominal() -> tuple[np.ndarray, tuple[BarTarget, ...]]:
    T = ACCEPTED.nominal_pose()
    return T, bar_targets(T, load_instrument(), table=load_reach_table())


def test_follow_is_each_joints_servo_model() -> None:
    names = arm_joint_names(Side.LEFT)
    start = np.radians([70.0, 30.0, -100.0, -60.0, 70.0])
    trajectory = Trajectory(names, np.array([0.0, 0.1]), np.vstack([start, start + np.radians(10.0)]))
    t = np.arange(0.0, 0.3, 1e-3)
    together = follow(names, trajectory, t, 2.5e-4)
    command = np.array([trajectory.sample(float(x)) for x in t])
    for j, name in enumerate(names):
        alone = ARM_SERVOS[name[1:]].respond(t, command[:, j])
        assert np.max(np.abs(together[:, j] - alone)) < 1e-3
    assert np.max(np.abs(together[-1] - start - np.radians(10.0))) < 1e-3  # it gets there


@pytest.mark.parametrize(("side", "a", "b"), LONG_MOVES)
def test_a_planned_move_clears_the_bars_and_keeps_within_the_joints_speed(nominal, side: Side, a: int,  # type: ignore[no-untyped-def]
                                                                          b: int) -> None:
    T, targets = nominal
    move = plan(T, targets, side, a, b)
    assert move.clearance >= DEFAULT_MOVE.clearance
    names = arm_joint_names(side)
    full = Trajectory(names, np.concatenate([[0.0], move.times]), np.vstack([targets[a].q(side), move.angles]))
    assert full.max_speed_ratio() <= 1.0
    assert move.angles[-1] == pytest.approx(targets[b].q(side))
    assert move.arrival >= move.times[-1]
    assert move.times[-1] >= min_duration(names, targets[a].q(side), targets[b].q(side)) / 0.8


def test_lifting_by_the_shoulder_raises_the_head_and_nothing_else() -> None:
    q = np.radians([70.0, 30.0, -100.0, -60.0, 70.0])
    up = lift_by_shoulder(head(Side.LEFT), q, 0.012)
    assert head_position(Side.LEFT, up)[2] - head_position(Side.LEFT, q)[2] == pytest.approx(0.012, abs=1e-5)
    assert up[1:] == pytest.approx(q[1:])


def test_planned_moves_touch_nothing_in_the_simulation_where_a_plain_fast_move_drags() -> None:
    """Executed in MuJoCo, whose position servos lag like NAO's: the planned moves over two to four bars
    touch nothing; the same move done plainly (8 mm higher half-way, at 0.6 of the top speed) drags the
    head across the bars in between."""
    sim = Simulation(default_scenario("twin"))
    robot = SimRobot(sim)
    T = sim.true_instrument_pose()
    targets = bar_targets(T, sim.instrument, table=load_reach_table())

    def touches(side: Side, a: int, times: np.ndarray, angles: np.ndarray) -> list[str]:
        names = arm_joint_names(side)
        robot.move_joints(names, targets[a].q(side), 0.4)
        robot.wait_until(robot.time() + 0.3)
        before = len(sim.hits.events)
        robot.start_trajectory(names, times, angles)
        robot.wait_until(robot.time() + float(times[-1]) + 0.1)
        return [f"{e.kind} {e.bars}" for e in sim.hits.events[before:]]

    try:
        for side, a, b in LONG_MOVES:
            move = plan(T, targets, side, a, b)
            assert touches(side, a, move.times, move.angles) == [], f"{side.value} {a}->{b}"
        side, a, b = Side.LEFT, 0, 4
        qa, qb = targets[a].q(side), targets[b].q(side)
        duration = min_duration(arm_joint_names(side), qa, qb) / 0.6
        middle = lift_by_shoulder(head(side), 0.5 * (qa + qb), 0.008)
        assert touches(side, a, np.array([0.5 * duration, duration]), np.vstack([middle, qb]))
    finally:
        robot.close()


def test_follow_is_the_servo_models_stepped_one_step_at_a_time() -> None:
    """The filter form of `follow` is the semi-implicit Euler steps it stands for."""
    names = arm_joint_names(Side.RIGHT)
    start = np.radians([70.0, -30.0, 100.0, 60.0, -70.0])
    trajectory = Trajectory(names, np.array([0.0, 0.08, 0.2]),
                            np.vstack([start, start + np.radians(6.0), start - np.radians(4.0)]))
    dt = 5e-4
    grid = np.arange(0.0, 0.3 + dt, dt)
    w = np.array([ARM_SERVOS[n[1:]].frequency for n in names])
    c = 2.0 * np.array([ARM_SERVOS[n[1:]].damping for n in names]) * w
    theta, speed, stepped = start.copy(), np.zeros(len(names)), []
    for t in grid:
        stepped.append(theta)
        speed = speed + dt * (w * w * (trajectory.sample(float(t)) - theta) - c * speed)
        theta = theta + dt * speed
    assert follow(names, trajectory, grid, dt) == pytest.approx(np.array(stepped), abs=1e-10)


def test_a_head_starting_low_gets_the_move_trying_every_candidate_would_give(nominal) -> None:  # type: ignore[no-untyped-def]
    """After a strike the head starts closer to the bars than `clearance`: no path can clear them by more
    than its start does, so the search stops at the first candidate that clear. Its answer is the one that
    trying every duration and lift, one at a time, gives: the first of those that clears most."""
    T, targets = nominal
    side, a, b = Side.LEFT, 2, 4
    low = lift_by_shoulder(head(side), targets[a].q(side), -0.005)
    bars = surfaces(T, targets, a, b)
    assert 0.0 < clearance(head_position(side, low)[None, :], bars) < DEFAULT_MOVE.clearance

    def planned(config: MoveConfig) -> BarMove:
        return plan_bar_move(side, head(side), low, targets[b].q(side), bars, targets[b].normal, config)

    lifts = np.arange(DEFAULT_MOVE.lift, DEFAULT_MOVE.max_lift + 1e-9, DEFAULT_MOVE.lift_step)
    each = [planned(replace(DEFAULT_MOVE, durations=(d,), lift=float(h), max_lift=float(h)))
            for d in DEFAULT_MOVE.durations for h in lifts]
    best = max(range(len(each)), key=lambda k: (each[k].clearance, -k))
    move = planned(DEFAULT_MOVE)
    assert move.clearance < DEFAULT_MOVE.clearance
    assert (move.lift, move.times.tolist(), move.clearance) == (each[best].lift, each[best].times.tolist(),
                                                                each[best].clearance)


def test_a_move_with_time_to_spare_is_calm_and_waits_for_the_strike_to_end(nominal) -> None:  # type: ignore[no-untyped-def]
    """Where the music leaves room, the move to the next bar starts `after_strike` after the strike's end and
    goes slower and lifted; where it does not, the fastest move, started as late as its slack allows."""
    from nao_guide.performer.schedule import PlayTiming

    T, targets = nominal
    bars = surfaces(T, targets, 0, len(targets) - 1)
    contact = {(s, t.index): t.strike(s).contact_time for t in targets for s in t.sides}
    timing = PlayTiming(targets, contact, {s: head(s) for s in Side}, bars, DEFAULT_MOVE)
    fast = timing.move(Side.LEFT, 3, 4)
    calm = timing.move(Side.LEFT, 3, 4, calm=True)
    assert calm.times[-1] >= DEFAULT_MOVE.calm_shortest > 2 * fast.times[-1] and calm.lift >= DEFAULT_MOVE.calm_lift
    assert calm.clearance > fast.clearance

    wait, move = timing.move_in(Side.LEFT, 3, 4, room=1.0)
    assert move is calm and wait == DEFAULT_MOVE.after_strike
    wait, move = timing.move_in(Side.LEFT, 3, 4, room=calm.arrival + 0.03)
    assert move is calm and wait == pytest.approx(0.03)
    room = (fast.arrival + calm.arrival) / 2
    wait, move = timing.move_in(Side.LEFT, 3, 4, room=room)
    assert move is fast and wait == pytest.approx(min(DEFAULT_MOVE.after_strike, room - fast.arrival))
    wait, move = timing.move_in(Side.LEFT, 3, 4, room=fast.arrival / 2)  # too fast a passage: at once
    assert move is fast and wait == 0.0
