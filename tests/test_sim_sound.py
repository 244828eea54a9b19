"""The simulated microphone's lab sound (robot/sim/sound/): recorded instrument samples the listener's model
does not produce, a room whose reverberation time is the one set, noises at the levels set, a microphone
with the response and gain set, detuned bars, a 30-second song in well under 2 s; and the default ear is
today's, sample for sample."""

from __future__ import annotations

import math
import statistics
import time
import types
from pathlib import Path

import numpy as np
import pytest

from nao_guide.core.instrument import Instrument
from nao_guide.core.music.synth import TONE_PEAK, dominant_frequency, render_tone
from nao_guide.core.nao_model import Side
from nao_guide.core.tomlfile import FileProblem
from nao_guide.robot.sim.ear import NOISE_STREAM, ROOM_NOISE, SimEar
from nao_guide.robot.sim.hits import HitEvent
from nao_guide.robot.sim.scenario import Scenario, Sound, default_scenario, scenario_from_text
from nao_guide.robot.sim.sound.lab import LabSound, bar_detune_cents
from nao_guide.robot.sim.sound.room import mic_gain_at, path_response, room_response
from nao_guide.robot.sim.sound.settings import DEFAULT_SOUNDFONT, LAB_SOUND
from nao_guide.robot.sim.sound.soundfont import SoundFontMissing, midi_velocity

RATE = 16000
needs_soundfont = pytest.mark.skipif(not DEFAULT_SOUNDFONT.is_file(), reason="fluid-soundfont-gm is not installed")


def stub_sim(instrument: Instrument, events: list[HitEvent], scenario: Scenario | None = None) -> types.SimpleNamespace:
    """What SimEar reads of a simulation: its instrument, scenario and hit events."""
    return types.SimpleNamespace(instrument=instrument, scenario=scenario or default_scenario("twin"),
                                 hits=types.SimpleNamespace(events=events))


def strike(t: float, bar: int, speed: float = 0.3, until: float | None = None) -> HitEvent:
    return HitEvent(t, Side.LEFT, "bar", bar, (bar,), speed, t + 0.03 if until is None else until)


def lab(instrument: Instrument, seed: int = 0, rate: int = RATE, room_noise: float = 0.0, **keys: object) -> LabSound:
    return LabSound(Sound(sample_rate_hz=rate, **keys), instrument, seed, rate, room_noise)  # type: ignore[arg-type]


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.asarray(x, dtype=np.float64) ** 2)))


# --- the default is today's ear --------------------------------------------------------------------------
def test_the_default_ear_is_todays_synth_ear_sample_for_sample(instrument: Instrument) -> None:
    ear = SimEar(stub_sim(instrument, [strike(0.1, 3)]))  # type: ignore[arg-type]
    samples, rate = ear.listen(0.0, 0.5)
    assert rate == 8000
    expected = np.zeros(4000)
    expected[800:] += TONE_PEAK * render_tone(instrument.bars[3].frequency, 0.3, instrument, 8000, 3200 / 8000)
    expected += np.random.default_rng([0, NOISE_STREAM, 1]).normal(0.0, ROOM_NOISE, 4000)
    assert samples.tobytes() == expected.astype(np.float32).tobytes()


# --- scenario keys ---------------------------------------------------------------------------------------
def test_sound_keys_are_read_and_range_checked() -> None:
    s = scenario_from_text('[sound]\nmodel = "soundfont"\nrt60_s = 1.2\nsample_rate_hz = 16000\n'
                           'soundfont_file = "/x/y.sf2"\n', name="s.toml").sound
    assert (s.model, s.rt60_s, s.sample_rate_hz, s.soundfont_file) == ("soundfont", 1.2, 16000, Path("/x/y.sf2"))
    with pytest.raises(FileProblem, match=r"s\.toml:2: 'sound\.rt60_s'.*0 to 3 s"):
        scenario_from_text("[sound]\nrt60_s = 9\n", name="s.toml")
    with pytest.raises(FileProblem, match=r"s\.toml:2: 'sound\.sample_rate_hz'.*8000, 16000, 48000"):
        scenario_from_text("[sound]\nsample_rate_hz = 11025\n", name="s.toml")
    with pytest.raises(FileProblem, match=r"'sound\.model'.*synth, soundfont"):
        scenario_from_text('[sound]\nmodel = "wav"\n', name="s.toml")
    assert Sound(**LAB_SOUND).model == "soundfont"  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fan_noise"):
        Sound(fan_noise=1.0)


