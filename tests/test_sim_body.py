"""NAO's body in the simulated world ([robot.body]): each effect is there, scaled right, and off by default."""

import hashlib
import math

import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import rot_x, rot_y
from nao_guide.core.kinematics.trajectory import plan
from nao_guide.core.tomlfile import FileProblem
from nao_guide.robot.sim import scene
from nao_guide.robot.sim.aim import strike_bar
from nao_guide.robot.sim.body import LAB_BODY, Body, lab_body
from nao_guide.robot.sim.body_dynamics import CREEP_REFERENCE_SPEED
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario, load_scenario, scenario_from_text, with_overrides
from nao_guide.robot.sim.world import Simulation

LEFT = nm.Side.LEFT
ARM = nm.arm_joint_names(LEFT)
STRETCHED = np.array([0.0, 0.1, -1.57, -0.035, 0.0])
"""Left arm held straight out in front, horizontal: the longest lever for gravity."""
FOLDED = np.array([0.0, 0.1, -1.57, -1.54, 0.0])
"""The same upper arm with the forearm folded back to the shoulder."""
SERVOS = Body(gravity=True, full_torque_error_deg=3.0, torque_limits=True)
DEFAULT_XML_SHA256 = "b32f8819ba04613e6de8cad63f3d84c77cf25bd01f109c440cd7c28f43abc034"
"""The default scene's MJCF before [robot.body] existed (issue 12), with the beater heads drawn as fine
icospheres since (a visual geom only): the ideal body must build exactly it."""
DEFAULT_STRIKES = [(1.421499999999899, "bar", 2, "left", 0.7441631353673486, 1.4414999999998968),
                   (3.281500000000263, "bar", 9, "right", 0.7441631353676692, 3.30150000000027)]
"""Hit events of two default strikes measured before [robot.body] existed."""


def body_sim(body: Body, seed: int = 0) -> Simulation:
    return Simulation(with_overrides(default_scenario("twin"), seed=seed, robot__body=body))


def held_error(body: Body, pose: np.ndarray, hold: float = 0.6) -> np.ndarray:
    """True minus commanded angles of the left arm after holding `pose` for `hold` seconds, radians."""
    s = body_sim(body)
    s.set_true_joint_angles(ARM, pose)
    s.advance(hold)
    error = s.true_joint_angles(ARM) - s.commanded[s.motors.indices(ARM)]
    s.close()
    return error


def test_the_default_body_builds_todays_scene_and_strikes():
    sc = default_scenario("twin")
    assert sc.robot.body == Body()
    s = Simulation(sc)
    grips = {nm.Side.LEFT: sc.beaters.left, nm.Side.RIGHT: sc.beaters.right}
    clutter = scene.make_clutter(sc.scene.count, sc.seed, s.instrument, sc.instrument.height)
    xml, _ = scene.build_mjcf(s.instrument, grips, sc.instrument.height, clutter, sc.seed)
    assert hashlib.sha256(xml.encode()).hexdigest() == DEFAULT_XML_SHA256
    for side, bar in ((nm.Side.LEFT, 2), (nm.Side.RIGHT, 9)):
        strike_bar(s, side, bar)
    got = [(e.time, e.kind, e.bar, e.side.value, e.speed, e.until) for e in s.hits.events]
    assert [g[1:4] for g in got] == [d[1:4] for d in DEFAULT_STRIKES]
    np.testing.assert_allclose([g[0] for g in got], [d[0] for d in DEFAULT_STRIKES], atol=1e-9)
    np.testing.assert_allclose([g[4] for g in got], [d[4] for d in DEFAULT_STRIKES], rtol=1e-9)
    assert s.dynamics is None
    s.close()


def test_the_arm_sags_more_stretched_than_folded_and_more_at_lower_stiffness():
    stretched = held_error(SERVOS, STRETCHED)[0]
    folded = held_error(SERVOS, FOLDED)[0]
    soft = held_error(Body(gravity=True, full_torque_error_deg=6.0, torque_limits=True), STRETCHED)[0]
    ideal = held_error(Body(), STRETCHED)[0]
    # Gravity pulls the arm down: ShoulderPitch + is down, so the true angle runs ahead of the command.
    assert abs(ideal) < math.radians(0.01)
    assert math.radians(0.7) < stretched < math.radians(2.5)
    assert folded < 0.7 * stretched
    assert soft == pytest.approx(2.0 * stretched, rel=0.15)


def test_warm_motors_sag_more_than_cold_ones():
    warm = Body(gravity=True, full_torque_error_deg=3.0, warm_stiffness_loss=0.4, warm_time_s=1.0)
    cold_error = held_error(Body(gravity=True, full_torque_error_deg=3.0), STRETCHED)[0]
    s = body_sim(warm)
    s.set_true_joint_angles(ARM, STRETCHED)
    s.advance(4.0)
    warm_error = s.true_joint_angles(ARM)[0] - s.commanded[s.motors.indices(ARM)][0]
    assert s.dynamics is not None and s.dynamics.warm is not None
    factor = float(s.dynamics.warm[s.motors.indices(ARM)[0]])
    assert 0.6 <= factor < 0.75  # holding an outstretched arm keeps the shoulder near its nominal torque
    assert warm_error == pytest.approx(cold_error / factor, rel=0.15)
    s.close()


