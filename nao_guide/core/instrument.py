"""The metallophone as data: bars, notes, geometry, key-points, read from a small TOML file.

Another metallophone is described by another file, not by code changes. Instruments are named by a file's
path or by the name of one shipped with the package (`metallophone`, the thesis' twelve bars, is the default;
`shipped_instruments()` lists the others). Everything that perceives, plans or plays takes the one chosen, and
what was made for one instrument (a key-frame set, a reach table) records its `geometry_id` so it is never
used for another.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources
from pathlib import Path

import numpy as np

from nao_guide.core.tomlfile import (
    FileProblem,
    TomlDoc,
    check_keys,
    get_number,
    get_vector,
)

DEFAULT_INSTRUMENT = "metallophone"
"""The shipped instrument used when none is chosen: the thesis' twelve bars, C5 to G6."""
SHIPPED_FOLDER = "instruments"
"""Inside the package's data: one TOML file per shipped instrument, named by its stem."""
SUFFIX = ".toml"
MAX_BARS = 16
"""One row of bars; more would not fit between NAO's arms at any pitch a beater head can strike."""
_NOTE_RE = re.compile(r"^([A-G])(#|b)?(-?\d)$")
_SEMITONES = {"C": 0, "D": 2, "E": 4, "F": 5, "G": 7, "A": 9, "B": 11}
_TOP_KEYS = ("name", "bar_pitch", "bar_width", "bar_thickness", "bar_give", "hover_height",
             "partials", "partial_levels", "decay_seconds", "frame", "keypoints", "bar")
_BAR_KEYS = ("note", "length", "colour", "width")
_FRAME_KEYS = ("height", "margin_x", "margin_y", "rail_width", "colour")
_KEYPOINT_KEYS = ("bars", "corners")


def note_to_midi(note: str) -> int:
    """'E5' -> 76 (scientific pitch notation, C4 = 60)."""
    m = _NOTE_RE.match(note)
    if not m:
        raise ValueError(f"{note!r} is not a note name like C5, F#4 or Bb3")
    letter, accidental, octave = m.groups()
    shift = {"#": 1, "b": -1}.get(accidental or "", 0)
    return 12 * (int(octave) + 1) + _SEMITONES[letter] + shift


def midi_to_frequency(midi: int) -> float:
    return 440.0 * 2.0 ** ((midi - 69) / 12)


