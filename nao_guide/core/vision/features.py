"""Local features and their matching: SIFT (the thesis' choice) or ORB, ratio test or cross-check."""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np

Detector = Literal["sift", "orb"]
Matching = Literal["ratio", "opencv_ratio", "crosscheck"]
"""Lowe's ratio test (exact nearest neighbours through one matrix product), the same test through OpenCV's
brute-force matcher (`knnMatch`, as the thesis matched: the same matches, three to four times slower), or
OpenCV's cross-check."""
DETECTORS: tuple[Detector, ...] = get_args(Detector)
MATCHING: tuple[Matching, ...] = get_args(Matching)

ORB_FEATURES = 3000
"""Features ORB keeps when the configuration does not say (it needs a number, SIFT does not)."""
ORB_SCALE_FACTOR = 1.2
"""Scale between ORB's pyramid levels (OpenCV's default)."""
ORB_LEVELS = 8
ORB_FAST_THRESHOLD = 10
"""FAST corner threshold, below OpenCV's 20, so the dim bars still give corners."""
ORB_DESCRIPTOR_BYTES = 32
SIFT_DESCRIPTOR_LENGTH = 128
NO_TERM = np.zeros((0, 0), np.float32)
"""cv2.gemm's third matrix when its weight is 0."""
DETECTOR_CACHE = 16
"""Feature detectors kept for reuse, one per configuration and thread."""


@dataclass(frozen=True)
class FeatureConfig:
    detector: Detector = "sift"
    max_features: int = 0
    """0: as many as the detector finds (SIFT); ORB needs a number."""
    sift_contrast: float = 0.03
    """SIFT's contrast threshold (OpenCV's default 0.04); lower finds more points on dim bars."""
    matching: Matching = "ratio"
    ratio: float = 0.8
    """Lowe's ratio test: keep a match when its distance is below this fraction of the second best."""
    scale: float = 1.0
    """Detect on the image resized by this much (positions are given back in full-size pixels). SIFT doubles
    the image internally first; at 0.75 it runs over twice as fast and still finds the bars' features."""

    def __post_init__(self) -> None:
        if self.detector not in DETECTORS:
            raise ValueError(f"unknown feature detector {self.detector!r}; use one of {', '.join(DETECTORS)}")
        if self.matching not in MATCHING:
            raise ValueError(f"unknown matching {self.matching!r}; use one of {', '.join(MATCHING)}")

    @property
    def norm(self) -> int:
        return cv2.NORM_HAMMING if self.detector == "orb" else cv2.NORM_L2

    def key(self) -> str:
        """Identifies descriptors computed with this configuration (for the on-disk cache)."""
        return f"{self.detector}-{self.max_features}-{self.sift_contrast:g}-{self.scale:g}"


@dataclass(frozen=True)
class Features:
    """Points (N, 2) in pixels and their descriptors (N, D): float32 for SIFT, uint8 for ORB."""

    points: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    def subset(self, keep: np.ndarray) -> Features:
        return Features(self.points[keep], self.descriptors[keep])

    @staticmethod
    def empty(config: FeatureConfig) -> Features:
        width, dtype = (ORB_DESCRIPTOR_BYTES, np.uint8) if config.detector == "orb" else \
            (SIFT_DESCRIPTOR_LENGTH, np.float32)
        return Features(np.zeros((0, 2), np.float32), np.zeros((0, width), dtype))


def _detector(config: FeatureConfig) -> cv2.Feature2D:
    """A detector for `config`, made once per thread: OpenCV does not promise that one may be used by two
    threads at once (the guide detects on a worker thread while another prepares views)."""
    return _thread_detector(config, threading.get_ident())


@functools.lru_cache(maxsize=DETECTOR_CACHE)
def _thread_detector(config: FeatureConfig, thread: int) -> cv2.Feature2D:
    if config.detector == "sift":
        return cv2.SIFT.create(nfeatures=config.max_features, contrastThreshold=config.sift_contrast)
    return cv2.ORB.create(nfeatures=config.max_features or ORB_FEATURES, scaleFactor=ORB_SCALE_FACTOR,
                          nlevels=ORB_LEVELS, fastThreshold=ORB_FAST_THRESHOLD)