def test_a_missing_soundfont_names_the_package_to_install(instrument: Instrument, tmp_path: Path) -> None:
    scenario = Scenario(sound=Sound(model="soundfont", soundfont_file=tmp_path / "none.sf2"))
    with pytest.raises(SoundFontMissing, match="apt-get install fluid-soundfont-gm"):
        SimEar(stub_sim(instrument, [], scenario))  # type: ignore[arg-type]
    SimEar(stub_sim(instrument, [], Scenario(sound=Sound(soundfont_file=tmp_path / "none.sf2"))))  # type: ignore[arg-type]


# --- a sound the listener's model does not make ----------------------------------------------------------
def synth_model_residual(x: np.ndarray, frequency: float, instrument: Instrument, rate: int) -> float:
    """Share of the energy that synth.py's model (the instrument's partials, each a sum of decaying sines over
    a grid of decay times that holds the instrument's own) leaves unexplained, 10-400 ms after the strike."""
    seg = x[round(0.01 * rate):round(0.4 * rate)].astype(np.float64)
    t = np.arange(seg.size) / rate
    taus = sorted({*instrument.decay_seconds, 0.05, 0.3, 1.0, 4.0})
    basis = [np.exp(-t / tau) * trig(2 * np.pi * frequency * ratio * t)
             for ratio in instrument.partials if frequency * ratio < rate / 2
             for tau in taus for trig in (np.sin, np.cos)]
    a = np.array(basis).T
    coef = np.linalg.solve(a.T @ a, a.T @ seg)  # least squares by the normal equations (64 unknowns): fast
    return float(np.sum((seg - a @ coef) ** 2) / np.sum(seg ** 2))


@needs_soundfont
def test_a_soundfont_strike_is_not_a_sound_synth_makes(instrument: Instrument) -> None:
    sf, synth = lab(instrument, model="soundfont"), lab(instrument)
    ours = [synth_model_residual(synth.dry_strike(b, 0.3), bar.frequency, instrument, RATE)
            for b, bar in enumerate(instrument.bars)]
    theirs = [synth_model_residual(sf.dry_strike(b, 0.3), bar.frequency, instrument, RATE)
              for b, bar in enumerate(instrument.bars)]
    assert max(ours) < 1e-3  # the model explains its own sound
    # The lower bars ring a strong partial at 5.31 f (a real bar's, not the model's 5.404): most of their
    # sound is unexplained; the top three, nearly a pure fundamental, still leave 1-5 %.
    assert statistics.median(theirs) > 0.3 and sum(r > 0.2 for r in theirs) >= 8 and min(theirs) > 10 * max(ours)


@needs_soundfont
def test_soundfont_strikes_are_louder_when_harder_and_repeatable(instrument: Instrument) -> None:
    assert [midi_velocity(v) for v in (0.0, 0.05, 0.3, 2.0, 5.0)] == [0, 20, 49, 127, 127]
    a, b = lab(instrument, model="soundfont"), lab(instrument, model="soundfont")
    soft, hard = np.max(np.abs(a.dry_strike(4, 0.1))), np.max(np.abs(a.dry_strike(4, 0.6)))
    assert 3.0 < hard / soft < 9.0  # amplitude grows with the speed (elastic impact), 6x here
    assert np.array_equal(a.record([strike(0.1, 4)], 0, 1), b.record([strike(0.1, 4)], 0, 1))


