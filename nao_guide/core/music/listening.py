"""Which bar sounded? Check each note by ear: a short recording around its onset -> right, wrong or missed.

A struck bar starts a new vibration at its fundamental. Earlier notes still ring, so what counts is the sound
that free ringing does not explain: the bars' vibrations are fitted to the sound just before the onset
(each partial a decaying sinusoid at its known frequency), carried on into the time just after it, and
taken away. What is left is new: its energy in each bar's band tells which bars were struck, even a bar
struck again while it still rings (whose new vibration may partly cancel the old one, so that the sound
gets no louder). The bar with the most new energy sounded; when no band has clearly more than the room's
noise, nothing sounded (a missed note); when the expected bar is not among them, or another bar has nearly
as much (two bars touched at once), the note was wrong.

Pure: it takes samples and returns a verdict. Where the samples come from (the simulation's microphone,
later a real robot's) is the caller's business.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from nao_guide.core.instrument import Instrument


class Heard(StrEnum):
    RIGHT = "right"
    WRONG = "wrong"
    MISSED = "missed"


@dataclass(frozen=True)
class ListeningConfig:
    early: float = 0.060
    """A stroke this much before the onset still counts as on time (the ringing before it is fitted
    from the sound before that)..."""
    late: float = 0.060
    """... and one this much after it; a new sound that starts later is not this note (it came late)."""
    before: float = 0.050
    """Seconds of sound before the earliest on-time stroke that tell what was already ringing."""
    after: float = 0.100
    """Seconds after the onset that must hold the new note."""
    sustain_gap: float = 0.070
    """A bar that sounded must still ring this long after the latest on-time stroke..."""
    sustain_length: float = 0.050
    muted_ratio: float = 0.1
    """... with at least this share of the energy it had just after it was struck (over windows this long):
    a free bar keeps about 85 % for a tenth of a second; one with a beater left on it dies at once."""
    silent_ratio: float = 100.0
    """... and down to within this factor (20 dB) of the room's noise in the band (so silent, but for the
    other bars' ringing leaking in)."""
    band: float = 0.025
    """Half-width of a bar's band around its fundamental, as a share of the frequency (bars a semitone
    apart differ by 6 %)."""
    min_gain_db: float = 20.0
    """A bar sounded when its band gained at least this much over the room's noise in that band (a stroke
    gains 49-58 dB in the twin; a beater let down onto two bars at 2 mm/s gained 16 dB, and at 15 dB that
    faint press counted as the note, right, while it had touched two bars)..."""
    second_ratio: float = 0.2
    """... and a second bar gaining at least this share of the loudest one's new energy sounded too."""
    attack_share: float = 0.1
    """The new sound starts where its envelope (2.5 ms RMS) first reaches this share of its peak (a soft
    stroke before a hard one still counts) and stands out of the noise."""

    @property
    def listen_after(self) -> float:
        """How long after the onset the recording must go on for a verdict."""
        return max(self.after, self.late + self.sustain_gap + self.sustain_length) + 0.01


DEFAULT_LISTENING = ListeningConfig()


@dataclass(frozen=True)
class NoteCheck:
    heard: Heard
    expected: tuple[int, ...]
    """The bar(s) that should have sounded (two for a chord)."""
    sounded: tuple[int, ...]
    """The bars judged to have sounded, loudest first."""
    gain_db: float
    """The loudest band's new energy over the noise in a band as wide."""


def _power(x: np.ndarray, size: int, flat: bool = False) -> np.ndarray:
    """Power spectrum with a Hann window, or (flat) a Tukey window that weighs the whole span alike but
    its ends (a sound starting late in the span counts fully)."""
    window = _tukey(len(x)) if flat else np.hanning(len(x))
    return np.abs(np.fft.rfft((x - x.mean()) * window, size)) ** 2 / max(float((window ** 2).sum()), 1e-12)


def _tukey(n: int, taper: float = 0.25) -> np.ndarray:
    window = np.ones(n)
    k = max(1, int(taper * n / 2))
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(k) / k)
    window[:k], window[n - k:] = ramp, ramp[::-1]
    return window


