"""Key-frame sets (DESIGN.md section 6): a folder of bottom-camera PNGs plus one `keyframes.json`.

The JSON lists, per image, the four corner key-points in pixels of that image (the outer corners of the two
red E bars, in the order far-left, near-left, far-right, near-right, as `Instrument.corners`), the lighting it
was taken in and where it came from; and, once for the set, the camera calibration the images were taken with::

    {
      "format": "nao-guide key-frames 1",
      "instrument": "Twelve-bar diatonic metallophone",
      "instrument_geometry": "dbc5ffaa2318be0a",
      "calibration": {"name": "...", "image_size": [640, 480], "camera_matrix": [[...]],
                      "distortion_coefficients": [k1, k2, p1, p2, k3]},
      "keyframes": [
        {"image": "overhead.png", "lighting": "overhead", "source": "simulation",
         "corners": [[129.1, 241.4], [58.1, 409.1], [518.6, 259.1], [569.1, 378.8]]}
      ]
    }

An entry may also say where the robot was when it took the picture (`camera_pose`, the camera in the torso
frame, and `torso_tilt_deg`, the inertial unit's roll and pitch: core/vision/keyframe_pose.py); measuring a
new instrument from it needs them.

A set is of one instrument: `instrument_geometry` is that instrument's `Instrument.geometry_id`, and a set is
refused for any other (`instrument_problem`). Without `--keyframes`, an instrument's set is the one named
after its file (`default_set_name`).

Sets are found by path or by name: `./keyframes/NAME`, then the user's data folder
(`$XDG_DATA_HOME/nao-guide/keyframes/NAME`), then the sets shipped in the package (`default`). Shipped sets
are never written to.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from nao_guide.core.atomic import write_bytes_atomic, write_text_atomic
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.stance import Tilt
from nao_guide.core.tomlfile import FileProblem, read_text_file
from nao_guide.core.vision import plane
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.keyframe_pose import TakenFrom, parse_taken_from
from nao_guide.core.vision.pose import pose_from_keypoints

FORMAT = "nao-guide key-frames 1"
INDEX_FILE = "keyframes.json"
DEFAULT_SET = "default"
CORNER_ORDER = ("far-left", "near-left", "far-right", "near-right")
SOURCES = ("simulation", "annotated", "auto")
FIT_TOLERANCE_PX = 3.0
"""The corners must fit the instrument's real shape (a pose through them) within this, pixels."""
MIN_BAR_FEATURES = 40
"""A key-frame with fewer features than this on the bars will rarely match anything."""
DATA_ENV = "XDG_DATA_HOME"


@dataclass(frozen=True)
class KeyFrame:
    """One reference image of the instrument."""

    image: str
    """File name inside the set's folder."""
    lighting: str
    corners: np.ndarray
    """(4, 2) pixels of the distorted (real) image: far-left, near-left, far-right, near-right."""
    source: str = "annotated"
    T_torso_camera: np.ndarray | None = None
    """Where the camera was (torso frame) when it was taken, if known."""
    added: str = ""
    """ISO time it was added (self-added key-frames)."""
    torso_tilt: Tilt | None = None
    """The inertial unit's torso angles when it was taken (core/stance.py), if known."""

    def to_json(self) -> dict[str, object]:
        node: dict[str, object] = {"image": self.image, "lighting": self.lighting, "source": self.source,
                                   "corners": [[round(float(u), 3), round(float(v), 3)] for u, v in self.corners]}
        node.update(TakenFrom(self.T_torso_camera, self.torso_tilt).to_json())
        if self.added:
            node["added"] = self.added
        return node


