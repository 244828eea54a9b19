"""A song -> a timed strike plan: which arm strikes which bar, and when the beater must touch it.

Planning only: nothing here drives a robot. The plan puts every contact on the beat (a note's onset in
seconds from the song's start, at the song's tempo or one given) and chooses the arms:

- each bar lists the arms that reach it, the arm of its own side first (`arms_from_targets`: what the
  kinematics found for the instrument's pose, where the bars near the middle are reached by both;
  `nominal_arms_and_timing` for the middle of the accepted region before the pose is known;
  `own_side_arms`: the left arm for the left half only, which holds anywhere in the region);
- the plan uses each bar's own arm unless that arm cannot get there in time, then the other arm where it
  reaches, and among plans that switch arms equally often it keeps the most spare time (a dynamic
  programme over the notes, exact);
- a chord of two notes takes one arm each;
- when a passage is too fast for the arms, `TooFast` names the measure, the line and the column, says which
  arm cannot get where in time, and gives the fastest tempo at which the whole song can be played.

How long an arm needs between two strikes comes from an `ArmTiming` (`core/kinematics/timing.py`; its names
are re-exported here). `arm_steps` turns a plan into what each arm must do and when: when to start each
strike so that it lands on the beat, and the window for moving between bars. Those are the helpers an
executor needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.kinematics.timing import (
    ArmMap,
    ArmTiming,
    BarTiming,
    TargetTiming,
    arms_from_targets,
    bar_timing,
    min_interval,
    nominal_arms_and_timing,
    own_side_arms,
    timing_from_targets,
    with_defaults,
)
from nao_guide.core.music.song import MAX_BPM, MIN_BPM, Song, SongProblem, format_beats
from nao_guide.core.nao_model import SIDES, Side

EPSILON = 1e-9
TEMPO_RESOLUTION = 0.5
"""`max_tempo` finds the fastest playable tempo to this many beats a minute."""


class Unplayable(SongProblem):
    """The arms cannot play this song on this instrument as placed (a bar no arm reaches, a chord whose
    notes only one arm reaches). `measure` is 0-based."""

    def __init__(self, song: Song, event_index: int, message: str, fix: str) -> None:
        event = song.events[event_index]
        self.measure = event.measure
        self.event = event_index
        super().__init__(song.source or "<song>", f"measure {event.measure + 1}: {message}", event.line or None,
                         event.column or None, fix)


class TooFast(Unplayable):
    """A passage comes faster than the arms can follow; `max_bpm` is the fastest tempo at which the whole
    song can be played (None if it cannot at any tempo)."""

    def __init__(self, song: Song, event_index: int, message: str, max_bpm: float | None) -> None:
        self.max_bpm = max_bpm
        fix = (f"play it at {max_bpm:g} beats a minute or slower (--tempo {max_bpm:g}), or give the notes "
               "there more time" if max_bpm else "give the notes there more time")
        super().__init__(song, event_index, message, fix)


@dataclass(frozen=True)
class PlannedStrike:
    """One contact of a beater with a bar."""

    time: float
    """When the beater touches the bar: seconds from the song's start (its beat 0)."""
    bar: int
    note: str
    side: Side
    chord: bool
    """Part of a chord of two (the other arm strikes at the same time)."""
    event: int
    """Index of the note in `song.events`."""
    measure: int
    """0-based measure (bar of music)."""
    beat: Fraction
    """Onset in beats from the song's start."""
    line: int = 0
    column: int = 0


Strike = PlannedStrike
"""The issue's name for a planned strike (kinematics has its own `Strike`: the joint keys of one blow)."""


@dataclass(frozen=True)
class _Note:
    event: int
    time: float
    bars: tuple[int, ...]


def _notes(song: Song, bpm: float | None) -> list[_Note]:
    spb = song.seconds_per_beat(bpm)
    return [_Note(i, float(e.onset) * spb, e.bars) for i, e in enumerate(song.events) if not e.is_rest]


_Last = tuple[int, int] | None
"""(note index, bar) of an arm's last strike, None if it has none that still matters."""
_State = tuple[_Last, _Last]
_Cost = tuple[int, float]
"""(strikes by an arm that is not the bar's first choice, minus the smallest spare time)."""


def _options(note: _Note, arms: ArmMap) -> list[dict[Side, int]]:
    if len(note.bars) == 1:
        return [{side: note.bars[0]} for side in arms.get(note.bars[0], ())]
    a, b = note.bars
    return [{s: a, s.other: b} for s in SIDES if s in arms.get(a, ()) and s.other in arms.get(b, ())]