def parse_colour(text: str) -> tuple[float, float, float]:
    """'#rrggbb' -> (r, g, b) in 0..1."""
    if not re.fullmatch(r"#[0-9a-fA-F]{6}", text):
        raise ValueError(f"{text!r} is not a colour like #d62728")
    return tuple(int(text[i:i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore[return-value]


@dataclass(frozen=True)
class Bar:
    """One bar: centred on y = 0 with its top surface at z = 0 of the instrument frame."""

    index: int
    note: str
    midi: int
    x: float
    length: float
    width: float
    colour: tuple[float, float, float]

    @property
    def frequency(self) -> float:
        return midi_to_frequency(self.midi)

    @property
    def letter(self) -> str:
        return self.note[0]


@dataclass(frozen=True)
class Frame:
    """The wooden frame the bars rest on."""

    height: float
    margin_x: float
    margin_y: float
    rail_width: float
    colour: tuple[float, float, float]


@dataclass(frozen=True)
class Instrument:
    name: str
    bars: tuple[Bar, ...]
    thickness: float
    give: float
    hover_height: float
    partials: tuple[float, ...]
    partial_levels: tuple[float, ...]
    decay_seconds: tuple[float, ...]
    frame: Frame
    corners: np.ndarray
    """The four corner key-points (instrument frame, z = 0), 4x3."""
    source: Path

    @property
    def keypoints(self) -> np.ndarray:
        """The corner key-points plus the centre (thesis: five points), 5x3."""
        return np.vstack([self.corners, np.zeros((1, 3))])

    def bar(self, note_or_index: str | int) -> Bar:
        if isinstance(note_or_index, int):
            return self.bars[note_or_index]
        for b in self.bars:
            if b.note == note_or_index:
                return b
        raise KeyError(f"no bar {note_or_index!r}; this instrument has {', '.join(self.notes)}")

    @property
    def notes(self) -> tuple[str, ...]:
        return tuple(b.note for b in self.bars)

    def sweet_spot(self, index: int) -> np.ndarray:
        """The centre of a bar's top surface: where a strike sounds best."""
        return np.array([self.bars[index].x, 0.0, 0.0])

    def hover_point(self, index: int) -> np.ndarray:
        """Where the beater-head centre waits before striking a bar (thesis: 2 cm above it)."""
        return self.sweet_spot(index) + np.array([0.0, 0.0, self.hover_height])

    @property
    def extent_x(self) -> tuple[float, float]:
        """The frame's outer edges along x."""
        half = self.bars[-1].x + self.bars[-1].width / 2 + self.frame.margin_x
        return (-half, half)

    @property
    def extent_y(self) -> float:
        """Half the frame's depth along y."""
        return max(b.length for b in self.bars) / 2 + self.frame.margin_y

    @property
    def key(self) -> str:
        """The short name people type (`--instrument KEY`): the file's stem."""
        return self.source.stem

    @cached_property
    def geometry_id(self) -> str:
        """A hash of what the camera and the arms depend on (the bars' places, sizes and colours, the frame,
        the key-points; not the name, the notes or the sound): a key-frame set made for one id is wrong for
        any other."""
        facts = {
            "bars": [[round(b.x, 6), round(b.length, 6), round(b.width, 6), [round(c, 4) for c in b.colour]]
                     for b in self.bars],
            "thickness": round(self.thickness, 6),
            "frame": [round(v, 6) for v in (self.frame.height, self.frame.margin_x, self.frame.margin_y,
                                            self.frame.rail_width)] + [round(c, 4) for c in self.frame.colour],
            "corners": np.round(self.corners, 6).tolist(),
        }
        return hashlib.sha256(json.dumps(facts, sort_keys=True).encode()).hexdigest()[:16]

    def reference_bars(self) -> tuple[Bar, Bar]:
        """The bars the left and right corner key-points are the outer corners of (or nearest to)."""
        left, right = (min(self.bars, key=lambda b: abs(b.x - side * b.width / 2 - x))
                       for side, x in ((1, self.corners[0, 0]), (-1, self.corners[2, 0])))
        return left, right

    def lacks(self, notes: list[str] | tuple[str, ...]) -> list[str]:
        """The notes of `notes` this instrument has no bar for, in order, each once."""
        have = set(self.notes)
        return list(dict.fromkeys(n for n in notes if n not in have))


def shipped_instruments() -> dict[str, Path]:
    """The instruments shipped with the package, by name (the default first)."""
    folder = Path(str(resources.files("nao_guide.data") / SHIPPED_FOLDER))
    names = sorted(p.stem for p in folder.glob(f"*{SUFFIX}"))
    names.sort(key=lambda n: n != DEFAULT_INSTRUMENT)
    return {n: folder / f"{n}{SUFFIX}" for n in names}


def instrument_file(name_or_path: Path | str) -> Path:
    """The file an instrument is named by: a path to a TOML file, else a shipped instrument's name."""
    path = Path(name_or_path).expanduser()
    if path.is_file():
        return path
    shipped = shipped_instruments()
    if str(name_or_path) in shipped:
        return shipped[str(name_or_path)]
    raise FileProblem(path, "no such instrument file or shipped instrument",
                      fix=f"give the path of an instrument file, or one of: {', '.join(shipped)}")


def load_instrument(name_or_path: Path | str | None = None) -> Instrument:
    """Read an instrument file, or a shipped instrument by name (default: the thesis' 12-bar metallophone)."""
    if name_or_path is None:
        return _default_instrument()
    path = instrument_file(name_or_path)
    if path == shipped_instruments().get(DEFAULT_INSTRUMENT):
        return _default_instrument()
    return _load(path)


@cache
def _default_instrument() -> Instrument:
    return _load(shipped_instruments()[DEFAULT_INSTRUMENT])


def _load(path: Path) -> Instrument:
    doc = TomlDoc(path)
    top = doc.data
    check_keys(doc, "", top, _TOP_KEYS)
    pitch = get_number(doc, "", top, "bar_pitch", None, 0.005, 0.2, "m")
    width = get_number(doc, "", top, "bar_width", None, 0.005, 0.2, "m")
    if width >= pitch:
        raise doc.problem("", "bar_width", f"{width} is not less than bar_pitch {pitch}",
                          "bars must not overlap: make bar_width smaller than bar_pitch")
    thickness = get_number(doc, "", top, "bar_thickness", None, 0.001, 0.05, "m")
    give = get_number(doc, "", top, "bar_give", 0.0015, 0.0, 0.01, "m")
    hover = get_number(doc, "", top, "hover_height", 0.02, 0.005, 0.1, "m")
    n_partials = len(top.get("partials", [1.0]))
    partials = get_vector(doc, "", top, "partials", [1.0], n_partials, 0.5, 40.0)
    levels = get_vector(doc, "", top, "partial_levels", [1.0] * n_partials, n_partials, 0.0, 1.0)
    decays = get_vector(doc, "", top, "decay_seconds", [1.0] * n_partials, n_partials, 0.01, 20.0, "s")

    frame_node = top.get("frame", {})
    check_keys(doc, "frame", frame_node, _FRAME_KEYS)
    frame = Frame(
        height=get_number(doc, "frame", frame_node, "height", 0.03, thickness, 0.2, "m"),
        margin_x=get_number(doc, "frame", frame_node, "margin_x", 0.02, 0.0, 0.2, "m"),
        margin_y=get_number(doc, "frame", frame_node, "margin_y", 0.015, 0.0, 0.2, "m"),
        rail_width=get_number(doc, "frame", frame_node, "rail_width", 0.012, 0.002, 0.1, "m"),
        colour=_colour(doc, "frame", frame_node, "#a8743f"),
    )

    raw_bars = top.get("bar", [])
    if not isinstance(raw_bars, list) or not 2 <= len(raw_bars) <= MAX_BARS:
        raise doc.problem("bar", "", f"needs from 2 to {MAX_BARS} [[bar]] tables (one row of bars)",
                          "list the bars left to right, one [[bar]] table each")
    bars = []
    centre = (len(raw_bars) - 1) / 2
    for i, node in enumerate(raw_bars):
        check_keys(doc, "bar", node, _BAR_KEYS)
        note = node.get("note")
        try:
            midi = note_to_midi(str(note))
        except ValueError as exc:
            raise doc.problem("bar", "note", str(exc), "write the note like C5, F#5 or Bb4") from exc
        bars.append(Bar(
            index=i, note=str(note), midi=midi, x=(i - centre) * pitch,
            length=get_number(doc, "bar", node, "length", None, 0.01, 0.5, "m"),
            width=get_number(doc, "bar", node, "width", width, 0.005, pitch, "m"),
            colour=_colour(doc, "bar", node, "#c0c0c0"),
        ))
    midis = [b.midi for b in bars]
    if midis != sorted(midis) or len(set(midis)) != len(midis):
        raise doc.problem("bar", "note", "bars must rise in pitch from left to right",
                          "list the [[bar]] tables from the lowest note to the highest")

    return Instrument(
        name=str(top.get("name", path.stem)), bars=tuple(bars), thickness=thickness, give=give,
        hover_height=hover, partials=partials, partial_levels=levels, decay_seconds=decays,
        frame=frame, corners=_corners(doc, top, bars), source=path,
    )


def _corners(doc: TomlDoc, top: dict[str, object], bars: list[Bar]) -> np.ndarray:
    """The four key-points: the outer corners of two reference bars named by `bars = [LEFT, RIGHT]` (the
    left one's far and near corners on its left side, then the right one's on its right side), or given
    as `corners = [[x, y], ...]` in that order (far-left, near-left, far-right, near-right)."""
    kp = top.get("keypoints", {})
    if not isinstance(kp, dict):
        raise doc.problem("keypoints", "", "must be a table", "write [keypoints] with bars = [\"E5\", \"E6\"]")
    check_keys(doc, "keypoints", kp, _KEYPOINT_KEYS)
    if ("bars" in kp) == ("corners" in kp):
        raise doc.problem("keypoints", "", "needs either 'bars' or 'corners' (one of them)",
                          'name the two reference bars, like bars = ["E5", "E6"]')
    if "bars" in kp:
        named = kp["bars"]
        by_note = {b.note: b for b in bars}
        if not isinstance(named, list) or len(named) != 2 or any(n not in by_note for n in named):
            raise doc.problem("keypoints", "bars", f"must name two of the bars ({', '.join(by_note)})",
                              'write bars = ["E5", "E6"]: the left and the right reference bar')
        left, right = by_note[str(named[0])], by_note[str(named[1])]
        if left.index >= right.index:
            raise doc.problem("keypoints", "bars", "the first bar must be left of the second",
                              "name the lower note first")
        xl, xr = left.x - left.width / 2, right.x + right.width / 2
        return np.array([[xl, left.length / 2, 0.0], [xl, -left.length / 2, 0.0],
                         [xr, right.length / 2, 0.0], [xr, -right.length / 2, 0.0]])
    corners = kp["corners"]
    if (not isinstance(corners, list) or len(corners) != 4
            or any(not isinstance(c, list) or len(c) != 2 for c in corners)):
        raise doc.problem("keypoints", "corners", "must list four [x, y] points",
                          "give the four outer corners of the two reference bars")
    return np.array([[float(x), float(y), 0.0] for x, y in corners])


def _colour(doc: TomlDoc, table: str, node: dict[str, object], default: str) -> tuple[float, float, float]:
    try:
        return parse_colour(str(node.get("colour", default)))
    except ValueError as exc:
        raise doc.problem(table, "colour", str(exc), "write colours as #rrggbb") from exc


__all__ = ["Bar", "FileProblem", "Frame", "Instrument", "instrument_file", "load_instrument", "midi_to_frequency",
           "note_to_midi", "shipped_instruments"]
