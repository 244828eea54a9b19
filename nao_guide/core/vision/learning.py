"""Self-added key-frames (the thesis' future work, section 5.2): when the light has changed so that the best
key-frame matches poorly, but the pose is still certain, the current frame becomes a key-frame.

Its key-points are projected from the pose, so nobody marks them. Bounded (`max_added`, the oldest learned
one goes first) and written to a folder of its own: never into the shipped set or the set it learns beside.
Nothing in the guide or the commands creates a learner yet (only its tests do): a session that learns has
to be asked for, and no option asks for one so far.
"""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nao_guide.core.vision import plane
from nao_guide.core.vision.detection import CameraFrame, Detection
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import (
    INDEX_FILE,
    KeyFrame,
    is_shipped,
    load_keyframe_set,
    new_keyframe_set,
    save_keyframe_set,
    upsert,
    write_image,
)
from nao_guide.core.vision.pose import project_plane
from nao_guide.core.vision.preprocess import appearance, exposure, to_gray
from nao_guide.core.vision.reference import make_reference


@dataclass(frozen=True)
class LearningConfig:
    max_added: int = 6
    """Learned key-frames kept at most; the oldest is dropped for a new one."""
    poor_inliers: int = 60
    """The best key-frame "matches poorly" below this many inliers."""
    certain_inliers: int = 20
    """... but the pose is "certain" when it rests on at least this many points,"""
    certain_rms_px: float = 1.0
    """... fitting them this well,"""
    certain_spread: float = 0.25
    """... spread over this fraction of the bars."""
    light_change: float = 0.06
    """The frame's light must differ this much (preprocess.appearance distance) from every key-frame's."""
    min_interval_s: float = 5.0
    """Robot seconds between two learned key-frames (and between checks while tracking)."""


class KeyFrameLearner:
    """Watches detections (or tracked frames) and adds key-frames to the detector and to `folder`."""

    def __init__(self, detector: InstrumentDetector, folder: Path | str, config: LearningConfig | None = None) -> None:
        self.detector = detector
        self.folder = Path(folder)
        self.config = config or LearningConfig()
        if is_shipped(self.folder):
            raise ValueError(f"{self.folder} is a shipped key-frame set: learned key-frames need a folder of their own")
        self.added: list[KeyFrame] = []
        self._last_check = -np.inf
        if (self.folder / INDEX_FILE).is_file():
            kset = load_keyframe_set(self.folder)
            self.added = [f for f in kset.frames if f.source == "auto"]
            for f in self.added:
                self._add_reference(kset.read_image(f), f)

    def _add_reference(self, bgr: np.ndarray, frame: KeyFrame) -> None:
        d = self.detector
        d.add_reference(make_reference(bgr, frame, d.calibration, d.instrument, d.config.preprocessing,
                                       d.config.features, d.config.mask_keyframes))

    def _certain(self, det: Detection) -> bool:
        q, c = det.quality, self.config
        return det.found and q.inliers >= c.certain_inliers and q.rms_px <= c.certain_rms_px and \
            q.spread >= c.certain_spread

    def consider(self, frame: CameraFrame, det: Detection) -> KeyFrame | None:
        """Learn this frame if the light is new, the match poor and the pose certain; returns the new key-frame.

        Poor and certain are judged on the full-size picture: the detector's first look at a smaller one rests
        on fewer points, so in a dim light it would call a pose uncertain that the full look is sure of."""
        c = self.config
        if not det.found or frame.time - self._last_check < c.min_interval_s:
            return None
        a = appearance(frame.bgr)
        if min(float(np.linalg.norm(r.appearance - a)) for r in self.detector.references) < c.light_change:
            return None
        self._last_check = frame.time
        matched = self.detector.detect(frame, first_look=False)  # how well do the key-frames match this light?
        if not self._certain(matched) or matched.quality.inliers >= c.poor_inliers:
            return None
        return self._learn(frame, matched)

    def _learn(self, frame: CameraFrame, det: Detection) -> KeyFrame | None:
        assert det.T_camera_instrument is not None
        d = self.detector
        corners = project_plane(det.T_camera_instrument, plane.corners_xy(d.instrument), d.calibration)
        if not (np.all(np.isfinite(corners)) and np.all(d.calibration.camera_model().inside(corners, 2.0))):
            return None
        kset = new_keyframe_set(self.folder, d.calibration, d.instrument)
        if len(self.added) >= self.config.max_added:
            oldest = self.added.pop(0)
            kset.frames = [f for f in kset.frames if f.image != oldest.image]
            d.remove_reference(oldest.image)
            (self.folder / oldest.image).unlink(missing_ok=True)
        numbers = [int(m.group(1)) for f in kset.frames if (m := re.fullmatch(r"auto-(\d+)\.png", f.image))]
        n = 1 + max(numbers, default=0)
        name = f"auto-{n:03d}.png"
        grey = exposure(to_gray(frame.bgr)).mean
        key = KeyFrame(name, f"learned (mean grey {grey:.0f})", corners, "auto", frame.T_torso_camera,
                       dt.datetime.now(dt.UTC).isoformat(timespec="seconds"))
        write_image(self.folder, name, frame.bgr)
        upsert(kset, key)
        save_keyframe_set(kset)
        self._add_reference(frame.bgr, key)
        self.added.append(key)
        return key
