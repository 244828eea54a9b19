"""The song format: a strict subset of ABC 2.1 (DESIGN.md section 6), read and written.

    X:1
    T:Twinkle, Twinkle, Little Star
    C:Lotte                 (optional: who wrote it)
    M:4/4                   (optional: meter, also 3/4, 6/8, C, C|, none)
    L:1/4                   (optional: what a plain note lasts; ABC's default from the meter otherwise)
    Q:1/4=100               (optional: tempo; plain Q:100 means 100 unit notes a minute, as in ABC)
    K:C                     (the key, last line of the header)
    C C G G | A A G2 | F F E E | D D C2 |]

Music: notes `C D E F G A B c d e f g` (`^` sharp, `_` flat, `=` natural before a note; `'` and `,`
after it for octaves up and down), lengths after a note (`C2`, `C/2`, `C3/2`, `C/`), `z` for a rest,
`[CE]` for two notes at once, bar lines `|`, `||`, `|]`. Comments start with `%`, `w:` lines hold lyrics.
Everything else of ABC (repeats, ties, tuplets, grace notes, decorations, voices) is refused with an
error that names the line, the column and what to write instead; a song is read to its end so that every
mistake is reported at once. A note that has no bar on the instrument is an error too.

This module reads (its header half is `abc_header`); `abc_writer` writes (and builds songs from timed
notes); `abc_syntax` holds the words both use.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.music.abc_header import HeaderReader
from nao_guide.core.music.abc_syntax import (
    ACCIDENTAL_TEXT,
    ACCIDENTALS,
    BAR_RE,
    CLOSERS,
    FIELD_RE,
    HEADER_HELP,
    HINTS,
    LENGTH_RE,
    LETTER_SEMITONES,
    MUSIC_HELP,
    NOTE_RE,
    REST_RE,
    multiplier,
    strip_comment,
    unescape,
    written_range,
)
from nao_guide.core.music.song import (
    MAX_CHORD,
    Event,
    Song,
    SongProblem,
    bar_of_pitch,
    format_beats,
)
from nao_guide.core.tomlfile import FileProblem, read_text_file


@dataclass
class _Measure:
    start: Fraction
    events: list[Event] = field(default_factory=list)


class _Reader(HeaderReader):
    """One pass over the text: the header (`HeaderReader`), then the music."""

    def read(self) -> Song | None:
        body_start = self.header()
        if body_start is None:
            return None
        return self._body(body_start)

    # --- body ---------------------------------------------------------------------------------------
    def _body(self, start: int) -> Song | None:
        assert self.unit is not None
        self.cursor = Fraction(0)
        self.measures: list[_Measure] = [_Measure(Fraction(0))]
        self.ends: list[str] = []
        self.accidentals: dict[tuple[str, int], int] = {}
        self.line_starts: list[int] = []
        self.lyrics: list[tuple[int, str]] = []
        self.first_on_line = True
        blank_at: int | None = None
        for index in range(start, len(self.lines)):
            number = index + 1
            raw = self.lines[index]
            content = strip_comment(raw)
            if not raw.strip():
                blank_at = blank_at or number
                continue
            if not content.strip():
                continue
            if blank_at is not None:
                self.error(blank_at, 1, "a blank line ends an ABC song, so the music after it would be lost",
                           "remove the blank line (a line with only % keeps a gap)")
                blank_at = None
            m = FIELD_RE.match(content.strip())
            if m and m.group(1) == "w":
                if not self.line_starts:
                    self.error(number, 1, "lyrics (w:) come below the music line they go with",
                               "write a line of notes first")
                else:
                    self.lyrics.append((len(self.line_starts) - 1, unescape(m.group(2).strip())))
                continue
            if m and len(content.strip()) > 1:
                self.error(number, 1, f"header fields ({m.group(1)}:) belong above K:, not in the music",
                           "move it up into the header; a song has one meter, unit length and tempo")
                continue
            self._music_line(content, number)
        return self._song()

    def _music_line(self, content: str, number: int) -> None:
        """Read one line of music."""
        i = 0
        self.first_on_line = True
        while i < len(content):
            ch = content[i]
            column = i + 1
            if ch.isspace() or (ch == "\\" and not content[i + 1:].strip()):
                i += 1
                continue
            if ch == ":" or re.match(r"(\|\]?|\[)[12]", content[i:]):
                self.error(number, column, "repeats and first/second endings are not supported",
                           "write the repeated part out again")
                i = re.match(r"[:|\[\]]*[12]?", content[i:]).end() + i  # type: ignore[union-attr]
                continue
            bar = BAR_RE.match(content, i)
            if bar:
                self._bar_line(bar.group())
                i = bar.end()
                continue
            if ch == "[":
                i = self._chord(content, i, number)
                continue
            note = NOTE_RE.match(content, i)
            if note:
                event = self._note(note, number, column)
                if event is not None:
                    self._add(event)
                i = note.end()
                continue
            rest = REST_RE.match(content, i)
            if rest:
                length = multiplier(*rest.groups())
                if isinstance(length, str):
                    self.error(number, column, f"the rest {rest.group()!r} has a bad length: {length}",
                               "write z, z2, z/2 or z3/2")
                else:
                    self._add(self._event((), (), length, number, column))
                i = rest.end()
                continue
            i = self._unknown(content, i, number)

    def _unknown(self, content: str, i: int, number: int) -> int:
        ch = content[i]
        column = i + 1
        if ch.isdigit():
            hint = "a length belongs right after its note, with no space (C2)"
        elif ch in HINTS:
            hint = HINTS[ch]
        else:
            hint = MUSIC_HELP
        shown = repr(ch) if ch.isprintable() else f"U+{ord(ch):04X}"
        self.error(number, column, f"unknown symbol {shown} in the music", hint)
        if ch == "(":
            return re.match(r"\(\d*", content[i:]).end() + i  # type: ignore[union-attr]
        closer = CLOSERS.get(ch)
        if closer:
            end = content.find(closer, i + 1)
            return end + 1 if end >= 0 else len(content)
        return i + 1

    def _pitch(self, accidental: str | None, letter: str, octaves: str, number: int, column: int
               ) -> tuple[int, int] | None:
        """(sounding MIDI pitch, bar index) of a written note, or None after reporting why not."""
        upper = letter.upper()
        natural = 60 + LETTER_SEMITONES[upper] + (12 if letter.islower() else 0)
        natural += 12 * octaves.count("'") - 12 * octaves.count(",")
        slot = (upper, natural)
        if accidental is not None:
            alter = ACCIDENTALS[accidental]
            self.accidentals[slot] = alter
        else:
            alter = self.accidentals.get(slot, self.signature.get(upper, 0))
        midi = natural + alter + self.transpose
        bar = bar_of_pitch(self.instrument, midi)
        if bar is None:
            written = f"{accidental or ''}{letter}{octaves}"
            why = f" ({ACCIDENTAL_TEXT.get(alter, '')}{letter} in K:{self.key})" if accidental is None and alter \
                else ""
            lowest, highest = self.instrument.bars[0].note, self.instrument.bars[-1].note
            name = f"{upper}{'#' * alter if alter > 0 else 'b' * -alter}{(natural + self.transpose) // 12 - 1}"
            self.error(number, column, f"the note {written}{why} is {name}, and there is no "
                       f"{name} bar: this instrument has {lowest} to {highest}",
                       f"use the notes {written_range(self.instrument, self.transpose)}", missing_bar=True)
            return None
        return midi, bar

    def _note(self, m: re.Match[str], number: int, column: int) -> Event | None:
        accidental, letter, octaves, num, slashes, den = m.groups()
        length = multiplier(num, slashes, den)
        if isinstance(length, str):
            self.error(number, column, f"the note {m.group()!r} has a bad length: {length}",
                       "write C, C2, C/2, C/ or C3/2")
            return None
        pitch = self._pitch(accidental, letter, octaves, number, column)
        if pitch is None:
            return None
        return self._event((pitch[0],), (pitch[1],), length, number, column)

    def _chord(self, content: str, i: int, number: int) -> int:
        column = i + 1
        if re.match(r"\[[A-Za-z]:", content[i:]):
            end = content.find("]", i)
            self.error(number, column, "inline fields like [M:3/4] are not supported",
                       "a song has one meter, unit length and key, set in the header")
            return end + 1 if end > 0 else len(content)
        j = i + 1
        notes: list[tuple[int, int]] = []
        lengths: set[Fraction] = set()
        ok = True
        while j < len(content) and content[j] != "]":
            m = NOTE_RE.match(content, j)
            if not m:
                end = content.find("]", j)
                if end < 0:
                    self.error(number, column, "this chord has no closing ]", "close it: [CE]")
                    return j
                self.error(number, j + 1, f"{content[j]!r} cannot go inside a chord",
                           "a chord holds two notes and nothing else, like [CE] or [Gc]2")
                return end + 1
            length = multiplier(*m.groups()[3:])
            pitch = self._pitch(m.group(1), m.group(2), m.group(3), number, j + 1)
            if isinstance(length, str):
                self.error(number, j + 1, f"the note {m.group()!r} has a bad length: {length}", "write [CE]2")
                ok = False
            else:
                lengths.add(length)
            if pitch is None:
                ok = False
            else:
                notes.append(pitch)
            j = m.end()
        if j >= len(content):
            self.error(number, column, "this chord has no closing ]", "close it: [CE]")
            return j
        outer = LENGTH_RE.match(content, j + 1)
        assert outer is not None
        end = outer.end()
        outer_length = multiplier(*outer.groups()) if outer.group() else Fraction(1)
        if isinstance(outer_length, str):
            self.error(number, column, f"the chord's length is bad: {outer_length}", "write [CE]2 or [CE]/2")
            return end
        if not ok:
            return end
        if not notes:
            self.error(number, column, "an empty chord []", "put two notes in it, like [CE], or remove it")
            return end
        if len(lengths) > 1:
            self.error(number, column, "the notes of a chord must last the same", "write the length after it: [CE]2")
            return end
        pitches = sorted(set(notes))
        if len(pitches) < len(notes):
            self.error(number, column, "the same note twice in a chord", "a chord holds two different notes")
            return end
        if len(pitches) > MAX_CHORD:
            self.error(number, column, f"a chord of {len(pitches)} notes: the robot has two beaters",
                       "keep two of the notes, like [CE]")
            return end
        length = next(iter(lengths)) * outer_length
        self._add(self._event(tuple(p for p, _ in pitches), tuple(b for _, b in pitches), length, number, column))
        return end

    def _event(self, pitches: tuple[int, ...], bars: tuple[int, ...], multiplier: Fraction, number: int,
               column: int) -> Event:
        assert self.unit is not None
        whole = multiplier * self.unit
        beat = self.tempo.beat
        return Event(onset=self.cursor / beat, duration=whole / beat, pitches=pitches, bars=bars,
                     measure=len(self.measures) - 1, line=number, column=column)

    def _add(self, event: Event) -> None:
        measure = self.measures[-1]
        if not measure.events and self.first_on_line:
            self.line_starts.append(event.measure)
        self.first_on_line = False
        measure.events.append(event)
        self.cursor += event.duration * self.tempo.beat

    def _bar_line(self, token: str) -> None:
        if self.measures[-1].events:
            self.ends.append(token)
            self.measures.append(_Measure(self.cursor))
        elif self.ends:
            self.ends[-1] = token if token != "|" else self.ends[-1]
        self.accidentals = {}

    def _song(self) -> Song | None:
        if self.measures and not self.measures[-1].events:
            self.measures.pop()
        else:
            self.ends.append("")
        events = tuple(e for m in self.measures for e in m.events)
        if not any(not e.is_rest for e in events) and not self.errors:
            number = self.fields["K"][1] if "K" in self.fields else 1
            self.error(number, 1, "the song has no notes", "write the notes on the lines below K:")
        self._check_measures()
        if self.errors:
            return None
        composer = "; ".join(self.composers)
        return Song(
            title=self.titles[0], events=events, composer=composer, meter=self.meter, unit=self.unit or
            Fraction(1, 8), tempo=self.tempo, key=self.key, transpose=self.transpose, number=self.number,
            titles=tuple(self.titles[1:]), info=tuple(self.info), lyrics=tuple(self.lyrics),
            line_starts=tuple(self.line_starts), measure_ends=tuple(self.ends), source=self.path,
            warnings=tuple(self.warnings),
        )

    def _check_measures(self) -> None:
        """Warn about a measure that does not fill the meter (a short first and last one are fine: a
        pickup and its complement)."""
        if self.meter.length is None:
            return
        expected = self.meter.length / self.tempo.beat
        last = len(self.measures) - 1
        for index, measure in enumerate(self.measures):
            total = sum((e.duration for e in measure.events), Fraction(0))
            if total == expected or not measure.events or (total < expected and index in (0, last)):
                continue
            first = measure.events[0]
            self.warn(first.line, first.column, f"measure {index + 1} lasts {format_beats(total)} beats, "
                      f"but M:{self.meter.text} has {format_beats(expected)} beats of {self.tempo.beat}",
                      "check the note lengths or the bar lines")


def parse_song(text: str, path: Path | str = "<song>", instrument: Instrument | None = None) -> Song:
    """Read a song from ABC text; raise SongProblem (with all problems found) when it cannot be played."""
    song, errors = check_song(text, path, instrument)
    if song is None:
        raise SongProblem(errors[0].path, errors[0].message, errors[0].line, errors[0].column, errors[0].fix,
                          tuple(errors[1:]), missing_bar=errors[0].missing_bar)
    return song


def check_song(text: str, path: Path | str = "<song>", instrument: Instrument | None = None
               ) -> tuple[Song | None, list[SongProblem]]:
    """(the song or None, every error) without raising: for an editor that underlines mistakes.
    Warnings are on the song (`song.warnings`)."""
    reader = _Reader(text, Path(path), instrument or load_instrument())
    song = reader.read()
    return (song if not reader.errors else None), reader.errors


def read_song(path: Path | str, instrument: Instrument | None = None) -> Song:
    """Read a song file (UTF-8)."""
    path = Path(path)
    try:
        text = read_text_file(path)
    except FileProblem as exc:
        fix = "save the song as UTF-8 plain text (.abc)" if exc.line else "check the file name"
        raise SongProblem(path, exc.message, exc.line, exc.column, fix) from exc
    return parse_song(text, path, instrument)


__all__ = ["HEADER_HELP", "MUSIC_HELP", "check_song", "parse_song", "read_song"]
