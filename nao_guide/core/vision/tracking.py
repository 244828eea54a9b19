"""Follow the instrument from frame to frame at camera rate, falling back to full detection when unsure.

Once the instrument is found, its matched points (and more corners found on the bars) are followed with
pyramidal Lucas-Kanade optical flow, checked forward and backward. Each point keeps its place on the
instrument plane, so every frame's pose is again IPPE + refinement over all of them, seeded with the last
pose. When too few points survive, the reprojection error grows or the plausibility checks fail, the next
frame is a full detection. A full detection also runs every `verify_every_s` so slow drift cannot build up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from nao_guide.core.vision import plane
from nao_guide.core.vision.detection import CameraFrame, Detection, Support
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.pose import intersect_plane, pose_from_plane_points, project_plane
from nao_guide.core.vision.preprocess import to_gray

LK_MAX_ITERATIONS = 20
LK_EPSILON = 0.03
"""Lucas-Kanade stops after this many iterations or when a point moves less than this (px): OpenCV's
sample values."""
BAR_MASK_SHRINK_PX = 3
"""New corners are taken this far inside the bars' edges (a corner on an edge slides along it)."""
CROP_MARGIN_PX = 4
"""Pixels kept around the bars' mask when looking for corners: the corner measure's window (3x3 of 3x3 Sobel
derivatives) and the local-maximum test see no further, so the corners are those of the whole image."""


@dataclass(frozen=True)
class TrackingConfig:
    window_px: int = 21
    pyramid_levels: int = 3
    max_forward_backward_px: float = 1.0
    """A point whose backward flow misses its start by more than this is dropped."""
    ransac_px: float = 2.0
    min_points: int = 25
    """Fewer tracked points than this: detect again."""
    replenish_below: int = 120
    """Find new corners on the bars when fewer points than this are left."""
    max_points: int = 220
    corner_quality: float = 0.01
    corner_spacing_px: int = 8
    verify_every_s: float = 3.0
    """Run a full detection this often even when tracking goes well (0: never)."""


@dataclass
class _State:
    gray: np.ndarray
    image_px: np.ndarray
    plane_xy: np.ndarray
    T_camera_instrument: np.ndarray
    keyframe: str
    detected_at: float