@dataclass
class KeyFrameSet:
    folder: Path
    calibration: Calibration
    frames: list[KeyFrame] = field(default_factory=list)
    instrument_name: str = ""
    instrument_geometry: str = ""
    """The `geometry_id` of the instrument the images show ("" in sets made before it was recorded)."""

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def index_path(self) -> Path:
        return self.folder / INDEX_FILE

    def image_path(self, frame: KeyFrame) -> Path:
        return self.folder / frame.image

    def read_image(self, frame: KeyFrame) -> np.ndarray:
        path = self.image_path(frame)
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise FileProblem(path, "cannot read this image", fix="replace it with a PNG from the bottom camera")
        return img

    def __iter__(self) -> Iterator[KeyFrame]:
        return iter(self.frames)

    def __len__(self) -> int:
        return len(self.frames)

    def to_json(self) -> dict[str, object]:
        node: dict[str, object] = {"format": FORMAT, "instrument": self.instrument_name}
        if self.instrument_geometry:
            node["instrument_geometry"] = self.instrument_geometry
        return node | {"corner_order": list(CORNER_ORDER), "calibration": self.calibration.to_json(),
                       "keyframes": [f.to_json() for f in self.frames]}

    def only(self, *images: str) -> KeyFrameSet:
        """The same set restricted to some images (e.g. one key-frame, as in the thesis' baseline)."""
        frames = [f for f in self.frames if f.image in images or f.lighting in images]
        if not frames:
            raise ValueError(f"no key-frame {', '.join(images)} in {self.folder}; it has "
                             f"{', '.join(f.lighting for f in self.frames)}")
        return replace(self, frames=frames)


# --- where sets live ------------------------------------------------------------------------------------
def shipped_root() -> Path:
    """The folder of the key-frame sets installed with the package."""
    return Path(str(resources.files("nao_guide.data") / "keyframes"))


def user_root() -> Path:
    base = os.environ.get(DATA_ENV)
    return (Path(base) if base else Path.home() / ".local" / "share") / "nao-guide" / "keyframes"


def is_shipped(folder: Path) -> bool:
    try:
        Path(folder).resolve().relative_to(shipped_root().resolve())
    except ValueError:
        return False
    return True


def default_set_name(instrument: Instrument) -> str:
    """The set used for an instrument when none is named: the shipped one for the shipped instrument, else
    the set named after the instrument's file (`keyframes capture --instrument FILE` writes it there)."""
    return DEFAULT_SET if instrument.geometry_id == load_instrument().geometry_id else instrument.key


def _candidates(name_or_path: str | Path) -> list[Path]:
    p = Path(name_or_path)
    return [p] if (p.is_absolute() or len(p.parts) > 1) else [p, Path("keyframes") / p, user_root() / p,
                                                               shipped_root() / p]


def has_keyframe_set(name_or_path: str | Path) -> bool:
    """Whether `find_keyframe_set` finds a set by this name or path."""
    return any((c / INDEX_FILE).is_file() for c in _candidates(name_or_path))


def find_keyframe_set(name_or_path: str | Path = DEFAULT_SET) -> Path:
    """The folder of a set given by path or by name (see the module's docstring for the search order)."""
    p = Path(name_or_path)
    candidates = _candidates(p)
    for c in candidates:
        if (c / INDEX_FILE).is_file():
            return c
    known = sorted({c.parent.name for root in (Path("keyframes"), user_root(), shipped_root()) if root.is_dir()
                    for c in root.glob(f"*/{INDEX_FILE}")})
    raise FileProblem(p, f"no key-frame set here (looked for {INDEX_FILE} in "
                      f"{', '.join(str(c) for c in candidates)})",
                      fix=f"capture one with `nao-guide keyframes capture --set {p.name}`"
                      + (f", or use one of: {', '.join(known)}" if known else ""))


# --- reading ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Problem:
    """One thing wrong with a key-frame set, with where and what to do."""

    path: Path
    message: str
    fix: str = ""
    line: int | None = None
    severity: str = "error"

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line else str(self.path)
        tag = "" if self.severity == "error" else f"{self.severity}: "
        return f"{where}: {tag}{self.message}" + (f" -- {self.fix}" if self.fix else "")

    def exception(self) -> FileProblem:
        return FileProblem(self.path, self.message, self.line, self.fix)


def _line_of(text: str, needle: str) -> int | None:
    for number, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return number
    return None


def _entry_line(text: str, image: str) -> int | None:
    return _line_of(text, f'"{image}"') if image else None


