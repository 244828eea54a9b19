"""The simulated camera as NAO's delivers it (issue 12): each effect is there, scaled right, and off by default."""

import itertools
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import mujoco
import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.robot.sim.aim import aim
from nao_guide.robot.sim.camera_effects import CameraEffectsPipeline
from nao_guide.robot.sim.camera_lens import rendered_calibration, true_intrinsics
from nao_guide.robot.sim.camera_sensor import RGB_LUMA, decode_table
from nao_guide.robot.sim.object_motion import MAX_SAMPLES as MAX_OBJECT_SAMPLES
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import (
    LAB_CAMERA,
    CameraEffects,
    FileProblem,
    Lighting,
    default_scenario,
    resolve_lighting,
    scenario_from_text,
    with_overrides,
)
from nao_guide.robot.sim.self_calibration import calibrate_in_simulation
from nao_guide.robot.sim.world import Simulation

W, H = nm.IMAGE_WIDTH, nm.IMAGE_HEIGHT
QUIET = {"noise": 0.0, "blur": 0.0}
"""The original effects off, to see one new effect alone."""


def effects(**keys: object) -> CameraEffects:
    return CameraEffects(**{**QUIET, **keys})  # type: ignore[arg-type]


def linear(bgr: np.ndarray) -> np.ndarray:
    """Delivered grey levels back to linear light (the pipeline's display-gamma decoding)."""
    return decode_table()[bgr].astype(float)


def luma(bgr: np.ndarray) -> float:
    return float((bgr.reshape(-1, 3).astype(np.float32) @ RGB_LUMA).mean())


@pytest.fixture(scope="module")
def sim():
    s = Simulation(default_scenario("twin"))
    yield s
    s.close()


# --- defaults ---------------------------------------------------------------------------------------
def original_camera(rgb: np.ndarray, e: CameraEffects, rng: np.random.Generator) -> np.ndarray:
    """The camera as it was before issue 12 (commit 3452475), restated: exposure, blur and noise."""
    out = rgb[..., ::-1].astype(np.float32) * e.exposure
    out = cv2.GaussianBlur(out, (0, 0), e.blur)
    out += rng.standard_normal(out.shape, dtype=np.float32) * np.float32(e.noise)
    return np.clip(out, 0, 255).astype(np.uint8)


def test_with_every_key_at_its_default_the_frames_are_todays(sim):
    robot = SimRobot(Simulation(default_scenario("twin")))
    rng = np.random.default_rng([0, 11])
    times = []
    for _ in range(2):
        image = robot.camera_image()
        expected = original_camera(robot.sim.render_clean(), CameraEffects(), rng)
        assert image.bgr.tobytes() == expected.tobytes()
        times.append(image.time)
        assert robot.time() == image.time  # delivered at once
    robot.close()
    assert np.allclose(times, [1 / 30, 2 / 30], atol=0.001)
    assert not CameraEffects().sensor_effects_on
    assert np.array_equal(true_intrinsics(CameraEffects(), 5), nm.nominal_intrinsics())


def test_the_keys_are_read_range_checked_and_the_lab_values_valid():
    s = scenario_from_text("[camera]\nyuv422 = true\nauto_exposure = true\nreadout_ms = 28\nfps = 2.5\n")
    assert s.camera.yuv422 and s.camera.auto_exposure and s.camera.readout_ms == 28.0 and s.camera.fps == 2.5
    with pytest.raises(FileProblem, match=r"camera.fps.*2.5 to 30") as err:
        scenario_from_text("[camera]\nfps = 60\n", "lab.toml")
    assert str(err.value).startswith("lab.toml:2:")
    with pytest.raises(FileProblem, match=r"camera\.yuv422"):
        scenario_from_text("[camera]\nyuv422 = 1\n")
    lab = CameraEffects(**LAB_CAMERA)  # type: ignore[arg-type]
    assert lab.sensor_effects_on and lab.distortion == "v5"


