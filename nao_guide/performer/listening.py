"""The performer's ears while it plays: each note checked by sound (core/music/listening) as right, wrong or
missed and counted; two misses by one arm pause the song to re-servo that arm, one left at the song's end has
it re-servoed before the next (without servoing they are only counted). Before its first song the robot
learns how its bars sound (`tuning_piece`, `Listening.learning`): the ear knows the bars by what it heard of
them, not by the instrument file's model of their partials."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

from nao_guide.core.instrument import Instrument
from nao_guide.core.music.abc_writer import song_from_notes
from nao_guide.core.music.bar_sounds import BarSounds
from nao_guide.core.music.listening import Heard, check_note
from nao_guide.core.music.song import Song, Tempo
from nao_guide.core.nao_model import Side
from nao_guide.core.player import PlannedStrike
from nao_guide.performer.events import NoteHeard
from nao_guide.performer.records import Ear, PerformanceReport, PlayConfig
from nao_guide.performer.schedule import Action, Pause
from nao_guide.robot.base import Robot

CHECK_SLACK = 0.01
"""The recording a note is checked on starts this much (s) before its window, so the window is all in it."""
RINGING = 2.0
"""Bars struck by the notes this long (s) before a note's window still ring in it (check_note's `ringing`)."""
TUNING_BPM = 120.0
"""The learning strikes, one bar a beat: half a second apart, each heard over what still rings of the last."""
Strike = tuple[np.ndarray, int, float, int]
"""A learning strike as heard: samples, their rate, the onset in seconds into them, the bar."""


def tuning_piece(instrument: Instrument, bars: Sequence[int] | None = None) -> Song:
    """Every bar (or each of `bars`) once, lowest first, a beat each."""
    chosen = sorted(range(len(instrument.bars)) if bars is None else set(bars))
    every = len(chosen) == len(instrument.bars)
    return song_from_notes("Every bar once" if every else "Some bars again",
                           [(Fraction(k), Fraction(1), (instrument.bars[i].midi,)) for k, i in enumerate(chosen)],
                           instrument, tempo=Tempo(bpm=TUNING_BPM))


class Listening:
    """One song's note checks; `tell` hears each check. Created for each play (the misses count per song)."""

    def __init__(self, robot: Robot, ear: Ear | None, instrument: Instrument, config: PlayConfig,
                 servo_enabled: bool, tell: Callable[[NoteHeard], None], sounds: BarSounds | None,
                 learning: list[Strike] | None = None) -> None:
        self.robot = robot
        self.sounds = sounds
        """The bars as this robot hears them; None: not learned (notes are not checked)."""
        self.learning = learning
        """Not None: the notes are learning strikes, kept here as heard instead of checked."""
        self.ear = ear
        self.instrument = instrument
        self.config = config
        self.servo_enabled = servo_enabled
        self.tell = tell
        self.misses: dict[Side, int] = {}
        """Wrong or missed notes so far, by arm (reset when the arm is re-servoed)."""

    def listen(self, action: Action, plan: Sequence[PlannedStrike], report: PerformanceReport) -> None:
        """Check the note of the listen `action` (and its chord) by ear; raises Pause to re-servo an arm."""
        if self.ear is None or not self.config.listen:
            return
        cfg = self.config.listening
        i = action.notes[0]
        note = report.notes[i]
        if note.check is not None or math.isnan(note.started):
            return
        chord = [j for j in range(len(plan)) if plan[j].time == plan[i].time and plan[j].event == plan[i].event]
        expected = tuple(sorted({plan[j].bar for j in chord}))
        # Other notes whose sound falls inside this one's window may sound without making it wrong.
        soon = tuple(sorted({plan[j].bar for j, other in enumerate(report.notes) if j not in chord
                             and note.onset - cfg.listen_before < other.onset < note.onset + cfg.listen_after}))
        ringing = tuple(sorted({plan[j].bar for j, other in enumerate(report.notes) if j not in chord
                                and note.onset - RINGING <= other.onset <= note.onset - cfg.listen_before
                                and not math.isnan(other.started)}))
        start = note.onset - cfg.listen_before - CHECK_SLACK
        samples, rate = self.ear.listen(start, self.robot.time())
        if self.learning is not None:
            self.learning.append((samples, rate, note.onset - start, plan[i].bar))
            return
        if self.sounds is None:
            return
        check = check_note(samples, rate, note.onset - start, expected, self.instrument, self.sounds, soon, cfg,
                           ringing)
        for j in chord:
            report.notes[j].check = check
        report.heard[check.heard.value] += 1
        p = plan[i]
        self.tell(NoteHeard(self.robot.time(), f"{p.note}: {check.heard.value}", index=i, total=len(plan),
                            note=p.note, bar=p.bar, side=p.side, check=check))
        if check.heard is Heard.RIGHT or not self.servo_enabled:
            return  # without servoing there is nothing to correct: the notes are only counted
        again = []
        for j in chord:
            side = plan[j].side
            self.misses[side] = self.misses.get(side, 0) + 1
            if self.misses[side] >= self.config.misses_to_reservo:
                self.misses[side] = 0
                again.append(side)
        if again:
            raise Pause(f"I missed {p.note} and another note with my {' and '.join(s.value for s in again)} "
                        f"beater: I check my aim with it", reservo=again)


__all__ = ["CHECK_SLACK", "TUNING_BPM", "Listening", "Strike", "tuning_piece"]
