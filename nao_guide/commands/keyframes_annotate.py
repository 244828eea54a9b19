"""A terminal screen to mark a key-frame's four corners: the whole image, a magnified patch around the
cursor for pixel-exact placing, and what to mark next. Arrows move one pixel (shift: ten), a mouse click
jumps there, Enter marks, Backspace takes the last mark back, S saves, Q leaves without saving.
"""

from __future__ import annotations

from typing import ClassVar

import cv2
import numpy as np
from rich.color import Color
from rich.style import Style
from rich.text import Text
from textual import events
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widget import Widget
from textual.widgets import Footer, Static

from nao_guide.core.instrument import Instrument
from nao_guide.core.vision.keyframes import CORNER_ORDER

UNKNOWN_BARS = ("a bar near the left end that you can tell apart", "one near the right end")
"""What to mark on an instrument not described yet (`instrument measure`): any two bars far apart."""


def corner_hints(instrument: Instrument | None = None) -> dict[str, str]:
    """What to mark for each corner: the outer corners of the instrument's two reference bars (its
    [keypoints]), or of two bars far apart on an instrument that has no file yet."""
    if instrument is None:
        left, right = UNKNOWN_BARS
    else:
        bars = instrument.reference_bars()
        left, right = (f"the {b.note} bar" for b in bars)
    return {
        "far-left": f"the far outer corner of {left} (away from the robot, on its left)",
        "near-left": f"the near outer corner of {left} (toward the robot)",
        "far-right": f"the far outer corner of {right}",
        "near-right": f"the near outer corner of {right}",
    }
MARK_COLOURS = ("#ff4040", "#40ff40", "#40a0ff", "#ffd040")
ZOOM_RADIUS = 10
"""The magnified patch shows this many pixels either side of the cursor."""


def _half_blocks(rgb: np.ndarray) -> Text:
    """An RGB image as half-block characters: two pixel rows per text row, one column per pixel."""
    h = rgb.shape[0] - rgb.shape[0] % 2
    styles: dict[tuple[int, ...], Style] = {}
    text = Text()
    for y in range(0, h, 2):
        for x in range(rgb.shape[1]):
            key = (*rgb[y, x], *rgb[y + 1, x])
            style = styles.get(key)
            if style is None:
                style = styles[key] = Style(color=Color.from_rgb(*key[:3]), bgcolor=Color.from_rgb(*key[3:]))
            text.append("▀", style)
        text.append("\n")
    return text


class Overview(Widget):
    """The whole picture, scaled to the widget; the cursor and the marks drawn on it."""

    def __init__(self, annotator: AnnotateApp) -> None:
        super().__init__()
        self.annotator = annotator
        self._base: tuple[float, Text, int] | None = None

    def scale(self) -> float:
        h, w = self.annotator.bgr.shape[:2]
        cols, rows = max(self.size.width, 8), max(self.size.height - 1, 4)
        return max(w / cols, h / (2 * rows))

    def render(self) -> Text:
        a = self.annotator
        s = self.scale()
        if self._base is None or self._base[0] != s:  # the picture is drawn once per size, marks on a copy
            h, w = a.bgr.shape[:2]
            small = cv2.resize(a.bgr, (max(1, int(w / s)), max(2, int(h / s))), interpolation=cv2.INTER_AREA)
            self._base = (s, _half_blocks(small[..., ::-1]), small.shape[1] + 1)
        _, base, row = self._base
        text = base.copy()
        marks = [((u, v), MARK_COLOURS[i]) for i, (u, v) in enumerate(a.corners)] + [(tuple(a.cursor), "#ffffff")]
        for (u, v), colour in marks:
            at = int(v / s / 2) * row + int(u / s)
            if 0 <= at < len(text.plain):
                text.stylize(Style(color=colour, bgcolor=colour), at, at + 1)
        return text

    def on_click(self, event: events.Click) -> None:
        s = self.scale()
        h, w = self.annotator.bgr.shape[:2]
        self.annotator.move_to(min(max(event.x * s, 0), w - 1), min(max(event.y * 2 * s, 0), h - 1))


