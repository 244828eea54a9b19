"""The ear in the lab's room: the soundfont's recorded glockenspiel (not the listener's model), a reverberant
room with a fan, motors and talking, the bars detuned; its sounds learned from one strike of each bar, as
the performer does before its first song. Notes struck right, on a neighbour, on two bars at once or not at
all, repeats, and beaters brushing the next bar on their way off, at the lab's strike speeds."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.music.bar_sounds import BarSounds
from nao_guide.core.music.listening import DEFAULT_LISTENING, Heard, check_note, learn_bar_sounds
from nao_guide.core.nao_model import Side
from nao_guide.robot.sim.hits import HitEvent
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.sound.lab import LabSound

BOUNCE = (0.008, 0.1)
"""The lab's mallet comes back onto the bar this long (s) after a stroke, at this speed (m/s)."""


def _strike(events: list[HitEvent], t: float, bars: tuple[int, ...], speed: float) -> None:
    kind = "two_bars" if len(bars) > 1 else "bar"
    events.append(HitEvent(t, Side.LEFT, kind, bars[0], bars, speed, until=t + 0.002))
    events.append(HitEvent(t + BOUNCE[0], Side.LEFT, kind, bars[0], bars, BOUNCE[1], until=t + 0.03))


def performance(seed: int, count: int) -> tuple[list[tuple[float, int, Heard]], list[HitEvent]]:
    """Planned notes (onset, bar, what really happened) and the strokes that happened."""
    rng = np.random.default_rng(seed)
    notes: list[tuple[float, int, Heard]] = []
    events: list[HitEvent] = []
    t = 1.0
    for i in range(count):
        bar = notes[-1][1] if i % 6 == 1 else int(rng.integers(0, 12))  # every sixth note a repeat
        actual = t + float(rng.normal(0.0, 0.012))
        speed = float(rng.uniform(0.22, 0.33))
        draw = rng.uniform()
        if draw < 0.06 and 0 < bar < 11:
            _strike(events, actual, (bar + int(rng.choice([-1, 1])),), speed)
            truth = Heard.WRONG
        elif draw < 0.09 and bar < 11:
            _strike(events, actual, (bar, bar + 1), speed)
            truth = Heard.WRONG
        elif draw < 0.12:
            truth = Heard.MISSED
        else:
            _strike(events, actual, (bar,), speed)
            truth = Heard.RIGHT
        if rng.uniform() < 0.4:  # a brush of a neighbour on the way off
            brush = min(11, max(0, bar + int(rng.choice([-1, 1]))))
            at = actual + float(rng.uniform(0.05, 0.1))
            soft = float(rng.uniform(0.01, 0.08))
            events.append(HitEvent(at, Side.LEFT, "bar", brush, (brush,), soft, until=at + 0.003))
        notes.append((t, bar, truth))
        t += float(rng.choice([0.25, 0.5, 0.5, 0.75]))
    events.sort(key=lambda e: e.time)
    return notes, events


def learning_strikes(sound: LabSound, instrument: Instrument, silent: int | None = None
                     ) -> list[tuple[np.ndarray, float, int]]:
    """Every bar struck once, half a second apart (but `silent`), as the ear records each: (samples, onset
    in seconds into them, bar)."""
    events: list[HitEvent] = []
    for bar in range(len(instrument.bars)):
        if bar != silent:
            _strike(events, 1.0 + 0.5 * bar, (bar,), 0.3)
    cfg = DEFAULT_LISTENING
    strikes = []
    for bar in range(len(instrument.bars)):
        t = 1.0 + 0.5 * bar
        start = t - cfg.listen_before - 0.01
        strikes.append((sound.record(events, start, t + cfg.listen_after).astype(float), t - start, bar))
    return strikes


def learned(sound: LabSound, instrument: Instrument, rate: int) -> BarSounds:
    return learn_bar_sounds(learning_strikes(sound, instrument), instrument, rate)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_lab_ear_agrees_with_what_happened_note_by_note(seed: int) -> None:
    instrument = load_instrument()
    scenario = with_overrides(default_scenario("lab"), seed=seed)
    rate = scenario.sound.sample_rate_hz
    sound = LabSound(scenario.sound, instrument, scenario.seed, rate, scenario.sound.room_noise)
    sounds = learned(sound, instrument, rate)
    notes, events = performance(seed + 100, 60)
    assert {truth for _, _, truth in notes} == set(Heard)
    cfg = DEFAULT_LISTENING
    heard = []
    for t, bar, truth in notes:
        start = t - cfg.listen_before - 0.01
        samples = sound.record(events, start, t + cfg.listen_after).astype(float)
        heard.append((truth, check_note(samples, rate, t - start, (bar,), instrument, sounds).heard))
    agree = sum(truth is h for truth, h in heard)
    assert agree >= len(heard) - 1, [(t.value, h.value) for t, h in heard if t is not h]
    assert not any(h is Heard.RIGHT and truth is not Heard.RIGHT for truth, h in heard)


def test_a_learning_strike_heard_with_a_voice_at_another_bar_s_pitch_was_struck_but_is_not_learned() -> None:
    """A visitor's voice at C5's pitch as F5 is struck: the ear does not learn F5's sound from that strike
    (it cannot tell the voice from a second bar touched), but it did hear F5 struck (`struck`: the head
    reached the bar, which the wrists' heights take in); a bar not struck at all is neither."""
    instrument = load_instrument()
    scenario = default_scenario("lab")
    rate = scenario.sound.sample_rate_hz
    sound = LabSound(scenario.sound, instrument, scenario.seed, rate, scenario.sound.room_noise)
    voiced, silent = 3, 5
    strikes = learning_strikes(sound, instrument, silent)
    samples, onset, _ = strikes[voiced]
    after = np.arange(len(samples)) / rate - onset
    burst = (after >= -0.02) & (after < 0.12)
    # (0.5 % of the window's power: what F5's strike adds in its band is a small part of the ringing bars
    # before it; this puts the voice's at 0.45 of it)
    level = float(np.sqrt(2 * 0.005 * np.mean(samples[(after >= 0) & (after < 0.16)] ** 2)))
    voice = burst * level * np.sin(2 * np.pi * instrument.bars[0].frequency * after)
    strikes[voiced] = (samples + voice, onset, voiced)
    sounds = learn_bar_sounds(strikes, instrument, rate)
    assert not sounds.learned[voiced] and sounds.struck[voiced]
    assert not sounds.learned[silent] and not sounds.struck[silent]
    others = [b for b in range(len(instrument.bars)) if b not in (voiced, silent)]
    assert all(sounds.learned[b] and sounds.struck[b] for b in others)
