"""Image preprocessing before features: exposure checks, contrast normalisation, the thesis' edge image.

Two ways to prepare an image are measured (`nao-guide bench vision`):
- "clahe": grey levels stretched over the full range, then contrast-limited adaptive histogram equalisation.
  Features keep the bars' letters, pins and corners at every light level, so a dark room still matches a
  bright key-frame.
- "thesis_edges": the thesis' section 3.1.2: Gaussian blur, Canny with Otsu's threshold, dilation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np

DARK_P99 = 18
"""An image whose brightest 1 % of pixels are below this grey level (0..255) holds nothing to match."""
BRIGHT_P1 = 245
"""... and one whose darkest 1 % are above this is washed out."""
SEEN_SIZE = (80, 60)
"""The image averaged down to this many pixels: what is there once the sensor's noise is averaged out."""
FLAT_SPREAD = 20
"""A dim frame (below DIM_MEAN) whose averaged-down grey levels span less than this (darkest to brightest
1 %) is too dark too: sensor noise over black (at full gain in a dark room a NAO's camera delivers grain
that reaches grey level 50, with nothing under it)."""
DIM_MEAN = 120
"""Mean grey level below which a flat frame is dark (a bright flat one is a covered lens or a wall)."""
MAX_GAIN = 10.0
"""Largest brightness gain of the global stretch (more only amplifies sensor noise)."""
CLAHE_CLIP = 2.5
CLAHE_TILES = (8, 8)
THESIS_BLUR_KERNEL = (5, 5)
THESIS_CANNY_LOW_FRACTION = 0.5
"""Canny's low threshold as a fraction of Otsu's threshold (the high one)."""
THESIS_DILATE_KERNEL = (3, 3)
Preprocessing = Literal["clahe", "gray", "thesis_edges"]
"""How an image is prepared for features (see the module's docstring)."""
PREPROCESSING: tuple[Preprocessing, ...] = get_args(Preprocessing)


@dataclass(frozen=True)
class Exposure:
    """How bright an image is: for "too dark" / "too bright" and for choosing a key-frame."""

    mean: float
    p1: float
    p99: float
    seen_spread: float = 255.0
    """p99 - p1 of the image averaged down to SEEN_SIZE (only when `exposure(..., seen=True)`)."""

    @property
    def too_dark(self) -> bool:
        return self.p99 < DARK_P99 or (self.seen_spread < FLAT_SPREAD and self.mean < DIM_MEAN)

    @property
    def too_bright(self) -> bool:
        return self.p1 > BRIGHT_P1

    def problem(self) -> str | None:
        if self.too_dark:
            if self.p99 < DARK_P99:
                return (f"the image is too dark (its brightest pixels reach grey level {self.p99:.0f} of 255): "
                        f"turn on a light or open the curtains")
            return ("the image is too dark: the camera at full gain shows only its own noise. Turn on a light or "
                    "open the curtains")
        if self.too_bright:
            return (f"the image is washed out (even its darkest pixels are at grey level {self.p1:.0f} of 255): "
                    f"shade the instrument from direct sun or a lamp pointing at the camera")
        return None


def to_gray(bgr: np.ndarray) -> np.ndarray:
    return bgr if bgr.ndim == 2 else cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)


def exposure(gray: np.ndarray, seen: bool = False) -> Exposure:
    """Brightness statistics of a grey image; with `seen`, also its spread once the noise is averaged out."""
    mean, p1, p99 = _levels(gray)
    if not seen:
        return Exposure(mean, p1, p99)
    _, s1, s99 = _levels(cv2.resize(gray, SEEN_SIZE, interpolation=cv2.INTER_AREA))
    return Exposure(mean, p1, p99, s99 - s1)


def _levels(gray: np.ndarray) -> tuple[float, float, float]:
    """Mean, and the darkest and brightest 1 % grey levels."""
    hist = cv2.calcHist([gray], [0], None, [256], [0, 256]).ravel()
    cdf = np.cumsum(hist) / max(hist.sum(), 1.0)
    return (float(np.dot(hist, np.arange(256)) / max(hist.sum(), 1.0)), float(np.searchsorted(cdf, 0.01)),
            float(np.searchsorted(cdf, 0.99)))


def stretch(gray: np.ndarray) -> np.ndarray:
    """Spread the grey levels between the darkest and brightest 1 % over 0..255 (gain at most MAX_GAIN):
    a dim frame's few grey levels become a full range before anything else looks at it."""
    e = exposure(gray)
    lo, hi = e.p1, max(e.p99, e.p1 + 1.0)
    gain = min(255.0 / (hi - lo), MAX_GAIN)
    if gain <= 1.05:
        return gray
    return cv2.convertScaleAbs(gray, alpha=gain, beta=-lo * gain)


def clahe(gray: np.ndarray) -> np.ndarray:
    """Global stretch, then local contrast normalisation: the same bar looks alike in a dim and a bright room."""
    return cv2.createCLAHE(clipLimit=CLAHE_CLIP, tileGridSize=CLAHE_TILES).apply(stretch(gray))


def thesis_edges(gray: np.ndarray) -> np.ndarray:
    """The thesis' edge image: Gaussian blur, Canny with Otsu's automatic threshold, dilate."""
    blurred = cv2.GaussianBlur(gray, THESIS_BLUR_KERNEL, 0)
    otsu, _ = cv2.threshold(blurred, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    edges = cv2.Canny(blurred, THESIS_CANNY_LOW_FRACTION * otsu, otsu)
    return cv2.dilate(edges, np.ones(THESIS_DILATE_KERNEL, np.uint8))


def prepare(gray: np.ndarray, method: Preprocessing) -> np.ndarray:
    """The image features are computed on."""
    if method == "clahe":
        return clahe(gray)
    if method == "gray":
        return gray
    if method == "thesis_edges":
        return thesis_edges(gray)
    raise ValueError(f"unknown preprocessing {method!r}; use one of {', '.join(PREPROCESSING)}")


def appearance(bgr: np.ndarray) -> np.ndarray:
    """A small vector describing the light in an image (brightness, colour cast, where the light falls):
    key-frames taken in similar light are tried first."""
    small = cv2.resize(bgr, (4, 3), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    mean = small.reshape(-1, 3).mean(axis=0)
    cast = mean / max(float(mean.sum()), 1e-3)
    return np.concatenate([small.mean(axis=2).ravel(), 2.0 * cast]).astype(np.float32)