def _parse(folder: Path) -> tuple[KeyFrameSet | None, list[Problem], str]:
    """Read the index; structural problems (file missing, bad JSON, bad entries) are returned, not raised."""
    index = folder / INDEX_FILE
    problems: list[Problem] = []
    if not folder.is_dir():
        return None, [Problem(folder, "no such folder", "give the folder of a key-frame set, or a set's name")], ""
    if not index.is_file():
        return None, [Problem(index, "missing", f"a key-frame set needs {INDEX_FILE} beside its images: capture "
                              f"with `nao-guide keyframes capture` or mark images with `keyframes annotate`")], ""
    try:
        text = read_text_file(index)
    except FileProblem as exc:
        return None, [Problem(index, exc.message, exc.fix, exc.line)], ""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        return None, [Problem(index, f"not valid JSON ({exc.msg})", "fix the syntax", exc.lineno)], text
    if not isinstance(data, dict):
        return None, [Problem(index, "must hold one JSON object", f'start it with {{"format": "{FORMAT}", ...')], text
    if data.get("format") != FORMAT:
        problems.append(Problem(index, f"'format' is {data.get('format')!r}", f'write "format": "{FORMAT}"',
                                _line_of(text, '"format"'), "warning"))
    try:
        calibration = Calibration.from_json(data.get("calibration"))
    except ValueError as exc:
        return None, [Problem(index, str(exc), "write the calibration the images were taken with "
                              "(`nao-guide calibrate` writes one)", _line_of(text, '"calibration"'))], text
    entries = data.get("keyframes")
    if not isinstance(entries, list) or not entries:
        return None, [Problem(index, "'keyframes' must list at least one key-frame",
                              'add entries like {"image": "x.png", "lighting": "overhead", "corners": [...]}',
                              _line_of(text, '"keyframes"'))], text
    frames: list[KeyFrame] = []
    seen: set[str] = set()
    for i, node in enumerate(entries):
        frame, problem = _entry(index, text, i, node, seen)
        if problem:
            problems.append(problem)
        if frame is not None:
            frames.append(frame)
            seen.add(frame.image)
    return KeyFrameSet(folder, calibration, frames, str(data.get("instrument", "")),
                       str(data.get("instrument_geometry", ""))), problems, text


def _entry(index: Path, text: str, i: int, node: object, seen: set[str]) -> tuple[KeyFrame | None, Problem | None]:
    label = f"key-frame {i + 1}"
    if not isinstance(node, dict):
        return None, Problem(index, f"{label} is not an object", '{"image": ..., "lighting": ..., "corners": ...}')
    image = node.get("image")
    line = _entry_line(text, str(image)) if isinstance(image, str) else None
    if not isinstance(image, str) or not image or Path(image).name != image:
        return None, Problem(index, f"{label}: 'image' must be a file name in the set's folder, not {image!r}",
                             'write "image": "name.png"', line)
    if image in seen:
        return None, Problem(index, f"{label}: {image} is listed twice", "remove one of the two entries", line)
    lighting = node.get("lighting")
    if not isinstance(lighting, str) or not lighting.strip():
        return None, Problem(index, f"{label} ({image}): 'lighting' is missing",
                             'say what light it was taken in, e.g. "lighting": "north_daylight"', line)
    corners = node.get("corners")
    try:
        c = np.array(corners, np.float64)
    except (TypeError, ValueError):
        c = np.zeros(0)
    if c.shape != (4, 2) or not np.all(np.isfinite(c)):
        return None, Problem(index, f"{label} ({image}): 'corners' must be four [u, v] pixel positions",
                             f"mark them with `nao-guide keyframes annotate {image}` ({', '.join(CORNER_ORDER)})",
                             line)
    source = node.get("source", "annotated")
    if source not in SOURCES:
        return None, Problem(index, f"{label} ({image}): 'source' {source!r} is not one of {', '.join(SOURCES)}",
                             'write "source": "annotated"', line)
    taken, wrong = parse_taken_from(node)
    if wrong:
        return None, Problem(index, f"{label} ({image}): {wrong}", "or leave it out", line)
    return KeyFrame(image, lighting.strip(), c, str(source), taken.T_torso_camera, str(node.get("added", "")),
                    taken.torso_tilt), None


def instrument_problem(kset: KeyFrameSet, instrument: Instrument, text: str = "") -> Problem | None:
    """Why `kset` cannot be used to find `instrument` (it shows another one), or None. A set that records
    no geometry is judged by the instrument's name."""
    if kset.instrument_geometry:
        same = kset.instrument_geometry == instrument.geometry_id
    else:
        same = not kset.instrument_name or kset.instrument_name == instrument.name
    if same:
        return None
    theirs = f"'{kset.instrument_name}'"
    if kset.instrument_geometry:
        theirs += f" (geometry {kset.instrument_geometry})"
    return Problem(kset.index_path, f"this set was taken of {theirs}, not of '{instrument.name}' (geometry "
                   f"{instrument.geometry_id}, {instrument.source})",
                   f"capture a set of this instrument with `nao-guide keyframes capture --instrument "
                   f"{instrument.source} --set {instrument.key}` and use it (--keyframes {instrument.key}), or "
                   f"choose the instrument this set shows", _line_of(text, '"instrument"'))


