"""QiRobot against the virtual NAO over libqi on loopback (one virtual NAO for the module), and the pieces
both sides share: addresses, logins, image encodings, trajectory keys, the login front door."""

from __future__ import annotations

import contextlib
import stat
import struct
import time

import numpy as np
import pytest
import qi

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import T_torso_camera
from nao_guide.core.kinematics.trajectory import plan
from nao_guide.core.placement import ACCEPTED, Advice, AdviceKind
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set
from nao_guide.guide import Guide, Said
from nao_guide.guide.pointing import DEFAULT_POINTING, Pointing
from nao_guide.robot.base import EYE_COLOURS, CameraImage, CameraTimeout, CannotConnect, MotorHot, Robot, RobotError
from nao_guide.robot.connect import is_simulation, open_robot, robot_session
from nao_guide.robot.naoqi import names as api
from nao_guide.robot.naoqi.images import decode_image, optical_pose
from nao_guide.robot.naoqi.names import Credentials, load_credentials, parse_robot_url
from nao_guide.robot.naoqi.robot import QiRobot, QiSettings, naoqi_keys
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.virtual_nao import VirtualNao
from nao_guide.robot.virtual_nao.front_door import error_reply, read_capabilities
from nao_guide.robot.virtual_nao.video import encode_image

LEFT = nm.arm_joint_names(nm.Side.LEFT)


# --- addresses and logins -------------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "url"), [
    ("nao.local", "tcp://nao.local:9559"),
    ("192.168.1.12:9000", "tcp://192.168.1.12:9000"),
    ("tcps://nao.local", "tcps://nao.local:9503"),
    ("TCP://Nao.Local:9559/", "tcp://nao.local:9559"),
    ("tcp://[::1]:9559", "tcp://[::1]:9559"),
])
def test_robot_addresses(text, url):
    assert parse_robot_url(text).url == url


@pytest.mark.parametrize(("url", "simulated"), [
    (None, True), ("", True), ("  ", True), ("sim", True), (" Simulation ", True),
    ("nao.local", False), ("tcp://127.0.0.1:9559", False), ("simulator.local", False),
])
def test_one_rule_says_which_urls_are_the_simulation(url, simulated):
    from nao_guide.app.config import AppConfig

    assert is_simulation(url) is simulated
    assert AppConfig(robot_url=url).simulated is simulated


@pytest.mark.parametrize(("text", "words"), [
    ("http://nao.local", "tcp:// or tcps://"),
    ("tcp://nao:secret@nao.local", "do not put a user name or password"),
    ("tcp://nao.local:99999", "port"),
    ("", "empty"),
])
def test_bad_robot_addresses_say_what_to_write(text, words):
    with pytest.raises(ValueError, match=words) as info:
        parse_robot_url(text)
    assert "secret" not in str(info.value)


def test_credentials_from_the_environment_never_show_the_password():
    env = {api.USER_ENV: "nao", api.PASSWORD_ENV: "s3cret-pw"}
    c = load_credentials("nao.local", env)
    assert c is not None and (c.user, c.password) == ("nao", "s3cret-pw")
    assert "s3cret-pw" not in repr(c) and "s3cret-pw" not in str(c)
    with pytest.raises(ValueError, match=api.PASSWORD_ENV):
        load_credentials("nao.local", {api.USER_ENV: "nao"})


def test_login_file_must_be_private_and_is_read_per_robot(tmp_path):
    path = tmp_path / "login.toml"
    path.write_text('[default]\nuser = "nao"\npassword = "pw-default"\n\n["museum.local"]\nuser = "guide"\n'
                    'password = "pw-museum"\n')
    env = {api.LOGIN_FILE_ENV: str(path)}
    path.chmod(0o644)
    with pytest.raises(ValueError, match="chmod 600") as info:
        load_credentials("museum.local", env)
    assert str(path) in str(info.value) and "pw-" not in str(info.value)
    path.chmod(stat.S_IRUSR | stat.S_IWUSR)
    assert load_credentials("museum.local", env) == Credentials("guide", "pw-museum", str(path))
    assert load_credentials("other.local", env).password == "pw-default"
    assert load_credentials("x", {api.LOGIN_FILE_ENV: str(tmp_path / "none.toml")}) is None


