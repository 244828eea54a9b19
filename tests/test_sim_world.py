"""The simulated world against nao_model's facts, and what it reports."""

import math

import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import CameraModel, T_torso_camera
from nao_guide.core.frames import apply, instrument_pose
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.base import Robot
from nao_guide.robot.sim.aim import aim, strike_bar
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import LIGHT_PRESETS, default_scenario, with_overrides
from nao_guide.robot.sim.world import Simulation

QUIET = with_overrides(default_scenario("twin"), camera__noise=0.0, camera__blur=0.0)


@pytest.fixture(scope="module")
def sim():
    s = Simulation(QUIET)
    yield s
    s.close()


def test_camera_pose_and_field_of_view_equal_nao_model(sim):
    np.testing.assert_allclose(sim.true_camera_pose(), T_torso_camera(0.0, 0.0), atol=1e-5)
    hfov, vfov = sim.camera_fov()
    assert math.degrees(hfov) == pytest.approx(60.9, abs=1e-3)
    assert math.degrees(vfov) == pytest.approx(47.6, abs=1e-3)
    yaw, pitch = 0.3, -0.2
    sim.set_true_joint_angles(nm.HEAD_JOINTS, np.array([yaw, pitch]))
    np.testing.assert_allclose(sim.true_camera_pose(), T_torso_camera(yaw, pitch), atol=1e-5)
    sim.set_true_joint_angles(nm.HEAD_JOINTS, np.zeros(2))


def test_rendering_projects_like_the_pinhole_model(sim):
    """The black beater head is where CameraModel says it is in the rendered image."""
    side = nm.Side.LEFT
    target = apply(sim.true_instrument_pose(), sim.instrument.hover_point(2))
    sim.set_true_joint_angles(nm.arm_joint_names(side), aim(sim, side, target))
    img = sim.render_clean()
    u, v = CameraModel().project(sim.true_camera_pose(), sim.true_beater_head(side))[0]
    patch = img[int(v) - 2:int(v) + 3, int(u) - 2:int(u) + 3].astype(float)
    assert patch.mean() < 60, "the head should be dark at its projected centre"
    assert img[int(v) - 50:int(v) + 50, int(u) + 60].astype(float).mean() > patch.mean() + 30


@pytest.mark.parametrize("corner", range(8))
def test_key_points_and_hovering_heads_are_in_view_at_every_accepted_corner(sim, corner):
    T = ACCEPTED.corners()[corner]
    sim.place_instrument(T)
    camera = CameraModel()
    points = [apply(T, sim.instrument.corners)]
    for side, bar in ((nm.Side.LEFT, "E5"), (nm.Side.RIGHT, "E6")):
        hover = apply(T, sim.instrument.hover_point(sim.instrument.bar(bar).index))
        sim.set_true_joint_angles(nm.arm_joint_names(side), aim(sim, side, hover))
        np.testing.assert_allclose(sim.true_beater_head(side), hover, atol=1e-4)
        points.append(sim.true_beater_head(side)[None])
    uv = camera.project(sim.true_camera_pose(), np.vstack(points))
    assert camera.inside(uv).all(), uv


def test_snapshots_differ_under_every_lighting_preset_and_are_not_blank():
    means = {}
    images = {}
    for preset in LIGHT_PRESETS:
        if preset == "custom":
            continue
        s = Simulation(with_overrides(QUIET, lighting__preset=preset))
        img = s.render_camera().astype(float)
        s.close()
        assert img.std() > 8, f"{preset}: the image is nearly uniform"
        images[preset] = img
        means[preset] = img.mean()
    names = list(images)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert np.abs(images[a] - images[b]).mean() > 2.0, f"{a} and {b} look the same"
    assert means["dark"] < min(v for k, v in means.items() if k != "dark")


def test_a_strike_on_each_bar_gives_exactly_one_hit_on_that_bar():
    s = Simulation(QUIET)
    n = len(s.instrument.bars)
    for bar in range(n):
        side = nm.Side.LEFT if bar < n // 2 else nm.Side.RIGHT
        t0 = strike_bar(s, side, bar)
        events = s.hits.since(t0)
        assert [(e.kind, e.bar, e.side) for e in events] == [("bar", bar, side)], events
        assert events[0].speed > 0.1
    s.close()


def test_imprecision_moves_the_beater_but_the_encoders_read_what_was_commanded():
    heads = {}
    for profile in ("none", "v5", "v6"):
        s = Simulation(with_overrides(QUIET, robot__profile=profile, robot__noise_deg=0.0))
        robot = SimRobot(s)
        names = nm.arm_joint_names(nm.Side.LEFT)
        goal = np.array([1.2, 0.3, -1.8, -1.0, 1.2])
        robot.move_joints(names, goal, 1.0)
        s.advance(0.5)
        np.testing.assert_allclose(robot.joint_positions(names), goal, atol=0.01)
        heads[profile] = s.true_beater_head(nm.Side.LEFT)
        s.close()
    assert np.linalg.norm(heads["v5"] - heads["none"]) > 0.004
    assert np.linalg.norm(heads["v6"] - heads["none"]) > 0.004
    assert np.linalg.norm(heads["v5"] - heads["v6"]) > 0.004