def load_keyframe_set(name_or_path: str | Path = DEFAULT_SET, instrument: Instrument | None = None) -> KeyFrameSet:
    """Read a set; the first error raises FileProblem naming the file, the line and the fix. With
    `instrument`, a set of another instrument is refused."""
    folder = find_keyframe_set(name_or_path)
    kset, problems, text = _parse(folder)
    wrong = instrument_problem(kset, instrument, text) if kset is not None and instrument is not None else None
    errors = [p for p in problems if p.severity == "error"] + ([wrong] if wrong else [])
    if errors:
        raise errors[0].exception()
    assert kset is not None
    for f in kset.frames:
        if not kset.image_path(f).is_file():
            raise FileProblem(kset.index_path, f"{f.image} is listed but not in the folder",
                              line=None, fix=f"put {f.image} back into {folder} or remove its entry")
    return kset


# --- checking -----------------------------------------------------------------------------------------------
def check_keyframe_set(name_or_path: str | Path, calibration: Calibration | None = None,
                       instrument: Instrument | None = None) -> list[Problem]:
    """Everything wrong with a set: missing or unreadable files, wrong image sizes, corners outside the image,
    degenerate or misordered quadrilaterals, corners that do not fit the instrument's shape, too few features,
    and a calibration other than the robot's (`calibration`). Warnings do not make a set unusable."""
    from nao_guide.core.vision.features import FeatureConfig, extract
    from nao_guide.core.vision.preprocess import clahe, to_gray

    try:
        folder = find_keyframe_set(name_or_path)
    except FileProblem:
        folder = Path(name_or_path)
    kset, problems, text = _parse(folder)
    if kset is None:
        return problems
    instrument = instrument or load_instrument()
    index = kset.index_path
    wrong = instrument_problem(kset, instrument, text)
    if wrong is not None:
        return [*problems, wrong]
    cal = kset.calibration
    if calibration is not None:
        why = cal.mismatch(calibration)
        if why:
            problems.append(Problem(index, f"calibration mismatch: the set was taken with '{cal.name}', the camera's "
                                    f"calibration '{calibration.name}' differs ({why})",
                                    "capture the key-frames again with this robot (`nao-guide keyframes capture`), "
                                    "or use the calibration they were taken with", _line_of(text, '"calibration"')))
    listed = {f.image for f in kset.frames}
    for png in sorted(folder.glob("*.png")):
        if png.name not in listed:
            problems.append(Problem(png, "not listed in " + INDEX_FILE, f"annotate it (`nao-guide keyframes annotate "
                                    f"{png}`) or remove it", severity="warning"))
    features = FeatureConfig()
    for f in kset.frames:
        line = _entry_line(text, f.image)
        path = kset.image_path(f)
        if not path.is_file():
            problems.append(Problem(index, f"{f.image} is listed but missing from the folder",
                                    f"put {f.image} into {folder} or remove its entry", line))
            continue
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            problems.append(Problem(path, "cannot be read as an image", "replace it with a PNG from the bottom camera"))
            continue
        h, w = img.shape[:2]
        if (w, h) != cal.size:
            problems.append(Problem(path, f"is {w}x{h} but the set's calibration is for {cal.width}x{cal.height}",
                                    "take key-frames at the calibrated size (640x480) or recalibrate"))
            continue
        outside = [CORNER_ORDER[i] for i, (u, v) in enumerate(f.corners) if not (0 <= u < w and 0 <= v < h)]
        if outside:
            problems.append(Problem(index, f"{f.image}: corner {', '.join(outside)} is outside the {w}x{h} image",
                                    "take the key-frame with all four corners of the red bars in view and mark "
                                    "them again", line))
            continue
        shape = plane.convex_quadrilateral_problem(f.corners)
        if shape:
            problems.append(Problem(index, f"{f.image}: {shape}", f"mark them again with `nao-guide keyframes "
                                    f"annotate {path}`", line))
            continue
        fit = _fit_px(f, cal, instrument)
        if fit > FIT_TOLERANCE_PX:
            problems.append(Problem(index, f"{f.image}: the corners do not fit the instrument's shape (off by "
                                    f"{fit:.1f} px): a corner is misplaced or the calibration is not this camera's",
                                    "mark the outer corners of the two red E bars again", line))
            continue
        polys = [cal.distort(plane.apply_homography(
            plane.homography_from_corners(instrument, cal.undistort(f.corners)), p))
            for p in plane.bar_polygons(instrument)]
        mask = plane.bar_mask(cal.size, polys)
        n = len(extract(clahe(to_gray(img)), features, mask))
        if n < MIN_BAR_FEATURES:
            problems.append(Problem(path, f"only {n} features on the bars (at least {MIN_BAR_FEATURES} are needed "
                                    f"to match it)", "take it again with more light on the instrument"))
    return problems