class InstrumentTracker:
    """`update(frame)` returns a Detection for every frame; its `mode` says "track" or "detect"."""

    def __init__(self, detector: InstrumentDetector, config: TrackingConfig | None = None) -> None:
        self.detector = detector
        self.config = config or TrackingConfig()
        self._state: _State | None = None
        self._seed: _State | None = None
        """The state as the last full detection left it (`rewind`)."""
        self._criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, LK_MAX_ITERATIONS, LK_EPSILON)

    @property
    def tracking(self) -> bool:
        return self._state is not None

    def reset(self) -> None:
        self._state = None
        self._seed = None

    def rewind(self) -> None:
        """Follow the next frame from the frame of the last full detection, not from the last one followed:
        a pose carried from frame to frame can drift (points dragged by an arm passing over the bars), one
        followed straight from the detection's frame cannot build that up."""
        if self._seed is not None:
            self._state = replace(self._seed)

    def update(self, frame: CameraFrame) -> Detection:
        s = self._state
        due = s is not None and self.config.verify_every_s > 0 and frame.time - s.detected_at >= \
            self.config.verify_every_s
        if s is not None and not due:
            tracked = self._track(frame, s)
            if tracked.found:
                return tracked
        return self._detect(frame)

    # --- full detection -----------------------------------------------------------------------------------
    def _detect(self, frame: CameraFrame) -> Detection:
        det = self.detector.detect(frame)
        self.start(frame, det)
        return det

    def start(self, frame: CameraFrame, det: Detection) -> None:
        """Follow the instrument from `det`, a full detection made on `frame` (elsewhere: the performer found
        it with its arms out of the view and follows it from there while playing)."""
        if not det.found or det.support is None or det.T_camera_instrument is None:
            self.reset()
            return
        gray = to_gray(frame.bgr)
        px, xy = det.support.image_px.astype(np.float32), det.support.plane_xy
        self._state = _State(gray, px, xy, det.T_camera_instrument, det.quality.keyframe, frame.time)
        self._replenish(self._state)
        self._seed = replace(self._state)

    # --- one tracked frame --------------------------------------------------------------------------------
    def _track(self, frame: CameraFrame, s: _State) -> Detection:
        t0 = time.perf_counter()
        cfg = self.config
        gray = to_gray(frame.bgr)
        if gray.shape != s.gray.shape:
            return Detection(False, frame.time, mode="track")
        lk = {"winSize": (cfg.window_px, cfg.window_px), "maxLevel": cfg.pyramid_levels, "criteria": self._criteria}
        p0 = s.image_px.reshape(-1, 1, 2).astype(np.float32)
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(s.gray, gray, p0, None, **lk)  # type: ignore[call-overload]
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray, s.gray, p1, None, **lk)  # type: ignore[call-overload]
        fb = np.linalg.norm((back - p0).reshape(-1, 2), axis=1)
        good = (st1.ravel() == 1) & (st2.ravel() == 1) & (fb < cfg.max_forward_backward_px)
        px, xy = p1.reshape(-1, 2)[good].astype(np.float64), s.plane_xy[good]
        if len(px) < cfg.min_points:
            return Detection(False, frame.time, mode="track")
        cal = self.detector.calibration
        _, inl = cv2.findHomography(xy, cal.undistort(px), cv2.RANSAC, cfg.ransac_px)
        if inl is None or int(inl.sum()) < cfg.min_points:
            return Detection(False, frame.time, mode="track")
        keep = inl.ravel().astype(bool)
        px, xy = px[keep], xy[keep]
        pose = pose_from_plane_points(xy, px, cal, self.detector.config.inlier_px, guess=s.T_camera_instrument)
        if pose is None or int(pose.used.sum()) < cfg.min_points:
            return Detection(False, frame.time, mode="track")
        det = self.detector.judge(frame, pose.T_camera_instrument, pose.rms_px,
                                  Support(px[pose.used], xy[pose.used]), s.keyframe, int(good.sum()), t0, "track")
        if det.found:
            s.gray, s.image_px, s.plane_xy = gray, px[pose.used].astype(np.float32), xy[pose.used]
            s.T_camera_instrument = pose.T_camera_instrument
            if len(s.image_px) < cfg.replenish_below:
                self._replenish(s)
        return det

    def _replenish(self, s: _State) -> None:
        """Add corners found on the bars, placed on the plane through the current pose."""
        cfg, cal = self.config, self.detector.calibration
        want = cfg.max_points - len(s.image_px)
        if want <= 0:
            return
        polys = [project_plane(s.T_camera_instrument, p, cal) for p in plane.bar_polygons(self.detector.instrument)]
        mask = plane.bar_mask(cal.size, polys, shrink_px=BAR_MASK_SHRINK_PX)
        for u, v in s.image_px:
            cv2.circle(mask, (round(float(u)), round(float(v))), cfg.corner_spacing_px, 0, -1)
        new_px = corners_in_mask(s.gray, mask, want, cfg.corner_quality, cfg.corner_spacing_px)
        if len(new_px) == 0:
            return
        new_xy = intersect_plane(s.T_camera_instrument, cal, new_px)
        ok = np.all(np.isfinite(new_xy), axis=1)
        s.image_px = np.vstack([s.image_px, new_px[ok]])
        s.plane_xy = np.vstack([s.plane_xy, new_xy[ok]])


def corners_in_mask(gray: np.ndarray, mask: np.ndarray, want: int, quality: float, spacing_px: int) -> np.ndarray:
    """OpenCV's good features to track where `mask` is set, (N, 2) float32 pixels: the corner measure is
    computed only around the mask (CROP_MARGIN_PX), which gives the whole image's corners sooner."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return np.zeros((0, 2), np.float32)
    x0, y0 = max(x - CROP_MARGIN_PX, 0), max(y - CROP_MARGIN_PX, 0)
    x1, y1 = x + w + CROP_MARGIN_PX, y + h + CROP_MARGIN_PX
    corners = cv2.goodFeaturesToTrack(gray[y0:y1, x0:x1], want, quality, spacing_px, mask=mask[y0:y1, x0:x1])
    if corners is None:
        return np.zeros((0, 2), np.float32)
    return corners.reshape(-1, 2).astype(np.float32) + np.array([x0, y0], np.float32)
