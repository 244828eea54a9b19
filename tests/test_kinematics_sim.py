"""The kinematics against the simulated NAO: same beater head, same wrist servo, strikes that hit on time."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.kinematics import (
    DEFAULT_STRIKE,
    arm_model,
    bar_targets,
    beater_pose,
    head_position,
    merge_strikes,
)
from nao_guide.core.kinematics.servo_model import identify_servo
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation

FK_TOLERANCE = 1e-6
ONSET_TOLERANCE = 0.010
"""The issue's bound on |hit time - expected contact time|, s."""
HOVER_MOVE = 0.6
SETTLE = 0.3


@pytest.fixture()
def sim() -> Simulation:
    scenario = default_scenario("twin")
    assert scenario.robot.profile == "none", "these tests need a robot without imprecision"
    return Simulation(scenario)


@pytest.mark.parametrize("side", list(Side))
def test_fk_equals_the_simulations_beater_head(sim: Simulation, side: Side) -> None:
    rng = np.random.default_rng(21)
    arm = arm_model(side)
    names = arm_joint_names(side)
    for _ in range(100):
        q = rng.uniform(arm.lower, arm.upper)
        sim.set_true_joint_angles(names, q)
        assert np.linalg.norm(head_position(side, q) - sim.true_beater_head(side)) < FK_TOLERANCE


def test_the_default_wrist_servo_model_is_the_simulations(sim: Simulation) -> None:
    """Identify the simulated WristYaw from its encoders during a step, as one would on a real NAO."""
    robot = SimRobot(sim)
    target = bar_targets(sim.true_instrument_pose(), sim.instrument)[8]
    names = arm_joint_names(target.side)
    robot.move_joints(names, target.q(), HOVER_MOVE)
    robot.wait_until(robot.time() + SETTLE)
    up = -1.0 if beater_pose(target.side, target.q()).flick[2] < 0 else 1.0  # away from the bar
    goal = target.q().copy()
    goal[4] += 0.15 * up
    start = robot.time()
    robot.start_trajectory(names, np.array([0.01]), goal[None, :])
    times, command, measured = [], [], []
    while robot.time() < start + 0.15:
        sim.step(2)
        times.append(robot.time() - start)
        command.append(robot.commanded_positions(names)[4])
        measured.append(robot.joint_positions(names)[4])
    found = identify_servo(np.array(times), np.array(command), np.array(measured))
    expected = DEFAULT_STRIKE.servo
    assert found.frequency == pytest.approx(expected.frequency, rel=0.1)
    assert found.damping == pytest.approx(expected.damping, abs=0.15)
    assert found.delay < 0.003


def test_striking_every_bar_hits_it_on_time(sim: Simulation) -> None:
    """Ground-truth instrument pose, no imprecision: each strike hits its own bar, once, when expected."""
    robot = SimRobot(sim)
    targets = bar_targets(sim.true_instrument_pose(), sim.instrument)
    for target in targets:
        side = target.side
        names = arm_joint_names(side)
        robot.move_joints(names, target.q(), HOVER_MOVE)
        robot.wait_until(robot.time() + SETTLE)
        assert np.linalg.norm(sim.true_beater_head(side) - target.hover) < 5e-4
        strike = target.strike()
        start = robot.time()
        robot.follow_trajectory(strike.joint_names, strike.times, strike.angles)
        robot.wait_until(robot.time() + SETTLE)
        events = sim.hits.since(start)
        assert [(e.kind, e.bar, e.side) for e in events] == [("bar", target.index, side)], events
        assert abs(events[0].time - (start + strike.contact_time)) <= ONSET_TOLERANCE
        assert events[0].speed > 0.0


def test_a_chord_of_two_hits_both_bars_together(sim: Simulation) -> None:
    """Both arms in one trajectory, started so that their contacts coincide."""
    robot = SimRobot(sim)
    targets = bar_targets(sim.true_instrument_pose(), sim.instrument)
    left, right = targets[2], targets[9]
    for target in (left, right):
        robot.move_joints(arm_joint_names(target.side), target.q(), HOVER_MOVE)
    robot.wait_until(robot.time() + SETTLE)
    a, b = left.strike(), right.strike()
    contact = max(a.contact_time, b.contact_time)
    names, times, angles = merge_strikes([(a, contact - a.contact_time), (b, contact - b.contact_time)])
    start = robot.time()
    robot.follow_trajectory(names, times, angles)
    robot.wait_until(robot.time() + SETTLE)
    events = sorted(sim.hits.since(start), key=lambda e: e.bar or -1)
    assert [(e.kind, e.bar) for e in events] == [("bar", 2), ("bar", 9)], events
    for e in events:
        assert abs(e.time - (start + contact)) <= ONSET_TOLERANCE