# --- YUV422 -----------------------------------------------------------------------------------------
def test_yuv422_bleeds_chroma_across_a_red_green_edge_within_a_pixel_pair():
    img = np.zeros((H, W, 3), np.uint8)
    img[:, :321] = (255, 0, 0)  # RGB red up to column 320, green from 321: the pair (320, 321) straddles
    img[:, 321:] = (0, 255, 0)
    out = CameraEffectsPipeline(effects(yuv422=True), 0).apply(img)
    plain = CameraEffectsPipeline(effects(), 0).apply(img)
    row, plain_row = out[240].astype(int), plain[240].astype(int)
    assert np.array_equal(plain_row[320], [0, 0, 255]) and np.array_equal(plain_row[321], [0, 255, 0])
    assert row[320, 1] > 60 and row[321, 2] > 60  # green in the red pixel, red in the green one
    for x in (316, 318, 323, 325):  # pairs wholly on one side keep their colour (up to YUV rounding)
        assert np.abs(row[x] - plain_row[x]).max() < 40
    assert abs(int(row[320, 1]) - int(row[318, 1])) > 60


# --- auto exposure and white balance ---------------------------------------------------------------------
def test_exposure_settles_over_frames_after_the_light_changes(sim):
    cam = CameraEffectsPipeline(effects(auto_exposure=True, exposure_ms=10.0), 0)
    target = cam.effects.exposure_target
    bright = sim.render_clean().copy()
    assert abs(luma(cam.apply(bright)) - target) < 8  # the camera was running before: settled already
    level, exposure_ms = cam.control.level, cam.control.exposure_ms
    sim.apply_lighting(resolve_lighting(Lighting(preset="overhead", intensity=0.35, ambient=0.1)))
    dark = sim.render_clean().copy()
    sim.apply_lighting(resolve_lighting(Lighting()))
    means = [luma(cam.apply(dark)) for _ in range(15)]
    assert means[0] < 0.75 * target  # the light went down, the exposure has not followed yet
    assert all(b >= a - 1 for a, b in itertools.pairwise(means))  # it climbs ...
    assert abs(means[-1] - target) < 0.05 * target  # ... and settles on the target
    assert abs(means[2] - target) > 0.1 * target  # over several frames, not at once
    assert cam.control.level > 1.5 * level and cam.control.exposure_ms > exposure_ms  # longer in the dark


def test_white_balance_makes_grey_grey_over_frames():
    cam = CameraEffectsPipeline(effects(auto_white_balance=True), 0)
    grey = np.full((H, W, 3), 150, np.uint8)
    warm = grey.copy()
    warm[..., 0], warm[..., 2] = 175, 125  # RGB: a grey card under a warm lamp
    cam.apply(grey)
    first = cam.apply(warm).reshape(-1, 3).mean(axis=0)
    for _ in range(30):
        last = cam.apply(warm).reshape(-1, 3).mean(axis=0)
    assert first[2] / first[0] > 1.3  # BGR: still red at first
    assert abs(last[2] / last[0] - 1) < 0.05  # grey after a second of frames


# --- noise, vignetting, tone curve ----------------------------------------------------------------------
def noise_std(cam: CameraEffectsPipeline, level: int) -> float:
    img = np.full((H, W, 3), level, np.uint8)
    return float(linear(cam.apply(img))[100:380, 100:540].std())


def test_shot_noise_grows_with_the_square_root_of_the_light():
    cam = CameraEffectsPipeline(effects(shot_noise=3.0), 0)
    low, high = noise_std(cam, 140), noise_std(cam, 255 - 8)  # linear ~37 and ~236 grey levels
    lin_low, lin_high = decode_table()[140], decode_table()[247]
    assert high / low == pytest.approx(np.sqrt(lin_high / lin_low), rel=0.15)
    assert high == pytest.approx(3.0 * np.sqrt(lin_high / 128.0), rel=0.15)