def test_a_bad_login_file_names_line_and_key_but_not_the_password(tmp_path):
    path = tmp_path / "login.toml"
    path.write_text('[default]\nuser = "nao"\npasword = "typo-pw"\n')
    path.chmod(0o600)
    with pytest.raises(ValueError) as info:
        load_credentials("nao.local", {api.LOGIN_FILE_ENV: str(path)})
    message = str(info.value)
    assert f"{path}:3" in message and "pasword" in message and "typo-pw" not in message


# --- shared encodings -------------------------------------------------------------------------------------
@pytest.mark.parametrize("space", sorted(api.COLOUR_SPACE_LAYERS))
def test_every_colour_space_decodes_to_the_image_sent(space):
    rng = np.random.default_rng(1)
    bgr = cv_smooth(rng.integers(0, 256, (48, 64, 3), dtype=np.uint8))
    data = encode_image(bgr, space)
    back = decode_image(64, 48, api.COLOUR_SPACE_LAYERS[space], space, bytearray(data.tobytes()))
    assert back.shape == bgr.shape and back.dtype == np.uint8
    if space in (api.K_RGB, api.K_BGR):
        assert np.array_equal(back, bgr)
    elif space == api.K_YUV:
        grey = back[..., 0].astype(int)
        assert np.abs(grey - cv_grey(bgr)).max() <= 1
    else:
        assert np.abs(back.astype(int) - bgr).mean() < 6  # YUV rounding, and chroma halved in kYUV422


def cv_smooth(img):
    import cv2

    return cv2.GaussianBlur(img, (0, 0), 2)


def cv_grey(img):
    import cv2

    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(int)


def test_trajectory_keys_for_angleinterpolation_follow_the_plan():
    traj = plan(LEFT, np.zeros(5), [0.3, 0.9], [[0.5, 0.2, -1.0, -0.5, 0.4], [0.1, 0.0, -0.5, -1.0, 0.0]])
    times, keys = naoqi_keys(traj, 0.02)
    assert times[0] > 0 and np.all(np.diff(times) > 0) and times[-1] == pytest.approx(traj.duration)
    assert np.max(np.diff(np.concatenate([[0.0], times]))) <= 0.02 + 1e-9
    for k, t in enumerate(times):
        assert np.allclose([keys[j][k] for j in range(5)], traj.sample(t))


def test_naoqi_camera_frame_is_the_optical_frame_turned():
    T_optical = T_torso_camera(0.2, 0.1)
    T_naoqi = T_optical.copy()
    T_naoqi[:3, :3] = T_optical[:3, :3] @ np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0.0]])
    assert np.allclose(optical_pose(T_naoqi), T_optical)
    assert np.allclose(T_naoqi[:3, 0], T_optical[:3, 2])  # NAOqi's x is the optical axis


def test_front_door_reads_the_login_of_a_libqi_client():
    def s(text):
        b = text.encode()
        return struct.pack("<I", len(b)) + b

    payload = struct.pack("<I", 3) + s("MessageFlags") + s("b") + b"\x01" + s("auth_token") + s("m") + s("s") \
        + s("pw") + s("auth_user") + s("m") + s("s") + s("nao")
    assert read_capabilities(payload) == {"MessageFlags": True, "auth_token": "pw", "auth_user": "nao"}
    header = b"\x42\xde\xad\x42" + struct.pack("<IIHBBIII", 7, len(payload), 0, 1, 0, 0, 0, 8)
    reply = error_reply(header, "Authentication failed")
    assert reply[14] == 3 and struct.unpack_from("<I", reply, 4)[0] == 7
    assert reply[28:].endswith(b"Authentication failed")


# --- through libqi -------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def nao():
    scenario = with_overrides(default_scenario("twin"), camera__noise=0.0)
    with VirtualNao(scenario, words_per_second=20.0) as vn:
        yield vn


@pytest.fixture(scope="module")
def robot(nao):
    with QiRobot(nao.url) as r:
        yield r


