"""Finding the instrument: pose against the simulation's truth, "not found" with its reason, tracking, learning."""

import math
import time

import cv2
import numpy as np
import pytest

from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.instrument import load_instrument
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.vision import PIPELINES, InstrumentDetector, InstrumentTracker, Reason, load_keyframe_set
from nao_guide.core.vision.learning import KeyFrameLearner
from nao_guide.robot.base import CameraImage
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import Lighting, default_scenario, resolve_lighting, with_overrides
from nao_guide.robot.sim.world import Simulation

Z = ACCEPTED.nominal_height


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("vision-cache")


@pytest.fixture(scope="module")
def kset():
    return load_keyframe_set("default")


TWIN_CAMERA = rendered_calibration(default_scenario("twin").camera, 0)
"""The twin's camera (the datasheet's, no lens): the worlds here. The key-frames were taken by another robot
in another room, so the set's own calibration is that robot's, not this one's."""


@pytest.fixture(scope="module")
def ours(kset, cache):
    detector = InstrumentDetector.from_set(kset, TWIN_CAMERA, cache_dir=cache)
    detector.prepare_views()  # as the guide does at start-up: results must not depend on which test runs first
    return detector


def new_world() -> tuple[Simulation, SimRobot]:
    sim = Simulation(with_overrides(default_scenario("twin"), scene__count=8, seed=3))
    return sim, SimRobot(sim)


@pytest.fixture(scope="module")
def world():
    sim, robot = new_world()
    yield sim, robot
    robot.close()


@pytest.fixture
def own_world():
    """A world of the test's own: its camera's noise does not depend on which tests rendered frames before."""
    sim, robot = new_world()
    yield sim, robot
    robot.close()


def frame_at(world, T, preset="overhead") -> CameraImage:
    sim, robot = world
    sim.place_instrument(T)
    sim.apply_lighting(resolve_lighting(Lighting(preset=preset)))
    return robot.camera_image()


def errors(det, T_true):
    assert det.found, det.message
    err_mm = float(np.linalg.norm(det.T_torso_instrument[:3, 3] - T_true[:3, 3])) * 1000
    return err_mm, abs(math.degrees(planar_yaw(det.T_torso_instrument) - planar_yaw(T_true)))


FIXED = [
    ("middle, overhead", instrument_pose(ACCEPTED.nominal_x, 0.0, Z, 0.0), "overhead"),
    ("far-left corner, north daylight", instrument_pose(ACCEPTED.x_max, 0.01, Z, math.radians(5)), "north_daylight"),
    ("near-right corner, west", instrument_pose(ACCEPTED.x_min, -0.01, Z, math.radians(-5)), "west"),
    ("just outside, turned 8 deg, dark", instrument_pose(0.22, 0.0, Z, math.radians(8)), "dark"),
]


@pytest.mark.parametrize(("label", "T", "preset"), FIXED, ids=[f[0] for f in FIXED])
def test_pose_matches_the_truth_within_two_millimetres(world, ours, label, T, preset):
    det = ours.detect(frame_at(world, T, preset))
    err_mm, yaw_deg = errors(det, T)
    assert err_mm < 2.0 and yaw_deg < 0.5, (label, err_mm, yaw_deg, det.quality)
    assert det.quality.inliers >= 25 and det.quality.rms_px < 1.0  # the first look's 2/5 picture has fewer
    assert det.keypoints_px is not None and det.keypoints_px.shape == (5, 2)


def test_the_thesis_pipeline_runs_on_the_same_frame(world, kset, cache):
    T = instrument_pose(ACCEPTED.nominal_x, 0.005, Z, math.radians(2))
    thesis = InstrumentDetector.from_set(kset, TWIN_CAMERA, PIPELINES["thesis"], cache_dir=cache)
    det = thesis.detect(frame_at(world, T))
    err_mm, _ = errors(det, T)
    assert err_mm < 10.0
    assert det.quality.matches >= 25


def test_a_lens_with_distortion_is_handled_with_its_calibration(kset, cache):
    """Key-frames from an ideal camera still serve a V6 lens, when the detector knows the V6 calibration."""
    scenario = with_overrides(default_scenario("twin"), camera__distortion="v6")
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    T = instrument_pose(0.21, -0.008, Z + 0.01, math.radians(-3))
    sim.place_instrument(T)
    detector = InstrumentDetector.from_set(kset, rendered_calibration(scenario.camera, scenario.seed), cache_dir=cache)
    err_mm, yaw_deg = errors(detector.detect(robot.camera_image()), T)
    robot.close()
    assert err_mm < 2.0 and yaw_deg < 0.5


def test_an_empty_table_is_not_found(world, ours):
    away = instrument_pose(0.0, 0.0, -5.0, 0.0)
    det = ours.detect(frame_at(world, away))
    assert not det.found and det.T_torso_instrument is None
    assert det.reason in (Reason.TOO_FEW_MATCHES, Reason.IMPLAUSIBLE)
    assert "key-frame" in det.message or "not sure" in det.message


