"""Camera frames as terminal cells: a box-filtered downscale and the guide's overlays, in numpy only.

A half-block cell (`▀`) shows two pixels, its foreground above its background, so a W x H cell area
holds a W x 2H image of nearly square pixels. Everything here is plain numpy (no OpenCV resampling, no
anti-aliasing), so the same frame gives the same cells on every machine: the SVG snapshots depend on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

GREEN = (40, 200, 60)
"""RGB of the fixed cross at the image centre (where the robot wants the instrument)."""
BLUE = (40, 110, 255)
"""RGB of the cross on the instrument where it is seen."""
ARROW = (255, 255, 255)
HEAD_FOUND = (255, 230, 0)
HEAD_EXPECTED = (255, 80, 80)


@dataclass(frozen=True)
class Overlay:
    """What to draw on a preview, in the source image's pixel coordinates."""

    centre_cross: bool = True
    target_px: tuple[float, float] | None = None
    """Where the green cross goes (where the robot wants the instrument's centre); None: the image centre."""
    instrument_px: tuple[float, float] | None = None
    """Where the instrument's centre is seen (blue cross), or None."""
    arrow: tuple[float, float] | None = None
    """Direction of the next move in image coordinates (x right, y down), unit-free; None: no arrow."""
    target_outline: Sequence[tuple[float, float]] = ()
    """Where the instrument should stand, drawn green round these points (closed)."""
    heads: Sequence[tuple[float, float, float, bool]] = field(default_factory=tuple)
    """Beater heads: (u, v, radius, found). Found heads are drawn yellow, expected-but-unseen ones red."""


def fit_size(width: int, height: int, cells_w: int, cells_h: int) -> tuple[int, int]:
    """The largest (pixel_w, pixel_h) with the image's aspect inside cells_w x 2*cells_h half-block pixels."""
    if width <= 0 or height <= 0 or cells_w <= 0 or cells_h <= 0:
        return (0, 0)
    scale = min(cells_w / width, 2 * cells_h / height)
    return (max(1, min(cells_w, round(width * scale))), max(1, min(2 * cells_h, round(height * scale))))


def box_resize(rgb: np.ndarray, out_w: int, out_h: int) -> np.ndarray:
    """Area-average downscale (nearest-neighbour where it would enlarge); uint8 out_h x out_w x 3."""
    h, w = rgb.shape[:2]
    img: np.ndarray = rgb.astype(np.float64)
    if out_h < h:
        edges = (np.arange(out_h) * h) // out_h
        sums = np.add.reduceat(img, edges, axis=0)
        counts = np.diff(np.append(edges, h)).astype(np.float64)
        img = sums / counts[:, None, None]
    else:
        img = img[np.minimum(((np.arange(out_h) + 0.5) * h / out_h).astype(int), h - 1)]
    if out_w < w:
        edges = (np.arange(out_w) * w) // out_w
        sums = np.add.reduceat(img, edges, axis=1)
        counts = np.diff(np.append(edges, w)).astype(np.float64)
        img = sums / counts[None, :, None]
    else:
        img = img[:, np.minimum(((np.arange(out_w) + 0.5) * w / out_w).astype(int), w - 1)]
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _put(img: np.ndarray, x: int, y: int, colour: tuple[int, int, int]) -> None:
    if 0 <= y < img.shape[0] and 0 <= x < img.shape[1]:
        img[y, x] = colour


def draw_line(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: tuple[int, int, int]) -> None:
    steps = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
    for t in np.linspace(0.0, 1.0, steps + 1):
        _put(img, round(x0 + (x1 - x0) * t), round(y0 + (y1 - y0) * t), colour)


def draw_cross(img: np.ndarray, x: float, y: float, arm: int, colour: tuple[int, int, int]) -> None:
    draw_line(img, x - arm, y, x + arm, y, colour)
    draw_line(img, x, y - arm, x, y + arm, colour)


def draw_circle(img: np.ndarray, x: float, y: float, r: float, colour: tuple[int, int, int]) -> None:
    r = max(r, 1.0)
    for a in np.linspace(0.0, 2 * np.pi, max(12, int(8 * r)), endpoint=False):
        _put(img, round(x + r * np.cos(a)), round(y + r * np.sin(a)), colour)


def draw_arrow(img: np.ndarray, x: float, y: float, dx: float, dy: float, length: float,
               colour: tuple[int, int, int]) -> None:
    norm = float(np.hypot(dx, dy))
    if norm == 0:
        return
    ux, uy = dx / norm, dy / norm
    tip_x, tip_y = x + ux * length, y + uy * length
    draw_line(img, x, y, tip_x, tip_y, colour)
    head = max(2.0, length / 3)
    for sx, sy in ((-ux - uy, -uy + ux), (-ux + uy, -uy - ux)):
        draw_line(img, tip_x, tip_y, tip_x + sx * head * 0.7, tip_y + sy * head * 0.7, colour)


def preview_pixels(bgr: np.ndarray, cells_w: int, cells_h: int, overlay: Overlay | None = None) -> np.ndarray:
    """An RGB image sized for cells_w x cells_h half-block cells (aspect kept), overlays drawn on it."""
    h, w = bgr.shape[:2]
    out_w, out_h = fit_size(w, h, cells_w, cells_h)
    if out_w == 0:
        return np.zeros((0, 0, 3), np.uint8)
    img = box_resize(bgr[..., ::-1], out_w, out_h).copy()
    if overlay is None:
        return img
    sx, sy = out_w / w, out_h / h
    arm = max(2, min(out_w, out_h) // 10)
    if overlay.centre_cross:
        gx, gy = overlay.target_px or (w / 2, h / 2)
        draw_cross(img, gx * sx, gy * sy, arm, GREEN)
    outline = list(overlay.target_outline)
    for (u0, v0), (u1, v1) in zip(outline, outline[1:] + outline[:1], strict=True):
        draw_line(img, u0 * sx, v0 * sy, u1 * sx, v1 * sy, GREEN)
    if overlay.instrument_px is not None:
        u, v = overlay.instrument_px
        draw_cross(img, u * sx, v * sy, arm, BLUE)
    for u, v, r, found in overlay.heads:
        draw_circle(img, u * sx, v * sy, r * sx + 1, HEAD_FOUND if found else HEAD_EXPECTED)
    if overlay.arrow is not None:
        origin = overlay.instrument_px or (w / 2, h / 2)
        draw_arrow(img, origin[0] * sx, origin[1] * sy, overlay.arrow[0], overlay.arrow[1], 2.5 * arm, ARROW)
    return img


def sample_card(width: int = 640, height: int = 480) -> np.ndarray:
    """A fixed BGR picture of a metallophone on a table (for snapshots and the preview's own check):
    no rendering, the same on every machine."""
    from nao_guide.core.instrument import load_instrument

    img = np.zeros((height, width, 3), np.uint8)
    img[:] = (60, 95, 140)  # wood, BGR
    instrument = load_instrument()
    n = len(instrument.bars)
    bar_w = width * 0.6 / n
    left = width * 0.2
    for bar in instrument.bars:
        r, g, b = (int(c * 255) for c in bar.colour)
        x0 = int(left + bar.index * bar_w)
        half = int(bar.length / 0.0971 * height * 0.3)
        img[height // 2 - half: height // 2 + half, x0: x0 + int(bar_w * 0.85)] = (b, g, r)
    return img