def _fit_px(frame: KeyFrame, calibration: Calibration, instrument: Instrument) -> float:
    """Largest corner reprojection error of the pose that best fits the four corners."""
    pose = pose_from_keypoints(instrument.corners, frame.corners, calibration)
    if pose is None:
        return float("inf")
    from nao_guide.core.vision.pose import reprojection_errors

    return float(np.max(reprojection_errors(pose.T_camera_instrument, instrument.corners[:, :2], frame.corners,
                                            calibration)))


# --- writing ---------------------------------------------------------------------------------------------
def _refuse_shipped(folder: Path) -> None:
    if is_shipped(folder):
        raise FileProblem(folder, "this is a key-frame set shipped with nao-guide and is never changed",
                          fix="write to another set (e.g. --set my_room), which is saved under ./keyframes/")


def write_image(folder: Path, name: str, bgr: np.ndarray) -> Path:
    """Save a key-frame image as PNG, atomically."""
    _refuse_shipped(folder)
    ok, data = cv2.imencode(".png", bgr)
    if not ok:
        raise ValueError("could not encode the image as PNG")
    path = folder / name
    write_bytes_atomic(path, data.tobytes())
    return path


def save_keyframe_set(kset: KeyFrameSet) -> Path:
    """Write the set's index atomically (its images are written with `write_image`)."""
    _refuse_shipped(kset.folder)
    write_text_atomic(kset.index_path, dumps(kset.to_json()) + "\n")
    return kset.index_path


def dumps(node: object, indent: int = 0) -> str:
    """JSON with two-space indents, but every list of numbers (a corner, a matrix row) on one line."""
    pad, inner = "  " * indent, "  " * (indent + 1)
    if isinstance(node, dict):
        if not node:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {dumps(v, indent + 1)}" for k, v in node.items()]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(node, list):
        if all(isinstance(x, int | float | str) and not isinstance(x, bool) for x in node):
            return "[" + ", ".join(json.dumps(x) for x in node) + "]"
        if all(isinstance(x, list) for x in node) and all(
                all(isinstance(y, int | float) for y in x) for x in node):
            return "[" + ", ".join(dumps(x) for x in node) + "]"
        return "[\n" + ",\n".join(f"{inner}{dumps(x, indent + 1)}" for x in node) + f"\n{pad}]"
    return json.dumps(node)


def new_keyframe_set(folder: Path | str, calibration: Calibration, instrument: Instrument | None = None,
                     rebind: bool = False) -> KeyFrameSet:
    """An empty set to add key-frames to (an existing one is read and extended). An existing set of another
    instrument is refused, unless `rebind`: then it is taken to show `instrument` from now on (the same
    physical instrument, described anew: `check_keyframe_set` then finds corners that do not fit it)."""
    folder = Path(folder)
    _refuse_shipped(folder)
    instrument = instrument or load_instrument()
    if (folder / INDEX_FILE).is_file():
        kset = load_keyframe_set(folder, None if rebind else instrument)
        if kset.calibration.mismatch(calibration):
            raise FileProblem(kset.index_path, f"the set was taken with another calibration ({kset.calibration.name})",
                              fix="use a new set name for this camera")
        return replace(kset, instrument_name=instrument.name, instrument_geometry=instrument.geometry_id)
    return KeyFrameSet(folder, calibration, [], instrument.name, instrument.geometry_id)


def upsert(kset: KeyFrameSet, frame: KeyFrame) -> None:
    """Add a key-frame, or replace the entry for the same image."""
    kset.frames = [f for f in kset.frames if f.image != frame.image] + [frame]