def _basis(t: np.ndarray, instrument: Instrument, sample_rate: int) -> np.ndarray:
    """Columns: a cosine and a sine, decaying as the bar does, for every bar's first two partials below
    the Nyquist frequency, and a constant."""
    cols = [np.ones_like(t)]
    for bar in instrument.bars:
        for ratio, tau in list(zip(instrument.partials, instrument.decay_seconds, strict=True))[:2]:
            f = bar.frequency * ratio
            if f >= 0.45 * sample_rate:
                continue
            envelope = np.exp(-t / tau)
            cols += [envelope * np.cos(2 * np.pi * f * t), envelope * np.sin(2 * np.pi * f * t)]
    return np.column_stack(cols)


@dataclass(frozen=True)
class NewSound:
    """What a recording holds around one onset that the ringing before it does not explain."""

    gains: np.ndarray
    """Each bar's new energy (band energy of what is left when the ringing is carried on and taken away)."""
    noise: np.ndarray
    """The room noise's energy in each bar's band (from the median spectrum level: tones fill few bins)."""
    start: float
    """When the new sound starts, seconds into the recording (NaN when nothing new stands out)."""
    quiet: float
    """Band energy of the room's noise alone over a `sustain_length` window (white: the median band)."""


def new_sound(samples: np.ndarray, sample_rate: int, onset: float, instrument: Instrument,
              config: ListeningConfig = DEFAULT_LISTENING) -> NewSound:
    """The new sound around `onset` (seconds into `samples`): the bars' vibrations are fitted to the sound
    before the earliest on-time stroke, carried on over [onset - early, onset + after] and taken away."""
    n_before = round(config.before * sample_rate)
    k_pre = round((onset - config.early) * sample_rate)
    k_end = round((onset + config.after) * sample_rate)
    lo = max(0, k_pre - n_before)
    pre = np.asarray(samples[lo:max(0, k_pre)], float)
    post = np.asarray(samples[max(0, k_pre):k_end], float)
    n_post = k_end - k_pre
    if len(pre) < n_before // 2 or len(post) < n_post * 3 // 4:
        raise ValueError("the recording does not cover the note's onset with enough sound either side")
    t_pre = (np.arange(len(pre)) + lo) / sample_rate
    t_post = (np.arange(len(post)) + k_pre) / sample_rate
    t0 = t_pre[0]
    A = _basis(t_pre - t0, instrument, sample_rate)
    weights = np.hanning(len(pre)) + 0.05
    coef = np.linalg.lstsq(A * weights[:, None], pre * weights, rcond=None)[0]
    carried = _basis(t_post - t0, instrument, sample_rate) @ coef
    carried -= coef[0]  # the constant does not carry on
    residual = post - carried
    size = 1 << math.ceil(math.log2(max(len(post), 8192)))
    p_new = _power(residual, size, flat=True)
    p_noise = _power(pre - A @ coef, size)
    freqs = np.fft.rfftfreq(size, 1.0 / sample_rate)
    noise_per_bin = float(np.median(np.minimum(p_noise, p_new)))
    gains = np.zeros(len(instrument.bars))
    noise = np.zeros(len(instrument.bars))
    for bar in instrument.bars:
        in_band = _band(freqs, bar.frequency, config.band)
        gains[bar.index] = float(p_new[in_band].sum())
        noise[bar.index] = max(noise_per_bin * int(in_band.sum()), 1e-30)
    # Where the new sound starts: its envelope first reaching a share of its peak, above the noise.
    width = max(1, round(0.0025 * sample_rate))
    envelope = np.sqrt(np.convolve((residual - residual.mean()) ** 2, np.ones(width) / width, mode="same"))
    floor = 6.0 * float(np.std(pre - A @ coef)) if len(pre) else 0.0
    level = max(config.attack_share * float(envelope.max(initial=0.0)), floor)
    above = np.nonzero(envelope >= level)[0] if envelope.size and envelope.max() > floor else np.zeros(0, int)
    start = float(t_post[above[0]]) if len(above) else math.nan
    leftover = pre - A @ coef
    quiet = float(np.median([band_energy(leftover, sample_rate, 0.0, config.sustain_length, bar.frequency, config)
                             for bar in instrument.bars]))
    return NewSound(gains, noise, start, quiet)


def _band(freqs: np.ndarray, f: float, share: float) -> np.ndarray:
    return (freqs >= f * (1 - share)) & (freqs <= f * (1 + share))