def test_link_and_beater_tolerances_move_the_true_hand_by_about_their_size():
    names = nm.arm_joint_names(LEFT)
    pose = np.array([0.6, 0.2, -1.2, -0.8, 0.5])

    def head(body: Body, seed: int) -> tuple[np.ndarray, Simulation]:
        s = body_sim(body, seed)
        s.set_true_joint_angles(names, pose)
        s.close()
        return s.true_beater_head(LEFT), s

    ideal, _ = head(Body(), 0)  # the ideal robot is the same for every seed
    shifts = [float(np.linalg.norm(head(Body(link_tolerance_mm=1.5), seed)[0] - ideal)) for seed in range(3)]
    length_changes = []
    for seed in range(2):
        at, s = head(Body(beater_length_mm=3.0), seed)
        length_changes.append(s.body.arms[LEFT].beater_length - nm.BEATER_LENGTH)
        assert float(np.linalg.norm(at - ideal)) == pytest.approx(abs(length_changes[-1]), abs=1e-6)
    # Four offsets (shoulder mount, elbow, wrist, grip), each up to ±1.5 mm per coordinate.
    assert all(0.0005 < d < 4 * math.sqrt(3) * 0.0015 for d in shifts), shifts
    assert 0.001 < float(np.mean(shifts)) < 0.006
    assert all(0.0 < abs(c) <= 0.003 for c in length_changes)


def test_the_grip_creeps_a_little_on_every_strike_and_it_adds_up():
    s = body_sim(Body(grip_creep_deg=0.2))
    assert s.dynamics is not None
    beater = s.model.body("LBeater").id
    start = s.model.body_quat[beater].copy()
    totals = []
    for _ in range(3):
        strike_bar(s, LEFT, 3)
        totals.append(math.degrees(s.dynamics.creep_total[LEFT]))
    assert len(s.hits.events) == 3
    assert totals[0] < totals[1] < totals[2]
    shares = sum(e.speed for e in s.hits.events) / CREEP_REFERENCE_SPEED  # a contact's impulse: its speed
    assert shares > 0 and shares * 0.2 * 0.5 <= totals[-1] <= shares * 0.2 * 1.5
    turned = 2 * math.degrees(math.acos(min(1.0, abs(float(np.dot(start, s.model.body_quat[beater]))))))
    assert turned == pytest.approx(totals[-1], rel=0.05)
    assert s.dynamics.creep_total[nm.Side.RIGHT] == 0.0
    s.close()


def test_the_torso_lean_moves_the_camera_with_it():
    ideal, leaning = body_sim(Body()), body_sim(Body(torso_lean_deg=2.0))
    pitch, roll = leaning.body.lean
    assert all(math.radians(0.5) <= abs(a) <= math.radians(2.0) for a in (pitch, roll))
    in_world = leaning.true_torso_pose() @ leaning.true_camera_pose()
    R = in_world[:3, :3] @ ideal.true_camera_pose()[:3, :3].T
    turned = math.acos((np.trace(R) - 1) / 2)
    expected = math.acos((np.trace(rot_y(pitch) @ rot_x(roll)) - 1) / 2)
    assert turned == pytest.approx(expected, rel=1e-6)
    # The camera rides on the head: in the torso's own frame it is exactly where it always was ...
    np.testing.assert_allclose(leaning.true_camera_pose(), ideal.true_camera_pose(), atol=1e-9)
    # ... and the instrument, on the same table, is not: seen from the leaning torso it has moved and tilted.
    assert np.allclose(leaning.instrument_on_table(), ideal.instrument_on_table())
    moved = leaning.true_instrument_pose()[:3, 3] - ideal.true_instrument_pose()[:3, 3]
    assert 0.002 < float(np.linalg.norm(moved)) < 0.02
    tilt = math.degrees(math.acos(float(leaning.true_instrument_pose()[2, 2])))
    assert tilt == pytest.approx(math.degrees(expected), abs=1e-3)
    ideal.close()
    leaning.close()


def test_a_standing_torso_sways_millimetres_as_the_arms_swing():
    s = body_sim(Body(torso_lean_deg=1.0, torso_sway_nm_per_rad=400.0))
    s.advance(0.5)
    rest = s.true_torso_pose()[:3, 3]
    start = s.commanded[s.motors.indices(ARM)]
    goal = np.array([0.2, 0.8, -1.2, -1.0, 0.0])
    s.start_trajectory(plan(ARM, start, [0.25, 0.5], [goal, start]))
    sway = []
    for _ in range(40):
        s.advance(0.02)
        sway.append(float(np.linalg.norm(s.true_torso_pose()[:3, 3] - rest)))
    assert 0.0003 < max(sway) < 0.01, max(sway)
    s.close()


