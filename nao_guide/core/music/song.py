"""What a song is once read: a title, a meter, a tempo and timed events on the instrument's bars.

Times inside a song are exact fractions of a *beat*, the note value of the tempo (`Q:1/4=100`: a quarter
note); seconds only appear when a tempo is applied. Pitches are MIDI numbers as the instrument sounds
them, and every note also names the bar that plays it.

How written ABC maps onto bars: the instrument's lowest octave is written from ABC `C` upwards (on the
shipped metallophone C5..G6 is written `C D E F G A B c d e f g`), like a glockenspiel, which sounds
higher than written. `transpose_for` gives that shift for any instrument, so another instrument file
with other bars needs no code change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path

from nao_guide.core.instrument import Instrument
from nao_guide.core.tomlfile import FileProblem

DEFAULT_BEAT = Fraction(1, 4)
DEFAULT_BPM = 100.0
MIN_BPM = 20.0
MAX_BPM = 400.0
MAX_CHORD = 2
"""The robot holds two beaters: at most two notes sound at once."""
_NAMES = ("C", "C#", "D", "D#", "E", "F", "F#", "G", "G#", "A", "A#", "B")


class SongProblem(FileProblem):
    """Something wrong in a song a person wrote: names the file, the line, the column and the fix.

    `more` holds the further problems found in the same file (a song is checked to the end, so a child
    sees every mistake at once, not one per try)."""

    def __init__(self, path: Path | str, message: str, line: int | None = None, column: int | None = None,
                 fix: str = "", more: tuple[SongProblem, ...] = (), missing_bar: bool = False) -> None:
        self.column = column
        self.message = message
        self.more = more
        self.missing_bar = missing_bar
        """The song is fine but asks for a note this instrument has no bar for (it fits another one)."""
        super().__init__(path, message, line, fix, column)
        where = f"{self.path}:{line}:{column}" if line and column else (f"{self.path}:{line}" if line else
                                                                          f"{self.path}")
        text = f"{where}: {message}" + (f" -- {fix}" if fix else "")
        if more:
            text += f" (and {len(more)} more problem{'s' if len(more) > 1 else ''}: see `nao-guide songs check`)"
        self.args = (text,)

    @property
    def problems(self) -> tuple[SongProblem, ...]:
        """This problem followed by the others found in the same file."""
        return (self, *self.more)

    @property
    def only_missing_bars(self) -> bool:
        """Every problem is a note without a bar: the song is for another instrument, not written wrong."""
        return all(p.missing_bar for p in self.problems)

    def location(self) -> str:
        """'file:line:column' (as far as known)."""
        return str(self).split(": ", 1)[0]

    def plain(self) -> str:
        """The message on its own, with the fix, without the other problems."""
        return self.message + (f" -- {self.fix}" if self.fix else "")


def note_name(midi: int) -> str:
    """72 -> 'C5' (scientific pitch notation, sharps)."""
    return f"{_NAMES[midi % 12]}{midi // 12 - 1}"


def transpose_for(instrument: Instrument) -> int:
    """Semitones from written ABC to sounding pitch: the octave of the lowest bar is written from `C`
    (MIDI 60 as written). 12 for the shipped C5..G6 metallophone."""
    lowest = min(b.midi for b in instrument.bars)
    return 12 * (lowest // 12 - 5)


def bar_of_pitch(instrument: Instrument, midi: int) -> int | None:
    """Index of the bar sounding `midi`, or None."""
    for b in instrument.bars:
        if b.midi == midi:
            return b.index
    return None


def format_beats(value: Fraction) -> str:
    """Fraction(3, 2) -> '1 1/2', Fraction(2) -> '2'."""
    whole, rest = divmod(value, 1)
    if rest == 0:
        return str(int(whole))
    return f"{int(whole)} {rest}" if whole else str(rest)


@dataclass(frozen=True)
class Tempo:
    """`bpm` beats per minute, one beat being a `beat` note (Fraction(1, 4): a quarter note)."""

    bpm: float = DEFAULT_BPM
    beat: Fraction = DEFAULT_BEAT
    text: str = ""
    """A word for the tempo written with it, e.g. "Allegro" (shown, not used)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bpm) and MIN_BPM <= self.bpm <= MAX_BPM):
            raise ValueError(f"tempo {self.bpm!r} bpm is outside {MIN_BPM:g}..{MAX_BPM:g} beats per minute")
        if self.beat <= 0:
            raise ValueError(f"the beat must be a positive note length, not {self.beat}")

    @property
    def seconds_per_beat(self) -> float:
        return 60.0 / self.bpm

    def abc(self) -> str:
        text = f'"{self.text}" ' if self.text else ""
        bpm = int(self.bpm) if float(self.bpm).is_integer() else round(self.bpm, 3)
        return f"{text}{self.beat.numerator}/{self.beat.denominator}={bpm}"


