"""Checking notes by ear: right, wrong and missed from the sound alone, with earlier notes still ringing
and room noise, against the bars' sounds learned from one strike each; the simulated microphone hears
exactly the synthesised performance (the lab's soundfont room: tests/test_listening_lab.py)."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.music.bar_sounds import BarSounds
from nao_guide.core.music.listening import Heard, check_note, learn_bar_sounds
from nao_guide.core.music.synth import render_performance
from nao_guide.core.nao_model import Side
from nao_guide.robot.sim.ear import EAR_SAMPLE_RATE, SimEar
from nao_guide.robot.sim.hits import HitEvent
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation

RATE = EAR_SAMPLE_RATE
SPEED = 0.3
"""About how fast the simulated strikes meet the bars (m/s)."""


def recording(instrument, hits: list[tuple[float, int]], noise: float = 0.003, seed: int = 1) -> np.ndarray:  # type: ignore[no-untyped-def]
    return render_performance([(t, instrument.bars[b], SPEED) for t, b in hits], instrument, RATE, tail=1.0,
                              noise_level=noise, seed=seed)


@pytest.fixture(scope="module")
def sounds(instrument) -> BarSounds:  # type: ignore[no-untyped-def]
    """Every bar struck once, half a second apart, as the performer does before its first song."""
    hits = [(0.5 + 0.5 * b, b) for b in range(len(instrument.bars))]
    audio = recording(instrument, hits, seed=7)
    return learn_bar_sounds([(audio, t, b) for t, b in hits], instrument, RATE)


def heard_at(audio, onset, expected, instrument, sounds, **kw):  # type: ignore[no-untyped-def]
    return check_note(audio, RATE, onset, expected, instrument, sounds, **kw)


def test_every_bar_is_learned_from_its_own_strike(sounds) -> None:  # type: ignore[no-untyped-def]
    assert all(sounds.learned)
    assert np.allclose(sounds.spectra.sum(axis=1), 1.0)
    assert len(sounds.sustain) == len(sounds.learned) and all(0 < k <= 1 for k in sounds.sustain)


def test_a_learning_strike_on_the_wrong_bar_is_not_learned(instrument) -> None:  # type: ignore[no-untyped-def]
    """Bar 4 was meant, bar 5 was hit: bar 4 borrows its neighbour's sound, shifted down by their pitch ratio."""
    hits = [(0.5 + 0.5 * b, b + (b == 4)) for b in range(len(instrument.bars))]
    audio = recording(instrument, hits, seed=7)
    learned = learn_bar_sounds([(audio, t, b) for t, b in zip((h[0] for h in hits), range(12), strict=True)],
                               instrument, RATE)
    assert not learned.learned[4] and sum(learned.learned) == len(instrument.bars) - 1
    struck = recording(instrument, [(0.5, 4)])
    assert heard_at(struck, 0.5, (4,), instrument, learned).heard is Heard.RIGHT


def test_nothing_heard_on_its_bar_cannot_be_learned(instrument) -> None:  # type: ignore[no-untyped-def]
    quiet = recording(instrument, [])
    with pytest.raises(ValueError, match="cannot tell the bars apart"):
        learn_bar_sounds([(quiet, 0.5, 3)], instrument, RATE)


def test_a_struck_bar_is_heard_and_a_silent_onset_is_missed(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 3)])
    assert heard_at(audio, 0.5, (3,), instrument, sounds).heard is Heard.RIGHT
    assert heard_at(audio, 1.0, (3,), instrument, sounds).heard is Heard.MISSED  # still ringing, not struck again


def test_the_wrong_bar_is_heard_as_wrong(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 4)])
    check = heard_at(audio, 0.5, (3,), instrument, sounds)
    assert check.heard is Heard.WRONG
    assert check.sounded[0] == 4


def test_two_neighbouring_bars_at_once_are_wrong(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 5), (0.5, 6)])
    assert heard_at(audio, 0.5, (5,), instrument, sounds).heard is Heard.WRONG


def test_a_repeated_note_is_heard_over_its_own_ringing(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.4, 7), (0.9, 7), (1.15, 2)])
    assert [heard_at(audio, t, (b,), instrument, sounds).heard for t, b in ((0.4, 7), (0.9, 7), (1.15, 2))] == \
        [Heard.RIGHT] * 3


