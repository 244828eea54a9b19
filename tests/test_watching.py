"""The performer's still look: grainy frames of a still scene averaged, as many as the grain asks, and only
new frames counted (a NAO asked faster than its frame rate hands back the frame it gave last)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from nao_guide.performer.records import PlayConfig
from nao_guide.performer.watching import Eyes, frames_for, grain
from nao_guide.robot.base import CameraImage

SCENE = np.tile(np.linspace(30, 200, 640, dtype=np.float32)[None, :, None], (480, 1, 3))
"""A still scene: a smooth ramp (no grain of its own)."""


class Camera:
    """Frames of SCENE with Gaussian noise of `sigma` (grey levels, the same in the three channels: the grain
    of the grey image is `sigma`); each frame handed out `repeats` times."""

    def __init__(self, sigma: float, repeats: int = 1) -> None:
        self.rng = np.random.default_rng(5)
        self.sigma = sigma
        self.repeats = repeats
        self.calls = 0
        self.frame: CameraImage | None = None

    def camera_image(self) -> CameraImage:
        if self.calls % self.repeats == 0:
            noisy = SCENE + self.rng.normal(0.0, self.sigma, SCENE.shape[:2])[..., None]
            self.frame = CameraImage(np.clip(np.rint(noisy), 0, 255).astype(np.uint8), self.calls / 30.0, np.eye(4))
        self.calls += 1
        assert self.frame is not None
        return self.frame


def eyes(camera: Camera) -> Eyes:
    e = Eyes.__new__(Eyes)  # the look needs only the camera and the config
    e.robot = camera  # type: ignore[assignment]
    e.config = PlayConfig()
    return e


def test_grain_is_measured_in_grey_levels() -> None:
    for sigma in (2.0, 8.0, 12.0):
        assert abs(grain(Camera(sigma).camera_image().bgr) - sigma) < 0.15 * sigma + 0.6


@given(st.floats(0.0, 40.0), st.floats(1.0, 10.0), st.integers(1, 8))
def test_frames_for_brings_the_noise_down_to_what_is_wanted_or_takes_the_most(noise: float, wanted: float,
                                                                             most: int) -> None:
    n = frames_for(noise, wanted, most)
    assert 1 <= n <= most
    assert n == most or noise / np.sqrt(n) <= wanted + 1e-9
    assert n == 1 or noise / np.sqrt(n - 1) > wanted - 1e-9  # no more than needed


def test_a_clean_frame_is_taken_alone() -> None:
    camera = Camera(2.0)
    image = eyes(camera).still_look()
    assert camera.calls == 1 and image.time == 0.0


def test_a_grainy_frame_is_averaged_with_new_frames_only() -> None:
    config = PlayConfig()
    for repeats in (1, 2):
        camera = Camera(12.0, repeats)
        image = eyes(camera).still_look()
        assert camera.calls == 1 + repeats * (config.still_frames - 1)  # asked again until each frame was new
        assert image.time == 0.0  # the first frame's time and pose
        assert grain(image.bgr) < 0.6 * 12.0


def test_a_camera_that_gives_no_new_frame_leaves_the_first() -> None:
    camera = Camera(12.0, repeats=1000)
    image = eyes(camera).still_look()
    assert np.array_equal(image.bgr, camera.camera_image().bgr)