def test_qirobot_is_a_robot(robot):
    assert isinstance(robot, Robot)
    assert {"ALMotion", "ALVideoDevice", "ALTextToSpeech", "ALMemory", "ALRobotPosture"} <= set(robot.service_names)
    assert robot.watched_joints == api.WATCHED_JOINTS  # every motor's temperature status is watched
    assert all(status == 0 for _, status in robot.motor_temperatures().values())


def test_the_inertial_units_angles_come_through_almemory(nao, robot):
    """QiRobot.torso_tilt reads ALMemory's InertialSensor AngleX/AngleY, which the virtual NAO serves from
    its world (the twin stands upright: both 0)."""
    assert robot.torso_tilt() == pytest.approx(nao.world.robot.torso_tilt(), abs=1e-9)
    assert robot.torso_tilt() == pytest.approx((0.0, 0.0), abs=1e-9)


def test_camera_frame_matches_the_simulation(nao, robot):
    before = robot.time()
    frame = robot.camera_image()
    assert frame.size == (nm.IMAGE_WIDTH, nm.IMAGE_HEIGHT) and frame.bgr.dtype == np.uint8
    assert before - 0.05 <= frame.time <= robot.time()
    reference = nao.services["ALVideoDevice"].render_now()
    assert np.array_equal(frame.bgr, reference)  # no sensor noise in this scenario: the same pixels
    T_true = nao.world.sim.true_camera_pose()
    assert np.linalg.norm(frame.T_torso_camera[:3, 3] - T_true[:3, 3]) < 0.003
    angle = np.degrees(np.arccos(np.clip((np.trace(frame.T_torso_camera[:3, :3].T @ T_true[:3, :3]) - 1) / 2, -1, 1)))
    assert angle < 1.0


def test_getimageremote_has_naoqis_fields(nao):
    session = qi.Session()
    session.connect(nao.url)
    video = session.service("ALVideoDevice")
    handle = video.subscribeCamera("fields", api.BOTTOM_CAMERA, 1, api.K_YUV, 30)
    try:
        img = video.getImageRemote(handle)
        time.sleep(0.05)
        img2 = video.getImageRemote(handle)
    finally:
        assert video.unsubscribe(handle)
        session.close()
    width, height, layers, space, sec, usec, data, camera, left, top, right, bottom = img
    assert (width, height, layers, space, camera) == (320, 240, 1, api.K_YUV, api.BOTTOM_CAMERA)
    assert isinstance(data, bytearray) and len(data) == 320 * 240
    assert abs(sec + usec * 1e-6 - time.time()) < 5 and 0 <= usec < 1_000_000
    assert img2[4] + img2[5] * 1e-6 > sec + usec * 1e-6
    assert left == pytest.approx(-right) and top == pytest.approx(-bottom) and left > 0.4 and top > 0.3