# --- detune ----------------------------------------------------------------------------------------------
@needs_soundfont
def test_detune_shifts_each_bar_by_its_cents(instrument: Instrument) -> None:
    cents = bar_detune_cents(20.0, len(instrument.bars), seed=5)
    assert np.all(np.abs(cents) <= 20.0) and np.ptp(cents) > 10.0
    assert np.array_equal(cents, bar_detune_cents(20.0, len(instrument.bars), seed=5))
    assert not np.array_equal(cents, bar_detune_cents(20.0, len(instrument.bars), seed=6))
    tuned, detuned = lab(instrument, model="soundfont"), lab(instrument, seed=5, model="soundfont", detune_cents=20.0)
    for bar in (9, 10, 11):  # the top bars, whose fundamental stands alone in the spectrum
        f0 = dominant_frequency(tuned.dry_strike(bar, 0.3), RATE)
        f1 = dominant_frequency(detuned.dry_strike(bar, 0.3), RATE)
        assert 1200 * math.log2(f1 / f0) == pytest.approx(cents[bar], abs=1.0)


# --- the room --------------------------------------------------------------------------------------------
def late_decay_time(h: np.ndarray, rate: int, top_db: float = -15.0) -> float:
    """RT60 from the Schroeder curve's slope over 20 dB from `top_db` on (below the direct sound's step)."""
    energy = np.cumsum(h[::-1] ** 2)[::-1]
    level = 10 * np.log10(energy / energy[0] + 1e-30)
    high, low = int(np.argmax(level < top_db)), int(np.argmax(level < top_db - 20.0))
    return 3.0 * (low - high) / rate


@pytest.mark.parametrize("rt60", [0.6, 1.2])
def test_the_room_reverberates_for_its_rt60(rt60: float) -> None:
    h = room_response(rt60, RATE, seed=0)
    assert late_decay_time(h, RATE) == pytest.approx(rt60, rel=0.1)
    direct = int(np.argmax(np.abs(h)))
    assert 0.5e-3 < direct / RATE < 2e-3  # the 0.34 m from the bars to the head, at 343 m/s
    reverberant = float(np.sum(h[direct + round(0.005 * RATE):] ** 2))
    assert 0.05 < reverberant < 0.5  # the head is inside the critical distance: direct sound dominates


@pytest.mark.parametrize("rt60", [0.6, 1.2])
def test_reverb_lengthens_a_damped_strikes_decay(instrument: Instrument, rt60: float) -> None:
    damped = [strike(0.1, 5, until=0.5)]  # the beater stayed on the bar: it dies within tens of ms

    def recorded(ear: LabSound) -> np.ndarray:
        return ear.record(damped, 0.0, 2.5).astype(np.float64)

    def to_40_db(x: np.ndarray) -> float:
        frames = np.sqrt(np.mean(x.reshape(-1, 160) ** 2, axis=1))  # 10 ms frames
        peak = int(np.argmax(frames))
        return int(np.argmax(frames[peak:] < frames[peak] * 0.01)) * 0.01

    dry, wet = recorded(lab(instrument)), recorded(lab(instrument, rt60_s=rt60))
    assert to_40_db(dry) <= 0.05
    assert to_40_db(wet) >= max(0.2 * rt60, 4 * to_40_db(dry))  # the room rings on...
    assert late_decay_time(wet, RATE, top_db=-25.0) == pytest.approx(rt60, rel=0.15)  # ... dying at its RT60


