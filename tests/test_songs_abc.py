"""The ABC song format: every shipped song reads and fits, the subset reads as ABC 2.1 says, every mistake
is reported with its line and column, and writing a song back gives the same song."""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nao_guide.core.instrument import load_instrument
from nao_guide.core.music.abc_notation import check_song, parse_song, read_song
from nao_guide.core.music.abc_syntax import Refusal, key_signature, parse_meter, parse_tempo, parse_unit
from nao_guide.core.music.abc_writer import write_song
from nao_guide.core.music.library import shipped_songs_dir
from nao_guide.core.music.song import Event, Meter, Song, SongProblem, Tempo, transpose_for

INSTRUMENT = load_instrument()
SHIPPED = sorted(shipped_songs_dir().glob("*.abc"))
HEAD = "X:1\nT:Test\nM:4/4\nL:1/4\nQ:1/4=120\nK:C\n"


def musical(song: Song) -> tuple[object, ...]:
    """What a song is, without where it was read from."""
    events = tuple(dataclasses.replace(e, line=0, column=0) for e in song.events)
    return (song.title, song.titles, song.composer, song.meter, song.unit, song.tempo, song.key, song.number,
            song.info, song.lyrics, song.line_starts, song.measure_ends, song.transpose, events)


def errors_of(text: str) -> list[SongProblem]:
    song, errors = check_song(text, "t.abc", INSTRUMENT)
    assert song is None and errors
    return errors


def test_at_least_ten_songs_are_shipped():
    assert len(SHIPPED) >= 10
    titles = {read_song(p).title for p in SHIPPED}
    for wanted in ("Twinkle, Twinkle, Little Star", "Happy Birthday to You", "Ode to Joy", "Jingle Bells"):
        assert wanted in titles


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_song_reads_fits_and_has_no_warnings(path: Path):
    song = read_song(path, INSTRUMENT)
    assert song.title and song.notes
    assert not song.warnings, [str(w) for w in song.warnings]
    for event in song.notes:
        assert len(event.pitches) == len(event.bars) <= 2
        for pitch, bar in zip(event.pitches, event.bars, strict=True):
            assert INSTRUMENT.bars[bar].midi == pitch
    assert all(a.end == b.onset for a, b in zip(song.events, song.events[1:], strict=False))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_song_writes_back_to_itself(path: Path):
    song = read_song(path, INSTRUMENT)
    again = parse_song(write_song(song), path, INSTRUMENT)
    assert musical(again) == musical(song)


def test_notes_map_onto_the_twelve_bars_in_order():
    song = parse_song(HEAD + "C D E F G A B c d e f g |]\n")
    assert [e.bars[0] for e in song.notes] == list(range(12))
    assert [INSTRUMENT.bars[e.bars[0]].note for e in song.notes] == list(INSTRUMENT.notes)
    assert transpose_for(INSTRUMENT) == 12


def test_lengths_rests_and_beats():
    song = parse_song(HEAD + "C2 C/2 C3/2 C/ C// z C3/ z2 |]\n")
    assert [e.duration for e in song.events] == [2, Fraction(1, 2), Fraction(3, 2), Fraction(1, 2),
                                                Fraction(1, 4), 1, Fraction(3, 2), 2]
    assert [e.onset for e in song.events][:3] == [0, 2, Fraction(5, 2)]
    assert [e.is_rest for e in song.events] == [False] * 5 + [True, False, True]


def test_unit_length_and_tempo_beats():
    eighths = parse_song("X:1\nT:t\nM:6/8\nL:1/8\nQ:3/8=60\nK:C\nC3 D3 |]\n")
    assert eighths.tempo == Tempo(60.0, Fraction(3, 8))
    assert [e.duration for e in eighths.events] == [1, 1]  # a dotted quarter is one beat of 3/8
    assert eighths.duration_seconds() == pytest.approx(2.0)
    plain = parse_song("X:1\nT:t\nL:1/4\nQ:120\nK:C\nC D |]\n")
    assert plain.tempo == Tempo(120.0, Fraction(1, 4)) and not plain.warnings
    old_style = parse_song("X:1\nT:t\nL:1/8\nQ:120\nK:C\nC D |]\n")
    assert old_style.tempo == Tempo(120.0, Fraction(1, 8))  # ABC: 120 unit notes a minute
    assert old_style.warnings and "Q:1/8=120" in str(old_style.warnings[0])


def test_default_unit_length_follows_the_meter_as_in_abc():
    assert parse_song("X:1\nT:t\nM:2/4\nK:C\nC|]\n").unit == Fraction(1, 16)
    assert parse_song("X:1\nT:t\nM:3/4\nK:C\nC|]\n").unit == Fraction(1, 8)
    assert parse_song("X:1\nT:t\nK:C\nC|]\n").unit == Fraction(1, 8)