def extract(image: np.ndarray, config: FeatureConfig, mask: np.ndarray | None = None) -> Features:
    """Detect and describe features in a single-channel image (only where `mask` is non-zero)."""
    s = config.scale
    if s != 1.0:
        h, w = image.shape[:2]
        size = (max(1, round(w * s)), max(1, round(h * s)))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        if mask is not None:
            mask = cv2.resize(mask, size, interpolation=cv2.INTER_NEAREST)
    keypoints, descriptors = _detector(config).detectAndCompute(image, mask)
    if descriptors is None or not keypoints:
        return Features.empty(config)
    points: np.ndarray = np.array([k.pt for k in keypoints], np.float32).reshape(-1, 2)
    if s != 1.0:
        points = (points + 0.5) / np.float32(s) - 0.5  # pixel centres are whole numbers at both sizes
    return Features(points, descriptors)


def match(query: Features, train: Features, config: FeatureConfig) -> tuple[np.ndarray, np.ndarray]:
    """Indices (into query, into train) of the accepted matches."""
    q, t, _ = match_descriptors(query.descriptors, train.descriptors, config)
    return q, t


def match_descriptors(query: np.ndarray, train: np.ndarray, config: FeatureConfig
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices into query and train of the accepted matches, and their descriptor distances.

    The ratio test compares each query descriptor's two nearest train descriptors, so the query may stack
    several key-frames' descriptors: the same bar corner seen in two key-frames never spoils the test."""
    empty = (np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0, np.float32))
    if len(query) < 2 or len(train) < 2:
        return empty
    if config.matching == "crosscheck":
        pairs = cv2.BFMatcher(config.norm, crossCheck=True).match(query, train)
        if not pairs:
            return empty
        return (np.array([m.queryIdx for m in pairs], np.intp), np.array([m.trainIdx for m in pairs], np.intp),
                np.array([m.distance for m in pairs], np.float32))
    if config.norm == cv2.NORM_L2 and config.matching == "ratio":
        nearest, first, second = nearest_two(query, train)
        ok = first < config.ratio * config.ratio * second  # squared distances
        return np.flatnonzero(ok), nearest[ok], np.sqrt(first[ok]).astype(np.float32)
    knn = cv2.BFMatcher(config.norm).knnMatch(query, train, k=2)
    q, t, d = [], [], []
    for pair in knn:
        if len(pair) == 2 and pair[0].distance < config.ratio * pair[1].distance:
            q.append(pair[0].queryIdx)
            t.append(pair[0].trainIdx)
            d.append(pair[0].distance)
    return np.array(q, np.intp), np.array(t, np.intp), np.array(d, np.float32)


def nearest_two(query: np.ndarray, train: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each query descriptor: its nearest train descriptor, and the squared L2 distances to the nearest
    and the second nearest. Exact, as OpenCV's brute-force matcher, but through one matrix product
    (|q|^2 + |t|^2 - 2 q.t): a frame against ten key-frames in 36 ms instead of 94 on one core."""
    q = np.ascontiguousarray(query, np.float32)
    t = np.ascontiguousarray(train, np.float32)
    d = cv2.gemm(q, t, -2.0, NO_TERM, 0.0, flags=cv2.GEMM_2_T)  # on OpenCV's threads, like the rest
    d += np.einsum("ij,ij->i", q, q)[:, None]
    d += np.einsum("ij,ij->i", t, t)[None, :]
    rows = np.arange(len(q))
    nearest = np.argmin(d, axis=1)
    first = np.maximum(d[rows, nearest], 0.0)
    d[rows, nearest] = np.inf
    second = np.maximum(d.min(axis=1), 0.0)
    return nearest.astype(np.intp), first, second