class Zoom(Widget):
    """Pixels around the cursor, each two characters wide, the cursor's pixel outlined."""

    def __init__(self, annotator: AnnotateApp) -> None:
        super().__init__()
        self.annotator = annotator

    def render(self) -> Text:
        a = self.annotator
        r = ZOOM_RADIUS
        u, v = round(a.cursor[0]), round(a.cursor[1])
        padded = cv2.copyMakeBorder(a.bgr, r, r, r, r, cv2.BORDER_CONSTANT, value=(40, 0, 40))
        patch = padded[v:v + 2 * r + 1, u:u + 2 * r + 1, ::-1]
        marked = {(round(cu) - u + r, round(cv) - v + r): MARK_COLOURS[i]
                  for i, (cu, cv) in enumerate(a.corners)}
        text = Text()
        for y in range(patch.shape[0]):
            for x in range(patch.shape[1]):
                p = patch[y, x]
                bg = f"rgb({p[0]},{p[1]},{p[2]})"
                if (x, y) == (r, r):
                    text.append("[]", Style(color="#ffffff", bgcolor=bg, bold=True))
                elif (x, y) in marked:
                    text.append("<>", Style(color=marked[(x, y)], bgcolor=bg, bold=True))
                else:
                    text.append("  ", Style(bgcolor=bg))
            text.append("\n")
        return text


class AnnotateApp(App[np.ndarray | None]):
    """Returns the four corners (4, 2) in pixels, or None when left without saving."""

    CSS = """
    Overview { width: 1fr; height: 1fr; }
    #side { width: 46; }
    Zoom { height: 22; }
    #status { height: auto; padding: 0 1; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("left", "move(-1, 0)", "←", show=False), Binding("right", "move(1, 0)", "→", show=False),
        Binding("up", "move(0, -1)", "↑", show=False), Binding("down", "move(0, 1)", "↓", show=False),
        Binding("shift+left", "move(-10, 0)", show=False), Binding("shift+right", "move(10, 0)", show=False),
        Binding("shift+up", "move(0, -10)", show=False), Binding("shift+down", "move(0, 10)", show=False),
        Binding("enter,space", "mark", "mark corner"), Binding("backspace", "undo", "undo"),
        Binding("s", "save", "save"), Binding("q,escape", "quit_unsaved", "quit"),
    ]

    def __init__(self, bgr: np.ndarray, name: str = "", instrument: Instrument | None = None) -> None:
        super().__init__()
        self.bgr = bgr
        self.image_name = name
        self.hints = corner_hints(instrument)
        h, w = bgr.shape[:2]
        self.cursor = np.array([w / 2, h / 2])
        self.corners: list[tuple[float, float]] = []

    def compose(self) -> ComposeResult:
        with Horizontal():
            yield Overview(self)
            with Horizontal(id="side"):
                yield Zoom(self)
        yield Static(id="status")
        yield Footer()

    def on_mount(self) -> None:
        self.title = f"mark the key-points of {self.image_name}"
        self._refresh()

    def _refresh(self) -> None:
        if len(self.corners) < 4:
            name = CORNER_ORDER[len(self.corners)]
            what = f"mark {len(self.corners) + 1}/4, {name}: {self.hints[name]}"
        else:
            what = "all four marked: S to save, Backspace to redo the last"
        u, v = self.cursor
        self.query_one("#status", Static).update(f"{self.image_name}  cursor ({u:.0f}, {v:.0f})\n{what}")
        for w in self.query(Overview):
            w.refresh()
        for z in self.query(Zoom):
            z.refresh()

    def move_to(self, u: float, v: float) -> None:
        self.cursor = np.array([u, v])
        self._refresh()

    def action_move(self, du: int, dv: int) -> None:
        h, w = self.bgr.shape[:2]
        self.move_to(min(max(self.cursor[0] + du, 0), w - 1), min(max(self.cursor[1] + dv, 0), h - 1))

    def action_mark(self) -> None:
        if len(self.corners) < 4:
            self.corners.append((float(self.cursor[0]), float(self.cursor[1])))
        self._refresh()

    def action_undo(self) -> None:
        if self.corners:
            self.corners.pop()
        self._refresh()

    def action_save(self) -> None:
        if len(self.corners) == 4:
            self.exit(np.array(self.corners, float))
        else:
            self.bell()

    def action_quit_unsaved(self) -> None:
        self.exit(None)


def annotate_interactively(bgr: np.ndarray, name: str = "", instrument: Instrument | None = None) -> np.ndarray | None:
    """Run the screen; the four corners, or None when the person left without saving. `instrument`: the one
    in the picture (its reference bars are named), None for one not described yet."""
    return AnnotateApp(bgr, name, instrument).run()