def test_default_tempo_is_a_hundred_quarter_notes():
    song = parse_song("X:1\nT:t\nL:1/4\nK:C\nC D E F|]\n")
    assert song.tempo == Tempo(100.0, Fraction(1, 4))
    assert song.duration_seconds() == pytest.approx(2.4)


def test_chords_of_two_and_bar_lines():
    song = parse_song(HEAD + "[Ce] [G,G]2 || [c'A]/ |\n".replace("[G,G]2", "[Gc]2").replace("[c'A]/", "[Ac]/"))
    assert [e.pitches for e in song.events] == [(72, 88), (79, 84), (81, 84)]
    assert [e.duration for e in song.events] == [1, 2, Fraction(1, 2)]
    assert all(e.is_chord for e in song.events)
    assert song.measure_ends == ("||", "|")
    assert [e.measure for e in song.events] == [0, 0, 1]


def test_a_chord_takes_its_notes_lowest_first_and_a_shared_length():
    song = parse_song(HEAD + "[eC]2 [c2e2] |\n")
    assert song.events[0].pitches == (72, 88) and song.events[0].duration == 2
    assert song.events[1].duration == 2


def test_accidentals_last_to_the_bar_line_and_the_key_signature_applies():
    # an instrument with an F sharp bar beside the F, as another instrument file could have
    bars = [*INSTRUMENT.bars[:4], dataclasses.replace(INSTRUMENT.bars[3], note="F#5", midi=78), *INSTRUMENT.bars[4:11]]
    sharp = dataclasses.replace(INSTRUMENT, bars=tuple(dataclasses.replace(b, index=i) for i, b in enumerate(bars)))
    song = parse_song(HEAD.replace("K:C", "K:G") + "F =F F | F |]\n", instrument=sharp)
    assert [e.pitches[0] for e in song.events] == [78, 77, 77, 78]  # =F holds to the bar line
    written = write_song(song)
    assert musical(parse_song(written, instrument=sharp)) == musical(song)
    assert key_signature("D") == {"F": 1, "C": 1}
    assert key_signature("Dm") == {"B": -1}
    assert key_signature("A minor") == {} and key_signature("E dor") == {"F": 1, "C": 1}
    assert key_signature("H") is None


def test_a_key_whose_sharps_the_tune_never_meets_is_fine():
    song = parse_song(HEAD.replace("K:C", "K:G") + "G A B c | d2 D2 |]\n")
    assert [INSTRUMENT.bars[e.bars[0]].note for e in song.notes] == ["G5", "A5", "B5", "C6", "D6", "D5"]


def test_one_header_field_at_a_time_for_an_editor():
    assert parse_meter("6/8") == Meter("6/8", Fraction(3, 4)) and parse_meter("none") == Meter("none", None)
    assert parse_unit("1/8") == Fraction(1, 8)
    assert parse_tempo('"Allegro" 3/8=60') == ("Allegro", Fraction(3, 8), 60.0)
    assert parse_tempo("120") == ("", None, 120.0)
    for refused in (parse_meter("7/5"), parse_unit("1/6"), parse_tempo("1/4=5000")):
        assert isinstance(refused, Refusal) and refused.message and refused.fix


def test_header_fields_are_kept():
    text = ("X:7\nT:Frère Jacques\nT:Vader Jacob\nC:Lotte (7)\nO:France\nN:100\\% traditional\nM:C\nL:1/4\n"
            "Q:\"Allegro\" 1/4=132\nK:C\nC D E C | C D E C |]\nw:Fre-re Ja-cques\n")
    song = parse_song(text)
    assert (song.number, song.title, song.titles, song.composer) == (7, "Frère Jacques", ("Vader Jacob",),
                                                                       "Lotte (7)")
    assert song.info == (("O", "France"), ("N", "100% traditional"))
    assert song.meter == Meter("C", Fraction(1)) and song.tempo.text == "Allegro" and song.tempo.bpm == 132
    assert song.lyrics == ((0, "Fre-re Ja-cques"),)
    assert musical(parse_song(write_song(song))) == musical(song)


def test_comments_and_layout():
    song = parse_song("% a song\nX:1\nT:t % the title\nL:1/4\nK:C\n% first line\nC D | E F |  % end\n"
                      "G A | B c |]\n")
    assert song.title == "t" and len(song.notes) == 8
    assert song.line_starts == (0, 2)
    assert [(e.line, e.column) for e in song.notes][:3] == [(7, 1), (7, 3), (7, 7)]