def test_a_black_frame_is_too_dark(world, ours):
    frame = frame_at(world, ACCEPTED.nominal_pose())
    black = CameraImage(np.zeros_like(frame.bgr), frame.time, frame.T_torso_camera)
    det = ours.detect(black)
    assert not det.found and det.reason is Reason.TOO_DARK
    assert "light" in det.message


def test_sensor_noise_over_black_is_too_dark_not_a_missing_instrument(world, ours):
    # A NAO's camera at full gain in a dark room: grain up to grey level ~50, nothing under it (bench vision's
    # dark preset met such frames; they were reported as "too few matches ... put the instrument in front").
    frame = frame_at(world, ACCEPTED.nominal_pose())
    grain = np.random.default_rng(0).normal(18.0, 12.0, frame.bgr.shape).clip(0, 255).astype(np.uint8)
    det = ours.detect(CameraImage(grain, frame.time, frame.T_torso_camera))
    assert not det.found and det.reason is Reason.TOO_DARK and "light" in det.message
    dim = np.clip(frame.bgr.astype(np.float32) * 0.35 + grain * 0.5, 0, 255).astype(np.uint8)  # dim but there
    assert ours.detect(CameraImage(dim, frame.time, frame.T_torso_camera)).reason is not Reason.TOO_DARK


def test_a_frame_of_the_wrong_size_says_so(world, ours):
    frame = frame_at(world, ACCEPTED.nominal_pose())
    small = CameraImage(np.ascontiguousarray(frame.bgr[::2, ::2]), frame.time, frame.T_torso_camera)
    det = ours.detect(small)
    assert not det.found and det.reason is Reason.WRONG_SIZE
    assert "320x240" in det.message and "640x480" in det.message


def test_the_instrument_half_out_of_view_is_not_found_but_roughly_placed(world, ours):
    # 11 cm to the robot's left: half the bars outside. (The few features left are now and then too few even
    # to say that, depending on the frame's noise: with the key-frames of the held-out room, 8 frames in a row
    # at 11 cm all said it, at 12 cm 6 of 8; under the suite's two workers, which frame a test gets varies,
    # and one at 11 cm said "too few matches". So: four frames, none found, at least three placed roughly.)
    T = instrument_pose(ACCEPTED.nominal_x, 0.11, Z, 0.0)
    dets = [ours.detect(frame_at(world, T)) for _ in range(4)]
    assert not any(d.found for d in dets)
    rough = [d for d in dets if d.reason is Reason.OUT_OF_VIEW]
    assert len(rough) >= 3, [d.reason for d in dets]
    for det in rough:
        assert "out of view" in det.message and det.quality.visible < 0.6
        assert det.estimate is not None and abs(det.estimate[1, 3] - 0.11) < 0.02  # enough to say "move it right"


def test_tracking_follows_a_moving_instrument_at_camera_rate(world, ours):
    tracker = InstrumentTracker(ours)
    T = instrument_pose(0.2, 0.0, Z, 0.0)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the cost on one core (CPU time), whatever else the machine runs
    try:
        c0 = time.thread_time()
        first = tracker.update(frame_at(world, T))
        finding = time.thread_time() - c0
        assert first.found and first.mode == "detect"
        modes, errs, times = [], [], []
        for k in range(6):  # a person sliding it 2 mm and turning it 0.4 degrees per frame
            T = instrument_pose(0.2 + 0.002 * (k + 1), 0.001 * k, Z, math.radians(0.4 * (k + 1)))
            frame = frame_at(world, T)
            c0 = time.thread_time()
            det = tracker.update(frame)
            times.append(time.thread_time() - c0)
            modes.append(det.mode)
            errs.append(errors(det, T)[0])
    finally:
        cv2.setNumThreads(threads)
    assert modes == ["track"] * 6
    assert max(errs) < 2.0
    # Camera rate (<= 33 ms) is measured by `nao-guide bench vision`; a test on a shared machine can only
    # check that following is far cheaper than finding.
    assert float(np.median(times)) < 0.5 * finding


def test_a_rewound_tracker_follows_from_the_frame_it_found_the_instrument_on(world, ours):
    """`rewind` (the moved check's doubt about a pose carried from frame to frame): the next frame is
    followed from the detection's frame, so it sees the instrument's whole move since then at once."""
    tracker = InstrumentTracker(ours)
    assert tracker.update(frame_at(world, instrument_pose(0.2, 0.0, Z, 0.0))).found
    for k in range(3):
        assert tracker.update(frame_at(world, instrument_pose(0.2 + 0.002 * (k + 1), 0.0, Z, 0.0))).mode == "track"
    tracker.rewind()
    T = instrument_pose(0.208, 0.0, Z, 0.0)
    det = tracker.update(frame_at(world, T))
    assert det.found and det.mode == "track" and errors(det, T)[0] < 2.0
    tracker.reset()
    tracker.rewind()  # nothing to rewind to: the next frame is found afresh
    assert tracker.update(frame_at(world, T)).mode == "detect"