def test_read_noise_dominates_in_the_dark_where_the_exposure_adds_gain():
    bright = CameraEffectsPipeline(effects(read_noise=1.0, auto_exposure=True, exposure_ms=10.0), 0)
    dark = CameraEffectsPipeline(effects(read_noise=1.0, auto_exposure=True, exposure_ms=10.0), 0)
    s_bright, s_dark = noise_std(bright, 190), noise_std(dark, 40)
    assert bright.control.analog_gain == pytest.approx(1.0) and dark.control.analog_gain > 2.0
    assert s_bright == pytest.approx(1.0, rel=0.2)
    assert s_dark == pytest.approx(dark.control.analog_gain, rel=0.2)


def test_vignetting_darkens_the_corners_by_its_fraction():
    cam = CameraEffectsPipeline(effects(vignetting=0.3), 0)
    out = linear(cam.apply(np.full((H, W, 3), 200, np.uint8)))
    assert out[0, 0].mean() / out[H // 2, W // 2].mean() == pytest.approx(0.7, abs=0.02)
    assert out[H // 2, 0].mean() / out[H // 2, W // 2].mean() == pytest.approx(1 - 0.3 * 0.64, abs=0.02)


def test_the_tone_curve_is_the_cameras_gamma():
    out = CameraEffectsPipeline(effects(tone_gamma=1.8), 0).apply(np.full((H, W, 3), 100, np.uint8))
    assert out[240, 320, 1] == pytest.approx(255 * (100 / 255) ** (2.2 / 1.8), abs=1)


# --- motion ---------------------------------------------------------------------------------------------
def set_head_speed(sim: Simulation, joint: str, speed: float) -> None:
    sim.data.qvel[:] = 0.0
    sim.data.qvel[sim.model.joint(joint).dofadr[0]] = speed
    mujoco.mj_forward(sim.model, sim.data)


def line_length(sim: Simulation, speed: float) -> int:
    """Rows over which a thin horizontal line spreads at this head pitch speed (10 ms exposure)."""
    img = np.zeros((H, W, 3), np.uint8)
    img[239:241] = 255
    set_head_speed(sim, "HeadPitch", speed)
    out = CameraEffectsPipeline(effects(motion_blur=True, exposure_ms=10.0), 0, sim.model).apply(img, sim.data)
    return int(np.count_nonzero(linear(out)[:, 320, 1] > 2.0))


def test_blur_length_grows_with_head_speed(sim):
    fy = nm.nominal_intrinsics()[1, 1]
    lengths = {w: line_length(sim, w) for w in (0.0, 1.0, 2.0, 4.0)}
    set_head_speed(sim, "HeadPitch", 0.0)
    assert lengths[0.0] <= 3
    for w in (1.0, 2.0, 4.0):  # the line's 2 px plus fy * speed * exposure
        assert lengths[w] == pytest.approx(2 + fy * w * 0.010, abs=2.5), lengths


def test_rolling_shutter_shows_the_bottom_rows_as_the_head_will_be(sim):
    speed, readout = 2.0, 0.030
    cam = CameraEffectsPipeline(effects(readout_ms=readout * 1000), 0, sim.model)
    still = sim.render_clean().copy()
    set_head_speed(sim, "HeadYaw", speed)
    skewed = cam.apply(still, sim.data)
    yaw0 = sim.true_joint_angles(["HeadYaw"])[0]
    sim.set_true_joint_angles(["HeadYaw"], np.array([yaw0 + speed * readout / 2]))  # the last row's instant
    later = CameraEffectsPipeline(effects(), 0).apply(sim.render_clean())
    sim.set_true_joint_angles(["HeadYaw"], np.array([yaw0]))
    base = CameraEffectsPipeline(effects(), 0).apply(still)
    bottom, top = slice(H - 30, H - 2), slice(2, 30)

    def diff(a: np.ndarray, b: np.ndarray, rows: slice) -> float:
        return float(np.abs(a[rows].astype(float) - b[rows]).mean())

    assert diff(skewed, later, bottom) < 0.5 * diff(base, later, bottom)
    assert diff(skewed, base, top) > diff(skewed, base, slice(H // 2 - 10, H // 2 + 10))


def test_a_swinging_beater_is_smeared_and_a_still_scene_is_rendered_once():
    """Object motion blur: a beater flicked by WristYaw during a 10 ms exposure leaves a trail against the bars;
    the rest of the frame (and the whole frame with the arm still) is one rendering."""
    scenario = with_overrides(default_scenario("twin"), camera__motion_blur=True, camera__exposure_ms=10.0)
    s = Simulation(scenario)
    try:
        hover = apply(s.true_instrument_pose(), s.instrument.hover_point(4))
        s.set_true_joint_angles(nm.arm_joint_names(nm.Side.LEFT), aim(s, nm.Side.LEFT, hover))
        s.data.qvel[:] = 0.0
        mujoco.mj_forward(s.model, s.data)
        motion = s.object_motion
        assert motion.earlier_states(s.data, 0.010) == []  # still: nothing to render again
        still = s.render_clean().astype(float)
        s.data.qvel[s.model.joint("LWristYaw").dofadr[0]] = 8.0  # a strike's flick, rad/s
        mujoco.mj_forward(s.model, s.data)
        blur = motion.blur_px(s.data, 0.010)
        assert 3.0 < blur < 60.0
        earlier = motion.earlier_states(s.data, 0.010)
        assert 1 <= len(earlier) <= MAX_OBJECT_SAMPLES - 1
        moved = np.abs(s.render_clean(earlier[-1]).astype(float) - still).max(axis=2) > 30
        head_px = s.true_beater_head(nm.Side.LEFT)
        assert moved.sum() > 50  # the beater drew somewhere else at the exposure's start
        ys, xs = np.nonzero(moved)
        assert xs.max() - xs.min() < W // 2 and ys.max() - ys.min() < H // 2, head_px  # only the beater moved
        assert motion.blur_px(s.data, 0.020) == pytest.approx(2 * blur)  # longer exposure, longer trail
    finally:
        s.close()


# --- lens ---------------------------------------------------------------------------------------------
def test_calibrate_recovers_this_robots_own_intrinsics_not_the_datasheets():
    scenario = with_overrides(default_scenario("twin"), seed=4, camera__distortion="v5", camera__focal_error_pct=3.0,
                              camera__principal_error_px=10.0)
    truth = rendered_calibration(scenario.camera, scenario.seed)
    nominal = nominal_calibration()
    assert abs(truth.fx / nominal.fx - 1) > 0.01 and max(abs(truth.cx - nominal.cx), abs(truth.cy - nominal.cy)) > 4
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    result = calibrate_in_simulation(sim, robot, 15, 1)
    robot.close()
    cal = result.calibration
    assert cal.fx == pytest.approx(truth.fx, rel=0.005) and cal.fy == pytest.approx(truth.fy, rel=0.005)
    assert cal.cx == pytest.approx(truth.cx, abs=2.0) and cal.cy == pytest.approx(truth.cy, abs=2.0)
    assert result.rms_px < 0.5


# --- delivery -----------------------------------------------------------------------------------------
def test_frames_arrive_late_at_the_frame_rate_and_some_never():
    scenario = with_overrides(default_scenario("twin"), camera__fps=2.5, camera__latency_ms=30.0,
                              camera__latency_jitter_ms=50.0, camera__drop_rate=0.3, seed=2)
    robot = SimRobot(Simulation(scenario))
    times, delays = [], []
    for _ in range(6):
        image = robot.camera_image()
        times.append(image.time)
        delays.append(robot.time() - image.time)
    robot.close()
    gaps = np.diff(times) / 0.4
    assert np.allclose(gaps, np.round(gaps), atol=0.01) and gaps.min() > 0.99  # on the 2.5 fps grid
    assert gaps.max() >= 2  # a frame was dropped
    assert all(0.029 <= d <= 0.081 for d in delays) and np.ptp(delays) > 0.005
