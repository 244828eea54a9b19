"""The performer's eyes: camera frames for perceiving and servoing, and the beater heads found on a frame
(the instrument watched while playing is performer/moved.py's)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.vision.beater import BeaterDetectorConfig, BeaterMethod, HeadSighting, detect_heads
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.performer.records import PlayConfig
from nao_guide.robot.base import CameraImage, Robot

HeadsSeen = Callable[[CameraImage, dict[Side, HeadSighting]], None]
"""Called with every beater-head look (the frame and what was found)."""


class Eyes:
    """Looks through the robot's camera for the performer."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, config: PlayConfig,
                 wait_until: Callable[[float], None] | None = None) -> None:
        self.robot = robot
        self.calibration = detector.calibration
        self.config = config
        self.wait_until = wait_until
        """Lets robot time pass while a frame comes, hearing stop requests (None: the frame is waited for)."""

    def look(self) -> CameraImage:
        """The next frame. Over Wi-Fi one takes a few hundred milliseconds to come: the stop key is heard
        meanwhile, not after it."""
        pending = self.robot.request_image()
        while self.wait_until is not None and not pending.ready():
            self.wait_until(self.robot.time() + self.config.poll)
        return pending.take()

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


__all__ = ["Eyes", "HeadsSeen"]
