"""The metallophone's bars as big coloured keys: lit when the robot strikes one, pressed in the song editor."""

from __future__ import annotations

from textual import events
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.css.query import NoMatches
from textual.message import Message
from textual.widget import Widget
from textual.widgets import Static

from nao_guide.core.instrument import Bar, Instrument

KEY_NAMES = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "0", "minus", "equals_sign",
             "left_square_bracket", "right_square_bracket", "backslash", "apostrophe")
"""The keyboard keys of bars 1..16 (the thesis numbered its bars 1 to 12; an instrument of up to 16 bars
goes on along the keyboard), left to right."""
KEY_LABELS = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "0", "-", "=", "[", "]", "\\", "'")
LIGHT_SECONDS = 0.35


def hex_colour(bar: Bar) -> str:
    r, g, b = (round(c * 255) for c in bar.colour)
    return f"#{r:02x}{g:02x}{b:02x}"


def text_colour(bar: Bar) -> str:
    r, g, b = bar.colour
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def written_name(bar: Bar, lowest_octave: int) -> str:
    """How the song files write the bar: C..B for the lowest octave, c..b above (ABC)."""
    return bar.letter if int(bar.note[-1]) == lowest_octave else bar.letter.lower()


class BarKey(Static):
    """One bar."""

    DEFAULT_CSS = """
    BarKey { width: 1fr; margin: 0 0 0 1; content-align: center top; text-style: bold; }
    BarKey.-lit { background: white; color: black; text-style: bold reverse; }
    """

    def __init__(self, bar: Bar, label: str, height: int) -> None:
        super().__init__(label, id=f"bar-{bar.index}")
        self.bar = bar
        self.styles.background = hex_colour(bar)
        self.styles.color = text_colour(bar)
        self.styles.height = height

    def on_click(self, event: events.Click) -> None:
        event.stop()
        self.post_message(BarKeys.Pressed(self.bar.index))


class BarKeys(Widget):
    """The instrument's bars side by side, as long as the real ones, each with its keyboard key."""

    DEFAULT_CSS = """
    BarKeys { height: auto; width: 1fr; }
    BarKeys > Horizontal { height: auto; }
    """

    class Pressed(Message):
        """A bar was clicked."""

        def __init__(self, index: int) -> None:
            super().__init__()
            self.index = index

    def __init__(self, instrument: Instrument, *, tall: int = 6, show_keys: bool = True,
                 id: str | None = None) -> None:
        super().__init__(id=id)
        self.instrument = instrument
        self.tall = tall
        self.show_keys = show_keys

    def compose(self) -> ComposeResult:
        longest = max(b.length for b in self.instrument.bars)
        lowest_octave = min(int(b.note[-1]) for b in self.instrument.bars)
        with Horizontal():
            for bar in self.instrument.bars:
                name = written_name(bar, lowest_octave)
                key = KEY_LABELS[bar.index] if bar.index < len(KEY_LABELS) else ""
                label = f"{name}\n{key}" if self.show_keys and self.tall >= 3 else name
                height = max(2 if self.show_keys else 1, round(self.tall * bar.length / longest))
                yield BarKey(bar, label, height)

    def light(self, index: int, seconds: float = LIGHT_SECONDS) -> None:
        """Light a bar for a moment (a strike)."""
        try:
            key = self.query_one(f"#bar-{index}", BarKey)
        except NoMatches:  # an index this instrument has not got
            return
        key.add_class("-lit")
        key.styles.background = "white"  # the key's own colour is an inline style, above any CSS class
        key.styles.color = "black"

        def unlight() -> None:
            key.remove_class("-lit")
            key.styles.background = hex_colour(key.bar)
            key.styles.color = text_colour(key.bar)

        self.set_timer(seconds, unlight)

    def lit(self) -> list[int]:
        return [k.bar.index for k in self.query(BarKey) if k.has_class("-lit")]
