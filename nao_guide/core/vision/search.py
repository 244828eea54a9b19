"""Which key-frames a frame matches, and through which homography: the search half of the detector.

"pooled" and "single" match groups of key-frames (or of synthesised views), each group's features placed on
the instrument plane, with one RANSAC homography per group; `best_candidate` keeps the group with the most
inliers and stops early at a convincing one. "most_matches" is the thesis' way.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.core.vision.features import FeatureConfig, Features, match, match_descriptors
from nao_guide.core.vision.pipelines import PipelineConfig
from nao_guide.core.vision.reference import Reference

RIGID_TOLERANCE = 0.1
"""A homography's two plane axes must have lengths within 10 % and be within about 6 degrees of square."""
MIN_HOMOGRAPHY_POINTS = 4
"""A homography needs four point pairs."""
RANSAC_CONFIDENCE = 0.999
"""RANSAC of the pooled search stops this sure (OpenCV's default 0.995), or at the pipeline's
`ransac_iterations`."""


@dataclass
class Candidate:
    """The best-supported set of matches of a search."""

    ref: Reference
    """The key-frame contributing most inliers."""
    matches: int
    source_xy: np.ndarray
    """Inliers' positions in the source: the instrument plane (ours) or key-frame pixels (thesis)."""
    train: np.ndarray
    """Inliers' indices into the frame's features."""
    H: np.ndarray | None = None

    @property
    def inliers(self) -> int:
        return len(self.train)


def rigid_homography(K: np.ndarray, H: np.ndarray, tolerance: float = RIGID_TOLERANCE) -> bool:
    """Whether H (plane metres -> ideal pixels) is K [r1 r2 t] up to scale with r1, r2 orthonormal: a real view
    of a rigid plane, not a stretched one."""
    M = np.linalg.solve(K, H)
    c1, c2 = M[:, 0], M[:, 1]
    n1, n2 = float(np.linalg.norm(c1)), float(np.linalg.norm(c2))
    if n1 == 0 or n2 == 0:
        return False
    return min(n1, n2) / max(n1, n2) >= 1 - tolerance and abs(float(c1 @ c2)) / (n1 * n2) <= tolerance


def best_candidate(pools: Iterable[list[Reference]], feats: Features, ideal: np.ndarray, K: np.ndarray,
                   config: PipelineConfig) -> Candidate | None:
    """The pool whose homography has the most inliers; the search stops at one with `confident_inliers`
    (`pools` may be lazy: pools after that are never made)."""
    best: Candidate | None = None
    matches = FrameMatches(feats, config.features)
    for pool in pools:
        cand = pooled_candidate(pool, feats, ideal, K, config, matches)
        if cand is not None and (best is None or cand.inliers > best.inliers):
            best = cand
        if best is not None and best.inliers >= config.confident_inliers:
            break
    return best


def pools_of(order: Sequence[Reference], config: PipelineConfig) -> list[list[Reference]]:
    """The groups of key-frames (most alike in light first) a search tries, at most `max_candidates`:
    "single": one at a time; "pooled": the `pool_size` most alike, then the whole set when there are more."""
    size = config.pool_size if config.keyframe_search == "pooled" else 1
    # Pools of the most alike key-frames first; the whole set only when they were not convincing.
    pools = [list(order[i:i + size]) for i in range(0, len(order), size)] if size == 1 else \
        [list(order[:size])] + ([list(order)] if len(order) > size else [])
    return pools[: config.max_candidates or None]


class FrameMatches:
    """One frame's matches with each reference, made once however many pools hold the reference (a key-frame
    feature's ratio test looks at the frame's features only, so it is the same in every pool)."""

    def __init__(self, feats: Features, config: FeatureConfig) -> None:
        self.feats = feats
        self.config = config
        self._made: dict[int, tuple[Reference, tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}

    def of(self, ref: Reference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Indices (into ref's features, into the frame's) of the accepted matches, and their distances."""
        made = self._made.get(id(ref))
        if made is None or made[0] is not ref:
            made = (ref, match_descriptors(ref.features.descriptors, self.feats.descriptors, self.config))
            self._made[id(ref)] = made
        return made[1]


def pooled_candidate(pool: list[Reference], feats: Features, ideal: np.ndarray, K: np.ndarray,
                     config: PipelineConfig, matches: FrameMatches | None = None) -> Candidate | None:
    """Matches of several key-frames at once, each placed on the plane, one RANSAC homography over all."""
    cfg = config
    matches = matches or FrameMatches(feats, cfg.features)
    xy_all = np.vstack([r.plane_xy for r in pool])
    owner = np.concatenate([np.full(len(r.features), k) for k, r in enumerate(pool)])
    offsets = np.cumsum([0] + [len(r.features) for r in pool])
    parts = [matches.of(r) for r in pool]
    q = np.concatenate([p[0] + offsets[k] for k, p in enumerate(parts)]).astype(np.intp)
    t = np.concatenate([p[1] for p in parts]).astype(np.intp)
    dist = np.concatenate([p[2] for p in parts])
    keep = np.all(np.isfinite(xy_all[q]), axis=1) if len(q) else np.zeros(0, bool)
    q, t, dist = q[keep], t[keep], dist[keep]
    # One match per frame feature (the closest) when several key-frames saw the same point.
    order = np.lexsort((dist, t))
    first = np.ones(len(order), bool)
    first[1:] = t[order][1:] != t[order][:-1]
    q, t = q[order][first], t[order][first]
    empty = Candidate(pool[0], len(q), np.zeros((0, 2)), np.zeros(0, np.intp))
    # Sequential RANSAC: a consensus whose homography is not a rigid motion of the plane (the bars of one
    # octave matched to the other's, which look alike but are shorter) is set aside and RANSAC runs again.
    left = np.ones(len(q), bool)
    for _ in range(cfg.ransac_rounds):
        idx = np.flatnonzero(left)
        if len(idx) < max(cfg.min_matches, MIN_HOMOGRAPHY_POINTS):
            return empty
        H, inl = cv2.findHomography(xy_all[q[idx]], ideal[t[idx]], cv2.RANSAC, cfg.ransac_px,
                                    maxIters=cfg.ransac_iterations, confidence=RANSAC_CONFIDENCE)
        if H is None or inl is None:
            return empty
        m = idx[inl.ravel().astype(bool)]
        if len(m) < cfg.min_inliers or rigid_homography(K, H):
            votes = np.bincount(owner[q[m]], minlength=len(pool))
            return Candidate(pool[int(np.argmax(votes))], len(q), xy_all[q[m]], t[m], H)
        left[m] = False
    return empty


def most_matches(references: Sequence[Reference], feats: Features, config: PipelineConfig) -> Candidate:
    """The thesis: the key-frame with the most good matches, then its RANSAC homography."""
    cfg = config
    scored = [(ref, *match(ref.features, feats, cfg.features)) for ref in references]
    ref, q, t = max(scored, key=lambda s: len(s[1]))
    if len(q) < max(cfg.min_matches, MIN_HOMOGRAPHY_POINTS):
        return Candidate(ref, len(q), np.zeros((0, 2)), np.zeros(0, np.intp))
    H, inl = cv2.findHomography(ref.features.points[q], feats.points[t], cv2.RANSAC, cfg.ransac_px)
    keep = np.zeros(len(q), bool) if inl is None else inl.ravel().astype(bool)
    return Candidate(ref, len(q), ref.features.points[q[keep]], t[keep], H)
