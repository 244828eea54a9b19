"""Checking notes by ear: right, wrong and missed from the sound alone, with earlier notes still ringing
and room noise; the simulated microphone hears exactly the synthesised performance."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.music.listening import Heard, check_note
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


def test_a_struck_bar_is_heard_and_a_silent_onset_is_missed(instrument) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 3)])
    assert check_note(audio, RATE, 0.5, (3,), instrument).heard is Heard.RIGHT
    assert check_note(audio, RATE, 1.0, (3,), instrument).heard is Heard.MISSED  # still ringing, not struck again


def test_the_wrong_bar_is_heard_as_wrong(instrument) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 4)])
    check = check_note(audio, RATE, 0.5, (3,), instrument)
    assert check.heard is Heard.WRONG
    assert check.sounded[0] == 4


def test_two_neighbouring_bars_at_once_are_wrong(instrument) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 5), (0.5, 6)])
    assert check_note(audio, RATE, 0.5, (5,), instrument).heard is Heard.WRONG


def test_a_repeated_note_is_heard_over_its_own_ringing(instrument) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.4, 7), (0.65, 7), (0.9, 2)])
    assert [check_note(audio, RATE, t, (b,), instrument).heard for t, b in ((0.4, 7), (0.65, 7), (0.9, 2))] == \
        [Heard.RIGHT] * 3


def test_a_chord_needs_both_bars(instrument) -> None:  # type: ignore[no-untyped-def]
    audio = recording(instrument, [(0.5, 2), (0.5, 9), (1.0, 2)])
    assert check_note(audio, RATE, 0.5, (2, 9), instrument).heard is Heard.RIGHT
    assert check_note(audio, RATE, 1.0, (2, 9), instrument).heard is Heard.MISSED  # only half of it


def test_a_note_due_just_after_is_allowed(instrument) -> None:  # type: ignore[no-untyped-def]
    """Fast notes: the next note may start inside this one's window without making it wrong."""
    audio = recording(instrument, [(0.5, 1), (0.56, 8)])
    assert check_note(audio, RATE, 0.5, (1,), instrument, allowed=(8,)).heard is Heard.RIGHT
    assert check_note(audio, RATE, 0.5, (1,), instrument).heard is Heard.WRONG


def test_loud_room_noise_makes_a_note_missed_not_right(instrument) -> None:  # type: ignore[no-untyped-def]
    quiet = recording(instrument, [], noise=0.003)
    assert check_note(quiet, RATE, 0.5, (6,), instrument).heard is Heard.MISSED


def test_every_bar_is_told_apart_from_its_neighbours(instrument) -> None:  # type: ignore[no-untyped-def]
    hits = [(0.3 + 0.25 * b, b) for b in range(len(instrument.bars))]
    audio = recording(instrument, hits)
    for t, b in hits:
        check = check_note(audio, RATE, t, (b,), instrument)
        assert check.heard is Heard.RIGHT, (b, check)
        for other in (b - 1, b + 1):
            if 0 <= other < len(instrument.bars):
                assert check_note(audio, RATE, t, (other,), instrument).heard is Heard.WRONG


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


def test_a_beater_left_on_the_bar_damps_it_and_the_note_is_wrong() -> None:
    """The ear damps a bar a beater stays on (contact >= hits.MUTING_CONTACT), earlier ringing included;
    the checker hears the note die at once."""
    sim = Simulation(default_scenario("twin"))
    try:
        sim.hits.events.extend([HitEvent(0.30, Side.LEFT, "bar", 2, (2,), SPEED, 0.32),      # rings on
                                HitEvent(0.80, Side.LEFT, "bar", 2, (2,), SPEED, 1.20),      # stays on it
                                HitEvent(1.30, Side.RIGHT, "bar", 8, (8,), SPEED, 1.32)])
        samples, rate = SimEar(sim).listen(0.0, 2.0)
        heard = [check_note(samples, rate, t, (b,), sim.instrument).heard for t, b in ((0.3, 2), (0.8, 2), (1.3, 8))]
        assert heard == [Heard.RIGHT, Heard.WRONG, Heard.RIGHT]
    finally:
        sim.close()


@pytest.mark.parametrize(("offset", "heard"), [(-0.045, Heard.RIGHT), (0.0, Heard.RIGHT), (0.045, Heard.RIGHT),
                                               (0.085, Heard.MISSED), (-0.11, Heard.MISSED)])
def test_a_stroke_counts_within_60_ms_of_its_onset_as_the_ground_truth_does(instrument, offset: float,  # type: ignore[no-untyped-def]
                                                                              heard: Heard) -> None:
    audio = recording(instrument, [(0.5 + offset, 4)])
    assert check_note(audio, RATE, 0.5, (4,), instrument).heard is heard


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
    pairs = unservoed_v5
    assert len(pairs) >= 40
    outcomes = {t for t, _ in pairs}
    assert {"right", "wrong", "missed"} <= outcomes, outcomes  # a test that can fail every way
    # A right note is heard as right, and a wrong or missed one is never heard as right.
    assert all((truth == "right") == (heard == "right") for truth, heard in pairs), pairs
    # Wrong and missed are told apart too, nearly always (a frame hit is silent: heard as missed).
    assert sum(truth == heard for truth, heard in pairs) >= 0.9 * len(pairs), pairs