def test_a_measure_of_the_wrong_length_is_a_warning_but_an_upbeat_is_not():
    upbeat = parse_song("X:1\nT:t\nM:3/4\nL:1/4\nK:C\nG | A G c | B2 |]\n")
    assert not upbeat.warnings
    wrong = parse_song("X:1\nT:t\nM:3/4\nL:1/4\nK:C\nG | A G c | B2 c d | A G c |\n")
    assert len(wrong.warnings) == 1
    w = wrong.warnings[0]
    assert w.line == 6 and w.column == 13 and "measure 3 lasts 4 beats" in str(w)


# --- mistakes ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(("body", "line", "column", "words"), [
    ("C D H E |\n", 7, 5, ["unknown symbol 'H'", "allowed in the music", "C D E F G A B c d e f g"]),
    ("C D c' |\n", 7, 5, ["c' is C7", "no C7 bar", "C5 to G6", "C D E F G A B c d e f g"]),
    ("C ^F |\n", 7, 3, ["^F is F#5", "no F#5 bar"]),
    ("C _B |\n", 7, 3, ["_B is Bb5"]),
    ("C C, |\n", 7, 3, ["C, is C4"]),
    ("C>D |\n", 7, 2, ["broken rhythm", "A3/2 B/2"]),
    ("C-C |\n", 7, 2, ["cannot be held", "C2"]),
    ("(3CDE |\n", 7, 1, ["tuplets"]),
    ('"Am"C |\n', 7, 1, ["chord names"]),
    ("{g}C |\n", 7, 1, ["grace notes"]),
    ("[CEG] |\n", 7, 1, ["3 notes", "two beaters"]),
    ("[CC] |\n", 7, 1, ["same note twice"]),
    ("[C2E] |\n", 7, 1, ["same"]),
    ("[CE |\n", 7, 1, ["no closing ]"]),
    ("[] |\n", 7, 1, ["empty chord"]),
    ("[M:3/4] C |\n", 7, 1, ["inline fields"]),
    ("|: C D :|\n", 7, 2, ["repeats"]),
    ("C D |1 E :|2 F |\n", 7, 5, ["repeats"]),
    ("C0 |\n", 7, 1, ["cannot last 0"]),
    ("C999 |\n", 7, 1, ["lengths run from"]),
    ("C 2 |\n", 7, 3, ["right after its note"]),
    ("C# |\n", 7, 2, ["^F for F sharp"]),
    ("x2 |\n", 7, 1, ["use z for a rest"]),
    ("C D\n\nE F |\n", 8, 1, ["blank line"]),
    ("C D\nM:3/4\nE F |\n", 8, 1, ["belong above K:"]),
    ("C \u00e9 |\n", 7, 3, ["unknown symbol 'é'"]),
])
def test_a_mistake_in_the_music_names_line_column_and_what_to_write(body, line, column, words):
    errors = errors_of(HEAD + body)
    first = errors[0]
    assert (first.line, first.column) == (line, column), str(first)
    for w in words:
        assert w in str(first), (w, str(first))
    assert str(first).startswith(f"t.abc:{line}:{column}: ")


@pytest.mark.parametrize(("text", "line", "words"), [
    ("", 1, ["no song"]),
    ("C D E\n", 1, ["music before the header"]),
    ("T:t\nX:1\nK:C\nC|\n", 1, ["starts with X:"]),
    ("X:1\nT:t\nC D E\n", 3, ["no K:"]),
    ("X:1\nT:t\nL:1/4\n", 3, ["no K: line"]),
    ("X:1\nK:C\nC|\n", 2, ["no title"]),
    ("X:1\nT:\nK:C\nC|\n", 2, ["title is empty"]),
    ("X:one\nT:t\nK:C\nC|\n", 1, ["whole number"]),
    ("X:1\nT:t\nM:4/3\nK:C\nC|\n", 3, ["M:4/3", "M:4/4"]),
    ("X:1\nT:t\nL:1/3\nK:C\nC|\n", 3, ["L:1/3", "L:1/8"]),
    ("X:1\nT:t\nQ:fast\nK:C\nC|\n", 3, ["Q:fast", "Q:1/4=100"]),
    ("X:1\nT:t\nQ:1/4=1000\nK:C\nC|\n", 3, ["out of range", "20 to 400"]),
    ("X:1\nT:t\nK:H\nC|\n", 3, ["K:H", "K:C"]),
    ("X:1\nT:t\nK:C clef=bass\nC|\n", 3, ["K:C clef=bass"]),
    ("X:1\nT:t\nV:1\nK:C\nC|\n", 3, ["unknown or unsupported header field V:"]),
    ("X:1\nT:t\nM:4/4\nM:3/4\nK:C\nC|\n", 4, ["given twice"]),
    ("X:1\nT:t\nK:C\n| z2 |\n", 3, ["no notes"]),
])
def test_a_malformed_header_names_its_line(text, line, words):
    first = errors_of(text)[0]
    assert first.line == line, str(first)
    for w in words:
        assert w in str(first), (w, str(first))