def test_a_move_is_followed_by_the_encoders(nao, robot):
    start = robot.joint_positions(LEFT)
    goal = np.array([0.0, 0.25, -0.9, -0.8, 0.4])
    t0 = robot.time()
    end = robot.start_trajectory(LEFT, np.array([0.8]), goal[None, :])
    readings = []
    while robot.time() < end - 0.05:
        readings.append(robot.joint_positions(LEFT))
        time.sleep(0.05)
    robot.wait_until(end + 0.1)
    final = robot.joint_positions(LEFT)
    assert end - t0 == pytest.approx(0.8, abs=0.1)
    assert np.abs(final - goal).max() < 0.01
    progress = [np.linalg.norm(r - start) for r in readings]
    assert len(progress) >= 8 and np.all(np.diff(progress) > -0.005)  # on its way, never back
    assert 0.1 < progress[len(progress) // 2] / np.linalg.norm(goal - start) < 0.9


def test_moves_are_clamped_and_speed_limited(nao, robot):
    robot.move_joints(LEFT, np.array([0.0, 0.2, -1.0, -1.0, 0.0]), 0.5)
    wild = np.array([0.0, 2.5, -1.0, -1.0, 3.0])  # ShoulderRoll and WristYaw far beyond their limits
    t0 = time.monotonic()
    robot.move_joints(LEFT, wild, 0.01)
    took = time.monotonic() - t0
    commanded, final = robot.commanded_positions(LEFT), robot.joint_positions(LEFT)
    assert np.allclose(commanded, nm.clamp_angles(LEFT, wild), atol=1e-6)  # what the robot was sent
    uppers = np.array([nm.JOINTS[n].upper for n in LEFT])
    assert np.all(final <= uppers + 0.01) and np.abs(final - commanded).max() < 0.1  # motors' calibration error
    assert took >= nm.min_duration(LEFT, np.array([0.0, 0.2, -1.0, -1.0, 0.0]), nm.clamp_angles(LEFT, wild))
    pose = nm.mirrored_pose(nm.READY_POSE)
    robot.move_joints(LEFT, np.array([pose[n] for n in LEFT]), 0.5)


def test_speech_is_recorded(nao, robot):
    t0 = time.monotonic()
    robot.say("Please put the instrument in front of me")
    assert time.monotonic() - t0 >= 8 / 20.0 - 0.02  # say() lasts as long as speaking (8 words at 20 per s)
    assert nao.spoken[-1][1] == "Please put the instrument in front of me"


def test_the_eyes_are_alleds_face_leds(nao, robot):
    for state, colour in EYE_COLOURS.items():
        robot.set_eyes(state)
        assert nao.services["ALLeds"].colours["FaceLeds"] == colour


def test_the_eyes_follow_the_guide_over_libqi(nao, robot):
    """A placement over libqi: the virtual NAO's eye LEDs go searching -> ... -> good -> neutral."""
    with nao.world.lock:
        nao.world.sim.place_instrument(ACCEPTED.nominal_pose())
    scenario = nao.world.sim.scenario
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET),
                                           rendered_calibration(scenario.camera, scenario.seed))
    guide = Guide(robot, detector)
    guide.listener = lambda e: guide.press_continue() if isinstance(e, Said) and e.key == "press_head" else None
    start = len(nao.services["ALLeds"].fades)
    assert guide.place()
    shown = [c for _, name, c in nao.services["ALLeds"].fades[start:] if name == "FaceLeds"]
    assert shown[0] == EYE_COLOURS["searching"] and shown[-1] == EYE_COLOURS["neutral"]
    assert shown[-2] == EYE_COLOURS["good"]


def test_the_robot_points_the_way_over_libqi(nao, robot):
    """A long move to the left: the virtual NAO's left arm goes out to the pointing pose and comes back to where
    it was; the right arm stays."""
    left, right = nm.arm_joint_names(nm.Side.LEFT), nm.arm_joint_names(nm.Side.RIGHT)
    before_left, before_right = robot.commanded_positions(left), robot.commanded_positions(right)
    pointing = Pointing(robot, lambda event: None)
    assert pointing.show(Advice(AdviceKind.LEFT, 10.0), 1.0) is nm.Side.LEFT
    robot.wait_until(robot.time() + DEFAULT_POINTING.out_seconds + 0.3)
    assert np.allclose(robot.joint_positions(left), nm.arm_pose(nm.POINT_POSE, nm.Side.LEFT), atol=0.05)
    robot.wait_until(pointing.until)
    assert np.allclose(robot.commanded_positions(left), before_left, atol=1e-3)
    assert np.allclose(robot.commanded_positions(right), before_right, atol=1e-6)


def test_a_head_touch_is_seen_once(nao, robot):
    robot.head_touched()
    nao.touch_head("Front")
    deadline = time.monotonic() + 1.0
    while not robot.head_touched():
        assert time.monotonic() < deadline, "the touch was not seen within 1 s"
        time.sleep(0.02)
    time.sleep(0.2)
    assert not robot.head_touched()


def test_hands_and_stiffness(nao, robot):
    sim = nao.world.sim
    robot.open_hand(nm.Side.RIGHT)
    assert not sim.hand_closed(nm.Side.RIGHT) and not sim.beater_held(nm.Side.RIGHT)  # the beater fell out
    nao.services["NaoGuideSimulation"].handOverBeater("right")  # a person gives it back
    robot.close_hand(nm.Side.RIGHT)
    assert sim.hand_closed(nm.Side.RIGHT) and sim.beater_held(nm.Side.RIGHT)
    robot.set_stiffness("Head", 0.4)
    assert nao.services["ALMotion"].getStiffnesses("Head") == [0.4, 0.4]
    robot.set_stiffness("Head", 1.0)
    with pytest.raises(ValueError, match="unknown chain"):
        robot.set_stiffness("Tail", 1.0)