# --- the microphone and the noises -----------------------------------------------------------------------
def test_the_microphone_has_the_response_and_gain_set(instrument: Instrument) -> None:
    path = path_response(0.0, 175.0, 5800.0, RATE, seed=0)
    assert path is not None
    spectrum = np.abs(np.fft.rfft(path.response, 1 << 16))
    freqs = np.fft.rfftfreq(1 << 16, 1 / RATE)
    def db(f: float) -> float:
        return float(20 * np.log10(spectrum[np.argmin(np.abs(freqs - f))]))
    assert db(1000) == pytest.approx(0.0, abs=0.2)
    assert db(175) == pytest.approx(-3.0, abs=0.5) and db(5800) == pytest.approx(-3.0, abs=0.5)
    assert db(100) == pytest.approx(-10.0, abs=1.0)  # NAO's sheet: 100 Hz to 10 kHz at -10 dB
    assert float(mic_gain_at(np.array([10000.0]), 175.0, 5800.0)[0]) == pytest.approx(10 ** -0.5, rel=0.05)
    plain, loud = lab(instrument).record([strike(0.1, 2)], 0, 1), lab(instrument, mic_gain_db=6.0).record(
        [strike(0.1, 2)], 0, 1)
    assert rms(loud) / rms(plain) == pytest.approx(10 ** (6 / 20), rel=1e-3)
    assert np.max(np.abs(lab(instrument, mic_gain_db=30.0).record([strike(0.1, 2, 2.0)], 0, 1))) <= 1.0  # clips


@pytest.mark.parametrize("key", ["fan_noise", "babble_noise"])
def test_steady_noises_have_the_level_set_and_no_seams(instrument: Instrument, key: str) -> None:
    ear = lab(instrument, **{key: 0.004})
    whole = ear.record([], 0.0, 4.0)
    assert rms(whole) == pytest.approx(0.004, rel=0.1)
    halves = np.concatenate([ear.record([], 0.0, 1.5), ear.record([], 1.5, 4.0)])
    assert np.allclose(halves, whole, atol=1e-7)


def test_babble_comes_and_goes_in_syllables(instrument: Instrument) -> None:
    x = lab(instrument, babble_noise=0.004).record([], 0.0, 8.0).astype(np.float64)
    frames = np.sqrt(np.mean(x.reshape(-1, 320) ** 2, axis=1))  # 20 ms
    envelope = np.abs(np.fft.rfft(frames - frames.mean()))
    rates = np.fft.rfftfreq(frames.size, 0.02)
    assert rates[np.argmax(envelope)] < 10.0  # a syllable rhythm of a few per second, not steady hiss
    assert np.std(frames) / np.mean(frames) > 0.15


def test_motor_noise_sounds_while_the_arms_move(instrument: Instrument) -> None:
    ear = lab(instrument, motor_noise=0.0015)
    x = ear.record([HitEvent(1.0, Side.LEFT, "frame", None, (), 0.3, 1.01)], 0.0, 3.0)
    assert rms(x[round(0.7 * RATE):round(1.2 * RATE)]) == pytest.approx(0.0015, rel=0.2)
    assert rms(x[round(1.5 * RATE):]) == 0.0 and rms(x[: round(0.5 * RATE)]) == 0.0


# --- speed -----------------------------------------------------------------------------------------------
@needs_soundfont
def test_a_30_second_song_in_the_lab_renders_in_under_2_s(instrument: Instrument) -> None:
    rng = np.random.default_rng(0)
    song = [strike(0.25 + 0.4 * i, int(rng.integers(12)), float(rng.uniform(0.2, 0.4))) for i in range(74)]
    keys = dict(LAB_SOUND, sample_rate_hz=RATE)
    times = []
    for _ in range(3):
        begin = time.perf_counter()
        ear = LabSound(Sound(**keys), instrument, 0, RATE, ROOM_NOISE)  # type: ignore[arg-type]
        samples = ear.record(song, 0.0, 30.0)
        times.append(time.perf_counter() - begin)
    assert samples.size == 30 * RATE and rms(samples) > 0.01
    print(f"30 s lab song at {RATE} Hz: median {statistics.median(times):.2f} s, first {times[0]:.2f} s")
    assert statistics.median(times) < 2.0
