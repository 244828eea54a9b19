"""Beater-head detection: the geometry of a ball seen by a pinhole camera, and the detector on simulated
frames (accuracy against the truth, lighting, the other beater, the red bar, a missing beater)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from nao_guide.core.frames import apply, inverse
from nao_guide.core.kinematics import Correction, bar_targets, load_reach_table
from nao_guide.core.nao_model import BEATER_HEAD_RADIUS, SIDES, Side, arm_joint_names
from nao_guide.core.vision.beater import (
    HOUGH,
    OURS,
    BeaterDetectorConfig,
    NotSeen,
    detect_head,
    detect_heads,
    draw_sightings,
    feature_jacobian,
    fit_sphere,
    sphere_features,
)
from nao_guide.core.vision.beater_image import edges, window
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import Lighting, default_scenario, resolve_lighting
from nao_guide.robot.sim.world import Simulation

CENTRE_PX = 0.6
"""Largest error of a head's centre seen whole (px): the benchmark's p95 is under 0.4."""
RADIUS_PX = 0.7
POSITION_MM = 4.0
"""Largest error of the head's 3-D position (mostly depth, from the apparent size)."""


def test_a_sphere_is_recovered_from_rays_tangent_to_it() -> None:
    centre = np.array([0.03, -0.02, 0.21])
    d = float(np.linalg.norm(centre))
    axis = centre / d
    alpha = math.asin(BEATER_HEAD_RADIUS / d)
    u = np.cross(axis, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    rays = (math.cos(alpha) * axis[None, :]
            + math.sin(alpha) * (np.cos(t)[:, None] * u[None, :] + np.sin(t)[:, None] * v[None, :]))
    fit = fit_sphere(rays[:25], BEATER_HEAD_RADIUS)  # part of the outline is enough
    assert fit is not None
    found, residual = fit
    assert np.allclose(found, centre, atol=1e-9)
    assert np.max(np.abs(residual)) < 1e-9
    assert fit_sphere(rays[:3], BEATER_HEAD_RADIUS) is None  # too few rays


def test_feature_jacobian_matches_finite_differences() -> None:
    cal = nominal_calibration()
    p = np.array([0.04, 0.03, 0.2])
    J = feature_jacobian(p, cal)
    eps = 1e-7
    numeric = np.column_stack([(sphere_features(p + e * eps, cal) - sphere_features(p - e * eps, cal)) / (2 * eps)
                               for e in np.eye(3)])
    assert np.allclose(J, numeric, rtol=1e-5, atol=1e-3)
    rho = sphere_features(p, cal)[2]
    f = 0.5 * (cal.fx + cal.fy)
    assert rho == pytest.approx(f * BEATER_HEAD_RADIUS / math.sqrt(p @ p - BEATER_HEAD_RADIUS ** 2))


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    """Both heads near the hover points of two bars (a few millimetres off), the search centred on the
    hover points (where the kinematics expects them)."""
    scenario = default_scenario("twin")
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    table = load_reach_table()
    offsets = {Side.LEFT: Correction(cartesian_offset=np.array([0.006, -0.008, 0.004])),
               Side.RIGHT: Correction(cartesian_offset=np.array([-0.005, 0.009, -0.003]))}
    targets = bar_targets(sim.true_instrument_pose(), sim.instrument, table=table, corrections=offsets)
    bars = {Side.LEFT: 2, Side.RIGHT: 9}
    for side in SIDES:
        robot.move_joints(arm_joint_names(side), targets[bars[side]].q(side), 0.5)
    robot.wait_until(robot.time() + 0.2)
    truth = rendered_calibration(scenario.camera, scenario.seed)
    yield sim, robot, truth, {s: targets[bars[s]].hover for s in SIDES}, targets
    robot.close()


def _truth(sim: Simulation, side: Side, cal) -> np.ndarray:  # type: ignore[no-untyped-def]
    return sphere_features(apply(inverse(sim.true_camera_pose()), sim.true_beater_head(side)), cal)


@pytest.mark.parametrize("preset", ["overhead", "north_daylight", "south", "west"])
def test_both_heads_are_found_accurately_in_the_thesis_lighting(scene, preset: str) -> None:  # type: ignore[no-untyped-def]
    """Over the red E bars (and their shadows), in bright, coloured and dim light."""
    sim, robot, cal, expected, _ = scene
    sim.apply_lighting(resolve_lighting(Lighting(preset=preset)))
    image = robot.camera_image()
    seen = detect_heads(image.bgr, image.T_torso_camera, cal, expected)
    for side in SIDES:
        s = seen[side]
        assert s.found, s.message
        assert s.features is not None and s.position_torso is not None
        truth = _truth(sim, side, cal)
        assert np.hypot(*(s.features[:2] - truth[:2])) < CENTRE_PX
        assert abs(s.features[2] - truth[2]) < RADIUS_PX
        assert np.linalg.norm(s.position_torso - sim.true_beater_head(side)) * 1000 < POSITION_MM
    assert draw_sightings(image.bgr, seen).shape == image.bgr.shape


def test_a_missing_beater_is_not_seen_rather_than_a_wrong_circle(scene) -> None:  # type: ignore[no-untyped-def]
    sim, robot, cal, expected, _ = scene
    sim.apply_lighting(resolve_lighting(Lighting(preset="overhead")))
    sim.take_beater(Side.LEFT)
    try:
        image = robot.camera_image()
        seen = detect_heads(image.bgr, image.T_torso_camera, cal, expected)
        assert not seen[Side.LEFT].found
        assert seen[Side.LEFT].reason in (NotSeen.NO_CIRCLE, NotSeen.WEAK)
        assert "left beater head" in seen[Side.LEFT].message
        assert seen[Side.RIGHT].found
    finally:
        sim.hand_over_beater(Side.LEFT)


def test_nothing_is_reported_where_there_is_no_head(scene) -> None:  # type: ignore[no-untyped-def]
    """Searching 5 cm away from a head (over other bars, their pins and shadows) finds nothing."""
    sim, robot, cal, _, targets = scene
    sim.apply_lighting(resolve_lighting(Lighting(preset="overhead")))
    image = robot.camera_image()
    config = BeaterDetectorConfig(search_radius=0.015)
    for bar in (5, 6):
        s = detect_head(image.bgr, image.T_torso_camera, cal, Side.LEFT, targets[bar].hover, (), config)
        assert not s.found, f"bar {bar}: {s.features}"


def test_the_other_head_in_the_window_is_left_to_its_own_arm(scene) -> None:  # type: ignore[no-untyped-def]
    """With a search wide enough to take in both heads, each arm gets its own."""
    sim, robot, cal, expected, _ = scene
    sim.apply_lighting(resolve_lighting(Lighting(preset="overhead")))
    image = robot.camera_image()
    wide = BeaterDetectorConfig(search_radius=0.09)
    seen = detect_heads(image.bgr, image.T_torso_camera, cal, expected, wide)
    for side in SIDES:
        assert seen[side].found
        assert seen[side].features is not None
        assert np.hypot(*(seen[side].features[:2] - _truth(sim, side, cal)[:2])) < CENTRE_PX


def test_a_head_outside_the_image_is_out_of_view(scene) -> None:  # type: ignore[no-untyped-def]
    _, robot, cal, _, _ = scene
    image = robot.camera_image()
    s = detect_head(image.bgr, image.T_torso_camera, cal, Side.LEFT, np.array([0.2, 0.35, 0.0]))
    assert not s.found and s.reason is NotSeen.OUT_OF_VIEW
    behind = detect_head(image.bgr, image.T_torso_camera, cal, Side.LEFT, np.array([-0.2, 0.0, 0.3]))
    assert not behind.found and behind.reason is NotSeen.OUT_OF_VIEW


def test_the_thesis_hough_method_runs_on_the_same_frames(scene) -> None:  # type: ignore[no-untyped-def]
    """The baseline: HoughCircles in the window. It finds circles near the heads but without sub-pixel
    edges or a sphere model; bench play measures both."""
    sim, robot, cal, expected, _ = scene
    sim.apply_lighting(resolve_lighting(Lighting(preset="overhead")))
    image = robot.camera_image()
    seen = detect_heads(image.bgr, image.T_torso_camera, cal, expected, HOUGH)
    ours = detect_heads(image.bgr, image.T_torso_camera, cal, expected, OURS)
    assert all(ours[side].found for side in SIDES)
    found = [side for side in SIDES if seen[side].found]
    assert found, "HoughCircles finds at least one head in overhead light"
    for side in found:
        assert seen[side].features is not None
        assert np.hypot(*(seen[side].features[:2] - _truth(sim, side, cal)[:2])) < 10.0



def test_a_circle_whose_rays_all_leave_the_image_has_no_edges() -> None:
    """The detector may refine a candidate at the image's border whose rays all end outside it."""
    img = np.full((480, 640, 3), 200, np.uint8)
    win = window(img, np.array([4.0, 4.0]), 40, OURS)
    assert win is not None
    points, angles, in_image, _ = edges(win, (-50.0, -50.0), 10.0, (640, 480), OURS)
    assert points.shape == (0, 2) and len(angles) == 0 and len(in_image) == 0


def test_a_darker_shadow_beside_the_head_does_not_hide_it() -> None:
    """The dark demo visit 45: the head's own shadow on a lit bar below it stood out more than the head against
    dim wood, and took every candidate circle; the head is a candidate of its own."""
    cal = nominal_calibration()
    f = 0.5 * (cal.fx + cal.fy)
    head = np.array([0.0, 0.0, 0.25])  # camera frame = torso frame here
    r = f * math.tan(math.asin(BEATER_HEAD_RADIUS / float(np.linalg.norm(head))))
    cx, cy = cal.cx, cal.cy
    img = np.zeros((cal.height, cal.width, 3), np.float32)
    img[:] = (20, 28, 35)  # dim wood
    yy, xx = np.mgrid[0:cal.height, 0:cal.width]
    img[yy > cy + 1.5 * r] = (200, 70, 40)  # a lit bar below the head
    shadow = ((xx - cx - 0.3 * r) / (1.3 * r)) ** 2 + ((yy - cy - 2.2 * r) / (0.5 * r)) ** 2 <= 1.0
    img[shadow] = (12, 8, 6)  # the head's shadow on it: flattened, and darker against the bar than the head is
    img[np.hypot(xx - cx, yy - cy) <= r] = (10, 10, 10)
    img += np.random.default_rng(3).normal(0.0, 2.0, img.shape)
    bgr = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    seen = detect_head(bgr, np.eye(4), cal, Side.LEFT, head, config=replace(OURS, search_radius=0.03))
    assert seen.found, seen.message
    assert seen.position_camera is not None and np.linalg.norm(seen.position_camera - head) < 0.004
