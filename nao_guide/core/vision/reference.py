"""Key-frames made ready for matching: features, their places on the instrument, computed once and cached.

Descriptors of a key-frame depend only on its image, its corners, the calibration, the instrument and the
feature settings; they are kept in memory for the process and on disk (`$XDG_CACHE_HOME/nao-guide/vision`,
never inside the installed package) under a hash of all of those, so a changed image or setting is never
served stale.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from nao_guide.core.atomic import write_atomic
from nao_guide.core.instrument import Instrument
from nao_guide.core.vision import plane
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.features import FeatureConfig, Features, extract
from nao_guide.core.vision.keyframes import KeyFrame, KeyFrameSet
from nao_guide.core.vision.preprocess import Preprocessing, appearance, prepare, to_gray

CACHE_VERSION = 4
"""Bump when the way references are computed changes: older cache entries are then ignored."""
CACHE_ENV = "XDG_CACHE_HOME"
BAR_MASK_SHRINK_PX = 1
"""Features are taken this far inside the bars' edges, so every one lies on the instrument's plane."""
MEMORY_ENTRIES = 1024
"""References kept in memory at most (a key-frame set with all its synthesised views is about 270; the
least recently used go first, and come back from the disk cache)."""


@dataclass(frozen=True)
class Reference:
    """A key-frame ready to be matched against camera frames."""

    image: str
    lighting: str
    source: str
    features: Features
    plane_xy: np.ndarray
    """(N, 2) where each feature lies on the instrument plane, metres (NaN off the bars: unmasked features)."""
    keypoints_px: np.ndarray
    """(5, 2) the four corners and the centre in this key-frame's pixels (the thesis' key-points)."""
    appearance: np.ndarray
    calibration: Calibration
    key: str = ""
    """Cache key (identifies image, corners, calibration, instrument and settings)."""
    bgr: np.ndarray | None = field(default=None, repr=False)
    """The key-frame's image, kept to synthesise other views of it (None for synthesised views)."""
    corners: np.ndarray | None = None
    """The key-frame's annotated corners (distorted pixels)."""
    view: tuple[float, float, float] | None = None
    """For a synthesised view: the instrument moved by (dx, dy, dyaw) in its own plane from the key-frame."""


def default_cache_dir() -> Path:
    base = os.environ.get(CACHE_ENV)
    return (Path(base) if base else Path.home() / ".cache") / "nao-guide" / "vision"


class _MemoryCache:
    """References already made in this process, by cache key: the `MEMORY_ENTRIES` used last are kept.
    Thread-safe: the guide prepares views on one worker thread while another may detect."""

    def __init__(self, entries: int) -> None:
        self._entries = entries
        self._items: OrderedDict[str, Reference] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: str) -> Reference | None:
        with self._lock:
            ref = self._items.get(key)
            if ref is not None:
                self._items.move_to_end(key)
            return ref

    def put(self, key: str, ref: Reference) -> None:
        with self._lock:
            self._items[key] = ref
            self._items.move_to_end(key)
            while len(self._items) > self._entries:
                self._items.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()


_MEMORY = _MemoryCache(MEMORY_ENTRIES)


def _key(bgr: np.ndarray, frame: KeyFrame, calibration: Calibration, instrument: Instrument,
         preprocessing: Preprocessing, features: FeatureConfig, mask_to_bars: bool) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(bgr).tobytes())
    h.update(json.dumps({
        "v": CACHE_VERSION, "corners": np.round(frame.corners, 4).tolist(), "cal": calibration.to_json(),
        "instrument": instrument.geometry_id,
        "pre": preprocessing, "feat": features.key(), "mask": mask_to_bars, "shrink": BAR_MASK_SHRINK_PX,
    }, sort_keys=True).encode())
    return h.hexdigest()[:32]


def make_reference(bgr: np.ndarray, frame: KeyFrame, calibration: Calibration, instrument: Instrument,
                   preprocessing: Preprocessing, features: FeatureConfig, mask_to_bars: bool,
                   cache_dir: Path | None = None) -> Reference:
    """Features of one key-frame image and their places on the instrument plane (cached)."""
    key = _key(bgr, frame, calibration, instrument, preprocessing, features, mask_to_bars)
    known = _MEMORY.get(key)
    if known is not None:
        return known
    H = plane.homography_from_corners(instrument, calibration.undistort(frame.corners))
    centre = calibration.distort(plane.apply_homography(H, np.zeros((1, 2))))
    keypoints = np.vstack([frame.corners, centre])
    folder = cache_dir if cache_dir is not None else default_cache_dir()
    feats = _read_cache(folder / f"{key}.npz")
    if feats is None:
        mask = None
        if mask_to_bars:
            polys = [calibration.distort(plane.apply_homography(H, p)) for p in plane.bar_polygons(instrument)]
            mask = plane.bar_mask(calibration.size, polys, BAR_MASK_SHRINK_PX)
        feats = extract(prepare(to_gray(bgr), preprocessing), features, mask)
        _write_cache(folder / f"{key}.npz", feats)
    plane_xy = plane.apply_homography(np.linalg.inv(H), calibration.undistort(feats.points))
    if not mask_to_bars:
        on_bars = _on_bars(plane_xy, instrument)
        plane_xy[~on_bars] = np.nan
    ref = Reference(frame.image, frame.lighting, frame.source, feats, plane_xy, keypoints, appearance(bgr),
                    calibration, key, bgr, frame.corners.copy())
    _MEMORY.put(key, ref)
    return ref