def test_a_choregraphe_style_script_runs(nao):
    """Plain qi calls, as a NAOqi script would make them."""
    session = qi.Session()
    session.connect(nao.url)
    motion, posture, memory = (session.service(n) for n in ("ALMotion", "ALRobotPosture", "ALMemory"))
    try:
        assert posture.goToPosture("StandInit", 0.8) is True
        motion.angleInterpolation(["HeadYaw", "HeadPitch"], [[0.3, 0.0], [0.1, 0.0]], [1.0, 1.5], True)
        assert np.allclose(motion.getAngles("Head", True), [0.0, 0.0], atol=0.02)
        motion.setAngles("HeadYaw", 0.2, 0.5)
        time.sleep(0.6)
        assert motion.getAngles("HeadYaw", False)[0] == pytest.approx(0.2, abs=1e-6)
        motion.angleInterpolationWithSpeed("HeadYaw", 0.0, 0.5)
        events = []
        sub = memory.subscriber("MiddleTactilTouched")
        sub.signal.connect(events.append)
        nao.touch_head("Middle")
        time.sleep(0.6)
        assert events[:2] == [1.0, 0.0]
        assert memory.getData(api.temperature_status_key("LShoulderPitch")) == 0
        with pytest.raises(RuntimeError, match="unknown joint or chain 'LKnee'"):
            motion.getAngles("LKnee", True)
        with pytest.raises(RuntimeError, match="stands fixed at its table"):
            posture.goToPosture("Crouch", 0.5)
    finally:
        session.close()


def test_robot_errors_carry_naoqis_message_without_a_traceback(robot):
    with pytest.raises(RobotError) as info:
        robot.joint_positions(["LKnee"])
    assert "unknown joint or chain 'LKnee'" in str(info.value) and "At:" not in str(info.value)
    assert robot.fault is None  # a refused call is not a safety fault


def test_slow_camera_times_out_and_recovers(nao):
    with QiRobot(nao.url, settings=QiSettings(camera_timeout=0.5)) as r:
        r.camera_image()
        nao.faults.camera_delay = 1.5
        try:
            t0 = time.monotonic()
            with pytest.raises(CameraTimeout, match=r"no image within 0\.5 s"):
                r.camera_image()
            assert time.monotonic() - t0 < 1.0
            assert r.fault is None and len(r.joint_positions(LEFT)) == 5  # the rest still works
        finally:
            nao.faults.camera_delay = 0.0
        time.sleep(1.6)  # let the late answer arrive and be dropped
        assert _next_image(r).size == (640, 480)


def _next_image(r: QiRobot, tries: int = 3) -> CameraImage:
    """A frame within a few camera timeouts: on a loaded machine one render and transfer of the virtual NAO's
    frame can take longer than the test's 0.5 s (the robot says so, and the next one comes)."""
    for _ in range(tries - 1):
        with contextlib.suppress(CameraTimeout):
            return r.camera_image()
    return r.camera_image()


def test_hot_motor_rests_the_robot_within_a_second(nao):
    motion = nao.services["ALMotion"]
    with QiRobot(nao.url) as r:
        r.set_stiffness("LArm", 1.0)
        r.set_stiffness("RArm", 1.0)
        start = r.commanded_positions(LEFT)
        far = start + np.array([-0.8, 0.3, 0.0, 0.0, 0.0])
        r.start_trajectory(LEFT, np.array([4.0]), far[None, :])
        time.sleep(0.3)
        hot_at = time.monotonic()
        nao.set_motor_temperature("RElbowRoll", 74.0, 2)
        try:
            while max(motion.getStiffnesses("LArm")[:5] + motion.getStiffnesses("RArm")[:5]) > 0.0:
                assert time.monotonic() - hot_at < 1.0, "the arms were not relaxed within 1 s"
                time.sleep(0.01)
            rested_after = time.monotonic() - hot_at
            with pytest.raises(MotorHot, match="RElbowRoll motor is hot") as info:
                r.joint_positions(LEFT)
            assert info.value.joint == "RElbowRoll" and "74 °C" in str(info.value) and "cool" in str(info.value)
            assert r.safety_log == ["stopped and rested"]
            ready = np.array([nm.mirrored_pose(nm.READY_POSE)[n] for n in LEFT])
            assert np.abs(nao.world.sim.encoder_angles(LEFT) - ready).max() < 0.05  # beaters lifted clear
        finally:
            nao.set_motor_temperature("RElbowRoll", 35.0, 0)
            motion.setStiffnesses("Body", 1.0)
    print(f"rested {rested_after:.2f} s after the hot status")


