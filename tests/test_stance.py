"""The torso's lean from the inertial unit (core/stance.py): angles, the level frame, and what it is used for."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nao_guide.core.stance import T_level_torso, describe, tilt_of, tilt_rotation
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision.keyframe_pose import TakenFrom, read_taken_from, write_taken_from
from nao_guide.core.vision.keyframes import INDEX_FILE, load_keyframe_set
from nao_guide.robot.sim.body import Body
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.world import Simulation

ANGLE = st.floats(-0.2, 0.2)


@given(ANGLE, ANGLE)
def test_a_tilt_reads_back_from_its_rotation(roll: float, pitch: float) -> None:
    assert tilt_of(tilt_rotation((roll, pitch))) == pytest.approx((roll, pitch), abs=1e-12)


def test_the_level_frame_is_where_the_simulated_robot_would_stand_upright() -> None:
    """The robot's own model of its lean (NAO's leg lengths, turning about the ankles) puts the torso where
    the world has it: the world frame is the upright torso's, built from the URDF's links, not core's."""
    sim = Simulation(with_overrides(default_scenario("twin"), seed=3, robot__body=Body(torso_lean_deg=2.0)))
    try:
        T_true = sim.true_torso_pose()
        assert math.degrees(np.arccos((np.trace(T_true[:3, :3]) - 1) / 2)) > 0.5  # it does lean
        T_model = T_level_torso(tilt_of(T_true[:3, :3]))
        assert np.allclose(T_model[:3, :3], T_true[:3, :3], atol=1e-6)
        assert np.linalg.norm(T_model[:3, 3] - T_true[:3, 3]) < 0.0005
    finally:
        sim.close()


def test_the_inertial_unit_reads_the_lean_within_its_error() -> None:
    body = Body(torso_lean_deg=2.0, inertial_error_deg=0.5)
    robot = SimRobot(Simulation(with_overrides(default_scenario("twin"), seed=5, robot__body=body)))
    try:
        truth = np.array(tilt_of(robot.sim.true_torso_pose()[:3, :3]))
        reads = np.array([robot.torso_tilt() for _ in range(20)])
        assert np.all(np.abs(reads - truth) < math.radians(0.5 + 4 * 0.05))
        assert np.std(reads[:, 0]) > 0  # noisy, not a copy of the truth
        exact = SimRobot(Simulation(with_overrides(default_scenario("twin"), seed=5,
                                                   robot__body=Body(torso_lean_deg=2.0))))
        assert exact.torso_tilt() == pytest.approx(tuple(truth), abs=1e-9)
        exact.close()
    finally:
        robot.close()


def test_describe_says_which_way_it_leans() -> None:
    assert describe((math.radians(-0.8), math.radians(1.2))) == "leaning 1.2° forward and 0.8° to the left"


def test_where_the_robot_was_is_kept_beside_a_picture_and_in_the_key_frame_index(tmp_path: Path) -> None:
    """capture_images saves the camera pose and lean beside each picture; annotate moves them into the index."""
    from nao_guide.cli import main
    from nao_guide.commands.keyframes import capture_images

    robot = SimRobot(Simulation(with_overrides(default_scenario(), seed=2)))
    try:
        [picture] = capture_images(robot, tmp_path / "shots", ["overhead"])
    finally:
        robot.close()
    taken = read_taken_from(picture)
    assert taken.T_torso_camera is not None and taken.torso_tilt is not None
    assert max(abs(a) for a in taken.torso_tilt) > math.radians(0.2)
    corners = "120,236 40,410 505,251 554,387"
    assert main(["keyframes", "annotate", str(picture), "--set", str(tmp_path / "set"), "--corners", corners]) == 0
    [frame] = load_keyframe_set(tmp_path / "set").frames
    assert frame.torso_tilt == pytest.approx(taken.torso_tilt, abs=1e-6)
    assert frame.T_torso_camera is not None and np.allclose(frame.T_torso_camera, taken.T_torso_camera, atol=1e-6)


def test_a_picture_from_elsewhere_has_no_pose_and_a_broken_lean_is_named(tmp_path: Path) -> None:
    assert read_taken_from(tmp_path / "nowhere.png") == TakenFrom()
    write_taken_from(tmp_path / "a.png", TakenFrom(None, (0.01, -0.02)))
    assert read_taken_from(tmp_path / "a.png").torso_tilt == pytest.approx((0.01, -0.02), abs=1e-6)
    from nao_guide.core.instrument import load_instrument
    from nao_guide.core.vision.calibration import thesis_calibration
    from nao_guide.core.vision.keyframes import KeyFrame, new_keyframe_set, save_keyframe_set, upsert, write_image

    kset = new_keyframe_set(tmp_path / "set", thesis_calibration("v5"), load_instrument())
    write_image(kset.folder, "a.png", np.zeros((480, 640, 3), np.uint8))
    upsert(kset, KeyFrame("a.png", "north", np.array([[1, 1], [1, 9], [9, 1], [9, 9]], float),
                          torso_tilt=(0.01, -0.02)))
    save_keyframe_set(kset)
    assert load_keyframe_set(kset.folder).frames[0].torso_tilt == pytest.approx((0.01, -0.02), abs=1e-6)
    index = json.loads((kset.folder / INDEX_FILE).read_text())
    index["keyframes"][0]["torso_tilt_deg"] = [1.0]
    (kset.folder / INDEX_FILE).write_text(json.dumps(index))
    with pytest.raises(FileProblem, match="torso_tilt_deg"):
        load_keyframe_set(kset.folder)
