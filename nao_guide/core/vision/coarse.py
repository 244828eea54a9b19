"""The coarse detector: the row of coloured bars, found by their colours, wherever the instrument lies.

Key-frame features stop matching once the instrument lies farther, turned or to a side of where the robot
plays it (a visitor's first put-down, 26-36 cm away and up to 25 degrees turned: the fine detector found a
quarter of them in bench vision's lab conditions). What stays recognisable at any distance and turn is the
bars' colours in their order. Each bar's colour is learnt from the key-frames (what this camera saw in the
lights it was shown, not the instrument file's paint), the frame is cut into blobs of those colours, and a
RANSAC over pairs of blobs taken for pairs of bars finds the plane pose that puts the most bars of the
right colour onto blobs of their size. Good to millimetres: enough to guide a visitor and to know where to
look; the fine detector takes over as the instrument comes near.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.core.instrument import Instrument
from nao_guide.core.vision import plane
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.pose import PlanePose, pose_from_plane_points

HUE_RANGE = 180
"""OpenCV's hue scale (0-179 for 8-bit images)."""
MODE_WINDOW = 12
"""A bar's hue in one key-frame: the circular mean of its pixels within this of their most common hue."""
TOP_HYPOTHESES = 5
"""The poses with the most bars that some blob could be, given each bar its own blob."""
SEED = 0xC0A25E
"""The RANSAC's random stream (the same frame always gives the same answer)."""


@dataclass(frozen=True)
class CoarseConfig:
    """How blobs are cut out and how many bars make a sighting. Hue in OpenCV units (half degrees)."""

    hue_tolerance: float = 8.0
    """A pixel is of a colour within this hue of the key-frames' (plus their own spread) ..."""
    saturation_share: float = 0.7
    """... and at least this share of the key-frames' saturation for it (the wooden table is an orange a
    little less saturated than the yellow and red bars)."""
    min_value: int = 35
    """Darker pixels have no hue to speak of."""
    top_share: float = 0.8
    """A blob's shape is taken from its pixels at least this bright against its median: a bar's top face,
    not the darker side face of the same paint that shows below it (which made the bars look longer, nearer
    by 4-11 mm)."""
    min_area_px: int = 25
    """Smaller blobs are noise, or a bar mostly hidden."""
    min_bars: int = 6
    """A sighting explains at least this many bars ..."""
    min_colours: int = 4
    """... of at least this many colours (one colour repeated is not a metallophone)."""
    centre_share: float = 0.35
    """A bar's blob lies within this share of the bars' spacing (in the image) of where the pose puts it."""
    area_range: tuple[float, float] = (0.3, 1.8)
    """A blob's area against its bar's projected top face."""
    hypotheses: int = 600
    """Pairs of blobs tried as pairs of bars (RANSAC) ..."""
    max_blobs: int = 36
    """... among the largest this many blobs: in a grainy frame hundreds of specks pass the colour test, and
    600 pairs drawn among them seldom hit two bars (bench search, a drop-off under the south lamp: 488 blobs,
    every look failed)."""
    inlier_px: float = 4.0
    """The pose is refined on the blobs' centres and ends within this many pixels of it ..."""
    max_rms_px: float = 3.0
    """... and refused when they sit farther from it than this on average."""


DEFAULT_COARSE = CoarseConfig()


@dataclass(frozen=True)
class BarColour:
    """One colour of the bars as the key-frames show it, and the bars painted with it."""

    hue: float
    spread: float
    """How far the key-frames' hues for it lie from `hue` (the lights' tints)."""
    saturation: float
    bars: tuple[int, ...]


@dataclass(frozen=True)
class Blob:
    """A patch of one bar colour (distorted pixels): its centroid, the centroids of its halves across its
    long axis (the far one up the image), its area."""

    colour: int
    centre: np.ndarray
    far: np.ndarray
    near: np.ndarray
    area: float


@dataclass(frozen=True)
class CoarseSighting:
    """The bars found by colour, and the pose they make."""

    pose: PlanePose
    bars: tuple[int, ...]
    """The bars a blob was found for."""
    colours: int


def hue_distance(a: np.ndarray | float, b: float) -> np.ndarray:
    """Distance between hues on the circle (red sits at both ends of the scale)."""
    d = np.abs(np.asarray(a, np.float64) - b) % HUE_RANGE
    return np.minimum(d, HUE_RANGE - d)


def _circular_mean(hues: np.ndarray) -> float:
    angle = np.asarray(hues, np.float64) * (2 * np.pi / HUE_RANGE)
    return float(np.arctan2(np.sin(angle).mean(), np.cos(angle).mean()) * HUE_RANGE / (2 * np.pi)) % HUE_RANGE


