"""The robot points the way (nao_guide/guide/pointing.py): the pose is safe and out of the camera's view, the
arm for a long move to its side goes out while the words are said and comes back to where it was, and only
then; the guide's part is in tests/test_guide.py."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from nao_guide.core.camera import CameraModel, T_torso_camera
from nao_guide.core.frames import apply
from nao_guide.core.gaze import DEFAULT_GAZE
from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics.model import arm_model
from nao_guide.core.nao_model import POINT_POSE, READY_POSE, SIDES, Side, arm_joint_names, arm_pose
from nao_guide.core.placement import ACCEPTED, Advice, AdviceKind
from nao_guide.guide import GuideEvent, Pointed
from nao_guide.guide.pointing import DEFAULT_POINTING, Pointing, pointing_side
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation

CLEAR_ABOVE_BARS = 0.10
"""The pointing hand (and a beater in it) stays at least this high above the bars' top (m)..."""
CLEAR_BESIDE = 0.10
"""... and this far to the side of the instrument standing where it should (m)."""
HAND_LENGTH = 0.06
"""From the model's grip frame to the finger tips, about (m)."""


def _arm_points(side: Side, q: np.ndarray) -> np.ndarray:
    """Elbow, wrist, grip, finger tips and beater head (torso frame) of one arm at model angles `q`."""
    arm = arm_model(side)
    data = arm.data
    pin.framesForwardKinematics(arm.model, data, q)
    grip = data.oMf[arm.grip_frame]
    joints = [data.oMi[i].translation.copy() for i in range(3, arm.model.njoints)]
    return np.array([*joints, grip.translation, grip.translation + HAND_LENGTH * grip.rotation[:, 0],
                     data.oMf[arm.head_frame].translation])


@pytest.mark.parametrize("side", SIDES)
def test_the_pointing_pose_is_within_limits_high_above_the_table_beside_the_instrument_and_out_of_view(
        side: Side) -> None:
    q = arm_pose(POINT_POSE, side)
    assert arm_model(side).within_limits(q)
    points = _arm_points(side, q)
    assert points[:, 2].min() >= ACCEPTED.nominal_height + CLEAR_ABOVE_BARS
    corners = apply(ACCEPTED.nominal_pose(), load_instrument().corners)
    hand = points[-3:-1]
    assert (side.sign * hand[:, 1]).min() >= np.abs(corners[:, 1]).max() + CLEAR_BESIDE
    camera = CameraModel()
    for posture in DEFAULT_GAZE.search:
        uv = camera.project(T_torso_camera(*posture), points)
        assert not (np.isfinite(uv).all(axis=1) & camera.inside(np.nan_to_num(uv, nan=-1e9))).any(), posture


@pytest.mark.parametrize(("advice", "side"), [
    (Advice(AdviceKind.LEFT, 9.0), Side.LEFT),
    (Advice(AdviceKind.RIGHT, 5.0), Side.RIGHT),
    (Advice(AdviceKind.CLOSER, 12.0, also=Advice(AdviceKind.RIGHT, 7.0)), Side.RIGHT),
    (Advice(AdviceKind.ANTICLOCKWISE, 10.0, also=Advice(AdviceKind.LEFT, 20.0)), Side.LEFT),
    (Advice(AdviceKind.LEFT, 4.0), None),  # a nudge: words are enough
    (Advice(AdviceKind.CLOSER, 15.0), None),  # no side to show
    (Advice(AdviceKind.CLOCKWISE, 20.0), None),
    (Advice(AdviceKind.GOOD), None),
    (Advice(AdviceKind.NOT_SEEN), None),
])
def test_only_a_long_move_to_a_side_is_pointed_and_with_that_sides_arm(advice: Advice, side: Side | None) -> None:
    assert pointing_side(advice) is side


def test_the_arm_points_while_the_words_are_said_comes_back_to_where_it_was_and_the_other_never_moves() -> None:
    sim = Simulation(default_scenario("lab"))
    robot = SimRobot(sim)
    events: list[GuideEvent] = []
    pointing = Pointing(robot, events.append)
    left, right = arm_joint_names(Side.LEFT), arm_joint_names(Side.RIGHT)
    before_left, before_right = robot.commanded_positions(left), robot.commanded_positions(right)
    try:
        assert pointing.show(Advice(AdviceKind.CLOSER, 3.0), 2.0) is None  # nothing to show: no move
        assert pointing.until == -np.inf
        assert pointing.show(Advice(AdviceKind.LEFT, 10.0), 3.0) is Side.LEFT
        assert events == [Pointed(0.0, Side.LEFT)]
        assert pointing.until == pytest.approx(
            3.0 + DEFAULT_POINTING.out_seconds + DEFAULT_POINTING.settle_seconds, abs=0.05)
        assert pointing.show(Advice(AdviceKind.RIGHT, 10.0), 3.0) is None  # one gesture at a time
        robot.wait_until(DEFAULT_POINTING.out_seconds + 0.5)
        out = robot.commanded_positions(left)
        assert np.allclose(out, arm_pose(POINT_POSE, Side.LEFT), atol=1e-3)
        head_above_bars = np.linalg.solve(sim.true_torso_pose(), [*sim.true_beater_head(Side.LEFT), 1.0])[2]
        assert head_above_bars >= ACCEPTED.nominal_height + CLEAR_ABOVE_BARS  # the body, not the model
        robot.wait_until(pointing.until)
        assert not pointing.moving(robot.time())
        assert np.allclose(robot.commanded_positions(left), before_left, atol=1e-9)
        assert np.array_equal(robot.commanded_positions(right), before_right)
        # an arm away from the ready pose (over the bars, say) does not point
        robot.move_joints(right, arm_pose(READY_POSE, Side.RIGHT) + np.array([-0.3, 0, 0, 0.4, 0]), 1.0)
        assert pointing.show(Advice(AdviceKind.RIGHT, 10.0), 3.0) is None
    finally:
        robot.close()