def band_energy(samples: np.ndarray, sample_rate: int, start: float, length: float, frequency: float,
                config: ListeningConfig = DEFAULT_LISTENING) -> float:
    """Energy of `samples` in the band of a bar at `frequency` over [start, start + length) seconds."""
    a = max(0, round(start * sample_rate))
    x = np.asarray(samples[a:a + round(length * sample_rate)], float)
    if len(x) < 8:
        return 0.0
    size = 1 << math.ceil(math.log2(max(len(x), 4096)))
    return float(_power(x, size)[_band(np.fft.rfftfreq(size, 1.0 / sample_rate), frequency, config.band)].sum())


def new_energy(samples: np.ndarray, sample_rate: int, onset: float, instrument: Instrument,
               config: ListeningConfig = DEFAULT_LISTENING) -> tuple[np.ndarray, np.ndarray]:
    """Each bar's new energy around `onset` and the room noise's energy in its band (see `new_sound`)."""
    sound = new_sound(samples, sample_rate, onset, instrument, config)
    return sound.gains, sound.noise


def check_note(samples: np.ndarray, sample_rate: int, onset: float, expected: tuple[int, ...],
               instrument: Instrument, allowed: tuple[int, ...] = (),
               config: ListeningConfig = DEFAULT_LISTENING) -> NoteCheck:
    """Did the bar(s) `expected` sound at `onset` (seconds into `samples`), on time, and keep ringing, and
    nothing else? Bars in `allowed` (notes due just after this one) may sound without making it wrong.

    Missed: nothing new sounded, only part of a chord, or the new sound started later than `late` after
    the onset. Wrong: another bar sounded (or two at once), or the bar was damped at once (a beater left
    lying on it). The recording should go on `config.listen_after` past the onset."""
    sound = new_sound(samples, sample_rate, onset, instrument, config)
    gains, noise = sound.gains, sound.noise
    db = 10.0 * np.log10(np.maximum(gains, 1e-30) / noise)
    order = [int(i) for i in np.argsort(-gains)]
    loud = [i for i in order if db[i] >= config.min_gain_db]
    gain_db = float(db[order[0]])
    if not loud:
        return NoteCheck(Heard.MISSED, expected, (), gain_db)
    top = gains[loud[0]]
    sounded = tuple(i for i in loud if gains[i] >= config.second_ratio * top)
    if not math.isnan(sound.start) and sound.start > onset + config.late:
        return NoteCheck(Heard.MISSED, expected, sounded, gain_db)  # it came late: not this note
    unexpected = [i for i in sounded if i not in expected and i not in allowed]
    if all(i in loud for i in expected) and not unexpected:
        if _damped(samples, sample_rate, onset, expected, instrument, config, sound.quiet):
            return NoteCheck(Heard.WRONG, expected, sounded, gain_db)
        return NoteCheck(Heard.RIGHT, expected, sounded, gain_db)
    if not unexpected:  # only part of a chord, or only a neighbouring note: this one did not sound
        return NoteCheck(Heard.MISSED, expected, sounded, gain_db)
    return NoteCheck(Heard.WRONG, expected, sounded, gain_db)


def _damped(samples: np.ndarray, sample_rate: int, onset: float, bars: tuple[int, ...], instrument: Instrument,
            config: ListeningConfig, quiet: float) -> bool:
    """Whether any of `bars` stopped ringing soon after it was struck: its band's energy after the latest
    on-time stroke, against the most it had in a window as long starting anywhere an on-time stroke may,
    and down to near the room's noise (`quiet`): a bar struck again while it rings may get quieter (the
    new vibration partly cancelling the old one) but does not fall silent."""
    length = config.sustain_length
    late = onset + config.late + config.sustain_gap
    if round((late + length) * sample_rate) > len(samples):
        return False  # the recording is too short to tell
    starts = np.arange(onset - config.early, onset + config.late + 1e-9, 0.01)
    for b in bars:
        f = instrument.bars[b].frequency
        struck = max(band_energy(samples, sample_rate, float(t), length, f, config) for t in starts)
        later = band_energy(samples, sample_rate, late, length, f, config)
        if later < config.muted_ratio * struck and later < config.silent_ratio * quiet:
            return True
    return False


__all__ = ["DEFAULT_LISTENING", "Heard", "ListeningConfig", "NewSound", "NoteCheck", "band_energy", "check_note",
           "new_energy", "new_sound"]