def test_a_bar_struck_again_soon_is_heard_in_most_phases_of_its_ringing(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    """A known limit: struck again a quarter of a second later, the new vibration may cancel the old one's
    fundamental (it depends on the phase it meets), and the synthesised bar's long-ringing partials leave
    little new power: some such notes are heard as missed, never as right when they were not struck."""
    heard = [heard_at(recording(instrument, [(0.4, 7), (0.4 + gap, 7)]), 0.4 + gap, (7,), instrument, sounds).heard
             for gap in np.arange(0.24, 0.26, 0.002)]
    assert heard.count(Heard.RIGHT) >= len(heard) // 2 and Heard.WRONG not in heard, heard


def test_a_chord_needs_both_bars(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 2), (0.5, 9), (1.0, 2)])
    assert heard_at(audio, 0.5, (2, 9), instrument, sounds).heard is Heard.RIGHT
    assert heard_at(audio, 1.0, (2, 9), instrument, sounds).heard is Heard.MISSED  # only half of it


def test_a_note_due_just_after_is_its_own_stroke(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    """Fast notes: the next note starting inside this one's window does not make it wrong (its sound starts
    later than `together`), nor does it when it is expected there (`allowed`)."""
    audio = recording(instrument, [(0.5, 1), (0.56, 8)])
    assert heard_at(audio, 0.5, (1,), instrument, sounds, allowed=(8,)).heard is Heard.RIGHT
    assert heard_at(audio, 0.5, (1,), instrument, sounds).heard is Heard.RIGHT


def test_a_neighbour_touched_a_little_later_is_not_part_of_the_stroke(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    """A beater brushing the next bar on its way off (40 ms later) is a stray, not a note on two bars."""
    audio = render_performance([(0.5, instrument.bars[5], SPEED), (0.54, instrument.bars[6], 0.1)], instrument, RATE,
                               tail=1.0, noise_level=0.003, seed=1)
    assert heard_at(audio, 0.5, (5,), instrument, sounds).heard is Heard.RIGHT


def test_a_bar_still_ringing_swells_without_making_the_next_note_wrong(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    """A bar struck just before that comes back softer than the note struck (a recorded bar's swell: here a
    soft second stroke of it, in a phase of its ringing where it adds power) does not make the note wrong
    when the ear knows it rings (`ringing`); louder than the note, or without the note's own bar, it still
    does."""
    def played(*hits: tuple[float, int, float]) -> np.ndarray:
        return render_performance([(t, instrument.bars[b], v) for t, b, v in hits], instrument, RATE, tail=1.0,
                                  noise_level=0.003, seed=1)
    swell = played((0.4, 8, SPEED), (0.9, 6, SPEED), (0.905, 8, 0.2))
    assert heard_at(swell, 0.9, (6,), instrument, sounds).heard is Heard.WRONG
    assert heard_at(swell, 0.9, (6,), instrument, sounds, ringing=(8,)).heard is Heard.RIGHT
    louder = played((0.4, 8, SPEED), (0.9, 6, 0.12), (0.9, 8, SPEED))
    assert heard_at(louder, 0.9, (6,), instrument, sounds, ringing=(8,)).heard is Heard.WRONG
    instead = played((0.4, 8, SPEED), (0.9, 8, SPEED))
    assert heard_at(instead, 0.9, (6,), instrument, sounds, ringing=(8,)).heard is not Heard.RIGHT


def test_loud_room_noise_makes_a_note_missed_not_right(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    quiet = recording(instrument, [], noise=0.003)
    assert heard_at(quiet, 0.5, (6,), instrument, sounds).heard is Heard.MISSED


def test_every_bar_is_told_apart_from_its_neighbours(instrument, sounds) -> None:  # type: ignore[no-untyped-def]
    hits = [(0.3 + 0.25 * b, b) for b in range(len(instrument.bars))]
    audio = recording(instrument, hits)
    for t, b in hits:
        check = heard_at(audio, t, (b,), instrument, sounds)
        assert check.heard is Heard.RIGHT, (b, check)
        for other in (b - 1, b + 1):
            if 0 <= other < len(instrument.bars):
                assert heard_at(audio, t, (other,), instrument, sounds).heard is Heard.WRONG


def test_the_simulated_ear_hears_the_synthesised_performance() -> None:
    sim = Simulation(default_scenario("twin"))
    try:
        bars = sim.instrument.bars
        sim.hits.events.extend([HitEvent(0.2, Side.LEFT, "bar", 2, (2,), SPEED),
                                HitEvent(0.45, Side.RIGHT, "two_bars", 8, (8, 9), SPEED),
                                HitEvent(0.5, Side.RIGHT, "frame", None, (), SPEED)])
        ear = SimEar(sim, noise=0.0)
        samples, rate = ear.listen(0.3, 0.9)
        assert rate == RATE
        whole = render_performance([(0.2, bars[2], SPEED), (0.45, bars[8], SPEED), (0.45, bars[9], SPEED)],
                                   sim.instrument, RATE, tail=1.0)
        start = round(0.3 * RATE)
        assert np.allclose(samples, whole[start:start + len(samples)], atol=2e-4)
        noisy, _ = SimEar(sim).listen(0.3, 0.9)
        assert 0.001 < float(np.std(noisy - samples)) < 0.01
    finally:
        sim.close()


def test_a_beater_left_on_the_bar_damps_it_and_the_note_is_not_right(sounds) -> None:  # type: ignore[no-untyped-def]
    """The ear damps a bar a beater stays on (contact >= hits.MUTING_CONTACT), earlier ringing included;
    the checker hears the note die at once (wrong), or hears too little of it to stand out (missed)."""
    sim = Simulation(default_scenario("twin"))
    try:
        sim.hits.events.extend([HitEvent(0.30, Side.LEFT, "bar", 2, (2,), SPEED, 0.32),      # rings on
                                HitEvent(0.80, Side.LEFT, "bar", 2, (2,), SPEED, 1.20),      # stays on it
                                HitEvent(1.30, Side.RIGHT, "bar", 8, (8,), SPEED, 1.32)])
        samples, rate = SimEar(sim).listen(0.0, 2.0)
        heard = [check_note(samples, rate, t, (b,), sim.instrument, sounds).heard
                 for t, b in ((0.3, 2), (0.8, 2), (1.3, 8))]
        assert heard[0] is Heard.RIGHT and heard[1] is not Heard.RIGHT and heard[2] is Heard.RIGHT, heard
    finally:
        sim.close()


@pytest.mark.parametrize(("offset", "heard"), [(-0.045, Heard.RIGHT), (0.0, Heard.RIGHT), (0.045, Heard.RIGHT),
                                               (0.085, Heard.MISSED), (-0.11, Heard.MISSED)])
def test_a_stroke_counts_within_60_ms_of_its_onset_as_the_ground_truth_does(instrument, sounds, offset: float,  # type: ignore[no-untyped-def]
                                                                              heard: Heard) -> None:
    audio = recording(instrument, [(0.5 + offset, 4)])
    assert heard_at(audio, 0.5, (4,), instrument, sounds).heard is heard


@pytest.fixture(scope="module")
def unservoed_v5():  # type: ignore[no-untyped-def]
    """Twinkle on a v5 robot without servoing (its calibration errors miss and mistake notes): the checker's
    verdicts and the simulation's hit events for the same notes."""
    from nao_guide.core.music.songs import SongLibrary
    from nao_guide.core.vision.detector import InstrumentDetector
    from nao_guide.core.vision.keyframes import load_keyframe_set
    from nao_guide.performer import Performer
    from nao_guide.robot.sim.camera_lens import rendered_calibration
    from nao_guide.robot.sim.robot import SimRobot
    from nao_guide.robot.sim.scenario import default_scenario, with_overrides
    from nao_guide.robot.sim.scoring import score_report

    scenario = with_overrides(default_scenario("twin"), seed=3, robot__profile="v5")
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    try:
        detector = InstrumentDetector.from_set(load_keyframe_set(),
                                               rendered_calibration(scenario.camera, scenario.seed))
        performer = Performer(robot, detector, ear=SimEar(sim), servo_enabled=False)
        report = performer.play(SongLibrary().find("twinkle").song)
        truth = {n.index: n.outcome for n in score_report(report, sim.hits.events).notes}
        yield [(truth[n.index], n.check.heard.value) for n in report.notes if n.check is not None]
    finally:
        robot.close()


def test_listening_agrees_with_the_hit_events_note_by_note(unservoed_v5) -> None:  # type: ignore[no-untyped-def]
    """Unservoed, the robot also misses some of its learning strikes, so those bars borrow a neighbour's
    sound: the ear still agrees with the hit events on nearly every note (measured since every move
    arrives from one side, approach.py: 40 of 42, 40 right and 2 missed, none wrong; before, 38 of 43 with
    one wrong note heard as right). Wrong bars by ear: the tests above."""
    pairs = unservoed_v5
    assert len(pairs) >= 40
    outcomes = {t for t, _ in pairs}
    assert {"right", "missed"} <= outcomes, outcomes  # a test that can fail both ways
    assert sum(truth == heard for truth, heard in pairs) >= 0.85 * len(pairs), pairs
    assert sum(heard == "right" and truth != "right" for truth, heard in pairs) <= 1, pairs
    assert sum(truth == "right" and heard != "right" for truth, heard in pairs) <= 0.1 * len(pairs), pairs
