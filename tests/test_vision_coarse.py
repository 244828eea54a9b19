"""The coarse detector: the bars' colours learnt from the key-frames, the instrument found by them where a
visitor first puts it down (far, turned, to a side) in the lab world, nothing found where it is not."""

from __future__ import annotations

import math
from collections.abc import Iterator

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.frames import instrument_pose, inverse, transform
from nao_guide.core.gaze import posture_for
from nao_guide.core.instrument import load_instrument
from nao_guide.core.nao_model import HEAD_JOINTS
from nao_guide.core.vision.coarse import (
    BarColour,
    bars_in_colour,
    find_bars,
    homographies_dlt,
    hue_distance,
    learn_bar_colours,
)
from nao_guide.core.vision.detector import COLOUR_AGREEMENT, InstrumentDetector, Reason
from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set
from nao_guide.robot.base import CameraImage
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.self_calibration import robot_calibration
from nao_guide.robot.sim.world import Simulation

INSTRUMENT = load_instrument()
COARSE_MM = 10.0
"""The issue's bound on a rough pose (the detector's own error: in the true camera's frame)."""


def _colours() -> list[BarColour]:
    kset = load_keyframe_set(DEFAULT_SET)
    images = []
    for f in kset.frames:
        bgr = cv2.imread(str(kset.image_path(f)))
        assert bgr is not None
        images.append((bgr, f.corners, kset.calibration))
    return learn_bar_colours(images, INSTRUMENT)


def test_each_bar_colour_is_learnt_from_the_keyframes_and_the_octaves_share_theirs() -> None:
    colours = _colours()
    bars = sorted(b for c in colours for b in c.bars)
    assert bars == list(range(len(INSTRUMENT.bars)))  # each bar in exactly one colour
    notes = [{INSTRUMENT.bars[b].note[0] for b in c.bars} for c in colours]
    assert all(len(n) == 1 for n in notes)  # a colour is one note name (C5 and C6 are both violet)
    assert len(colours) == 7


@pytest.fixture(scope="module")
def lab() -> Iterator[tuple[Simulation, SimRobot]]:
    sim = Simulation(default_scenario("lab"))
    robot = SimRobot(sim)
    yield sim, robot
    robot.close()


def _look(sim: Simulation, robot: SimRobot, x: float, y: float, yaw_deg: float) -> tuple[CameraImage, np.ndarray]:
    """The instrument put down at (x, y, yaw) in front of the robot, the head turned to see it whole."""
    z = float(sim.instrument_on_table()[2, 3])
    T = instrument_pose(x, y, z, math.radians(yaw_deg))
    sim.place_instrument(T)
    robot.move_joints(HEAD_JOINTS, np.array(posture_for(T, INSTRUMENT.corners)), 0.5)
    sim.settle_camera()
    frame = robot.camera_image()
    return frame, inverse(sim.true_camera_pose()) @ sim.true_instrument_pose()


@pytest.mark.parametrize(("x", "y", "yaw"), [(0.34, 0.0, 0.0), (0.30, 0.11, 22.0), (0.28, -0.11, -24.0)])
def test_a_first_put_down_far_or_turned_is_found_by_its_colours(lab: tuple[Simulation, SimRobot], x: float,
                                                                y: float, yaw: float) -> None:
    sim, robot = lab
    frame, truth = _look(sim, robot, x, y, yaw)
    sighting = find_bars(frame.bgr, robot_calibration(sim.scenario), INSTRUMENT, _colours())
    assert sighting is not None and len(sighting.bars) >= 6
    error_mm = 1000 * float(np.linalg.norm(sighting.pose.T_camera_instrument[:3, 3] - truth[:3, 3]))
    assert error_mm <= COARSE_MM


def test_a_pose_shifted_by_an_octave_does_not_show_the_bars_colours(lab: tuple[Simulation, SimRobot]) -> None:
    """The check a pose from the synthesised views must pass: the true pose puts most bars on their colour, one
    seven bars off (the look-alike octave) at most the five that overlap."""
    sim, robot = lab
    frame, truth = _look(sim, robot, 0.31, 0.04, 12.0)
    calibration, colours = robot_calibration(sim.scenario), _colours()
    n = len(INSTRUMENT.bars)
    seen, _ = bars_in_colour(frame.bgr, calibration, INSTRUMENT, colours, truth)
    assert seen >= COLOUR_AGREEMENT * n
    octave = INSTRUMENT.bars[7].x - INSTRUMENT.bars[0].x
    for shift in (octave, -octave):
        shifted, _ = bars_in_colour(frame.bgr, calibration, INSTRUMENT, colours,
                                    truth @ transform(np.eye(3), np.array([shift, 0.0, 0.0])))
        assert shifted <= n - 7 < COLOUR_AGREEMENT * n


def test_no_instrument_in_view_is_nothing_found(lab: tuple[Simulation, SimRobot]) -> None:
    sim, robot = lab
    z = float(sim.instrument_on_table()[2, 3])
    sim.place_instrument(instrument_pose(0.3, 1.5, z, 0.0))  # far off to the robot's left, on the table
    robot.move_joints(HEAD_JOINTS, np.zeros(2), 0.5)
    sim.settle_camera()
    frame = robot.camera_image()
    calibration = robot_calibration(sim.scenario)
    assert find_bars(frame.bgr, calibration, INSTRUMENT, _colours()) is None
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET), calibration)
    det = detector.detect(frame)
    assert not det.found and det.estimate is None and det.reason is not Reason.ROUGH


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_the_batched_homographies_are_the_true_ones_as_opencvs_are(seed: int) -> None:
    rng = np.random.default_rng(seed)
    H = np.eye(3) + rng.normal(0, 0.2, (3, 3))
    H[2, 2] = 1.0
    src = rng.uniform(-0.1, 0.1, (6, 2))
    p = np.column_stack([src, np.ones(6)]) @ H.T
    if np.any(np.abs(p[:, 2]) < 0.1):
        return  # points near the homography's horizon: no finite image
    dst = p[:, :2] / p[:, 2:]
    ours = homographies_dlt(src[None], dst[None])[0]
    theirs, _ = cv2.findHomography(src, dst, 0)
    assert np.allclose(ours, H / H[2, 2], atol=1e-6)
    assert np.allclose(ours, theirs / theirs[2, 2], atol=1e-3)


@given(st.floats(0, 179), st.floats(0, 179))
def test_hue_distance_is_a_distance_on_the_circle(a: float, b: float) -> None:
    d = float(hue_distance(a, b))
    assert 0 <= d <= 90 and d == pytest.approx(float(hue_distance(b, a)))
    assert float(hue_distance(0.0, 179.0)) == pytest.approx(1.0)
