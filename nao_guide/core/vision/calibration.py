"""Camera calibration: intrinsics and lens distortion, from checkerboard views or the thesis' measurements.

A calibration is written and read as OpenCV FileStorage YAML (DESIGN.md section 6) with the keys
`image_width`, `image_height`, `camera_matrix` and `distortion_coefficients`; `rms_px` and `views`
are written too when the calibration was measured here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.atomic import write_atomic_via_path
from nao_guide.core.camera import CameraModel
from nao_guide.core.tomlfile import FileProblem, read_text_file
from nao_guide.core.vision.calibration_yaml import read_calibration_yaml

MATCH_TOLERANCE = 0.01
"""Two calibrations agree when their focal lengths and principal points differ by less than this fraction."""
DISTORTION_TOLERANCE_PX = 2.0
"""... and their lens distortion moves no pixel of the image (but its outermost 5 %, where a calibration
extrapolates) by more than this, relative to each other."""
GRID_INSET = 0.05
SUBPIX_HALF_WINDOW = 8
"""cornerSubPix search window (pixels either side): squares are 25-45 px in a 640x480 view of the board."""
OUTLIER_VIEW_FACTOR = 3.0
OUTLIER_VIEW_MIN_PX = 0.5
"""A view whose reprojection error is above both OUTLIER_VIEW_FACTOR times the median view's and this is
left out of the calibration."""
MIN_VIEWS = 5
"""Fewest checkerboard views a calibration is computed from (OpenCV needs at least three; five give sane
distortion coefficients)."""


@dataclass(frozen=True)
class Calibration:
    """Pinhole intrinsics plus OpenCV's five distortion coefficients (k1 k2 p1 p2 k3) for one image size."""

    K: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    width: int = nm.IMAGE_WIDTH
    height: int = nm.IMAGE_HEIGHT
    name: str = ""
    """Where it came from ("thesis v5", a file name, "nominal"): for messages."""
    rms_px: float | None = None
    """Reprojection error of the checkerboard views it was measured from (None: not measured here)."""

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        d = np.asarray(self.distortion, dtype=np.float64).ravel()
        if d.size < 5:
            d = np.concatenate([d, np.zeros(5 - d.size)])
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "distortion", d[:5])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return (self.width, self.height)

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.distortion != 0.0))

    def camera_model(self) -> CameraModel:
        return CameraModel(K=self.K.copy(), distortion=self.distortion.copy(), width=self.width, height=self.height)

    def undistort(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of the real (distorted) image -> where an ideal pinhole camera with K would see them."""
        pts = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts.reshape(-1, 2).copy()
        return cv2.undistortPoints(pts, self.K, self.distortion, P=self.K).reshape(-1, 2)

    def distort(self, uv_ideal: np.ndarray) -> np.ndarray:
        """The inverse of `undistort`: ideal pinhole pixels -> pixels of the real image."""
        pts = np.asarray(uv_ideal, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts.copy()
        rays = np.column_stack([(pts[:, 0] - self.cx) / self.fx, (pts[:, 1] - self.cy) / self.fy, np.ones(len(pts))])
        uv, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), self.K, self.distortion)
        return uv.reshape(-1, 2)

    def mismatch(self, other: Calibration) -> str | None:
        """Why `other` describes a different camera (size, focal length, centre or distortion), or None."""
        if self.size != other.size:
            return f"image size {other.width}x{other.height} is not {self.width}x{self.height}"
        for label, a, b in (("fx", self.fx, other.fx), ("fy", self.fy, other.fy),
                            ("cx", self.cx, other.cx), ("cy", self.cy, other.cy)):
            if abs(a - b) > MATCH_TOLERANCE * abs(a):
                return f"{label} {b:.1f} differs from {a:.1f} by more than {MATCH_TOLERANCE:.0%}"
        shift = self._distortion_shift(other)
        if shift > DISTORTION_TOLERANCE_PX:
            return f"lens distortion differs (by up to {shift:.1f} px)"
        return None

    def _distortion_shift(self, other: Calibration) -> float:
        """Largest distance between where the two calibrations put the same ray, over a grid of the image."""
        iw, ih = GRID_INSET * self.width, GRID_INSET * self.height
        u, v = np.meshgrid(np.linspace(iw, self.width - 1 - iw, 9), np.linspace(ih, self.height - 1 - ih, 7))
        grid = np.column_stack([u.ravel(), v.ravel()])
        rays = cv2.undistortPoints(grid.reshape(-1, 1, 2), self.K, self.distortion).reshape(-1, 2)
        pts = np.column_stack([rays, np.ones(len(rays))])
        a, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.distortion)
        b, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, other.distortion)
        return float(np.max(np.linalg.norm(a.reshape(-1, 2) - b.reshape(-1, 2), axis=1)))

    def scaled(self, width: int, height: int) -> Calibration:
        """The same lens at another resolution of the same sensor (NAOqi's kQVGA, k4VGA, ...)."""
        sx, sy = width / self.width, height / self.height
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        return Calibration(K, self.distortion.copy(), width, height, f"{self.name} scaled to {width}x{height}")

    # --- JSON (inside key-frame sets) --------------------------------------------------------------------
    def to_json(self) -> dict[str, object]:
        return {
            "name": self.name,
            "image_size": [self.width, self.height],
            "camera_matrix": [[round(float(x), 6) for x in row] for row in self.K],
            "distortion_coefficients": [round(float(x), 8) for x in self.distortion],
        }

    @classmethod
    def from_json(cls, node: object) -> Calibration:
        """Raises ValueError with what is wrong (the caller adds the file)."""
        if not isinstance(node, dict):
            raise ValueError("'calibration' must be an object with image_size, camera_matrix and "
                             "distortion_coefficients")
        try:
            w, h = (int(x) for x in node["image_size"])
            K = np.array(node["camera_matrix"], dtype=np.float64)
            d = np.array(node.get("distortion_coefficients", [0, 0, 0, 0, 0]), dtype=np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"'calibration' needs image_size [w, h], camera_matrix 3x3 and "
                             f"distortion_coefficients (5 numbers): {exc}") from exc
        if K.shape != (3, 3) or d.size not in (4, 5, 8) or w <= 0 or h <= 0:
            raise ValueError("'calibration': camera_matrix must be 3x3, distortion_coefficients 5 numbers "
                             "and image_size two positive whole numbers")
        _check_intrinsics(K, w, h)
        return cls(K, d[:5], w, h, str(node.get("name", "")))


def _check_intrinsics(K: np.ndarray, w: int, h: int) -> None:
    if not (K[0, 0] > 0 and K[1, 1] > 0 and 0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
        raise ValueError(f"camera_matrix {K.tolist()} is not a camera's: focal lengths must be positive "
                         f"and the principal point inside the {w}x{h} image")


# --- defaults ----------------------------------------------------------------------------------------
def nominal_calibration() -> Calibration:
    """An ideal NAO bottom camera from the datasheet's field of view, without distortion (the simulation's
    camera when its scenario turns distortion off)."""
    return Calibration(nm.nominal_intrinsics(), np.zeros(5), name="nominal (datasheet field of view)")


def thesis_calibration(version: str) -> Calibration:
    """The thesis' measured intrinsics of its V5 or V6 robot (DESIGN.md section 4): the default for a real
    NAO whose camera has not been calibrated."""
    key = version.lower()
    if key not in nm.THESIS_CALIBRATIONS:
        raise ValueError(f"no thesis calibration for {version!r}: use one of {', '.join(nm.THESIS_CALIBRATIONS)}")
    c = nm.THESIS_CALIBRATIONS[key]
    return Calibration(c.matrix(), np.array(c.distortion), name=f"thesis {key.upper()}")


# --- FileStorage YAML ----------------------------------------------------------------------------------
def save_calibration(calibration: Calibration, path: Path | str, views: int | None = None) -> Path:
    """Write OpenCV FileStorage YAML atomically (temp file + rename)."""
    path = Path(path)

    def write(tmp: Path) -> None:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
        if not fs.isOpened():
            raise FileProblem(path, "cannot write the calibration here", fix="choose a folder you can write to")
        try:
            fs.write("image_width", calibration.width)
            fs.write("image_height", calibration.height)
            fs.write("camera_matrix", calibration.K)
            fs.write("distortion_coefficients", calibration.distortion.reshape(1, 5))
            if calibration.rms_px is not None:
                fs.write("rms_px", float(calibration.rms_px))
            if views is not None:
                fs.write("views", int(views))
            if calibration.name:
                fs.write("name", calibration.name)
        finally:
            fs.release()

    try:
        return write_atomic_via_path(path, write)
    except PermissionError as exc:
        raise FileProblem(path, "cannot write the calibration here", fix="choose a folder you can write to") from exc


def load_calibration(path: Path | str) -> Calibration:
    """Read a FileStorage YAML (or XML/JSON) calibration; a bad file raises FileProblem saying what to fix.
    YAML is read by calibration_yaml.py (OpenCV's YAML reader is not safe on a damaged file), XML and JSON
    by OpenCV."""
    path = Path(path)
    if not path.is_file():
        raise FileProblem(path, "no such calibration file", fix="give the file `nao-guide calibrate -o FILE` wrote")
    fields = _opencv_fields(path) if path.suffix.lower() in (".xml", ".json") else \
        read_calibration_yaml(read_text_file(path), path)
    K, d = fields.get("camera_matrix"), fields.get("distortion_coefficients")
    if not isinstance(K, np.ndarray) or K.shape != (3, 3):
        raise FileProblem(path, "'camera_matrix' is missing or not 3x3", fix="add camera_matrix as a 3x3 opencv-matrix")
    if not isinstance(d, np.ndarray) or d.size not in (4, 5, 8, 12, 14):
        raise FileProblem(path, "'distortion_coefficients' is missing or has the wrong length",
                          fix="add distortion_coefficients as 5 numbers (k1 k2 p1 p2 k3)")
    w, h = fields.get("image_width"), fields.get("image_height")
    if not isinstance(w, float) or not isinstance(h, float):
        raise FileProblem(path, "'image_width' / 'image_height' are missing or not numbers",
                          fix="add the image size the camera was calibrated at (640 and 480)")
    try:
        _check_intrinsics(K, int(w), int(h))
    except ValueError as exc:
        raise FileProblem(path, str(exc), fix="calibrate again with `nao-guide calibrate`") from exc
    name, rms = fields.get("name"), fields.get("rms_px")
    return Calibration(K.astype(np.float64), d.ravel()[:5].astype(np.float64), int(w), int(h),
                       str(name) if name not in (None, "") else path.name, rms if isinstance(rms, float) else None)


def _opencv_fields(path: Path) -> dict[str, float | str | np.ndarray]:
    """The calibration's fields as OpenCV's FileStorage reads them (XML, JSON)."""
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser reports bad syntax as either
        detail = str(exc.__cause__ or exc).strip().splitlines()[-1]
        raise FileProblem(path, f"not an OpenCV FileStorage file ({detail})",
                          fix="write it with `nao-guide calibrate -o FILE.yaml`") from exc
    try:
        if not fs.isOpened():
            raise FileProblem(path, "not an OpenCV FileStorage file", fix="write it with `nao-guide calibrate`")
        out: dict[str, float | str | np.ndarray] = {}
        for key in ("camera_matrix", "distortion_coefficients"):
            m = fs.getNode(key).mat()
            if m is not None:
                out[key] = np.asarray(m, np.float64)
        for key in ("image_width", "image_height", "rms_px"):
            if not fs.getNode(key).empty():
                out[key] = float(fs.getNode(key).real())
        if not fs.getNode("name").empty():
            out["name"] = fs.getNode("name").string()
        return out
    finally:
        fs.release()


# --- from checkerboard views ---------------------------------------------------------------------------------
def board_points(inner_corners: tuple[int, int], square: float) -> np.ndarray:
    """The board's inner corners in its own plane (z = 0), metres, in OpenCV's corner order."""
    cols, rows = inner_corners
    grid = np.zeros((rows * cols, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return grid


def find_board(bgr_or_gray: np.ndarray, inner_corners: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners (N, 2) of a checkerboard in the image, or None when it is not fully seen.

    OpenCV's classic detector refined with cornerSubPix comes first: measured on rendered boards it is the
    least biased (fx within 0.1 %, against 0.5 % for findChessboardCornersSB); SB is the fallback when the
    classic detector misses the board."""
    gray = bgr_or_gray if bgr_or_gray.ndim == 2 else cv2.cvtColor(bgr_or_gray, cv2.COLOR_BGR2GRAY)
    found, corners = cv2.findChessboardCorners(gray, inner_corners, flags=cv2.CALIB_CB_ADAPTIVE_THRESH
                                               | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if found:
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
        corners = cv2.cornerSubPix(gray, corners, (SUBPIX_HALF_WINDOW, SUBPIX_HALF_WINDOW), (-1, -1), criteria)
        return np.asarray(corners, np.float64).reshape(-1, 2)
    found, corners = cv2.findChessboardCornersSB(gray, inner_corners, flags=cv2.CALIB_CB_NORMALIZE_IMAGE
                                                 | cv2.CALIB_CB_ACCURACY)
    return np.asarray(corners, np.float64).reshape(-1, 2) if found else None


@dataclass(frozen=True)
class CalibrationResult:
    calibration: Calibration
    rms_px: float
    per_view_rms_px: tuple[float, ...]
    views: int


def calibrate(views: Sequence[np.ndarray], inner_corners: tuple[int, int], square: float,
              image_size: tuple[int, int], name: str = "calibrated") -> CalibrationResult:
    """Intrinsics and five distortion coefficients from the corners of several checkerboard views.

    A view that fits much worse than the others (a corner found on the wrong square, a board bent in the
    hand) is left out and the calibration computed again, as long as MIN_VIEWS remain.
    Raises ValueError with what to do when there are too few views."""
    if len(views) < MIN_VIEWS:
        raise ValueError(f"only {len(views)} checkerboard views were usable, {MIN_VIEWS} are needed: show the "
                         f"whole board, at different angles and in different parts of the image")
    kept = list(views)
    calibration, per_view = _calibrate_once(kept, inner_corners, square, image_size, name)
    while len(kept) > MIN_VIEWS:
        worst = int(np.argmax(per_view))
        limit = max(OUTLIER_VIEW_FACTOR * float(np.median(per_view)), OUTLIER_VIEW_MIN_PX)
        if per_view[worst] <= limit:
            break
        kept.pop(worst)
        calibration, per_view = _calibrate_once(kept, inner_corners, square, image_size, name)
    assert calibration.rms_px is not None
    return CalibrationResult(calibration, calibration.rms_px, tuple(per_view), len(kept))


def _calibrate_once(views: Sequence[np.ndarray], inner_corners: tuple[int, int], square: float,
                    image_size: tuple[int, int], name: str) -> tuple[Calibration, list[float]]:
    obj = board_points(inner_corners, square)
    object_points = [obj for _ in views]
    image_points = [np.asarray(v, np.float32).reshape(-1, 1, 2) for v in views]
    w, h = image_size
    f0 = max(w, h)
    K0 = np.array([[f0, 0.0, w / 2], [0.0, f0, h / 2], [0.0, 0.0, 1.0]])
    rms, K, d, rvecs, tvecs = cv2.calibrateCamera(object_points, image_points, (w, h), K0, np.zeros(5),
                                                  flags=cv2.CALIB_USE_INTRINSIC_GUESS)
    per_view = []
    for rv, tv, pts in zip(rvecs, tvecs, image_points, strict=True):
        proj, _ = cv2.projectPoints(obj, rv, tv, K, d)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pts.reshape(-1, 2)) ** 2, axis=1)))))
    return Calibration(K, d.ravel()[:5], w, h, name, float(rms)), per_view


def field_of_view_deg(calibration: Calibration) -> tuple[float, float]:
    """Horizontal and vertical field of view of the pinhole part, degrees (for people)."""
    return (math.degrees(2 * math.atan(calibration.width / 2 / calibration.fx)),
            math.degrees(2 * math.atan(calibration.height / 2 / calibration.fy)))