@dataclass(frozen=True)
class Meter:
    """A time signature: `text` as written (4/4, 3/4, 6/8, C, C|, none); `length` of a measure in whole
    notes (None: free meter, no measure lengths to check)."""

    text: str = "4/4"
    length: Fraction | None = Fraction(1)

    @property
    def beats(self) -> tuple[int, int] | None:
        """(3, 4) for 3/4; None for free meter."""
        if self.text in ("C", "C|"):
            return (4, 4) if self.text == "C" else (2, 2)
        if "/" in self.text:
            top, bottom = self.text.split("/")
            return int(top), int(bottom)
        return None


@dataclass(frozen=True)
class Event:
    """A note, a chord of two notes, or a rest. Times are in beats of the song's tempo."""

    onset: Fraction
    duration: Fraction
    pitches: tuple[int, ...] = ()
    """Sounding MIDI pitches, lowest first; empty for a rest."""
    bars: tuple[int, ...] = ()
    """The instrument bar of each pitch (same order)."""
    measure: int = 0
    """Index of the measure (the bar of music), 0 for the first."""
    line: int = 0
    column: int = 0
    """Where it is written (1-based); 0 when the song was not read from text."""

    @property
    def is_rest(self) -> bool:
        return not self.pitches

    @property
    def is_chord(self) -> bool:
        return len(self.pitches) > 1

    @property
    def end(self) -> Fraction:
        return self.onset + self.duration

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(note_name(p) for p in self.pitches)


@dataclass(frozen=True)
class Song:
    """A tune ready to be played on one instrument."""

    title: str
    events: tuple[Event, ...]
    composer: str = ""
    meter: Meter = field(default_factory=Meter)
    unit: Fraction = Fraction(1, 8)
    """ABC's unit note length (L:): what a plain letter lasts, in whole notes."""
    tempo: Tempo = field(default_factory=Tempo)
    key: str = "C"
    transpose: int = 12
    """Semitones from written ABC to sounding pitch on the instrument (see `transpose_for`)."""
    number: int = 1
    """ABC's reference number (X:)."""
    titles: tuple[str, ...] = ()
    """Other titles (further T: lines), e.g. the Dutch name of a tune."""
    info: tuple[tuple[str, str], ...] = ()
    """Other header fields kept as written: (letter, text) for O: origin, N: notes, S: source, Z:, R:, ..."""
    lyrics: tuple[tuple[int, str], ...] = ()
    """Lyrics lines (w:) as (index of the music line they follow, text)."""
    line_starts: tuple[int, ...] = ()
    """Measure index at which each written music line begins (empty: the writer chooses)."""
    measure_ends: tuple[str, ...] = ()
    """The bar line closing each measure as written (|, ||, |]), '' for a measure left open."""
    source: Path | None = None
    warnings: tuple[SongProblem, ...] = ()
    """Things a musician would want pointed out that do not stop the song (a measure of the wrong
    length, a tempo written the old way)."""

    @property
    def notes(self) -> tuple[Event, ...]:
        """The events that sound (rests left out)."""
        return tuple(e for e in self.events if not e.is_rest)

    @property
    def length(self) -> Fraction:
        """Beats from the start to the end of the last event."""
        return max((e.end for e in self.events), default=Fraction(0))

    @property
    def measure_count(self) -> int:
        return max((e.measure for e in self.events), default=-1) + 1

    @property
    def pitches(self) -> tuple[int, ...]:
        """Every sounding pitch in order (chords lowest first)."""
        return tuple(p for e in self.events for p in e.pitches)

    def beat_in_measure(self, index: int) -> Fraction:
        """Where event `index` falls in its measure, counting from beat 1 (an upbeat's notes are counted
        from the end of its measure, as musicians do)."""
        event = self.events[index]
        first = next(e for e in self.events if e.measure == event.measure)
        position = event.onset - first.onset + 1
        if event.measure == 0 and self.meter.length is not None:
            upbeat = sum((e.duration for e in self.events if e.measure == 0), Fraction(0))
            position += max(Fraction(0), self.beats(self.meter.length) - upbeat)
        return position

    def seconds_per_beat(self, bpm: float | None = None) -> float:
        """Seconds per beat at the song's tempo or at `bpm` (beats of the song's beat note)."""
        return (replace(self.tempo, bpm=float(bpm)) if bpm is not None else self.tempo).seconds_per_beat

    def duration_seconds(self, bpm: float | None = None) -> float:
        return float(self.length) * self.seconds_per_beat(bpm)

    def whole_notes(self, beats: Fraction) -> Fraction:
        """A time in beats as whole notes."""
        return beats * self.tempo.beat

    def beats(self, whole_notes: Fraction) -> Fraction:
        """A time in whole notes as beats."""
        return whole_notes / self.tempo.beat

    def describe(self) -> str:
        """One line for people: title, composer, meter, tempo, length."""
        by = f" ({self.composer})" if self.composer else ""
        return (f"{self.title}{by}: {len(self.notes)} notes in {self.measure_count} measures, "
                f"{self.meter.text}, {self.tempo.abc()} ({self.duration_seconds():.0f} s)")


__all__ = ["DEFAULT_BEAT", "DEFAULT_BPM", "MAX_BPM", "MAX_CHORD", "MIN_BPM", "Event", "Meter", "Song",
           "SongProblem", "Tempo", "bar_of_pitch", "format_beats", "note_name", "transpose_for"]