def _assign(song: Song, instrument: Instrument, notes: list[_Note], arms: ArmMap, timing: ArmTiming
            ) -> tuple[list[dict[Side, int]] | None, int, str]:
    """The best arm for every note, or (None, index of the first note that cannot be reached in time,
    why). Viterbi over states (last strike of each arm)."""
    reach = {s: [bar for bar, sides in arms.items() if s in sides] for s in SIDES}
    horizon = max((min_interval(timing, s, a, b) for s in SIDES for a in reach[s] for b in reach[s]), default=0.0)
    start: _State = (None, None)
    layer: dict[_State, _Cost] = {start: (0, -math.inf)}
    back: list[dict[_State, tuple[_State, dict[Side, int]]]] = []
    for k, note in enumerate(notes):
        options = _options(note, arms)
        following: dict[_State, _Cost] = {}
        came_from: dict[_State, tuple[_State, dict[Side, int]]] = {}
        worst: tuple[float, str] | None = None
        for state, cost in layer.items():
            for option in options:
                slack = math.inf
                failed = ""
                for side, bar in option.items():
                    last = state[SIDES.index(side)]
                    if last is None:
                        continue
                    gap = note.time - notes[last[0]].time
                    need = min_interval(timing, side, last[1], bar)
                    slack = min(slack, gap - need)
                    if gap + EPSILON < need:
                        failed = _too_fast_reason(side, instrument, notes[last[0]], last[1], bar, gap, need)
                if failed:
                    if worst is None or slack > worst[0]:
                        worst = (slack, failed)
                    continue
                new = list(state)
                for side, bar in option.items():
                    new[SIDES.index(side)] = (k, bar)
                for i, last in enumerate(new):  # an arm idle for longer than any move needs is free
                    if last is not None and note.time - notes[last[0]].time > horizon:
                        new[i] = None
                switches = sum(1 for side, bar in option.items() if arms[bar][0] != side)
                new_cost = (cost[0] + switches, max(cost[1], -slack))
                key = (new[0], new[1])
                if key not in following or new_cost < following[key]:
                    following[key] = new_cost
                    came_from[key] = (state, option)
        if not following:
            return None, k, worst[1] if worst else ""
        layer = following
        back.append(came_from)
    state = min(layer, key=lambda st: layer[st])
    path: list[dict[Side, int]] = []
    for came_from in reversed(back):
        state, option = came_from[state]
        path.append(option)
    return path[::-1], -1, ""


def _too_fast_reason(side: Side, instrument: Instrument, before: _Note, start: int, goal: int, gap: float,
                     need: float) -> str:
    what = (f"strike {instrument.bars[goal].note} again" if start == goal else
            f"get from {instrument.bars[start].note} to {instrument.bars[goal].note}")
    return (f"the {side.value} arm needs {need:.2f} s to {what} and has {gap:.2f} s "
            f"(from {before.time:.2f} s into the song)")


def _check_reach(song: Song, instrument: Instrument, notes: list[_Note], arms: ArmMap) -> None:
    for note in notes:
        if _options(note, arms):
            continue
        names = [instrument.bars[b].note for b in note.bars]
        missing = [instrument.bars[b].note for b in note.bars if not arms.get(b)]
        if missing:
            raise Unplayable(song, note.event, f"no arm reaches {' and '.join(missing)} with the instrument "
                             "where it is", "place the instrument where the robot can reach every bar")
        sides = {s.value for b in note.bars for s in arms[b]}
        raise Unplayable(song, note.event, f"the chord {' + '.join(names)} needs one arm for each note, but "
                         f"only the {' and '.join(sorted(sides))} arm reaches them",
                         "choose two notes further apart (one on each half of the instrument)")


def plan_song(song: Song, instrument: Instrument | None = None, *, tempo: float | None = None,
              arm_of_bar: ArmMap | None = None, timing: ArmTiming | None = None,
              from_event: int = 0) -> list[PlannedStrike]:
    """The strikes that play `song`, in time order (a chord's two strikes at the same time, left first);
    with `from_event`, only those of the events from that one on (the rest of a song after a pause: the
    arms start it from wherever they are), at their times in the whole song.

    `tempo`: beats (of the song's beat note) a minute, default the song's. `arm_of_bar`: which arms reach
    which bar, the preferred first; `timing`: how fast the arms are (the shortest time between two strikes
    of one arm is `min_interval(timing, side, bar, next_bar)`). Both default to the kinematics at the nominal placement
    (`nominal_arms_and_timing`); an executor passes `arms_from_targets(targets)` and
    `timing_from_targets(targets)` for where the instrument actually stands.
    Raises `Unplayable` when a note has no arm, `TooFast` when the arms cannot keep up."""
    instrument = instrument or load_instrument()
    if tempo is not None and not (math.isfinite(tempo) and MIN_BPM <= tempo <= MAX_BPM):
        raise ValueError(f"tempo {tempo!r} is outside {MIN_BPM:g}..{MAX_BPM:g} beats a minute")
    arms, timing = with_defaults(instrument, arm_of_bar, timing)
    notes = [n for n in _notes(song, tempo) if n.event >= from_event]
    _check_reach(song, instrument, notes, arms)
    assignment, failed, why = _assign(song, instrument, notes, arms, timing)
    if assignment is None:
        bpm = tempo if tempo is not None else song.tempo.bpm
        fastest = max_tempo(song, instrument, arm_of_bar=arms, timing=timing, below=bpm)
        index = notes[failed].event
        raise TooFast(song, index, f"beat {format_beats(song.beat_in_measure(index))} comes too fast at {bpm:g} "
                      f"beats a minute: {why}", fastest)
    strikes = []
    for note, option in zip(notes, assignment, strict=True):
        event = song.events[note.event]
        for side in SIDES:
            if side in option:
                bar = option[side]
                strikes.append(PlannedStrike(
                    time=note.time, bar=bar, note=instrument.bars[bar].note, side=side, chord=len(option) > 1,
                    event=note.event, measure=event.measure, beat=event.onset, line=event.line,
                    column=event.column))
    return strikes


