"""What a real camera adds to a perfect rendering, in the order light meets it: the camera turning during the
exposure and readout (camera_motion.py), the lens (camera_lens.py), the sensor and its ISP (camera_sensor.py).

With every issue-12 key off (CameraEffects.sensor_effects_on False) the image is made exactly as it always
was: exposure, lens distortion, blur and noise.
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.robot.sim.camera_lens import (
    distortion_coefficients,
    distortion_maps,
    set_renderer_intrinsics,
    true_intrinsics,
)
from nao_guide.robot.sim.camera_motion import MotionWarp, camera_angular_velocity
from nao_guide.robot.sim.camera_sensor import (
    RGB_LUMA,
    STATS_STEP,
    ExposureControl,
    NoiseBank,
    decode_table,
    grey_world_means,
    noise_sigma,
    tone_curve,
    vignette_map,
    yuv422,
)
from nao_guide.robot.sim.scenario import CameraEffects

CAMERA_NAME = "bottom"
"""The simulated camera in the MuJoCo model."""
NOISE_STREAM = 11
"""Seed stream of the camera's noise."""
SENSOR_NOISE_STREAM = 1
"""Sub-stream of the sensor model's noise (the original noise keeps stream 11 alone, frame for frame)."""


def _remap(img: np.ndarray, maps: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return cv2.remap(img, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class CameraEffectsPipeline:
    """Applies a scenario's camera effects, seeded so every run of a scenario sees the same frames; carries
    the AE/AWB state from frame to frame. Gives the renderer's camera this robot's own intrinsics."""

    def __init__(self, effects: CameraEffects, seed: int, model: mujoco.MjModel | None = None) -> None:
        self.effects = effects
        self._rng = np.random.default_rng([seed, NOISE_STREAM])
        self.K = true_intrinsics(effects, seed)
        """The camera matrix the renderer draws with (nominal_intrinsics' convention)."""
        self._model = model
        self._camera_id = -1 if model is None else model.camera(CAMERA_NAME).id
        if model is not None and effects.own_intrinsics:
            set_renderer_intrinsics(model, self._camera_id, self.K)
        size = (nm.IMAGE_WIDTH, nm.IMAGE_HEIGHT)
        self._maps: tuple[np.ndarray, np.ndarray] | None = None
        if effects.calibration is not None:
            self._maps = distortion_maps(self.K, self.distortion, size)
        self.control = ExposureControl(effects)
        self._vignette = vignette_map(effects.vignetting, *size) if effects.vignetting > 0 else None
        self._motion = MotionWarp(self.K, self._maps, size) if self._moves else None
        self._warmed = False
        self._decode = decode_table()
        self._noise: NoiseBank | None = None
        if effects.sensor_effects_on and (effects.noise > 0 or effects.shot_noise > 0 or effects.read_noise > 0):
            self._noise = NoiseBank(np.random.default_rng([seed, NOISE_STREAM, SENSOR_NOISE_STREAM]),
                                    nm.IMAGE_WIDTH * nm.IMAGE_HEIGHT * 3)

    @property
    def distortion(self) -> np.ndarray:
        return distortion_coefficients(self.effects)

    def exposure_s(self) -> float:
        """How long the frame being taken now is exposed, s (0: an instantaneous snapshot, no motion blur)."""
        e = self.effects
        return self.control.exposure_ms / 1000.0 if e.sensor_effects_on and e.motion_blur else 0.0

    @property
    def _moves(self) -> bool:
        """Whether the camera's motion during the frame shows (motion blur or a rolling shutter)."""
        e = self.effects
        return (e.motion_blur and e.exposure_ms > 0) or e.readout_ms > 0

    def settle(self) -> None:
        """The camera has been on in the present view for a while: its AE and AWB settle on the next frame (as
        on the first one) instead of stepping toward it from the last view's."""
        self._warmed = False

    def apply(self, rgb: np.ndarray, state: mujoco.MjData | None = None) -> np.ndarray:
        """The delivered BGR frame from a clean RGB rendering of `state` (whose velocities drive the blur)."""
        if self.effects.sensor_effects_on:
            return self._sensor(rgb, state)
        e = self.effects
        img: np.ndarray = rgb[..., ::-1]
        if self._maps is not None:
            img = _remap(np.ascontiguousarray(img), self._maps)
        out: np.ndarray = img.astype(np.float32)
        if e.exposure != 1.0:
            out *= e.exposure
        if e.blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), e.blur)
        if e.noise > 0:
            out += self._rng.standard_normal(out.shape, dtype=np.float32) * np.float32(e.noise)
        return np.clip(out, 0, 255).astype(np.uint8)

    def _optics(self, bgr: np.ndarray, state: mujoco.MjData | None) -> np.ndarray:
        """Light on the sensor (`bgr`: the linear rendering, float): the lens, and the camera's turning during
        exposure and readout."""
        e, c = self.effects, self.control
        maps = None
        if self._motion is not None and self._model is not None and state is not None:
            omega = camera_angular_velocity(self._model, state, self._camera_id)
            exposure_s = c.exposure_ms / 1000.0 if e.motion_blur else 0.0
            maps = self._motion.maps(omega, exposure_s, e.readout_ms / 1000.0)
        if maps is None:
            return bgr if self._maps is None else _remap(bgr, self._maps)
        out = np.zeros(bgr.shape, np.float32)
        for m in maps:
            out += _remap(bgr, m)
        out *= np.float32(1.0 / len(maps))
        return out

    def _sensor(self, rgb: np.ndarray, state: mujoco.MjData | None) -> np.ndarray:
        e, c = self.effects, self.control
        linear = cv2.LUT(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), self._decode)
        if not self._warmed:
            self._warmed = True
            c.warm_up(linear, self._vignette)
        out = self._optics(linear, state)
        if self._vignette is not None:
            out *= self._vignette
        out *= c.gains()
        if e.blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), e.blur)
        if self._noise is not None:
            out += self._noise.draw(out.shape) * noise_sigma(out, e, c.analog_gain)
        raw_means = grey_world_means(out[::STATS_STEP, ::STATS_STEP])
        if e.auto_white_balance:
            out *= c.white_balance
        img = tone_curve(out, e.tone_gamma)
        if e.yuv422:
            img = yuv422(img)
        c.update(raw_means, float((img[::STATS_STEP, ::STATS_STEP].reshape(-1, 3) @ RGB_LUMA).mean()))
        return img
