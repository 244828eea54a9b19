"""Find the instrument in one camera frame: match key-frames, fit the plane, solve the pose.

Two pipelines, chosen by name (`PIPELINES`), measured side by side by `nao-guide bench vision`:

- **ours**: grey levels stretched and equalised (CLAHE); SIFT at 2/5 size first, at 3/4 size only when that
  finds nothing (the key-frames' at 3/4 size either way); key-frame features only on the
  bars, each placed on the instrument plane through the key-frame's annotated corners; the six key-frames
  taken in the most similar light matched at once (then all of them, if that was not convincing), Lowe's
  ratio test; RANSAC homography from the plane to the undistorted image, refused when it is not a rigid
  motion of the plane; IPPE on every inlier and Levenberg-Marquardt refinement with the lens model. When
  nothing is found, synthesised views of the key-frames (the instrument farther, turned, to a side) are
  tried. A frame is only "found" when the pose is plausible: enough inliers spread over the instrument, a
  small reprojection error, a level instrument at a believable distance, and most of it in view.
- **thesis**: the thesis' section 3.1 as DESIGN.md section 5 sums it up: Gaussian blur, Canny with Otsu's
  threshold and dilation on both images; SIFT; OpenCV's brute-force matcher with ratio 0.6; the key-frame with the
  most good matches, at least 25; findHomography with RANSAC (5 px); the five key-points mapped through it;
  solvePnP ITERATIVE on those five.

The result is a `Detection`: T_torso_instrument through the camera pose the robot reported with the frame,
a quality figure, or a reason why the instrument was not found that says what to do.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.placement import ACCEPTED, RegionMargin
from nao_guide.core.vision import plane
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.coarse import BarColour, bars_in_colour, find_bars, learn_bar_colours
from nao_guide.core.vision.detection import (
    CameraFrame,
    Detection,
    DetectionMode,
    Quality,
    Reason,
    Support,
    not_found,
)
from nao_guide.core.vision.features import Features, extract
from nao_guide.core.vision.keyframes import KeyFrameSet
from nao_guide.core.vision.pipelines import OURS, PIPELINES, THESIS, PipelineConfig
from nao_guide.core.vision.pose import (
    PlanePose,
    intersect_plane,
    pose_from_keypoints,
    pose_from_plane_points,
    project_plane,
    tilt_deg,
)
from nao_guide.core.vision.preprocess import appearance, exposure, prepare, to_gray
from nao_guide.core.vision.reference import Reference, make_views, prepare_references
from nao_guide.core.vision.search import Candidate, best_candidate, most_matches, pools_of

COLOUR_CHECK_BEYOND = RegionMargin(0.02, math.radians(10.0))
"""Poses farther than this outside the accepted region are checked by the bars' colours ..."""
COLOUR_AGREEMENT = 0.6
"""Share of the bars that must show their colour where a pose found away from the robot puts them (a pose
shifted by an octave, seven bars, has at most the other five on bars of their colour)."""
UNSEEABLE = (Reason.TOO_DARK, Reason.TOO_BRIGHT, Reason.WRONG_SIZE)
"""Frames no detector can use: the colours are not looked for either."""
PARTIAL_MIN_INLIERS = 6
"""Fewest inliers a rough "partly out of view" pose is believed from."""