# --- synthesised views ------------------------------------------------------------------------------------
VIEW_OFFSETS: tuple[tuple[float, float, float], ...] = tuple(
    (dx, dy, math.radians(dyaw_deg))
    for dx, dy, dyaw_deg in itertools.product((-0.08, 0.0, 0.08), (0.0, 0.07, 0.14), (-20.0, 0.0, 20.0))
    if (dx, dy, dyaw_deg) != (0.0, 0.0, 0.0))
"""Where synthesised views put the instrument relative to the key-frame: dx to the instrument's right (metres),
dy away from the robot (metres), dyaw turned (radians). They cover where a visitor puts it down before the
robot guides it into place: up to 15 cm farther, 12 cm to a side, 25 degrees turned."""
MIN_VIEW_VISIBLE = 0.4
"""A synthesised view with less of the bars than this inside the image is not made."""


def make_views(ref: Reference, instrument: Instrument, preprocessing: Preprocessing, features: FeatureConfig,
               offsets: tuple[tuple[float, float, float], ...] = VIEW_OFFSETS,
               cache_dir: Path | None = None) -> list[Reference]:
    """The key-frame as the camera would see the instrument moved on the table: its bars re-projected through
    the plane's homography, features found on the bars of each view (cached like key-frames).

    Features are not invariant to strong foreshortening; these views let a key-frame taken at the usual
    place match an instrument put down far off, turned, or half out of view."""
    from nao_guide.core.frames import rot_z, transform
    from nao_guide.core.vision.pose import pose_from_keypoints, project_plane

    if ref.bgr is None or ref.corners is None:
        return []
    cal = ref.calibration
    ideal = Calibration(cal.K, np.zeros(5), cal.width, cal.height, f"{cal.name} (undistorted)")
    H_kf = plane.homography_from_corners(instrument, cal.undistort(ref.corners))
    pose = pose_from_keypoints(instrument.corners, ref.corners, cal)
    if pose is None:
        return []
    undistorted = ref.bgr
    if cal.has_distortion:
        undistorted = cv2.undistort(ref.bgr, cal.K, cal.distortion)
    folder = cache_dir if cache_dir is not None else default_cache_dir()
    views = []
    for dx, dy, dyaw in offsets:
        T = pose.T_camera_instrument @ transform(rot_z(dyaw), np.array([dx, dy, 0.0]))
        polys = [project_plane(T, p, ideal) for p in plane.bar_polygons(instrument)]
        if plane.visible_fraction(polys, cal.size) < MIN_VIEW_VISIBLE:
            continue
        H = cal.K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]])
        H /= H[2, 2]
        key = f"{ref.key}-view{dx:+.3f}{dy:+.3f}{dyaw:+.4f}-{preprocessing}-{features.key()}"
        name = f"{ref.image}@{dx * 100:+.0f}cm,{dy * 100:+.0f}cm,{math.degrees(dyaw):+.0f}deg"
        cached = _MEMORY.get(key)
        if cached is not None:
            views.append(cached)
            continue
        feats = _read_cache(folder / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz")
        if feats is None:
            warped = cv2.warpPerspective(undistorted, H @ np.linalg.inv(H_kf), cal.size, flags=cv2.INTER_LINEAR)
            mask = plane.bar_mask(cal.size, polys, BAR_MASK_SHRINK_PX + 1)
            feats = extract(prepare(to_gray(warped), preprocessing), features, mask)
            _write_cache(folder / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz", feats)
        plane_xy = plane.apply_homography(np.linalg.inv(H), feats.points)
        keypoints = plane.apply_homography(H, np.vstack([plane.corners_xy(instrument), np.zeros((1, 2))]))
        view = Reference(name, ref.lighting, "view", feats, plane_xy, keypoints, ref.appearance, ideal, key,
                         view=(dx, dy, dyaw))
        _MEMORY.put(key, view)
        views.append(view)
    return views


def _on_bars(xy: np.ndarray, instrument: Instrument) -> np.ndarray:
    inside = np.zeros(len(xy), bool)
    for b in instrument.bars:
        inside |= (np.abs(xy[:, 0] - b.x) <= b.width / 2) & (np.abs(xy[:, 1]) <= b.length / 2)
    return inside


def prepare_references(kset: KeyFrameSet, instrument: Instrument, preprocessing: Preprocessing, features: FeatureConfig,
                       mask_to_bars: bool, cache_dir: Path | None = None) -> list[Reference]:
    """Every key-frame of a set, ready for matching."""
    return [make_reference(kset.read_image(f), f, kset.calibration, instrument, preprocessing, features,
                           mask_to_bars, cache_dir) for f in kset.frames]


def _read_cache(path: Path) -> Features | None:
    try:
        with np.load(path) as data:
            return Features(data["points"], data["descriptors"])
    except (OSError, KeyError, ValueError):
        return None


def _write_cache(path: Path, feats: Features) -> None:
    """Best effort: a read-only or full disk only costs recomputing next time (and leaves no temp file)."""
    with contextlib.suppress(OSError):
        write_atomic(path, lambda f: np.savez(f, points=feats.points, descriptors=feats.descriptors))


def clear_memory_cache() -> None:
    _MEMORY.clear()
