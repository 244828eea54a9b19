"""The performer's eyes: camera frames for perceiving and servoing, and the beater heads found on a frame
(the instrument watched while playing is performer/moved.py's)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import cv2
import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.vision.beater import BeaterDetectorConfig, BeaterMethod, HeadSighting, detect_heads
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.performer.records import PlayConfig
from nao_guide.robot.base import CameraImage, Robot

HeadsSeen = Callable[[CameraImage, dict[Side, HeadSighting]], None]
"""Called with every beater-head look (the frame and what was found)."""

GRAIN_BLUR_SIGMA = 2.0
"""A frame's grain is its grey image's difference from itself blurred by this much (px) ..."""
MAD_TO_SIGMA = 1.4826
"""... its median absolute deviation, as a standard deviation (normally distributed noise)."""
NEW_FRAME_TRIES = 3
"""A camera that hands back the frame it gave last (a real NAO asked faster than its frame rate) is asked
this many times per frame wanted before the look makes do with the frames it has."""


def grain(bgr: np.ndarray) -> float:
    """The frame's noise (grey levels, one sigma): the sensor's grain, robust to the edges in the scene."""
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
    rest = grey - cv2.GaussianBlur(grey, (0, 0), GRAIN_BLUR_SIGMA)
    return MAD_TO_SIGMA * float(np.median(np.abs(rest - np.median(rest))))


def frames_for(noise: float, wanted: float, most: int) -> int:
    """How many frames averaged bring `noise` down to `wanted` (the noise falls as the square root of
    their number), at least one, at most `most`."""
    return max(1, min(most, math.ceil((noise / wanted) ** 2)))


def still_image(robot: Robot, wanted: float, most: int, first: CameraImage | None = None) -> CameraImage:
    """A frame of a still scene: in a dim room the camera's gain makes the frame grainy and the black beater
    heads' edges drown in it, so successive frames are averaged, as many as bring the grain down to `wanted`
    (at most `most`), from `first` if it is given. The time and camera pose are the first frame's. (Not for
    the instrument: on the dark preset's frames it found none that one frame had not; what is too dark
    there is the scene, not the grain: bench vision seed 2026, 30 dark trials, 15 found either way.)"""
    first = first if first is not None else robot.camera_image()
    n = frames_for(grain(first.bgr), wanted, most)
    frames = [first]
    for _ in range(NEW_FRAME_TRIES * (n - 1)):
        if len(frames) >= n:
            break
        image = robot.camera_image()
        if image.time > frames[-1].time:
            frames.append(image)
    if len(frames) == 1:
        return first
    mean = np.mean([f.bgr for f in frames], axis=0, dtype=np.float32)
    return CameraImage(np.clip(np.rint(mean), 0, 255).astype(np.uint8), first.time, first.T_torso_camera)


class Eyes:
    """Looks through the robot's camera for the performer."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, config: PlayConfig) -> None:
        self.robot = robot
        self.calibration = detector.calibration
        self.config = config

    def look(self) -> CameraImage:
        return self.robot.camera_image()

    def still_look(self) -> CameraImage:
        """A frame for the beater heads while the head and arms are still (`still_image`)."""
        return still_image(self.robot, self.config.still_noise, self.config.still_frames)

    def heads(self, image: CameraImage, expected: Mapping[Side, np.ndarray], others: Mapping[Side, np.ndarray],
              search_radius: float, on_heads: HeadsSeen | None = None, method: BeaterMethod | None = None
              ) -> dict[Side, HeadSighting]:
        """The beater heads of `expected` on `image` (the heads of `others` may be near too); `on_heads`
        hears what was found. `method`: the detector's method instead of the configured one."""
        sightings = self._detect_heads(image, expected, others, search_radius, method)
        if on_heads is not None:
            on_heads(image, sightings)
        return sightings

    def _detect_heads(self, image: CameraImage, expected: Mapping[Side, np.ndarray],
                      others: Mapping[Side, np.ndarray], search_radius: float, method: BeaterMethod | None = None
                      ) -> dict[Side, HeadSighting]:
        config = BeaterDetectorConfig(**{**self.config.beater.__dict__, "search_radius": search_radius,
                                         "method": method or self.config.beater.method})
        everything = {**others, **expected}
        out = {}
        for side, point in expected.items():
            rest = {s: p for s, p in everything.items() if s is not side}
            out[side] = detect_heads(image.bgr, image.T_torso_camera, self.calibration, {side: point, **rest},
                                     config)[side]
        return out


__all__ = ["Eyes", "HeadsSeen", "frames_for", "grain", "still_image"]