class InstrumentDetector:
    """Finds the instrument in single frames, from a set of references (prepared key-frames)."""

    def __init__(self, references: Sequence[Reference], calibration: Calibration, config: PipelineConfig = OURS,
                 instrument: Instrument | None = None, cache_dir: Path | None = None) -> None:
        if not references:
            raise ValueError("a detector needs at least one key-frame")
        self.references = list(references)
        self.calibration = calibration
        self.config = config
        self.instrument = instrument or load_instrument()
        self.cache_dir = cache_dir
        self._views: dict[str, list[Reference]] = {}
        self.preparation_s = 0.0
        """Time spent making synthesised views on first use (once per key-frame; cached on disk after)."""
        self.preparation_cpu_s = 0.0
        """The same in CPU time of the calling thread."""
        self._bar_polys = plane.bar_polygons(self.instrument)
        self._bars_area = plane.bars_area(self.instrument)
        self._colours: list[BarColour] | None = None
        """The bars' colours as the key-frames show them, learnt on the first coarse look."""

    @classmethod
    def from_set(cls, kset: KeyFrameSet, calibration: Calibration | None = None, config: PipelineConfig = OURS,
                 instrument: Instrument | None = None, cache_dir: Path | None = None) -> InstrumentDetector:
        """A detector for a key-frame set; `calibration` is the robot's camera (default: the set's)."""
        instrument = instrument or load_instrument()
        refs = prepare_references(kset, instrument, config.preprocessing, config.features, config.mask_keyframes,
                                  cache_dir)
        return cls(refs, calibration or kset.calibration, config, instrument, cache_dir)

    def add_reference(self, ref: Reference) -> None:
        self.references = [r for r in self.references if r.image != ref.image] + [ref]
        self._colours = None

    def remove_reference(self, image: str) -> None:
        self.references = [r for r in self.references if r.image != image]
        self._colours = None

    # --- one frame ---------------------------------------------------------------------------------------
    def prepared(self, frame: CameraFrame) -> tuple[np.ndarray | None, Detection | None]:
        """The frame's grey image prepared for features (once per detection, whatever the scales looked at),
        or a Detection saying why the frame cannot be used."""
        t0 = time.perf_counter()
        h, w = frame.bgr.shape[:2]
        cal = self.calibration
        if (w, h) != cal.size:
            return None, not_found(
                frame, Reason.WRONG_SIZE, f"the camera image is {w}x{h} but the calibration is for "
                f"{cal.width}x{cal.height}: set the camera to {cal.width}x{cal.height} or calibrate at this size", t0)
        gray = to_gray(frame.bgr)
        problem = exposure(gray, seen=True).problem()
        if problem:
            reason = Reason.TOO_DARK if "dark" in problem else Reason.TOO_BRIGHT
            return None, not_found(frame, reason, problem, t0)
        return prepare(gray, self.config.preprocessing), None

    def features(self, image: np.ndarray, scale: float | None = None) -> Features:
        """The features of a prepared image, detected at `scale` (default the pipeline's)."""
        config = self.config.features if scale is None else replace(self.config.features, scale=scale)
        return extract(image, config)

    def detect(self, frame: CameraFrame, first_look: bool = True) -> Detection:
        """Where the instrument is in this frame; `first_look=False` searches the full-size picture at once (for
        a pose that rests on as many points as the frame has, as the key-frame learner needs). A pose found
        away from where the robot plays must show the bars' colours; where the key-frames find nothing, the
        colours give a rough estimate."""
        t0 = time.perf_counter()
        return self._rough(frame, self._in_colour(frame, self._by_keyframes(frame, first_look, t0), t0), t0)

    def _by_keyframes(self, frame: CameraFrame, first_look: bool, t0: float) -> Detection:
        cfg = self.config
        image, refused = self.prepared(frame)
        if image is None:
            assert refused is not None
            return refused
        if cfg.quick_scale and first_look:  # a first look at the smaller picture; the full one only if it finds nothing
            feats = self.features(image, cfg.quick_scale)
            if len(feats) >= cfg.min_matches:
                quick = replace(cfg, confident_inliers=cfg.quick_confident_inliers,
                                ransac_iterations=cfg.quick_ransac_iterations)
                det = self._conclude(frame, feats, self._search(frame, feats, quick), t0)
                if det.found:
                    return det
        feats = self.features(image)
        if len(feats) < cfg.min_matches:
            return not_found(frame, Reason.TOO_FEW_MATCHES, f"only {len(feats)} features in the whole image: "
                             "is the lens covered or the instrument missing?", t0)
        det = self._conclude(frame, feats, self._search(frame, feats), t0)
        if det.found or not (cfg.wide_search and cfg.pose == "inliers"):
            return det
        wide = self._conclude(frame, feats, self._wide_search(frame, feats), t0, cfg.wide_min_inliers)
        if wide.found or (wide.reason is Reason.OUT_OF_VIEW and det.reason is not Reason.OUT_OF_VIEW):
            return wide
        return replace(det, elapsed_s=wide.elapsed_s)

    def _bar_colours(self) -> list[BarColour]:
        if self._colours is None:
            self._colours = learn_bar_colours([(r.bgr, r.corners, r.calibration) for r in self.references
                                               if r.bgr is not None and r.corners is not None], self.instrument)
        return self._colours

    def _in_colour(self, frame: CameraFrame, det: Detection, t0: float) -> Detection:
        """A pose away from where the robot plays, refused unless most bars show their colour where it puts
        them: far off, the two octaves' look-alike bars can agree on a pose shifted by seven bars (bench search,
        seed 0: one of 200 first put-downs, 15 inliers, 166 mm off). Where the robot plays the key-frames match
        well and are not checked (it costs 30-50 ms)."""
        if not det.found or det.T_camera_instrument is None or det.T_torso_instrument is None \
                or not self.config.coarse or ACCEPTED.near(det.T_torso_instrument, COLOUR_CHECK_BEYOND):
            return det
        seen, inside = bars_in_colour(frame.bgr, self.calibration, self.instrument, self._bar_colours(),
                                      det.T_camera_instrument)
        if seen >= COLOUR_AGREEMENT * max(inside, len(self.instrument.bars)):
            return det
        return not_found(frame, Reason.IMPLAUSIBLE, f"not sure it is the instrument: only {seen} of its "
                         f"{len(self.instrument.bars)} bars show their colour where the match puts them", t0,
                         det.quality)

    def _rough(self, frame: CameraFrame, det: Detection, t0: float) -> Detection:
        """`det`, or where it found nothing to guide by, the bars found by their colours (coarse.py)."""
        if det.found or det.estimate is not None or not self.config.coarse or det.reason in UNSEEABLE:
            return det
        sighting = find_bars(frame.bgr, self.calibration, self.instrument, self._bar_colours())
        if sighting is None:
            return replace(det, elapsed_s=time.perf_counter() - t0)
        T_torso = frame.T_torso_camera @ sighting.pose.T_camera_instrument
        distance = float(np.linalg.norm(sighting.pose.T_camera_instrument[:3, 3]))
        lo, hi = self.config.distance_range
        if tilt_deg(T_torso) > self.config.max_tilt_deg or not lo <= distance <= hi:
            return replace(det, elapsed_s=time.perf_counter() - t0)
        return not_found(frame, Reason.ROUGH, f"seen by the colours of {len(sighting.bars)} bars only: bring it "
                         "nearer, in front of the robot", t0, det.quality, estimate=T_torso)

    def _conclude(self, frame: CameraFrame, feats: Features, best: Candidate | None, t0: float,
                  min_inliers: int | None = None) -> Detection:
        """The Detection a search's best candidate makes."""
        cfg = self.config
        need_inliers = cfg.min_inliers if min_inliers is None else min_inliers
        if best is None or best.matches < cfg.min_matches or best.inliers < need_inliers:
            partial = self._partly_out_of_view(frame, feats, best, t0)
            if partial is not None:
                return partial
            got = 0 if best is None else (best.matches if cfg.pose == "keypoints" else best.inliers)
            need = cfg.min_matches if cfg.pose == "keypoints" else need_inliers
            where = f" (best key-frame: {best.ref.lighting})" if best is not None else ""
            return not_found(frame, Reason.TOO_FEW_MATCHES,
                             f"too few matches with any key-frame: {got} of the {need} needed{where}. Put the "
                             "instrument in front of the robot; if the light is unusual, capture a key-frame in it",
                             t0, Quality(best.ref.image if best else "", best.matches if best else 0,
                                          best.inliers if best else 0))
        if cfg.pose == "keypoints":
            return self._pose_from_keypoints(frame, feats, best, t0)
        det = self._pose_from_inliers(frame, feats, best, t0)
        if det.found and det.quality.inliers < need_inliers:
            return not_found(frame, Reason.TOO_FEW_MATCHES, f"too few matches: {det.quality.inliers} of the "
                             f"{need_inliers} needed fit one pose", t0, det.quality)
        return det

    def views(self, ref: Reference) -> list[Reference]:
        """Synthesised views of a key-frame (made on first use, then cached in memory and on disk)."""
        views = self._views.get(ref.key)
        if views is None:
            t0, c0 = time.perf_counter(), time.thread_time()
            views = make_views(ref, self.instrument, self.config.preprocessing, self.config.features,
                               cache_dir=self.cache_dir)
            self._views[ref.key] = views
            self.preparation_s += time.perf_counter() - t0
            self.preparation_cpu_s += time.thread_time() - c0
        return views

    def prepare_views(self, progress: Callable[[str], None] | None = None) -> int:
        """Make every key-frame's synthesised views now (the first wide search would otherwise)."""
        n = 0
        for i, ref in enumerate(self.references, start=1):
            n += len(self.views(ref))
            if progress:
                progress(f"views of key-frame {i}/{len(self.references)} ({ref.image}) ready")
        return n

    def _wide_search(self, frame: CameraFrame, feats: Features) -> Candidate | None:
        """Synthesised views of the key-frames most alike in light, each key-frame's views one pool (made only
        as far as the search goes)."""
        refs = [r for r in self._order(frame) if r.bgr is not None][: self.config.wide_keyframes]
        pools = (views for views in map(self.views, refs) if views)
        return best_candidate(pools, feats, self.calibration.undistort(feats.points), self.calibration.K,
                              self.config)

    def _partly_out_of_view(self, frame: CameraFrame, feats: Features, best: Candidate | None,
                            t0: float) -> Detection | None:
        """Too few matches for a detection, but do the few say that most of the instrument is outside the image?
        Then that is the reason to give, with the rough pose (for "move it to the right")."""
        cfg = self.config
        if not cfg.checks or cfg.pose != "inliers" or best is None or best.inliers < PARTIAL_MIN_INLIERS:
            return None
        pose = pose_from_plane_points(best.source_xy, feats.points[best.train].astype(np.float64), self.calibration,
                                      cfg.inlier_px)
        if pose is None or int(pose.used.sum()) < PARTIAL_MIN_INLIERS or pose.rms_px > cfg.max_rms_px:
            return None
        det = self._accept(frame, pose, best, Support(feats.points[best.train][pose.used].astype(np.float64),
                                                      best.source_xy[pose.used]), t0)
        return det if det.reason is Reason.OUT_OF_VIEW else None

    def _order(self, frame: CameraFrame) -> list[Reference]:
        """Key-frames, those taken in the most similar light first."""
        a = appearance(frame.bgr)
        return sorted(self.references, key=lambda r: float(np.linalg.norm(r.appearance - a)))

    def _search(self, frame: CameraFrame, feats: Features, config: PipelineConfig | None = None) -> Candidate | None:
        cfg = config or self.config
        if cfg.keyframe_search == "most_matches":
            return most_matches(self.references, feats, cfg)
        return best_candidate(pools_of(self._order(frame), cfg), feats, self.calibration.undistort(feats.points),
                              self.calibration.K, cfg)

    def _pose_from_keypoints(self, frame: CameraFrame, feats: Features, best: Candidate, t0: float) -> Detection:
        """The thesis: the five key-points through the image-to-image homography, solvePnP ITERATIVE."""
        ref, H = best.ref, best.H
        if H is None:
            return not_found(frame, Reason.TOO_FEW_MATCHES, "no homography fits the matches", t0,
                             Quality(ref.image, best.matches, best.inliers))
        mapped = plane.apply_homography(H, ref.keypoints_px)
        pose = pose_from_keypoints(self.instrument.keypoints, mapped, self.calibration)
        if pose is None:
            return not_found(frame, Reason.IMPLAUSIBLE, "the key-points gave no pose", t0,
                             Quality(ref.image, best.matches, best.inliers))
        support = Support(feats.points[best.train].astype(np.float64),
                          intersect_plane(pose.T_camera_instrument, self.calibration, feats.points[best.train]))
        return self._accept(frame, pose, best, support, t0)

    def _pose_from_inliers(self, frame: CameraFrame, feats: Features, best: Candidate, t0: float) -> Detection:
        ref = best.ref
        xy = best.source_xy
        px = feats.points[best.train].astype(np.float64)
        pose = pose_from_plane_points(xy, px, self.calibration, self.config.inlier_px)
        if pose is None:
            return not_found(frame, Reason.IMPLAUSIBLE, "the matches do not fit one plane", t0,
                             Quality(ref.image, best.matches, best.inliers))
        return self._accept(frame, pose, best, Support(px[pose.used], xy[pose.used]), t0)

    def _accept(self, frame: CameraFrame, pose: PlanePose, best: Candidate, support: Support, t0: float) -> Detection:
        return self.judge(frame, pose.T_camera_instrument, pose.rms_px, support, best.ref.image, best.matches, t0,
                          "detect")

    def judge(self, frame: CameraFrame, T_camera_instrument: np.ndarray, rms_px: float, support: Support,
              keyframe: str, matches: int, t0: float, mode: DetectionMode) -> Detection:
        """Apply the plausibility checks to a pose and build the Detection (also used by the tracker)."""
        cfg, cal = self.config, self.calibration
        T_torso = frame.T_torso_camera @ T_camera_instrument
        polys = [project_plane(T_camera_instrument, p, cal) for p in self._bar_polys]
        visible = plane.visible_fraction(polys, cal.size)
        tilt = tilt_deg(T_torso)
        spread = _spread(support.plane_xy, self._bars_area)
        n = len(support.image_px)
        quality = Quality(keyframe, matches, n, rms_px, visible, tilt, spread)
        keypoints = project_plane(T_camera_instrument, self.instrument.keypoints[:, :2], cal)
        if cfg.checks:
            distance = float(np.linalg.norm(T_camera_instrument[:3, 3]))
            lo, hi = cfg.distance_range
            why = None
            if not lo <= distance <= hi:
                why = f"the match puts the instrument {distance * 100:.0f} cm from the camera"
            elif tilt > cfg.max_tilt_deg:
                why = f"the match puts the instrument tilted {tilt:.0f}° from level"
            elif rms_px > cfg.max_rms_px:
                why = f"the matched points do not fit the instrument's plane ({rms_px:.1f} px off)"
            elif n < cfg.min_inliers:
                why = f"only {n} matched points fit the pose"
            elif spread < cfg.min_spread and visible >= cfg.min_visible:
                why = f"the matched points cover only {spread:.0%} of the instrument"
            if why:
                return not_found(frame, Reason.IMPLAUSIBLE, f"not sure it is the instrument: {why}. Check that "
                                 "nothing covers the bars and that the instrument lies flat", t0, quality)
            if visible < cfg.min_visible:
                return not_found(frame, Reason.OUT_OF_VIEW, f"the instrument is partly out of view (only "
                                 f"{visible:.0%} of its bars are in the image): move it toward the middle of the "
                                 "robot's view", t0, quality, estimate=T_torso)
        return Detection(True, frame.time, T_torso, T_camera_instrument, frame.T_torso_camera, quality,
                         keypoints_px=keypoints, support=support, mode=mode, elapsed_s=time.perf_counter() - t0)


def _spread(xy: np.ndarray, bars_area: float) -> float:
    pts = np.asarray(xy, np.float32)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        return 0.0
    return float(cv2.contourArea(cv2.convexHull(pts))) / bars_area


__all__ = [  # the detector's own names and the types callers have always imported from here
    "OURS", "PIPELINES", "THESIS", "CameraFrame", "Detection", "InstrumentDetector", "PipelineConfig", "Quality",
    "Reason", "Support",
]
