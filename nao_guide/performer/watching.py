"""The performer's eyes: camera frames for perceiving and servoing, and the beater heads found on a frame
(the instrument watched while playing is performer/moved.py's)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.vision.beater import (
    BeaterDetectorConfig,
    BeaterMethod,
    HeadSighting,
    NotSeen,
    detect_heads,
)
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.performer.records import PlayConfig
from nao_guide.robot.base import CameraImage, Robot

HeadsSeen = Callable[[CameraImage, dict[Side, HeadSighting]], None]
"""Called with every beater-head look (the frame and what was found)."""


class Eyes:
    """Looks through the robot's camera for the performer."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, config: PlayConfig) -> None:
        self.robot = robot
        self.calibration = detector.calibration
        self.config = config

    def look(self) -> CameraImage:
        return self.robot.camera_image()

    def still_heads(self, expected: Mapping[Side, np.ndarray], others: Mapping[Side, np.ndarray],
                    search_radius: float, on_heads: HeadsSeen | None = None, method: BeaterMethod | None = None
                    ) -> tuple[CameraImage, dict[Side, HeadSighting]]:
        """The heads of `expected` seen with the arms and the head still: a frame, and when it did not show a
        head that should be in view, the average of `still_frames` of them (ours only: the thesis looked at
        one). The frame looked at and the sightings; `on_heads` hears the last look."""
        image = self.look()
        sightings = self._detect_heads(image, expected, others, search_radius, method)
        missing = [s for s, h in sightings.items() if not h.found and h.reason is not NotSeen.OUT_OF_VIEW]
        if missing and (method or self.config.beater.method) == "ours" and self.config.still_frames > 1:
            image = averaged([image] + [self.look() for _ in range(self.config.still_frames - 1)])
            sightings = self._detect_heads(image, expected, others, search_radius, method)
        if on_heads is not None:
            on_heads(image, sightings)
        return image, sightings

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


def averaged(images: Sequence[CameraImage]) -> CameraImage:
    """Frames of a still camera as one, their grain averaged out (at the first frame's time and pose: the
    rest differ only by the encoders' noise)."""
    mean = np.mean([im.bgr.astype(np.float32) for im in images], axis=0)
    return CameraImage(np.clip(np.rint(mean), 0, 255).astype(np.uint8), images[0].time, images[0].T_torso_camera)


__all__ = ["Eyes", "HeadsSeen", "averaged"]