def test_two_bars_at_once_the_frame_and_a_resting_beater_are_reported_as_such():
    s = Simulation(QUIET)
    inst, side = s.instrument, nm.Side.LEFT
    names = nm.arm_joint_names(side)
    T = s.true_instrument_pose()

    def press(point, hold=0.0):
        above = aim(s, side, apply(T, point + np.array([0, 0, 0.03])))
        near = aim(s, side, apply(T, point + np.array([0, 0, nm.BEATER_HEAD_RADIUS + 0.001])))
        down = aim(s, side, apply(T, point + np.array([0, 0, nm.BEATER_HEAD_RADIUS - 0.004])))
        robot = SimRobot(s)
        robot.move_joints(names, above, 0.8)
        robot.move_joints(names, near, 0.3)
        s.advance(0.3)
        t0 = s.time
        robot.move_joints(names, down, 0.04)
        s.advance(hold)
        robot.move_joints(names, above, 0.1)
        s.advance(0.2)
        return [e for e in s.hits.since(t0)]

    gap = (inst.bar(1).x + inst.bar(2).x) / 2
    events = press(np.array([gap, 0.0, 0.0]))
    assert events and events[0].kind == "two_bars" and events[0].bars == (1, 2)
    end = inst.extent_x[0] + 0.004  # on the frame's end wall, beyond the lowest bar
    events = press(np.array([end, 0.0, -inst.thickness - 0.002]))
    assert events and events[0].kind == "frame"
    events = press(np.array([inst.bar(3).x, 0.0, 0.0]), hold=0.5)
    assert [e.kind for e in events][:2] == ["bar", "resting"]
    s.close()


def test_sim_robot_is_a_robot_and_clamps_every_command():
    s = Simulation(QUIET)
    robot = SimRobot(s)
    assert isinstance(robot, Robot)
    names = nm.arm_joint_names(nm.Side.RIGHT)
    t0 = robot.time()
    robot.move_joints(names, np.array([5.0, 5.0, 5.0, 5.0, 5.0]), 0.01)
    commanded = robot.commanded_positions(names)
    assert all(c == nm.JOINTS[n].upper for n, c in zip(names, commanded, strict=True))
    assert robot.time() - t0 >= nm.min_duration(names, np.zeros(5), commanded) * 0.5
    frame = robot.camera_image()
    assert frame.bgr.shape == (480, 640, 3) and frame.bgr.dtype == np.uint8
    robot.say("hello")
    assert robot.spoken == ["hello"]
    assert not robot.head_touched()
    s.touch_head()
    assert robot.head_touched() and not robot.head_touched()
    robot.open_hand(nm.Side.LEFT)
    assert not s.beater_held(nm.Side.LEFT)
    s.hand_over_beater(nm.Side.LEFT)
    robot.close_hand(nm.Side.LEFT)
    assert s.beater_held(nm.Side.LEFT)
    robot.rest()
    s.close()


def test_moving_the_instrument_is_ground_truth(sim):
    T = instrument_pose(0.2, 0.005, ACCEPTED.nominal_height, math.radians(3))
    sim.place_instrument(T)
    np.testing.assert_allclose(sim.true_instrument_pose(), T, atol=1e-6)


def test_a_visitor_scenario_starts_with_the_instrument_out_of_place_and_empty_hands():
    sc = with_overrides(QUIET, instrument__mode="visitor", beaters__in_hands=False, seed=4)
    s = Simulation(sc)
    assert not ACCEPTED.contains(s.true_instrument_pose())
    assert not any(s.beater_held(side) for side in nm.SIDES)
    again = Simulation(sc)
    np.testing.assert_allclose(again.true_instrument_pose(), s.true_instrument_pose())
    s.hand_over_beater(nm.Side.LEFT)
    assert s.beater_held(nm.Side.LEFT)
    s.close()
    again.close()


def test_the_world_renders_from_one_thread_and_closes_from_another() -> None:
    """The app renders on the guide's worker and quits on the main thread: the renderer's OpenGL context
    (current in one thread at a time) used to refuse to be freed from there (EGL_BAD_ACCESS)."""
    import threading

    sim = Simulation(default_scenario("twin"))
    seen: list[np.ndarray] = []
    worker = threading.Thread(target=lambda: seen.append(sim.render_clean()))
    worker.start()
    worker.join()
    again = sim.render_clean()  # and on this thread, after it
    sim.close()
    sim.close()  # twice is harmless
    assert seen and np.array_equal(seen[0], again)