def test_camera_mount_and_head_offsets_are_not_in_what_the_robot_knows():
    s = body_sim(Body(camera_mount_mm=3.0, camera_mount_deg=1.5, head_offset_deg=1.5))
    head = nm.HEAD_JOINTS
    s.start_trajectory(plan(head, s.commanded[s.motors.indices(head)], [0.5], [np.array([0.1, 0.3])]))
    s.advance(1.0)
    np.testing.assert_allclose(s.encoder_angles(head), [0.1, 0.3], atol=2e-3)
    offsets = np.degrees(s.true_joint_angles(head) - np.array([0.1, 0.3]))
    assert all(0.05 < abs(o) <= 1.55 for o in offsets), offsets
    believed = T_torso_camera(*s.encoder_angles(head))
    true = s.true_camera_pose()
    assert 0.001 < float(np.linalg.norm(believed[:3, 3] - true[:3, 3])) < 0.02
    shift = np.linalg.norm(np.array(s.body.camera_shift))
    assert 0.0 < shift <= 0.003 * math.sqrt(3)
    assert all(0.0 < abs(a) <= math.radians(1.5) for a in s.body.camera_turn)
    s.close()


def first_command_time(body: Body, start_at: float) -> float:
    """When the left ShoulderPitch's actuator target first changes after a move commanded at start_at."""
    s = body_sim(body)
    s.advance_to(start_at)
    act = s.model.actuator("LShoulderPitch").id
    before = float(s.data.ctrl[act])
    start = s.commanded[s.motors.indices(ARM)]
    s.start_trajectory(plan(ARM, start, [0.2], [start + 0.3]))
    while float(s.data.ctrl[act]) == before:
        s.step()
    t = s.time - s.dt  # the target was set at the start of the step that just ran
    s.close()
    return t


def test_the_dcm_cycle_quantises_command_onsets_and_latency_delays_them():
    commanded_at = 0.1033
    assert first_command_time(Body(), commanded_at) < commanded_at + 0.0011  # the next physics step or two
    for cycle in (10.0, 12.0):
        onset = first_command_time(Body(dcm_cycle_ms=cycle), commanded_at)
        ticks = onset / (cycle / 1000)
        assert ticks == pytest.approx(round(ticks), abs=1e-6)
        assert commanded_at < onset <= commanded_at + cycle / 1000 + 0.0006
    late = first_command_time(Body(dcm_cycle_ms=10.0, command_latency_ms=20.0), commanded_at)
    assert late == pytest.approx(0.13, abs=1e-6)


@pytest.mark.parametrize(("body", "low", "high"), [(Body(), 0.0, 0.0011),
                                                   (Body(dcm_cycle_ms=10.0, command_latency_ms=20.0), 0.02, 0.031)])
def test_the_robot_learns_its_command_latency_from_the_moves_that_ended(body: Body, low: float,
                                                                         high: float) -> None:
    """Nothing tells the robot the world's latency: it measures it as a NAO does, from when moves end."""
    robot = SimRobot(body_sim(body))
    assert robot.command_latency == 0.0  # nothing measured yet
    start = robot.commanded_positions(ARM)
    for k in range(4):
        robot.sim.advance(0.0037 * k)  # sent at odd times: the DCM's ticks fall anywhere in between
        robot.follow_trajectory(ARM, np.array([0.2]), (start + 0.1 * (k % 2))[None, :])
    assert low <= robot.command_latency <= high
    due = robot.start_trajectory(ARM, np.array([0.2]), start[None, :])
    assert due == pytest.approx(robot.time() + 0.2 + robot.command_latency)
    robot.close()



def test_body_keys_are_read_checked_and_documented():
    sc = scenario_from_text("realism = 'twin'\n[robot.body]\ngravity = true\nfull_torque_error_deg = 3\n"
                            "dcm_cycle_ms = 12\n")
    assert sc.robot.body == Body(gravity=True, full_torque_error_deg=3.0, dcm_cycle_ms=12.0)
    with pytest.raises(FileProblem, match=r"robot\.body\.link_tolerance_mm.*0.*5") as err:
        scenario_from_text("[robot]\nprofile = 'none'\n[robot.body]\nlink_tolerance_mm = 9\n", "bad.toml")
    assert str(err.value).startswith("bad.toml:4:")
    with pytest.raises(FileProblem, match="unknown key"):
        scenario_from_text("[robot.body]\nsag = true\n")
    with pytest.raises(FileProblem, match="cannot hold NAO up"):
        scenario_from_text("[robot.body]\ntorso_sway_nm_per_rad = 20\n")
    assert load_scenario("scenarios/default.toml").robot.body == lab_body()
    assert lab_body() == Body(**LAB_BODY)  # type: ignore[arg-type]
    assert set(LAB_BODY) == {f for f in Body.__dataclass_fields__}
