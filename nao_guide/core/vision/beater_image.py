"""Where a black ball's silhouette is in a camera frame: the "not black" score of a window around its expected
place, circles scored by a dark disc inside a brighter ring, and sub-pixel edges along rays from a centre.

A step in the logarithm of the score is a ratio: the black ball's edge is a big step against a dark shadow as
much as against a lit bar, and the same in a dim room as in a bright one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.core.vision.beater_config import BeaterDetectorConfig

MIN_WINDOW_PX = 8
"""A search window narrower or lower than this (cut by the image's border) is not searched."""
MAD_TO_SIGMA = 1.4826
"""Median absolute deviation to standard deviation, for normally distributed noise."""
NOISE_BLUR_SIGMA = 2.0
"""The window's noise is its difference from itself blurred by this much (px)."""
DISC_INSIDE = 0.75
"""A coarse circle's inside is the disc within this share of its radius..."""
RING_INSIDE = 1.12
RING_OUTSIDE = 1.45
"""... and its outside the ring between these multiples of it (clear of the blurred edge between)."""
NO_CONTRAST = -1e9
"""The contrast given to places a circle's centre cannot be (finite, so that a dilation can compare it)."""
MIN_LEVEL_SAMPLES = 2
LEVEL_SHARE = 5
"""The levels inside and outside an edge are medians over a fifth of the ray's samples (at least two)."""
INSIDE_DISC = 0.6
"""The inside level of a fitted head is the median over the disc within this share of its radius."""
GAP_EPSILON = 1e-9
"""Angles (rad) this close to an edge point's count as the edge point itself."""
MIN_EDGE_SLOPE = 1e-6
"""Smallest rise of the linear score between two samples the sub-pixel edge interpolates over."""


@dataclass(frozen=True)
class Window:
    x0: int
    y0: int
    linear: np.ndarray
    """Float32 linear score of the window (blurred)."""
    score: np.ndarray
    """Its logarithm: what circles and edges are looked for in."""
    min_step: float
    """Smallest log step that counts as an edge here (config.min_step, or more where the frame is noisy)."""


def linear_score(bgr: np.ndarray, config: BeaterDetectorConfig) -> np.ndarray:
    """Brightness plus weighted colourfulness, blurred (float32): where an edge is half-way up this, the
    ball's silhouette is (a blurred step is symmetric here, not in the logarithm)."""
    img = bgr.astype(np.float32)
    hi = img.max(axis=2)
    lo = img.min(axis=2)
    score = hi + config.chroma_weight * (hi - lo)
    return cv2.GaussianBlur(score, (0, 0), config.blur_sigma) if config.blur_sigma > 0 else score


def window(bgr: np.ndarray, centre: np.ndarray, half: int, config: BeaterDetectorConfig) -> Window | None:
    h, w = bgr.shape[:2]
    x0, y0 = max(0, int(centre[0]) - half), max(0, int(centre[1]) - half)
    x1, y1 = min(w, int(centre[0]) + half + 1), min(h, int(centre[1]) + half + 1)
    if x1 - x0 < MIN_WINDOW_PX or y1 - y0 < MIN_WINDOW_PX:
        return None
    linear = linear_score(bgr[y0:y1, x0:x1], config)
    score = np.log(linear + config.dark_floor)
    noise = MAD_TO_SIGMA * float(np.median(np.abs(score - cv2.GaussianBlur(score, (0, 0), NOISE_BLUR_SIGMA))))
    return Window(x0, y0, linear, score, max(config.min_step, config.noise_steps * noise))


def disc_kernel(r_in: float, r_out: float) -> np.ndarray:
    n = math.ceil(r_out)
    yy, xx = np.mgrid[-n:n + 1, -n:n + 1]
    d = np.hypot(xx, yy)
    k = ((d >= r_in) & (d <= r_out)).astype(np.float32)
    return k / max(float(k.sum()), 1.0)


def coarse_circles(win: Window, expected: np.ndarray, bounds: tuple[float, float], reach_px: float,
                    others: Sequence[np.ndarray], config: BeaterDetectorConfig
                    ) -> list[tuple[float, float, float, float]]:
    """Candidate circles (u, v, r, contrast) in image pixels, best first: ring-outside minus disc-inside, each
    at its best radius, and no two closer than the smallest radius. Distinct places, not one: a darker blob
    near the head (its own shadow on the lit bars, in the dark demo visit 45) must not take every candidate
    from the head beside it, which stands against dim wood."""
    s = config.coarse_step
    small = cv2.resize(win.score, None, fx=1.0 / s, fy=1.0 / s, interpolation=cv2.INTER_AREA)
    lo, hi = bounds
    hh, ww = small.shape
    yy, xx = np.mgrid[0:hh, 0:ww]
    u = win.x0 + (xx + 0.5) * s - 0.5
    v = win.y0 + (yy + 0.5) * s - 0.5
    near = np.hypot(u - expected[0], v - expected[1]) <= reach_px
    for other in others:  # the other beater's head may be in the window: leave its side to it
        near &= np.hypot(u - expected[0], v - expected[1]) <= np.hypot(u - other[0], v - other[1])
    best = np.full(small.shape, NO_CONTRAST, np.float32)
    best_r = np.zeros(small.shape, np.float32)
    for r in np.geomspace(lo, hi, config.radius_steps):
        rs = r / s
        inside = cv2.filter2D(small, -1, disc_kernel(0.0, DISC_INSIDE * rs), borderType=cv2.BORDER_REPLICATE)
        ring = cv2.filter2D(small, -1, disc_kernel(RING_INSIDE * rs, RING_OUTSIDE * rs),
                            borderType=cv2.BORDER_REPLICATE)
        contrast = np.where(near, ring - inside, NO_CONTRAST)
        better = contrast > best
        best[better] = contrast[better]
        best_r[better] = r
    apart = 2 * max(1, math.floor(lo / s)) + 1  # local maxima at least the smallest radius apart
    peaks = (best >= win.min_step) & (best >= cv2.dilate(best, np.ones((apart, apart), np.uint8)))
    j, i = np.nonzero(peaks)
    out = [(float(u[a, b]), float(v[a, b]), float(best_r[a, b]), float(best[a, b])) for a, b in zip(j, i, strict=True)]
    out.sort(key=lambda c: -c[3])
    return out


def edges(win: Window, centre: tuple[float, float], r: float, image_size: tuple[int, int],
          config: BeaterDetectorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Sub-pixel edge points along rays from `centre` (image pixels), their rays' angles, the angles of all
    rays that stayed inside the image, and the median score outside the edges. All rays at once."""
    w, h = image_size
    a = np.linspace(0.0, 2 * math.pi, config.rays, endpoint=False)
    t = np.arange(config.edge_band[0] * r, config.edge_band[1] * r, 1.0 / config.samples_per_px)
    px = centre[0] + np.cos(a)[:, None] * t[None, :]
    py = centre[1] + np.sin(a)[:, None] * t[None, :]
    inside_image = (px.min(axis=1) >= 0) & (px.max(axis=1) <= w - 1) & (py.min(axis=1) >= 0) & \
        (py.max(axis=1) <= h - 1)
    rays = np.nonzero(inside_image)[0]
    if len(rays) == 0:
        return np.zeros((0, 2)), np.zeros(0), a[inside_image], 0.0
    mx, my = (px[rays] - win.x0).astype(np.float32), (py[rays] - win.y0).astype(np.float32)
    prof = cv2.remap(win.score, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    lin = cv2.remap(win.linear, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    n = len(t)
    near = max(2, round(config.plateau_px[0] * config.samples_per_px))
    far = max(near + 2, round(config.plateau_px[1] * config.samples_per_px))
    quarter = max(MIN_LEVEL_SAMPLES, n // LEVEL_SHARE)
    m = _edge_indices(np.gradient(prof, axis=1), config.first_edge)
    ok = (m > 0) & (m < n - 1)
    # The levels either side of the edge, and the linear score's plateaus for the sub-pixel crossing.
    inner = _window_median(prof, np.maximum(0, m - quarter - 2), np.maximum(1, m - 2))
    outer = np.where(m + 2 < n, _window_median(prof, m + 2, m + quarter + 2), prof[:, -1])
    lo_lin = _window_median(lin, np.maximum(0, m - far), np.maximum(1, m - near))
    hi_lin = np.where(m + near < n, _window_median(lin, np.minimum(n - 1, m + near), m + far), lin[:, -1])
    ok &= outer - inner >= win.min_step
    # Sub-pixel: where the linear score crosses half-way between its levels just inside and outside.
    half = 0.5 * (lo_lin + hi_lin)
    start = np.maximum(0, m - near)
    idx = start[:, None] + np.arange(2 * near + 1)[None, :]
    seg_ok = idx < np.minimum(n, m + near + 1)[:, None]
    seg = np.take_along_axis(lin, np.minimum(idx, n - 1), axis=1)
    above = seg_ok & (seg >= half[:, None])
    j = np.argmax(above, axis=1)
    ok &= above.any(axis=1) & (j > 0)
    j = np.maximum(j, 1)
    rows = np.arange(len(rays))
    rise = np.maximum(seg[rows, j] - seg[rows, j - 1], MIN_EDGE_SLOPE)
    tm = t[np.minimum(start + j - 1, n - 1)] + (half - seg[rows, j - 1]) / rise * (t[1] - t[0])
    angles = a[rays][ok]
    points = np.column_stack([centre[0] + np.cos(angles) * tm[ok], centre[1] + np.sin(angles) * tm[ok]])
    outside = float(np.median(outer[ok])) if ok.any() else 0.0
    return points.reshape(-1, 2), angles, a[inside_image], outside


def _edge_indices(grad: np.ndarray, first_edge: float) -> np.ndarray:
    """Each ray's edge sample: the first strong rise outward (a shadow beside the ball makes a second one),
    climbed to its peak. -1 where a ray has no rise at all."""
    strong = grad >= first_edge * grad.max(axis=1, keepdims=True)
    m = np.where(strong.any(axis=1), np.argmax(strong, axis=1), -1)
    rows = np.arange(len(grad))
    climbing = m >= 0
    while climbing.any():
        nxt = np.minimum(m + 1, grad.shape[1] - 1)
        climbing &= (m + 1 < grad.shape[1]) & (grad[rows, nxt] > grad[rows, np.maximum(m, 0)])
        m = np.where(climbing, m + 1, m)
    return m


def _window_median(values: np.ndarray, start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Per row, the median of values[row, start:stop] (a window emptied by the ends is kept one sample
    wide: such rows are not used)."""
    n = values.shape[1]
    start = np.clip(start, 0, n - 1)
    stop = np.clip(stop, start + 1, n)
    idx = start[:, None] + np.arange(max(1, int(np.max(stop - start, initial=1))))[None, :]
    picked = np.take_along_axis(values, np.minimum(idx, n - 1), axis=1)
    return np.nanmedian(np.where(idx < stop[:, None], picked, np.nan), axis=1)


def largest_gap_deg(angles: np.ndarray, in_image: np.ndarray) -> float:
    """The widest angle (degrees) between neighbouring edge points over which rays inside the image found no
    edge. A stretch of the silhouette beyond the image's border is not missing, only unseen."""
    if len(angles) == 0:
        return 360.0
    a = np.sort(np.mod(angles, 2 * math.pi))
    ends = np.concatenate([a[1:], [a[0] + 2 * math.pi]])
    rays = np.mod(in_image, 2 * math.pi)
    widest = 0.0
    for start, end in zip(a, ends, strict=True):
        inside = ((rays > start + GAP_EPSILON) & (rays < end - GAP_EPSILON)) | (
            (rays + 2 * math.pi > start + GAP_EPSILON) & (rays + 2 * math.pi < end - GAP_EPSILON))
        if inside.any():
            widest = max(widest, float(end - start))
    return math.degrees(widest)


def inside_level(win: Window, centre: tuple[float, float], r: float) -> float:
    hh, ww = win.score.shape
    cx, cy = centre[0] - win.x0, centre[1] - win.y0
    yy, xx = np.ogrid[0:hh, 0:ww]
    disc = (xx - cx) ** 2 + (yy - cy) ** 2 <= (INSIDE_DISC * r) ** 2
    return float(np.median(win.score[disc])) if disc.any() else math.inf
