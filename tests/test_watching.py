"""The performer's eyes: a look at the heads that one grainy frame does not settle averages a few frames of
the still camera."""

from __future__ import annotations

import math

import numpy as np

from nao_guide.core.nao_model import BEATER_HEAD_RADIUS, Side
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.performer.records import PlayConfig
from nao_guide.performer.watching import Eyes, averaged
from nao_guide.robot.base import CameraImage

HEAD = np.array([0.0, 0.0, 0.25])
"""The head in the camera's frame (= the torso frame here), on the optical axis."""


class GrainyCamera:
    """A still camera over a black head on dim wood, at full gain: every frame has new grain."""

    def __init__(self, grain: float) -> None:
        self.calibration = nominal_calibration()
        cal = self.calibration
        r = 0.5 * (cal.fx + cal.fy) * math.tan(math.asin(BEATER_HEAD_RADIUS / float(np.linalg.norm(HEAD))))
        yy, xx = np.mgrid[0:cal.height, 0:cal.width]
        self.scene = np.full((cal.height, cal.width, 3), (20.0, 28.0, 35.0), np.float32)
        self.scene[np.hypot(xx - cal.cx, yy - cal.cy) <= r] = (8.0, 8.0, 8.0)
        self.grain = grain
        self.rng = np.random.default_rng(5)
        self.frames = 0

    def camera_image(self) -> CameraImage:
        self.frames += 1
        img = self.scene + self.rng.normal(0.0, self.grain, self.scene.shape)
        return CameraImage(np.clip(np.rint(img), 0, 255).astype(np.uint8), 0.4 * self.frames, np.eye(4))


def _eyes(camera: GrainyCamera) -> Eyes:
    return Eyes(camera, camera, PlayConfig())  # type: ignore[arg-type]  # the detector only lends its calibration


def test_a_head_lost_in_one_grainy_frame_is_seen_in_the_average_of_a_few() -> None:
    camera = GrainyCamera(grain=14.0)
    eyes = _eyes(camera)
    one = eyes._detect_heads(camera.camera_image(), {Side.LEFT: HEAD}, {}, 0.03)[Side.LEFT]
    assert not one.found  # the grain hides its edge in a single frame
    heard = []
    image, seen = eyes.still_heads({Side.LEFT: HEAD}, {}, 0.03, lambda im, s: heard.append((im, s)))
    assert camera.frames == 1 + PlayConfig().still_frames
    assert seen[Side.LEFT].found and seen[Side.LEFT].position_camera is not None
    assert np.linalg.norm(seen[Side.LEFT].position_camera - HEAD) < 0.004
    assert heard == [(image, seen)]  # the look reported is the averaged one, once


def test_a_head_seen_in_the_first_frame_takes_one_frame_and_the_thesis_always_one() -> None:
    camera = GrainyCamera(grain=2.0)
    _, seen = _eyes(camera).still_heads({Side.LEFT: HEAD}, {}, 0.03)
    assert seen[Side.LEFT].found and camera.frames == 1
    grainy = GrainyCamera(grain=14.0)
    _eyes(grainy).still_heads({Side.LEFT: HEAD}, {}, 0.03, method="hough")
    assert grainy.frames == 1


def test_averaged_frames_keep_the_first_frames_time_and_pose() -> None:
    a = CameraImage(np.full((2, 2, 3), 10, np.uint8), 1.0, np.eye(4))
    b = CameraImage(np.full((2, 2, 3), 13, np.uint8), 1.4, 2 * np.eye(4))
    mean = averaged([a, b])
    assert mean.bgr.dtype == np.uint8 and np.all(mean.bgr == 12) and mean.time == 1.0
    assert np.array_equal(mean.T_torso_camera, np.eye(4))