def dominant_hue(hues: np.ndarray) -> float:
    """The hue of a patch: the circular mean of the pixels near its most common hue (letters, pins and
    glare on a bar are few and far from it)."""
    counts = np.bincount(np.asarray(hues, np.int64) % HUE_RANGE, minlength=HUE_RANGE).astype(np.float64)
    window = np.ones(2 * 3 + 1)
    smooth = np.convolve(np.concatenate([counts[-3:], counts, counts[:3]]), window, "valid")
    mode = float(np.argmax(smooth))
    near = hues[hue_distance(hues, mode) <= MODE_WINDOW]
    return _circular_mean(near) if len(near) else mode


def learn_bar_colours(images: Sequence[tuple[np.ndarray, np.ndarray, Calibration]], instrument: Instrument,
                      config: CoarseConfig = DEFAULT_COARSE) -> list[BarColour]:
    """Each bar's hue and saturation from key-frames (bgr, annotated corners in distorted pixels, their
    calibration); bars whose hues lie within the tolerance of each other share one colour."""
    hues: dict[int, list[float]] = {b.index: [] for b in instrument.bars}
    sats: dict[int, list[float]] = {b.index: [] for b in instrument.bars}
    for bgr, corners, cal in images:
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        H = plane.homography_from_corners(instrument, cal.undistort(corners))
        for bar, poly in zip(instrument.bars, plane.bar_polygons(instrument), strict=True):
            px = cal.distort(plane.apply_homography(H, _inset(poly)))
            mask = np.zeros(bgr.shape[:2], np.uint8)
            cv2.fillConvexPoly(mask, np.round(px).astype(np.int32), 255)
            pixels = hsv[mask > 0]
            pixels = pixels[pixels[:, 2] >= config.min_value]
            if len(pixels) < config.min_area_px:
                continue
            hues[bar.index].append(dominant_hue(pixels[:, 0]))
            sats[bar.index].append(float(np.median(pixels[:, 1])))
    colours: list[BarColour] = []
    for bar in instrument.bars:
        if not hues[bar.index]:
            continue
        hue = _circular_mean(np.array(hues[bar.index]))
        spread = float(np.max(hue_distance(np.array(hues[bar.index]), hue)))
        sat = float(np.median(sats[bar.index]))
        same = next((k for k, c in enumerate(colours) if hue_distance(c.hue, hue) <= config.hue_tolerance), None)
        if same is None:
            colours.append(BarColour(hue, spread, sat, (bar.index,)))
        else:
            c = colours[same]
            colours[same] = BarColour(c.hue, max(c.spread, spread, float(hue_distance(c.hue, hue))),
                                      min(c.saturation, sat), (*c.bars, bar.index))
    return colours


def _inset(poly: np.ndarray, share: float = 0.25) -> np.ndarray:
    """The polygon shrunk toward its centre by `share` (away from the bar's edges and the frame's shadow)."""
    centre = poly.mean(axis=0)
    return centre + (poly - centre) * (1.0 - share)


