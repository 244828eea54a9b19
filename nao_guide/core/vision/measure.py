"""Describe a metallophone from a picture: the bars counted and measured in one key-frame, for a person to check.

A museum's own instrument needs a file (core/instrument.py). Rather than measure twelve bars with a ruler, the
robot looks: in a key-frame with its four corners marked (the outer corners of two reference bars), the bars'
plane is seen from a known camera (the calibration, and the camera's pose from the head's kinematics), so
the picture is rectified onto that plane and read like a drawing: the dark gaps between the bars give their
count and pitch, each bar's ends its length, its middle its colour.

One picture fixes the shape but not its size: the plane's distance is taken as where the robot expects the
bars' top (the accepted region's nominal height, on a level table) unless told (`bars_top`), and a pitch
measured with a ruler (`pitch`) rescales everything. The proposal says which it used. A standing NAO leans a
degree or two, which tilts and shifts that plane in the torso frame by millimetres (a 30 mm pitch would come
out a millimetre long); the inertial unit's angles saved with the key-frame take the lean out (core/stance.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import apply
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.stance import T_level_torso, Tilt, describe
from nao_guide.core.vision.calibration import Calibration

MM_PER_PX = 0.25
"""Resolution of the rectified picture of the bars' plane."""
REACH_BEYOND = 0.06
"""How far beyond the reference bars (m, along the row) the rectified picture looks for more bars."""
BAND = (0.004, 0.020)
"""The strip along the row (m, toward the far ends from the middle line) read for the gaps: inside every bar,
clear of the letters painted on their near half."""
GAP_FILTER = 0.006
"""Width (m) of the black-hat filter that finds the dark gaps between bars (wider than any gap)."""
MIN_GAP_CONTRAST = 12.0
"""A gap is this much darker (grey levels, L of Lab) than the bars either side of it."""
PITCH_SPREAD = 0.12
"""Gaps farther from the median pitch than this share of it are not taken as gaps between two bars. At 0.1
the children's metallophone under the north lamp (tests/test_instruments_play.py) measured 5 bars of its 8
on one machine: a faint gap, its darkest column beside a pin's shadow, came 13 px (of a 120 px pitch) from
where the others put it, and the run of gaps stopped there (the renderer's pixels differ a little from one
processor to another)."""
END_CONTRAST = 25.0
"""A bar's end: where its colour (a and b of Lab: shadows change mostly L) leaves the bar's own by this much ..."""
END_RUN = 0.004
"""... for this long (m): longer than a pin hole or a painted letter's stroke."""
FRAME_STRIP = 0.004
"""Width (m) of the strips beside the outermost bars that the frame's colour is read from (past a gap's width)."""
SIDE_COLUMN = 0.35
"""The columns a bar's length is read along, this share of its width either side of its middle."""
HALF = 0.5
UNIFORM = 14.0
UNIFORM_SHARE = 80.0
"""A bar is one colour across its width: 80 % of the columns of its middle are within UNIFORM (Lab distance) of
the bar's colour (a shadow may reach into the rest); the frame's margin and the table beyond the last bar do
not pass."""


@dataclass(frozen=True)
class MeasuredBar:
    x: float
    """Centre along the row (m, instrument frame: 0 at the row's middle)."""
    width: float
    length: float
    colour: tuple[int, int, int]
    """As seen in this picture's light (RGB 0-255)."""


@dataclass(frozen=True)
class Measurement:
    bars: tuple[MeasuredBar, ...]
    pitch: float
    width: float
    frame_colour: tuple[int, int, int]
    reference: tuple[int, int]
    """The indices of the bars the marked corners belong to (left, right)."""
    scale_from: str
    """What the size was taken from (the plane's assumed height, or a pitch measured by hand)."""


class CannotMeasure(ValueError):
    """The picture does not show the bars well enough to count them; the message says what to do."""


def _plane_points(uv: np.ndarray, calibration: Calibration, T_torso_cam: np.ndarray, z: float) -> np.ndarray:
    """Torso-frame points where the rays through pixels `uv` (distorted) meet the plane z = `z`."""
    K, dist = calibration.K, calibration.distortion
    norm = cv2.undistortPoints(uv.reshape(-1, 1, 2).astype(np.float64), K, dist).reshape(-1, 2)
    rays = np.c_[norm, np.ones(len(norm))] @ T_torso_cam[:3, :3].T
    origin = T_torso_cam[:3, 3]
    t = (z - origin[2]) / rays[:, 2]
    if np.any(t <= 0):
        raise CannotMeasure("a marked corner is not below the camera's horizon: mark the corners on the bars")
    return origin + t[:, None] * rays


