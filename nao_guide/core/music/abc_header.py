"""Reading a song's header (X:, T:, C:, M:, L:, Q:, K: and the information fields): the first half of
`abc_notation`'s reader, which also holds what the body needs to know (unit, meter, key signature)."""

from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

from nao_guide.core.instrument import Instrument
from nao_guide.core.music.abc_syntax import (
    FIELD_RE,
    HEADER_HELP,
    INFO_FIELDS,
    MAX_PROBLEMS,
    Refusal,
    key_signature,
    parse_meter,
    parse_tempo,
    parse_unit,
    strip_comment,
    unescape,
)
from nao_guide.core.music.song import Meter, SongProblem, Tempo, transpose_for


class HeaderReader:
    """The header half of one pass over a song's text (the body is read by `abc_notation`); problems are
    collected, not raised, so every mistake is reported."""

    def __init__(self, text: str, path: Path, instrument: Instrument) -> None:
        self.lines = [raw.rstrip("\r") for raw in text.lstrip("\ufeff").split("\n")]
        self.path = path
        self.instrument = instrument
        self.transpose = transpose_for(instrument)
        self.errors: list[SongProblem] = []
        self.warnings: list[SongProblem] = []
        self.fields: dict[str, tuple[str, int]] = {}
        self.titles: list[str] = []
        self.info: list[tuple[str, str]] = []
        self.composers: list[str] = []
        self.meter = Meter("none", None)
        self.unit: Fraction | None = None
        self.tempo = Tempo()
        self.tempo_field: tuple[str, Fraction | None, float | None, int, int, str] | None = None
        """(text, beat or None for plain Q:N, bpm or None, line, column, as written)."""
        self.key = "C"
        self.signature: dict[str, int] = {}
        self.number = 1

    # --- problems -----------------------------------------------------------------------------------
    def error(self, line: int, column: int | None, message: str, fix: str = "", missing_bar: bool = False) -> None:
        if len(self.errors) < MAX_PROBLEMS:
            self.errors.append(SongProblem(self.path, message, line, column, fix, missing_bar=missing_bar))

    def warn(self, line: int, column: int | None, message: str, fix: str = "") -> None:
        self.warnings.append(SongProblem(self.path, message, line, column, fix))

    # --- header -------------------------------------------------------------------------------------
    def header(self) -> int | None:
        """Read the header; the index of the body's first line, or None when there is no body to read."""
        first_field = True
        for index, raw in enumerate(self.lines):
            number = index + 1
            line = strip_comment(raw).strip()
            if not line:
                continue
            m = FIELD_RE.match(line)
            if not m:
                missing = "K:" if self.fields else "X:1, T:title and K:C"
                self.error(number, 1, f"music before the header is complete (no {missing} line yet)",
                           HEADER_HELP)
                return None
            letter, value = m.group(1), m.group(2).strip()
            if first_field and letter != "X":
                self.error(number, 1, f"a song starts with X: (its number), not {letter}:",
                           "put X:1 on the first line")
            first_field = False
            if self._field(letter, value, number):
                self._finish_header(number)
                return index + 1
        last = max(1, len(self.lines) if self.lines[-1].strip() else len(self.lines) - 1)
        if not self.fields:
            self.error(1, 1, "the file has no song in it", f"write a song: {HEADER_HELP}, then the notes")
        else:
            self.error(last, 1, "the header has no K: line, so the music never starts",
                       "end the header with K:C and write the notes below it")
        return None

    def _field(self, letter: str, value: str, number: int) -> bool:
        """Take one header field; True when it was K: (the end of the header)."""
        column = len(letter) + 2
        if letter in self.fields and letter in "XMLQK":
            self.error(number, 1, f"{letter}: is given twice (first on line {self.fields[letter][1]})",
                       "keep one of them")
            return letter == "K"
        self.fields.setdefault(letter, (value, number))
        if letter == "X":
            if not re.fullmatch(r"\d{1,6}", value):
                self.error(number, column, f"X: takes a whole number, not {value!r}", "write X:1")
            else:
                self.number = int(value)
        elif letter == "T":
            if value:
                self.titles.append(unescape(value))
            else:
                self.error(number, column, "the title is empty", "write the song's name after T:")
        elif letter == "C":
            if value:
                self.composers.append(unescape(value))
        elif letter == "M":
            self._meter(value, number, column)
        elif letter == "L":
            self._unit(value, number, column)
        elif letter == "Q":
            self._tempo(value, number, column)
        elif letter == "K":
            self._key(value, number, column)
            return True
        elif letter in INFO_FIELDS:
            self.info.append((letter, unescape(value)))
        elif letter == "w":
            self.error(number, 1, "lyrics (w:) belong below the music line they go with", "move it below K:")
        else:
            self.error(number, 1, f"unknown or unsupported header field {letter}:", HEADER_HELP)
        return False

    def _meter(self, value: str, number: int, column: int) -> None:
        result = parse_meter(value)
        if isinstance(result, Refusal):
            self.error(number, column, result.message, result.fix)
        else:
            self.meter = result

    def _unit(self, value: str, number: int, column: int) -> None:
        result = parse_unit(value)
        if isinstance(result, Refusal):
            self.error(number, column, result.message, result.fix)
        else:
            self.unit = result

    def _tempo(self, value: str, number: int, column: int) -> None:
        result = parse_tempo(value)
        if isinstance(result, Refusal):
            self.error(number, column, result.message, result.fix)
        else:
            self.tempo_field = (*result, number, column, value)

    def _key(self, value: str, number: int, column: int) -> None:
        signature = key_signature(value or "C")
        if signature is None:
            self.error(number, column, f"K:{value} is not a key this reader knows",
                       "write K:C (other keys: K:G, K:F, K:Am, K:D dor ...; no clefs or other settings)")
            return
        self.key = value or "C"
        self.signature = signature

    def _finish_header(self, k_line: int) -> None:
        if "T" not in self.fields:
            self.error(k_line, 1, "the song has no title", "add a line T:<the song's name> above K:")
        if self.unit is None:
            # ABC 2.1: without L:, the unit is 1/16 for meters below 3/4 and 1/8 otherwise.
            short = self.meter.length is not None and self.meter.length < Fraction(3, 4)
            self.unit = Fraction(1, 16) if short else Fraction(1, 8)
        if self.tempo_field is not None:
            text, beat, bpm, number, column, value = self.tempo_field
            if bpm is None:
                self.warn(number, column, f"Q:{value} names no speed: playing at {self.tempo.bpm:g} beats a minute",
                          "add the speed, e.g. Q:1/4=100")
                self.tempo = Tempo(self.tempo.bpm, beat or self.tempo.beat, text)
            elif beat is None:
                # Plain Q:N is N unit notes a minute (ABC 1.6, kept by 2.1).
                self.tempo = Tempo(bpm, self.unit, text)
                if self.unit != Fraction(1, 4):
                    self.warn(number, column, f"Q:{value} means {value} notes of length {self.unit} a minute in ABC",
                              f"write Q:{self.unit}={value} to say so, or Q:1/4=<speed> for quarter notes")
            else:
                self.tempo = Tempo(bpm, beat, text)