def test_wrong_address_is_a_clear_message():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    with pytest.raises(CannotConnect, match=f"nothing answers at 127\\.0\\.0\\.1:{free}"):
        open_robot(f"tcp://127.0.0.1:{free}")
    with pytest.raises(CannotConnect, match=r"cannot find a robot called 'no-such-nao\.invalid'"):
        open_robot("tcp://no-such-nao.invalid:9559")
    with pytest.raises(CannotConnect, match="tcp:// or tcps://"):
        open_robot("http://nao.local")


def test_login_over_tcps(monkeypatch):
    right = Credentials("nao", "right-pw")
    with VirtualNao(login=right, tls=True) as vn:
        assert vn.url.startswith("tcps://")
        with QiRobot(vn.url, right) as r:
            assert len(r.joint_positions(LEFT)) == 5 and r.camera_image().size == (640, 480)
        with pytest.raises(CannotConnect, match=r"password .* is probably wrong") as info:
            QiRobot(vn.url, Credentials("nao", "wrong-pw", "$NAO_GUIDE_NAOQI_USER/$NAO_GUIDE_NAOQI_PASSWORD"))
        assert "wrong-pw" not in str(info.value) and "right-pw" not in str(info.value)
        with pytest.raises(CannotConnect, match="it probably asks for a login"):
            QiRobot(vn.url)
        monkeypatch.setenv(api.USER_ENV, "nao")
        monkeypatch.setenv(api.PASSWORD_ENV, "right-pw")
        with robot_session(vn.url) as r:  # the login comes from the environment
            assert isinstance(r, QiRobot) and r.fault is None
        plain = vn.url.replace("tcps://", "tcp://")
        with pytest.raises(CannotConnect):
            QiRobot(plain, right)


def test_check_robot_command_drives_the_virtual_nao(nao):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "nao_guide", "check-robot", "--robot", nao.url, "--move",
                           "--frames", "2"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert f"connected to {nao.url}" in out and "motor temperatures: all normal" in out and "640x480" in out
    assert "largest encoder error" in out and "rested: arms relaxed" in out
    assert nao.spoken[-1][1] == "Hello! I am ready to play."
    assert max(nao.services["ALMotion"].getStiffnesses("LArm")[:5]) == 0.0
    nao.services["ALMotion"].setStiffnesses("Body", 1.0)


def test_a_tiny_naoqi_benchmark(nao):
    from nao_guide.bench.naoqi import run_naoqi_benchmark

    result = run_naoqi_benchmark(nao.url, frames=3, calls=10, moves=2, with_strikes=False, progress=lambda m: None)
    assert result["robot"] == f"virtual NAO at {nao.url}"
    assert 0 < result["camera"]["frames_per_second"] < 100
    assert result["camera"]["transfer_of_one_frame"]["median_ms"] < result["camera"]["camera_image"]["median_ms"]
    assert all(0 < v["median_ms"] < 1000 for v in result["latency"].values())
    assert 0 <= result["move_joints_0.5s_extra_ms"]["median_ms"] < 500


def test_the_embedded_simulation_is_the_default_robot_and_rests_on_errors():
    from nao_guide.robot.sim.robot import SimRobot

    with pytest.raises(KeyboardInterrupt), robot_session(None) as sim_robot:
        assert isinstance(sim_robot, SimRobot)
        sim_robot.set_stiffness("LArm", 1.0)
        raise KeyboardInterrupt  # the stop key
    assert sim_robot.stiffness["LShoulderPitch"] == 0.0  # it stopped and rested before closing