def test_tracking_falls_back_to_detection_when_the_instrument_is_taken_away_and_put_back(world, ours):
    tracker = InstrumentTracker(ours)
    assert tracker.update(frame_at(world, instrument_pose(0.2, 0.0, Z, 0.0))).found
    gone = tracker.update(frame_at(world, instrument_pose(0.0, 0.0, -5.0, 0.0)))
    assert not gone.found and gone.mode == "detect" and not tracker.tracking
    T = instrument_pose(0.21, -0.01, Z, math.radians(-4))
    back = tracker.update(frame_at(world, T))
    assert back.found and back.mode == "detect" and tracker.tracking
    assert errors(back, T)[0] < 2.0


def test_a_new_light_is_learned_as_a_key_frame_and_helps(own_world, kset, cache, tmp_path):
    world = own_world
    detector = InstrumentDetector.from_set(kset.only("overhead"), TWIN_CAMERA, cache_dir=cache)
    learner = KeyFrameLearner(detector, tmp_path / "learned")
    sim, robot = world
    T = instrument_pose(0.205, 0.004, Z, math.radians(2))
    frame = frame_at(world, T, "dark")
    before = detector.detect(frame)
    assert before.found and before.quality.inliers < 60
    new = learner.consider(frame, before)
    assert new is not None and new.source == "auto"
    assert (tmp_path / "learned" / new.image).is_file()
    sim.advance(1.0)
    after = detector.detect(robot.camera_image())
    assert after.quality.keyframe == new.image and after.quality.inliers > 2 * before.quality.inliers
    assert learner.consider(robot.camera_image(), after) is None  # that light is known now
    reloaded = KeyFrameLearner(InstrumentDetector.from_set(kset.only("overhead"), TWIN_CAMERA, cache_dir=cache),
                               tmp_path / "learned")
    assert [f.image for f in reloaded.added] == [new.image]
    with pytest.raises(ValueError, match="shipped"):
        KeyFrameLearner(detector, kset.folder)


def test_the_thesis_solver_gives_no_pose_for_key_points_a_degenerate_homography_threw_away():
    """A homography fitted to look-alike bars can map the five key-points onto one spot or far off the image:
    the thesis' solvePnP then has no pose to give, and must say so rather than raise (bench vision met one)."""
    from nao_guide.core.vision.calibration import thesis_calibration
    from nao_guide.core.vision.pose import pose_from_keypoints

    keypoints = load_instrument().keypoints
    v5 = thesis_calibration("v5")
    assert pose_from_keypoints(keypoints, np.tile([[320.0, 240.0]], (len(keypoints), 1)), v5) is None
    assert pose_from_keypoints(keypoints, np.array([[1e6 * i, 0.0] for i in range(len(keypoints))]), v5) is None


def test_a_first_look_at_a_smaller_picture_then_the_full_one_when_it_finds_nothing(world, kset, cache, monkeypatch):
    """The first look detects the frame's features at `quick_scale` (matched against the key-frames' at the
    full scale: SIFT is scale-invariant); only if it finds nothing is the full-scale picture searched."""
    from dataclasses import replace

    import nao_guide.core.vision.detector as detector_module

    scales: list[float] = []
    extract = detector_module.extract

    def recording(image, config, mask=None):
        scales.append(config.scale)
        return extract(image, config, mask)

    monkeypatch.setattr(detector_module, "extract", recording)
    T = instrument_pose(ACCEPTED.nominal_x, 0.004, Z, math.radians(3))
    frame = frame_at(world, T, "north")
    full = PIPELINES["ours"].features.scale
    for quick, looks in ((0.4, [0.4]), (0.05, [0.05, full])):  # a 32x24 picture holds too few features
        config = replace(PIPELINES["ours"], quick_scale=quick)
        scales.clear()
        det = InstrumentDetector.from_set(kset, TWIN_CAMERA, config, cache_dir=cache).detect(frame)
        err_mm, yaw_deg = errors(det, T)
        assert err_mm < 2.0 and yaw_deg < 0.5, (quick, err_mm, yaw_deg)
        assert scales[-len(looks):] == looks


def test_corners_near_the_bars_are_the_whole_images_corners_there(world):
    """The tracker looks for corners only around the bars' mask: the same corners as over the whole image."""
    from nao_guide.core.vision import plane
    from nao_guide.core.vision.pose import project_plane
    from nao_guide.core.vision.preprocess import to_gray
    from nao_guide.core.vision.tracking import corners_in_mask

    T = instrument_pose(ACCEPTED.nominal_x, 0.0, Z, math.radians(3))
    frame = frame_at(world, T)
    sim, _ = world
    T_camera = np.linalg.solve(sim.true_camera_pose(), sim.true_instrument_pose())
    polys = [project_plane(T_camera, p, TWIN_CAMERA) for p in plane.bar_polygons(load_instrument())]
    mask = plane.bar_mask(TWIN_CAMERA.size, polys, shrink_px=3)
    cv2.circle(mask, (320, 240), 30, 0, -1)  # where tracked points already are
    gray = to_gray(frame.bgr)
    whole = cv2.goodFeaturesToTrack(gray, 150, 0.01, 8, mask=mask).reshape(-1, 2)
    near = corners_in_mask(gray, mask, 150, 0.01, 8)
    assert len(near) > 50 and np.array_equal(near, whole)
    assert len(corners_in_mask(gray, np.zeros_like(mask), 150, 0.01, 8)) == 0