def find_blobs(bgr: np.ndarray, colours: Sequence[BarColour], config: CoarseConfig = DEFAULT_COARSE) -> list[Blob]:
    """The patches of each bar colour large enough to be a bar."""
    hsv = cv2.cvtColor(cv2.GaussianBlur(bgr, (3, 3), 0), cv2.COLOR_BGR2HSV)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    kernel = np.ones((3, 3), np.uint8)
    blobs: list[Blob] = []
    for k, colour in enumerate(colours):
        near = hue_distance(hue, colour.hue) <= config.hue_tolerance + colour.spread
        mask = (near & (sat >= config.saturation_share * colour.saturation) & (val >= config.min_value))
        mask8 = cv2.morphologyEx(cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, kernel),
                                 cv2.MORPH_OPEN, kernel)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask8, connectivity=8)
        for label in range(1, count):
            area = float(stats[label, cv2.CC_STAT_AREA])
            if area < config.min_area_px:
                continue
            x, y, w, h = (int(stats[label, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                          cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
            ys, xs = np.nonzero(labels[y:y + h, x:x + w] == label)
            ys, xs = ys + y, xs + x
            lit = val[ys, xs] >= config.top_share * np.median(val[ys, xs])
            blobs.append(_blob(k, np.column_stack([xs[lit], ys[lit]]).astype(np.float64), area))
    return blobs


def _blob(colour: int, pixels: np.ndarray, area: float) -> Blob:
    """A blob from its pixels (N, 2) and its whole area: its axis from their spread, its far and near halves'
    centres."""
    centre = pixels.mean(axis=0)
    vectors = np.linalg.eigh(np.cov(pixels.T))[1]
    axis = vectors[:, 1] if vectors[1, 1] <= 0 else -vectors[:, 1]  # up the image: toward the bar's far end
    along = (pixels - centre) @ axis
    far, near = pixels[along > 0], pixels[along <= 0]
    if not len(far) or not len(near):
        return Blob(colour, centre, centre, centre, area)
    return Blob(colour, centre, far.mean(axis=0), near.mean(axis=0), area)


def _bar_points(instrument: Instrument, bar: int) -> np.ndarray:
    """A bar's centre and the centres of its far and near halves on the plane (3, 2): where a blob's are."""
    b = instrument.bars[bar]
    return np.array([[b.x, 0.0], [b.x, b.length / 4], [b.x, -b.length / 4]])


def _blob_points(blob: Blob) -> np.ndarray:
    return np.vstack([blob.centre, blob.far, blob.near])


def _assigned(distances: np.ndarray) -> dict[int, int]:
    """bar -> blob from one pose's blob-to-bar distances (blobs, bars; inf where a blob cannot be that bar):
    the bars nearest to a blob first, one blob each."""
    d = distances.copy()
    out: dict[int, int] = {}
    for bar in np.argsort(d.min(axis=0)):
        j = int(np.argmin(d[:, bar]))
        if np.isfinite(d[j, bar]):
            out[int(bar)] = j
            d[j, :] = np.inf
    return out


@dataclass(frozen=True)
class _Blobs:
    """The blobs and the bars, as arrays for testing many poses."""

    centres: np.ndarray
    """Blob centroids, ideal pixels (B, 2)."""
    areas: np.ndarray
    same_colour: np.ndarray
    """(B, bars): whether the blob has the bar's colour."""
    bar_xy: np.ndarray
    polygons: np.ndarray
    """The bars' top faces on the plane (bars, 4, 2)."""


def _arrays(blobs: Sequence[Blob], centres_ideal: np.ndarray, colour_of: dict[int, int],
            instrument: Instrument) -> _Blobs:
    """The blobs (their centroids in ideal pixels) and the bars as arrays."""
    return _Blobs(centres_ideal, np.array([b.area for b in blobs]),
                  np.array([[colour_of.get(bar.index) == b.colour for bar in instrument.bars] for b in blobs]),
                  np.array([[bar.x, 0.0] for bar in instrument.bars]), np.array(plane.bar_polygons(instrument)))


def _pairs(candidates: Sequence[tuple[int, int]], count: int) -> list[tuple[int, int, int, int]]:
    """Up to `count` distinct pairs of (blob, bar) candidates, two blobs for two bars: all of them when there
    are few, else a seeded random draw (the same frame always gives the same answer)."""
    n = len(candidates)
    every = [(i, k) for i in range(n) for k in range(i + 1, n)]
    if len(every) > count:
        rng = np.random.default_rng(SEED)
        every = [every[i] for i in rng.choice(len(every), count, replace=False)]
    return [(*candidates[i], *candidates[k]) for i, k in every
            if candidates[i][0] != candidates[k][0] and candidates[i][1] != candidates[k][1]]


def homographies_dlt(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares plane homographies (N, 3, 3) mapping src (N, P, 2) onto dst (N, P, 2), P >= 4: the direct
    linear transform on points normalised to unit spread, all at once."""
    def normaliser(points: np.ndarray) -> np.ndarray:
        mean = points.mean(axis=1)
        scale = np.sqrt(2.0) / np.maximum(np.linalg.norm(points - mean[:, None], axis=2).mean(axis=1), 1e-12)
        T = np.zeros((len(points), 3, 3))
        T[:, 0, 0] = T[:, 1, 1] = scale
        T[:, :2, 2] = -mean * scale[:, None]
        T[:, 2, 2] = 1.0
        return T

    Ts, Td = normaliser(src), normaliser(dst)
    s = np.einsum("nij,npj->npi", Ts[:, :2, :2], src) + Ts[:, None, :2, 2]
    d = np.einsum("nij,npj->npi", Td[:, :2, :2], dst) + Td[:, None, :2, 2]
    x, y, u, v = s[..., 0], s[..., 1], d[..., 0], d[..., 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    rows_u = np.stack([-x, -y, -one, zero, zero, zero, u * x, u * y, u], axis=-1)
    rows_v = np.stack([zero, zero, zero, -x, -y, -one, v * x, v * y, v], axis=-1)
    A = np.concatenate([rows_u, rows_v], axis=1)
    Hn = np.linalg.svd(A)[2][:, -1].reshape(-1, 3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[:, 2:3, 2:3]


def _distances(homographies: np.ndarray, blobs: _Blobs, config: CoarseConfig) -> np.ndarray:
    """For each plane homography (N, 3, 3), how far each blob lies from where it puts each bar (N, blobs,
    bars; pixels), inf where the blob's colour or size is not the bar's or it lies too far to be it."""
    def through(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
        p = np.einsum("nij,kj->nki", H[:, :, :2], xy) + H[:, None, :, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            return p[..., :2] / p[..., 2:3]

    centres = through(homographies, blobs.bar_xy)  # (N, bars, 2)
    corners = through(homographies, blobs.polygons.reshape(-1, 2)).reshape(len(homographies), -1, 4, 2)
    x, y = corners[..., 0], corners[..., 1]
    areas = 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=2) - np.roll(x, -1, axis=2) * y, axis=2))
    spacing = np.median(np.linalg.norm(np.diff(centres, axis=1), axis=2), axis=1)
    with np.errstate(invalid="ignore"):
        d = np.linalg.norm(blobs.centres[None, :, None, :] - centres[:, None, :, :], axis=3)
        lo, hi = config.area_range
        a = blobs.areas[None, :, None]
        ok = (blobs.same_colour[None] & (d < config.centre_share * spacing[:, None, None])
              & (a >= lo * areas[:, None, :]) & (a <= hi * areas[:, None, :]))
    return np.where(ok, d, np.inf)


def find_bars(bgr: np.ndarray, calibration: Calibration, instrument: Instrument, colours: Sequence[BarColour],
              config: CoarseConfig = DEFAULT_COARSE) -> CoarseSighting | None:
    """The instrument's pose in the camera from its bars' colours, or None when too few bars are seen."""
    blobs = sorted(find_blobs(bgr, colours, config), key=lambda b: -b.area)[:config.max_blobs]
    colour_of = {bar: k for k, c in enumerate(colours) for bar in c.bars}
    candidates = [(j, bar) for j, blob in enumerate(blobs) for bar in colours[blob.colour].bars]
    if len(blobs) < config.min_bars or len(candidates) < 2:
        return None
    ideal = [calibration.undistort(_blob_points(b)) for b in blobs]
    arrays = _arrays(blobs, np.array([p[0] for p in ideal]), colour_of, instrument)
    pairs = _pairs(candidates, config.hypotheses)
    if not len(pairs):
        return None
    src = np.stack([np.vstack([_bar_points(instrument, b1), _bar_points(instrument, b2)]) for _, b1, _, b2 in pairs])
    dst = np.stack([np.vstack([ideal[j1], ideal[j2]]) for j1, _, j2, _ in pairs])
    homographies = homographies_dlt(src, dst)
    distances = _distances(homographies, arrays, config)
    counts = np.isfinite(distances).any(axis=1).sum(axis=1)  # bars with a blob that could be them
    best: dict[int, int] = {}
    for k in np.argsort(-counts, kind="stable")[:TOP_HYPOTHESES]:
        found = _assigned(distances[k])
        if len(found) > len(best):
            best = found
    if len(best) < config.min_bars or len({colour_of[b] for b in best}) < config.min_colours:
        return None
    bars = sorted(best)
    xy = np.vstack([_bar_points(instrument, b) for b in bars])
    px = np.vstack([_blob_points(blobs[best[b]]) for b in bars])
    pose = pose_from_plane_points(xy, px, calibration, config.inlier_px)
    if pose is None or pose.rms_px > config.max_rms_px:
        return None
    return CoarseSighting(pose, tuple(bars), len({colour_of[b] for b in bars}))


def bars_in_colour(bgr: np.ndarray, calibration: Calibration, instrument: Instrument,
                   colours: Sequence[BarColour], T_camera_instrument: np.ndarray,
                   config: CoarseConfig = DEFAULT_COARSE) -> tuple[int, int]:
    """(bars a blob of their colour and size lies on where the pose puts them, bars the pose puts in the
    image): a check of a pose found otherwise. A pose shifted by seven bars, which the two octaves' look-alike
    bars can give the key-frames, puts five bars where no bar is."""
    T = T_camera_instrument
    H = calibration.K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]])
    H = H / H[2, 2]
    xy = np.array([[bar.x, 0.0] for bar in instrument.bars])
    centres = plane.apply_homography(H, xy)
    w, h = calibration.size
    inside = int(np.sum((centres[:, 0] >= 0) & (centres[:, 0] < w) & (centres[:, 1] >= 0) & (centres[:, 1] < h)))
    blobs = find_blobs(bgr, colours, config)
    if not blobs:
        return 0, inside
    colour_of = {bar: k for k, c in enumerate(colours) for bar in c.bars}
    arrays = _arrays(blobs, calibration.undistort(np.array([b.centre for b in blobs])), colour_of, instrument)
    return len(_assigned(_distances(H[None], arrays, config)[0])), inside


__all__ = ["DEFAULT_COARSE", "BarColour", "Blob", "CoarseConfig", "CoarseSighting", "bars_in_colour", "dominant_hue",
           "find_bars", "find_blobs", "hue_distance", "learn_bar_colours"]
