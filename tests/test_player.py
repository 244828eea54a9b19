"""The player's schedule: on the beat at any tempo, arms that keep up (the own-side arm first, the other
where needed, alternating on fast passages), chords of two, and clear refusals naming the measure."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics.targets import bar_targets
from nao_guide.core.music.abc_notation import parse_song, read_song
from nao_guide.core.music.library import shipped_songs_dir
from nao_guide.core.music.song import Event, Meter, Song, Tempo
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.player import (
    BarTiming,
    PlannedStrike,
    TooFast,
    Unplayable,
    arm_steps,
    arms_from_targets,
    bar_timing,
    first_bars,
    lead_in,
    max_tempo,
    min_interval,
    nominal_arms_and_timing,
    own_side_arms,
    plan_song,
    timing_from_targets,
)

INSTRUMENT = load_instrument()
SHIPPED = sorted(shipped_songs_dir().glob("*.abc"))
ARMS, TIMING = nominal_arms_and_timing(INSTRUMENT)
HEAD = "X:1\nT:t\nM:4/4\nL:1/16\nQ:1/4={bpm}\nK:C\n"


def song(body: str, bpm: float = 120) -> Song:
    return parse_song(HEAD.format(bpm=bpm) + body, "t.abc", INSTRUMENT)


def assert_arms_keep_up(strikes: list[PlannedStrike], arms, timing) -> None:
    for side in SIDES:
        mine = [s for s in strikes if s.side is side]
        for s in mine:
            assert side in arms[s.bar]
        for a, b in itertools.pairwise(mine):
            assert b.time - a.time >= min_interval(timing, side, a.bar, b.bar) - 1e-9, (a, b)


FASTER = 1.1
"""Every shipped song also plays this much faster than written (Happy Birthday up to 113.5 beats a minute,
1.135 times, since a strike's rebound comes back down onto hover: 1.2 before)."""


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_song_plays_on_the_beat_at_its_tempo_and_another(path: Path):
    tune = read_song(path, INSTRUMENT)
    for bpm in (None, 60.0, tune.tempo.bpm * FASTER):
        strikes = plan_song(tune, INSTRUMENT, tempo=bpm)
        spb = 60.0 / (bpm or tune.tempo.bpm)
        sounding = [(e, p) for e in tune.notes for p in e.pitches]
        assert len(strikes) == len(sounding)
        for s, (event, pitch) in zip(strikes, sounding, strict=True):
            assert s.time == pytest.approx(float(event.onset) * spb, abs=1e-12)
            assert INSTRUMENT.bars[s.bar].midi == pitch and s.note == INSTRUMENT.bars[s.bar].note
            assert s.chord == event.is_chord and s.measure == event.measure
        assert [s.time for s in strikes] == sorted(s.time for s in strikes)
        assert_arms_keep_up(strikes, ARMS, TIMING)


def test_quarter_notes_are_evenly_spaced_and_the_tempo_scales_time():
    tune = song("C4 D4 E4 F4 | G4 A4 B4 c4 |]", bpm=96)
    times = [s.time for s in plan_song(tune, INSTRUMENT)]
    assert [round(b - a, 12) for a, b in itertools.pairwise(times)] == [0.625] * 7
    doubled = [s.time for s in plan_song(tune, INSTRUMENT, tempo=192)]
    assert doubled == pytest.approx([t / 2 for t in times])


def test_rests_keep_their_time():
    times = [s.time for s in plan_song(song("C4 z4 E4 z8 G4 |]", bpm=60), INSTRUMENT)]
    assert times == pytest.approx([0.0, 2.0, 5.0])


def test_each_bar_is_played_by_its_own_arm_when_there_is_time():
    strikes = plan_song(song("C4 D4 E4 F4 | G4 A4 B4 c4 | d4 e4 f4 g4 |]", bpm=80), INSTRUMENT)
    assert [s.side for s in strikes] == [Side.LEFT] * 6 + [Side.RIGHT] * 6


def test_a_fast_passage_takes_the_other_arm_where_it_reaches():
    fast = song("C4 G C G C G C G C G C G C G C |]", bpm=120)  # sixteenths, C5 and G5
    strikes = plan_song(fast, INSTRUMENT)
    assert Side.RIGHT in ARMS[4]
    assert {s.side for s in strikes if s.note == "C5"} == {Side.LEFT}
    assert {s.side for s in strikes if s.note == "G5"} == {Side.RIGHT}
    assert_arms_keep_up(strikes, ARMS, TIMING)
    slow = plan_song(fast, INSTRUMENT, tempo=40)
    assert {s.side for s in slow} == {Side.LEFT}
    with pytest.raises(TooFast):  # with each arm on its own half only, the left arm cannot keep up
        plan_song(fast, INSTRUMENT, arm_of_bar=own_side_arms(INSTRUMENT))


def test_a_fast_repeated_note_alternates_hands():
    roll = song("A/ A/ A/ A/ A/ A/ A/ A/ A4 |]", bpm=120)  # 32nd notes on A5: 62.5 ms apart
    same_bar = min_interval(TIMING, Side.LEFT, 5, 5)
    assert 0.0625 < same_bar < 0.125
    strikes = plan_song(roll, INSTRUMENT)
    sides = [s.side for s in strikes]
    assert all(a is not b for a, b in itertools.pairwise(sides[:8])), sides
    with pytest.raises(TooFast):
        plan_song(song("C/ C/ C/ C/ C4 |]"), INSTRUMENT)  # C5: only the left arm reaches it


def test_chords_of_two_take_one_arm_each_at_the_same_moment():
    jingle = read_song(shipped_songs_dir() / "jingle_bells.abc", INSTRUMENT)
    strikes = plan_song(jingle, INSTRUMENT)
    last = strikes[-2:]
    assert all(s.chord for s in last) and last[0].time == last[1].time
    assert {s.side for s in last} == {Side.LEFT, Side.RIGHT} and {s.note for s in last} == {"C5", "C6"}
    middle = plan_song(song("[Ac]4 [Bd]4 [GB]4 |]"), INSTRUMENT)
    assert [(s.note, s.side) for s in middle] == [("A5", Side.LEFT), ("C6", Side.RIGHT), ("B5", Side.LEFT),
                                                  ("D6", Side.RIGHT), ("G5", Side.LEFT), ("B5", Side.RIGHT)]


def test_a_chord_only_one_arm_reaches_is_refused_with_its_place():
    with pytest.raises(Unplayable) as caught:
        plan_song(song("C4 D4 | [CE]8 |]"), INSTRUMENT)
    problem = caught.value
    assert (problem.line, problem.column, problem.measure) == (7, 9, 1)
    assert "measure 2" in str(problem) and "C5 + E5" in str(problem) and "only the left arm" in str(problem)
    assert str(problem).startswith("t.abc:7:9:")


def test_a_bar_no_arm_reaches_is_refused():
    arms = dict(ARMS)
    arms[11] = ()
    with pytest.raises(Unplayable, match="no arm reaches G6"):
        plan_song(song("C4 g4 |]"), INSTRUMENT, arm_of_bar=arms)


def test_too_fast_names_measure_beat_line_column_and_the_fastest_tempo():
    fast = song("C4 C4 C4 C4 | C D C D C D C D c4 c4 |]", bpm=200)
    with pytest.raises(TooFast) as caught:
        plan_song(fast, INSTRUMENT)
    problem = caught.value
    assert (problem.line, problem.column, problem.measure) == (7, 17, 1)
    text = str(problem)
    assert "measure 2: beat 1 1/4 comes too fast at 200 beats a minute" in text
    assert "left arm needs" in text and "C5 to D5" in text
    assert problem.max_bpm is not None and f"--tempo {problem.max_bpm:g}" in text
    plan_song(fast, INSTRUMENT, tempo=problem.max_bpm)
    with pytest.raises(TooFast):
        plan_song(fast, INSTRUMENT, tempo=problem.max_bpm + 1.0)
    assert max_tempo(fast, INSTRUMENT) == problem.max_bpm


def test_max_tempo_of_songs_that_cannot_be_played():
    assert max_tempo(song("[CE]4 |]"), INSTRUMENT) is None
    assert max_tempo(song("C8 E8 |]"), INSTRUMENT) == 400  # the ceiling
    assert 300 < (max_tempo(song("C4 F4 |]"), INSTRUMENT) or 0) < 400


def test_a_tempo_out_of_range_is_refused():
    with pytest.raises(ValueError, match=r"outside 20\.\.400"):
        plan_song(song("C4 |]"), INSTRUMENT, tempo=1000)


def test_what_each_arm_does_and_when():
    tune = song("C4 G4 c4 e4 | [Cc]8 |]", bpm=120)
    strikes = plan_song(tune, INSTRUMENT)
    steps = arm_steps(strikes, TIMING)
    assert sum(len(v) for v in steps.values()) == len(strikes)
    for side, mine in steps.items():
        assert mine[0].previous_bar is None and mine[0].free_at == -math.inf and mine[0].slack == math.inf
        for step in mine:
            s = step.strike
            assert step.strike_at == pytest.approx(s.time - TIMING.contact_delay(side, s.bar))
            assert step.slack >= -1e-9
        for a, b in itertools.pairwise(mine):
            assert b.previous_bar == a.strike.bar
            assert b.free_at == pytest.approx(a.strike_at + TIMING.strike_duration(side, a.strike.bar))
            assert b.move_time == pytest.approx(TIMING.move_time(side, a.strike.bar, b.strike.bar))
    assert lead_in(strikes, TIMING) == pytest.approx(TIMING.contact_delay(Side.LEFT, 0))
    assert first_bars(strikes) == {Side.LEFT: 0, Side.RIGHT: 7}


def test_the_timing_comes_from_the_strike_of_the_pose():
    targets = bar_targets(ACCEPTED.corners()[0], INSTRUMENT)
    timing = timing_from_targets(targets)
    arms = arms_from_targets(targets)
    for t in targets:
        for side in t.sides:
            assert timing.contact_delay(side, t.index) == t.strike(side).contact_time
            assert timing.strike_duration(side, t.index) == t.strike(side).duration
    left_only = next(t.index for t in targets if t.sides == (Side.LEFT,))
    with pytest.raises(ValueError, match="right arm cannot play"):
        timing.contact_delay(Side.RIGHT, left_only)
    tune = read_song(shipped_songs_dir() / "old_macdonald.abc", INSTRUMENT)
    assert_arms_keep_up(plan_song(tune, INSTRUMENT, arm_of_bar=arms, timing=timing), arms, timing)


@pytest.mark.parametrize("pose", range(9), ids=["nominal", *(f"corner{i}" for i in range(8))])
def test_the_pose_free_bound_holds_anywhere_in_the_accepted_region(pose: int):
    T = [ACCEPTED.nominal_pose(), *ACCEPTED.corners()][pose]
    targets = bar_targets(T, INSTRUMENT)
    timing, bound = timing_from_targets(targets), bar_timing(INSTRUMENT)
    own = own_side_arms(INSTRUMENT)
    for t in targets:
        assert own[t.index][0] in t.sides  # each bar's own arm reaches it everywhere
    for side in SIDES:
        reach = [t.index for t in targets if side in t.sides]
        for a, b in itertools.product(reach, reach):
            assert min_interval(bound, side, a, b) >= min_interval(timing, side, a, b) - 1e-9, (side, a, b)


def test_another_instrument_maps_by_pitch(tmp_path: Path):
    text = (Path(INSTRUMENT.source)).read_text(encoding="utf-8")
    head, *bars = text.split("[[bar]]")
    eight = tmp_path / "eight.toml"
    head = head.replace('bars = ["E5", "E6"]', 'bars = ["D5", "B5"]')  # key-points on bars this one has
    eight.write_text(head + "[[bar]]".join(["", *bars[:8]]), encoding="utf-8")
    small = load_instrument(eight)
    assert small.notes == ("C5", "D5", "E5", "F5", "G5", "A5", "B5", "C6")
    tune = parse_song("X:1\nT:t\nL:1/4\nK:C\nC E G c | G E C2 |]\n", instrument=small)
    strikes = plan_song(tune, small)
    assert [s.note for s in strikes] == ["C5", "E5", "G5", "C6", "G5", "E5", "C5"]
    assert {s.side for s in strikes if s.note == "C6"} == {Side.RIGHT}


# --- the arm choice is the best there is -------------------------------------------------------------
FAST = BarTiming(bar_x=tuple(b.x for b in INSTRUMENT.bars), move_base=0.05, move_per_metre=0.5,
                 speed_fraction=1.0)
SHARED = {**own_side_arms(INSTRUMENT), 4: (Side.LEFT, Side.RIGHT), 5: (Side.LEFT, Side.RIGHT),
          6: (Side.RIGHT, Side.LEFT), 7: (Side.RIGHT, Side.LEFT)}


def _best_by_brute_force(tune: Song, bpm: float) -> int | None:
    """The fewest strikes by a bar's second arm over every assignment that keeps up (None: none does)."""
    notes = [(float(e.onset) * 60 / bpm, e.bars) for e in tune.notes]
    choices = []
    for _, bars in notes:
        if len(bars) == 1:
            choices.append([{s: bars[0]} for s in SHARED[bars[0]]])
        else:
            choices.append([{s: bars[0], s.other: bars[1]} for s in SIDES
                            if s in SHARED[bars[0]] and s.other in SHARED[bars[1]]])
    best = None
    for pick in itertools.product(*choices):
        last: dict[Side, tuple[float, int]] = {}
        ok, cost = True, 0
        for (time, _), option in zip(notes, pick, strict=True):
            for side, bar in option.items():
                cost += SHARED[bar][0] is not side
                if side in last and time - last[side][0] < min_interval(FAST, side, last[side][1], bar) - 1e-9:
                    ok = False
                last[side] = (time, bar)
        if ok and (best is None or cost < best):
            best = cost
    return best


@settings(max_examples=120, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.one_of(st.integers(0, 11).map(lambda b: (b,)),
                                    st.tuples(st.integers(0, 5), st.integers(6, 11))),
                          st.sampled_from([Fraction(1, 4), Fraction(1, 2), Fraction(1)])),
                min_size=1, max_size=9),
       st.sampled_from([60.0, 120.0, 240.0]))
def test_the_plan_switches_arms_as_little_as_any_plan_that_keeps_up(notes, bpm):
    events, onset = [], Fraction(0)
    for bars, length in notes:
        events.append(Event(onset, length, tuple(INSTRUMENT.bars[b].midi for b in bars), tuple(bars)))
        onset += length
    tune = Song(title="random", events=tuple(events), meter=Meter("none", None), tempo=Tempo(bpm))
    best = _best_by_brute_force(tune, bpm)
    try:
        strikes = plan_song(tune, INSTRUMENT, arm_of_bar=SHARED, timing=FAST)
    except TooFast:
        assert best is None
        return
    assert best is not None
    assert sum(SHARED[s.bar][0] is not s.side for s in strikes) == best
    assert_arms_keep_up(strikes, SHARED, FAST)