def _frame_axes(corners_torso: np.ndarray) -> np.ndarray:
    """T_torso_instrument of the rows' frame: x from the left reference bar's middle to the right one's, y
    toward the bars' far ends, z up; its origin half way between the two."""
    left, right = corners_torso[:2].mean(axis=0), corners_torso[2:].mean(axis=0)
    x = right - left
    x[2] = 0.0
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    if np.dot(corners_torso[0] - corners_torso[1], y) < 0:
        raise CannotMeasure("the corners are not in the order far-left, near-left, far-right, near-right")
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = (left + right) / 2
    return T


def rectify(bgr: np.ndarray, calibration: Calibration, T_torso_cam: np.ndarray, T_torso_inst: np.ndarray,
            x_range: tuple[float, float], y_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The picture seen from above over the instrument frame's [x_range] x [y_range] (m), MM_PER_PX a pixel,
    rows from far (+y) to near; and the mask of pixels the camera saw."""
    step = MM_PER_PX / 1000
    xs = np.arange(x_range[0], x_range[1], step)
    ys = np.arange(y_range[1], y_range[0], -step)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    model = calibration.camera_model()
    uv = model.project(T_torso_cam, apply(T_torso_inst, pts)).reshape((*gx.shape, 2)).astype(np.float32)
    seen = np.isfinite(uv).all(axis=2) & (uv[..., 0] >= 0) & (uv[..., 0] <= bgr.shape[1] - 1) \
        & (uv[..., 1] >= 0) & (uv[..., 1] <= bgr.shape[0] - 1)
    uv[~seen] = -1
    top = cv2.remap(bgr, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return top, seen


def _lab(bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB).astype(np.float64)


def _gaps(lab: np.ndarray, seen: np.ndarray, ys: slice) -> tuple[np.ndarray, np.ndarray]:
    """Columns (px) of the dark gaps between bars along the band `ys` of rows, and each gap's width (px)."""
    band_l = np.where(seen[ys], lab[ys, :, 0], np.nan)
    valid = np.isfinite(band_l).any(axis=0)
    profile = np.full(band_l.shape[1], np.nan)
    profile[valid] = np.nanmedian(band_l[:, valid], axis=0)
    filled = np.interp(np.arange(len(profile)), np.flatnonzero(valid), profile[valid])
    k = round(GAP_FILTER * 1000 / MM_PER_PX) | 1
    closed = cv2.morphologyEx(filled.astype(np.float32)[None, :], cv2.MORPH_CLOSE, np.ones((1, k), np.uint8))[0]
    dark = closed - filled
    dark[~valid] = 0.0
    peaks: list[int] = []
    for i in np.argsort(-dark):  # strongest first; one peak per gap
        if dark[i] < MIN_GAP_CONTRAST:
            break
        if all(abs(int(i) - p) > k for p in peaks):
            peaks.append(int(i))
    peaks.sort()
    widths = [float(np.sum(dark[max(0, i - k):i + k + 1] >= dark[i] / 2)) for i in peaks]
    return np.array(peaks, dtype=float), np.array(widths)


def _regular(gaps: np.ndarray) -> tuple[np.ndarray, float]:
    """The longest run of gaps a pitch apart (the others are shadows, pins or the frame), and the pitch."""
    if len(gaps) < 2:
        raise CannotMeasure("fewer than two gaps between bars are seen: take the picture in brighter light")
    pitch = float(np.median(np.diff(gaps)))

    def run_from(start: float) -> list[float]:  # a shadow's edge between two gaps is stepped over
        run = [start]
        while True:
            after = gaps[np.abs(gaps - run[-1] - pitch) <= PITCH_SPREAD * pitch]
            if not len(after):
                return run
            run.append(float(after[np.argmin(np.abs(after - run[-1] - pitch))]))

    best = max((run_from(float(g)) for g in gaps), key=len)
    if len(best) < 2:
        raise CannotMeasure("the gaps between the bars are not evenly spaced: is it one row of equal bars?")
    return np.array(best), float(np.polyfit(np.arange(len(best)), best, 1)[0])


def _bar_ends(lab: np.ndarray, seen: np.ndarray, col: int, row0: int, colour: np.ndarray) -> tuple[int, int]:
    """(far end, near end) rows of the bar along column `col`, walking out from `row0` until the colour
    has left the bar's own (`colour`) for END_RUN (a pin or a painted letter is shorter)."""
    run = round(END_RUN * 1000 / MM_PER_PX)
    chroma = np.linalg.norm(lab[:, col, 1:] - colour[1:], axis=1)
    off = (chroma > END_CONTRAST) | ~seen[:, col]
    ends = []
    for direction in (-1, 1):
        r = row0
        while 0 <= r + direction * run < len(off) and not off[r + direction:r + direction * (run + 1):direction].all():
            r += direction
        ends.append(r)
    return ends[0], ends[1]


def _bar_length(lab: np.ndarray, seen: np.ndarray, c: float, width_px: float, row0: int,
                colour: np.ndarray) -> float:
    """A bar's length (px): its ends along two columns near its sides (clear of the pins and letters in its
    middle), the farther of each."""
    spans = [_bar_ends(lab, seen, round(c + side * SIDE_COLUMN * width_px), row0, colour) for side in (-1, 1)]
    return float(max(near for _, near in spans) - min(far for far, _ in spans))


def _frame_colour(lab: np.ndarray, seen: np.ndarray, band: slice, centres: np.ndarray, width_px: float,
                  strip: int) -> np.ndarray:
    """The frame's colour: beside the outermost bars, a strip just past their outer edges (what is seen of it)."""
    left = int(centres[0] - width_px / 2) - strip
    right = int(centres[-1] + width_px / 2)
    picks = [lab[band, a:b][seen[band, a:b]] for a, b in ((max(left - strip, 0), max(left, 0)),
                                                           (right + strip, right + 2 * strip))]
    shown = [p for p in picks if len(p)]
    if not shown:
        return np.array([128.0, 128.0, 128.0])
    return _colour(np.concatenate(shown))


def _colour(lab_pixels: np.ndarray) -> np.ndarray:
    return np.median(lab_pixels.reshape(-1, 3), axis=0)


def _middle(c: float, width_px: float) -> slice:
    """The middle half of a bar centred on column `c` (clear of the shadows beside it)."""
    return slice(round(c - 0.25 * width_px), round(c + 0.25 * width_px) + 1)


def _bar_colour(lab: np.ndarray, seen: np.ndarray, band: slice, c: float, width_px: float) -> np.ndarray:
    cols = _middle(c, width_px)
    return _colour(lab[band, cols][seen[band, cols]])


def _is_bar(lab: np.ndarray, seen: np.ndarray, band: slice, c: float, width_px: float) -> bool:
    """Whether the middle of a bar's width centred on column `c` is (mostly) in view and of one colour
    across."""
    cols = _middle(c, width_px)
    if cols.start < 0 or cols.stop > lab.shape[1]:
        return False
    shown = seen[band, cols].mean(axis=0) >= HALF
    if shown.mean() < HALF:
        return False
    columns = np.array([np.median(lab[band, j][seen[band, j]], axis=0)
                        for j in range(cols.start, cols.stop) if shown[j - cols.start]])
    spread = np.linalg.norm(columns - np.median(columns, axis=0), axis=1)
    return bool(np.percentile(spread, UNIFORM_SHARE) <= UNIFORM)


def _between_bars(lab: np.ndarray, seen: np.ndarray, band: slice, gaps: np.ndarray, pitch_px: float,
                  width_px: float) -> np.ndarray:
    """The gaps that have a bar on either side: a dark line at the row's end (a bar's shadow on the frame)
    is dropped, from both ends, until the bar beyond the outermost gap is one."""
    lo, hi = 0, len(gaps)
    while hi - lo >= 1 and not _is_bar(lab, seen, band, gaps[lo] - pitch_px / 2, width_px):
        lo += 1
    while hi - lo >= 1 and not _is_bar(lab, seen, band, gaps[hi - 1] + pitch_px / 2, width_px):
        hi -= 1
    if hi - lo < 1:
        raise CannotMeasure("no gap between two bars is seen whole: take the key-frame with the whole "
                            "instrument in view, in brighter light")
    return gaps[lo:hi]


def _rgb(lab: np.ndarray) -> tuple[int, int, int]:
    px = np.clip(np.round(lab), 0, 255).astype(np.uint8).reshape(1, 1, 3)
    b, g, r = cv2.cvtColor(px, cv2.COLOR_LAB2BGR)[0, 0]
    return int(r), int(g), int(b)


def measure_bars(bgr: np.ndarray, corners: np.ndarray, calibration: Calibration,
                 T_torso_cam: np.ndarray | None = None, bars_top: float | None = None,
                 pitch: float | None = None, torso_tilt: Tilt | None = None) -> Measurement:
    """The bars of the instrument in `bgr`, whose four corner key-points are at `corners` (distorted px,
    far-left, near-left, far-right, near-right). `T_torso_cam`: where the camera was (default: head straight);
    `bars_top`: the height of the bars' top from the torso of the robot standing upright (default: the
    accepted region's); `pitch`: the pitch measured by hand (m), which then sets the size; `torso_tilt`: the
    inertial unit's angles when the picture was taken (default: upright)."""
    T_cam = T_torso_camera() if T_torso_cam is None else T_torso_cam
    lean = "the robot upright: its lean unknown"
    if torso_tilt is not None:  # everything below is in the level frame the table is level in
        T_cam = T_level_torso(torso_tilt) @ T_cam
        lean = f"the robot {describe(torso_tilt)}, by its inertial unit"
    z = ACCEPTED.nominal_height if bars_top is None else bars_top
    corners_torso = _plane_points(np.asarray(corners, float), calibration, T_cam, z)
    T_inst = _frame_axes(corners_torso)
    local = apply(np.linalg.inv(T_inst), corners_torso)
    x_range = (float(local[:, 0].min()) - REACH_BEYOND, float(local[:, 0].max()) + REACH_BEYOND)
    half = float(np.abs(local[:, 1]).max()) + 0.03
    top, seen = rectify(bgr, calibration, T_cam, T_inst, x_range, (-half, half))
    lab = _lab(top)
    step = MM_PER_PX / 1000

    def row(y: float) -> int:
        return round((half - y) / step)

    def col(x: float) -> int:
        return round((x - x_range[0]) / step)

    band = slice(row(BAND[1]), row(BAND[0]))
    gaps, gap_widths = _gaps(lab, seen, band)
    gap_cols, pitch_px = _regular(gaps)
    gap_px = float(np.median([gap_widths[int(np.argmin(np.abs(gaps - g)))] for g in gap_cols]))
    width_px = pitch_px - gap_px
    gap_cols = _between_bars(lab, seen, band, gap_cols, pitch_px, width_px)
    centres = np.r_[gap_cols[0] - pitch_px / 2, (gap_cols[:-1] + gap_cols[1:]) / 2, gap_cols[-1] + pitch_px / 2]
    bar_colours = [_bar_colour(lab, seen, band, c, width_px) for c in centres]
    row0 = (band.start + band.stop) // 2
    bars = []
    for c, colour in zip(centres, bar_colours, strict=True):
        bars.append((c, _bar_length(lab, seen, c, width_px, row0, colour) * step, colour))
    scale, scale_from = 1.0, (f"the bars' top {z * 1000:+.0f} mm from the torso of the upright robot ("
                              f"{'where it expects it' if bars_top is None else 'as told'}; {lean})")
    if pitch is not None:
        scale, scale_from = pitch / (pitch_px * step), f"the pitch measured by hand, {pitch * 1000:.1f} mm"
    middle = (centres[0] + centres[-1]) / 2
    measured = tuple(MeasuredBar(x=(c - middle) * step * scale, width=width_px * step * scale,
                                 length=length * scale, colour=_rgb(colour)) for c, length, colour in bars)
    ref = tuple(int(np.argmin(np.abs(centres - col(float(local[k:k + 2, 0].mean()))))) for k in (0, 2))
    frame = _frame_colour(lab, seen, band, centres, width_px, round(FRAME_STRIP / step))
    return Measurement(measured, pitch_px * step * scale, width_px * step * scale, _rgb(frame),
                       (ref[0], ref[1]), scale_from)


def combine(measurements: list[Measurement]) -> Measurement:
    """One measurement from several key-frames of the same instrument (different lights): the bar count most
    of them agree on, then the median of every size over those (a shadow shortens a bar in one light, not in
    all of them); the colours of the first."""
    if not measurements:
        raise CannotMeasure("no key-frame could be measured")
    counts = [len(m.bars) for m in measurements]
    count = max(set(counts), key=lambda n: (counts.count(n), n))
    agree = [m for m in measurements if len(m.bars) == count]
    first = agree[0]

    def median(values: list[float]) -> float:
        return float(np.median(values))

    bars = tuple(MeasuredBar(x=median([m.bars[i].x for m in agree]), width=median([m.bars[i].width for m in agree]),
                             length=median([m.bars[i].length for m in agree]), colour=first.bars[i].colour)
                 for i in range(count))
    return Measurement(bars, median([m.pitch for m in agree]), median([m.width for m in agree]), first.frame_colour,
                       first.reference, first.scale_from)