def max_tempo(song: Song, instrument: Instrument | None = None, *, arm_of_bar: ArmMap | None = None,
              timing: ArmTiming | None = None, below: float = MAX_BPM) -> float | None:
    """The fastest tempo (beats a minute, to TEMPO_RESOLUTION, at most `below`) at which the arms can play
    the whole song, or None if they cannot at any tempo."""
    instrument = instrument or load_instrument()
    arms, timing = with_defaults(instrument, arm_of_bar, timing)

    def playable(bpm: float) -> bool:
        try:
            _check_reach(song, instrument, _notes(song, bpm), arms)
        except Unplayable:
            return False
        return _assign(song, instrument, _notes(song, bpm), arms, timing)[0] is not None

    top = min(below, MAX_BPM)
    if playable(top):
        return top
    if not playable(MIN_BPM):
        return None
    lo, hi = MIN_BPM, top
    while hi - lo > TEMPO_RESOLUTION / 2:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if playable(mid) else (lo, mid)
    best = math.floor(lo / TEMPO_RESOLUTION) * TEMPO_RESOLUTION
    up = best + TEMPO_RESOLUTION  # the bisection stops short of a step that may still play
    return up if up < hi and playable(up) else best


@dataclass(frozen=True)
class ArmStep:
    """What one arm does for one of its strikes, in seconds from the song's start."""

    strike: PlannedStrike
    previous_bar: int | None
    """The bar of this arm's strike before (None: its first, from wherever it waits)."""
    free_at: float
    """When this arm's previous strike is over (its command back at hover); -inf for its first strike."""
    move_time: float
    """How long the move from the previous bar's hover takes (0 for the same bar or the first strike)."""
    strike_at: float
    """When to start the strike's motion so that the beater touches the bar on the beat."""
    slack: float
    """Spare time: strike_at - (free_at + move_time + settle); inf for the first strike."""


def arm_steps(strikes: Sequence[PlannedStrike], timing: ArmTiming) -> dict[Side, list[ArmStep]]:
    """Each arm's strikes with when to start them (contact delay before the beat) and the window for
    the move between bars before them."""
    steps: dict[Side, list[ArmStep]] = {side: [] for side in SIDES}
    for strike in strikes:
        mine = steps[strike.side]
        start = strike.time - timing.contact_delay(strike.side, strike.bar)
        if not mine:
            mine.append(ArmStep(strike, None, -math.inf, 0.0, start, math.inf))
            continue
        before = mine[-1]
        free = before.strike_at + timing.strike_duration(strike.side, before.strike.bar)
        move = timing.move_time(strike.side, before.strike.bar, strike.bar)
        mine.append(ArmStep(strike, before.strike.bar, free, move, start, start - (free + move + timing.settle)))
    return steps


def lead_in(strikes: Sequence[PlannedStrike], timing: ArmTiming) -> float:
    """How long before the song's beat 0 the first strike must start (0 if none starts before it): the
    executor starts its clock this much earlier, with each arm already hovering over its first bar."""
    starts = [s.time - timing.contact_delay(s.side, s.bar) for s in strikes]
    return max(0.0, -min(starts, default=0.0))


def first_bars(strikes: Sequence[PlannedStrike]) -> dict[Side, int]:
    """The bar each arm strikes first: where it should hover before the song starts."""
    out: dict[Side, int] = {}
    for s in strikes:
        out.setdefault(s.side, s.bar)
    return out


__all__ = ["ArmMap", "ArmStep", "ArmTiming", "BarTiming", "PlannedStrike", "Strike",
           "TargetTiming", "TooFast", "Unplayable", "arm_steps", "arms_from_targets", "bar_timing",
           "first_bars", "lead_in", "max_tempo", "min_interval", "nominal_arms_and_timing", "own_side_arms",
           "plan_song", "timing_from_targets"]