def test_every_mistake_is_reported_at_once():
    errors = errors_of(HEAD + "C H D | c' E |\nF G > A |\n")
    assert [(e.line, e.column) for e in errors] == [(7, 3), (7, 9), (8, 5)]
    with pytest.raises(SongProblem) as caught:
        parse_song(HEAD + "C H D | c' E |\nF G > A |\n", "t.abc")
    assert caught.value.line == 7 and len(caught.value.problems) == 3
    assert "and 2 more problems" in str(caught.value)


def test_found_by_fuzzing_a_whole_note_beat_and_tabs_in_a_title_write_back():
    song = parse_song("X:1\nT:A\tlittle  song\nL:1/4\nQ:4/4=60\nK:C\nC D |]\n")
    assert song.title == "A little song" and song.tempo.beat == 1
    assert musical(parse_song(write_song(song))) == musical(song)
    assert "beat that is not a note length" in str(errors_of("X:1\nT:t\nQ:16/4=60\nK:C\nC|\n")[0])


def test_a_file_that_is_not_utf8_names_the_line(tmp_path):
    path = tmp_path / "latin1.abc"
    path.write_bytes((HEAD + "C D |\nT:caf\xe9\n").encode("latin-1"))
    with pytest.raises(SongProblem) as caught:
        read_song(path)
    assert caught.value.line == 8 and caught.value.column == 6 and "UTF-8" in str(caught.value)


def test_a_missing_file_says_so(tmp_path):
    with pytest.raises(SongProblem, match=r"cannot read the file.*check the file name"):
        read_song(tmp_path / "nope.abc")


# --- fuzzing ----------------------------------------------------------------------------------------
ABC_CHARS = "ABCDEFGabcdefgzxZ^_=',/0123456789|[]:()<>-~.!+\"{}% \t\\#HwXTKMLQ\u00e9\u00a0"
FUZZ = settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
"""Deterministic (DESIGN.md: every random thing takes a seed); a longer random run found the cases kept below."""


def _assert_well_reported(text: str) -> None:
    lines = max(1, len(text.split("\n")))
    song, errors = check_song(text, "fuzz.abc", INSTRUMENT)
    if song is None:
        assert errors
        for e in errors:
            assert e.line is not None and 1 <= e.line <= lines, str(e)
            assert e.column is None or e.column >= 1
            assert str(e).startswith(f"fuzz.abc:{e.line}")
    else:
        assert not errors
        assert musical(parse_song(write_song(song), instrument=INSTRUMENT)) == musical(song)


@FUZZ
@given(st.text(alphabet=ABC_CHARS + "\n", max_size=200))
def test_random_text_never_crashes_and_every_error_names_a_line(body: str):
    _assert_well_reported(HEAD + body)
    _assert_well_reported(body)


@FUZZ
@given(st.sampled_from(SHIPPED), st.data())
def test_damaged_shipped_songs_never_crash(path: Path, data: st.DataObject):
    text = path.read_text(encoding="utf-8")
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(text)))
        if data.draw(st.booleans()) and text:
            text = text[:at] + text[at + 1:]
        else:
            text = text[:at] + data.draw(st.sampled_from(ABC_CHARS + "\n")) + text[at:]
    _assert_well_reported(text)


_length = st.sampled_from([Fraction(1, 4), Fraction(1, 2), Fraction(3, 4), Fraction(1), Fraction(3, 2),
                           Fraction(2), Fraction(3), Fraction(4)])
_sound = st.one_of(st.just(()), st.lists(st.integers(0, 11), min_size=1, max_size=2, unique=True))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(st.tuples(_sound, _length), min_size=1, max_size=30), st.sampled_from(["C", "Am", "G"]))
def test_any_song_written_reads_back_the_same(events, key):
    events = [*events, ([0], Fraction(1))]  # a song has at least one note
    out, onset = [], Fraction(0)
    for bars, length in events:
        bars = tuple(sorted(bars))
        out.append(Event(onset, length, tuple(INSTRUMENT.bars[b].midi for b in bars), bars, measure=len(out) // 3))
        onset += length
    song = Song(title="Generated", events=tuple(out), tempo=Tempo(90.0), unit=Fraction(1, 4), key=key,
                meter=Meter("none", None), measure_ends=tuple("|" for _ in range(out[-1].measure + 1)))
    again = parse_song(write_song(song), instrument=INSTRUMENT)
    assert [(e.onset, e.duration, e.pitches, e.bars, e.measure) for e in again.events] == \
        [(e.onset, e.duration, e.pitches, e.bars, e.measure) for e in song.events]
