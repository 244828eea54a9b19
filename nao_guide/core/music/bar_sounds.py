"""What each bar sounds like to this robot, in this room: learned from the robot's own strikes.

A bar's sound is not its fundamental alone. A real metallophone's (or a soundfont's recording of one) low
bars may put most of their energy in an overtone five times higher, and which overtones ring, and how
long, differs from one instrument to the next and from the model in the instrument file. So the ear does
not assume them: before its first song the robot strikes every bar once while listening (`learn`), and
keeps the spectrum of each strike's new sound (`new_sound_spectrum`: the power the strike added, after
what already rang is taken away) as that bar's signature. A note's new sound is then split over the
signatures (non-negative least squares), which tells which bars it holds and how loud each is.

Only the bars' nominal pitches are taken from the instrument file, to check that a learning strike hit
its bar (its fundamental's band holds the most new energy of all the bars' fundamentals); a bar whose
strike failed the check borrows its nearest learned neighbour's signature, shifted by their pitch ratio.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nao_guide.core.instrument import Instrument

SPAN = 0.16
"""Seconds of sound just before a note's earliest on-time stroke, and after it, that are compared: both the
same length, so a tone that only rings on has the same spectrum in both (a longer window makes a peak
higher). Tried and left: two windows of 80 ms after one before (a note struck again compared with its
ringing just before: fewer right, the low bars' learning strikes less sure), and carrying each bin's
ringing on as a decaying complex sinusoid fitted over the frames before (a room's reverberation does not
follow one: 24 to 42 of 240 lab notes heard wrong), and a shorter window before, its tones scaled to the longer one's
(a note a quarter of a second before then out of it: more lab notes heard wrong, not fewer)."""
FFT_SIZE = 4096
TAPER = 0.25
"""Share of a window's length in its cosine tapers (Tukey): the rest weighs the sound alike, so a stroke late
in the window before an onset counts there fully and is not taken for a new one."""
LOWEST_SHARE = 0.8
"""The analysis band starts this far below the lowest bar's fundamental..."""
HIGHEST_HZ = 6000.0
"""... and ends here (or near the Nyquist frequency): NAO's microphones pass little above 6 kHz."""
NYQUIST_SHARE = 0.45
FUNDAMENTAL_BAND = 0.015
"""Half-width of a fundamental's band in the learning check, as a share of its frequency (a semitone is 6 %)."""
FLANK = (0.02, 0.04)
"""Either side of a fundamental's band, as shares of its frequency: between it and the next bar's band (a
semitone, 6 %, away), where a tone of this bar or its neighbours puts little energy."""
SECOND_FUNDAMENTAL = 0.3
"""A learning strike whose second-loudest fundamental band has this share of the loudest touched two bars."""
NNLS_SWEEPS = 200
NNLS_TOLERANCE = 1e-9


def power_spectrum(x: np.ndarray) -> np.ndarray:
    """Power spectrum (FFT_SIZE points) of `x` under a Tukey window (TAPER), normalised by the window's energy
    (so windows of the same length compare alike)."""
    x = np.asarray(x, float)
    window = _tukey(len(x))
    return np.abs(np.fft.rfft((x - x.mean()) * window, FFT_SIZE)) ** 2 / max(float((window ** 2).sum()), 1e-12)


def _tukey(n: int, taper: float = TAPER) -> np.ndarray:
    window = np.ones(n)
    k = max(1, int(taper * n / 2))
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(k) / k)
    window[:k], window[n - k:] = ramp, ramp[::-1]
    return window


def analysis_band(instrument: Instrument, sample_rate: int) -> np.ndarray:
    """Which FFT bins the ear compares (a boolean mask)."""
    freqs = np.fft.rfftfreq(FFT_SIZE, 1.0 / sample_rate)
    lowest = min(b.frequency for b in instrument.bars)
    return (freqs >= LOWEST_SHARE * lowest) & (freqs <= min(HIGHEST_HZ, NYQUIST_SHARE * sample_rate))


@dataclass(frozen=True)
class NewSound:
    """The power a stroke added around one onset, over the analysis band."""

    added: np.ndarray
    """The spectrum after the earliest on-time stroke minus the one before it, floored at 0."""
    before: np.ndarray
    """The spectrum before it: what rang already and the room's noise."""

    @property
    def noise(self) -> float:
        """The room's noise power over the band: the median bin of `before` (tones fill few bins) times
        the band's bins."""
        return max(float(np.median(self.before)) * len(self.before), 1e-30)


def new_sound_spectrum(samples: np.ndarray, sample_rate: int, start: float, band: np.ndarray) -> NewSound:
    """The new sound from `start` (seconds into `samples`): the SPAN after it against the SPAN just before
    it. What rang before only fades (a room's reverberation makes its level waver a little), so it adds
    nothing; a stroke adds its bar's overtones, which die fast, even where it meets the old ringing's
    fundamental out of phase."""
    k = round(start * sample_rate)
    n = round(SPAN * sample_rate)
    if k - n < 0 or k + n > len(samples):
        raise ValueError("the recording does not cover the note's onset with enough sound either side")
    before = power_spectrum(samples[k - n:k])[band]
    after = power_spectrum(samples[k:k + n])[band]
    return NewSound(np.maximum(after - before, 0.0), before)


def nonnegative_fit(columns: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Non-negative least squares of `target` on the rows of `columns` (bars x bins), by coordinate descent
    (a dozen unknowns: a few hundred cheap sweeps)."""
    gram = columns @ columns.T
    rhs = columns @ target
    a = np.zeros(len(columns))
    for _ in range(NNLS_SWEEPS):
        largest = 0.0
        for i in range(len(a)):
            if gram[i, i] <= 0:
                continue
            new = max(0.0, a[i] + (rhs[i] - gram[i] @ a) / gram[i, i])
            largest = max(largest, abs(new - a[i]))
            a[i] = new
        if largest <= NNLS_TOLERANCE * max(float(a.max(initial=0.0)), 1e-30):
            break
    return a


@dataclass(frozen=True)
class BarSounds:
    """Every bar's signature: the unit-sum spectrum of the power a strike of it adds."""

    sample_rate: int
    band: np.ndarray
    """The analysis band's FFT bins (mask)."""
    spectra: np.ndarray
    """Bars x band bins, each row summing to 1."""
    learned: tuple[bool, ...]
    """Which bars were learned from their own strike (the others borrowed a neighbour's, shifted)."""
    fundamentals: np.ndarray
    """Bars x band bins: each bar's fundamental band (`band_masks`)."""
    flanks: np.ndarray
    """Bars x band bins: either side of it, between it and its neighbours' bands."""
    loudness: tuple[float, ...] = ()
    """Each bar's new power in its learning strike: how loud a stroke of it is to this ear (a high bar's
    may be 15 dB above a low one's at the same speed), so that bars are compared by how hard they were
    struck; empty: all alike."""
    sustain: tuple[float, ...] = ()
    """Each bar's share of its fundamental's energy still ringing a little after a free strike (the ear's
    damping check, `listening.learn_bar_sounds`); empty: not measured."""
    struck: tuple[bool, ...] = ()
    """Which bars' last learning strike was heard on its bar at all (`sounded`): learned or not, the head
    reached that bar; empty: as `learned`."""

    def split(self, sound: NewSound) -> np.ndarray:
        """Each bar's share of the new power (same units as the spectra's input)."""
        return nonnegative_fit(self.spectra, sound.added)

    def strength(self, shares: np.ndarray) -> np.ndarray:
        """Shares of new power as shares of each bar's learning strike (1: struck as hard as then)."""
        return shares / np.asarray(self.loudness) if self.loudness else shares

    def describe(self) -> str:
        missing = [i for i, ok in enumerate(self.learned) if not ok]
        return ("every bar learned from its own strike" if not missing else
                f"bars {', '.join(str(i) for i in missing)} borrowed a neighbour's sound")


def band_masks(instrument: Instrument, sample_rate: int, band: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bars x band bins: each bar's fundamental band, and its flanks between that band and its neighbours'."""
    freqs = np.fft.rfftfreq(FFT_SIZE, 1.0 / sample_rate)[band]
    off = np.abs(freqs[None, :] / np.array([b.frequency for b in instrument.bars])[:, None] - 1.0)
    return off <= FUNDAMENTAL_BAND, (off > FLANK[0]) & (off <= FLANK[1])


def sounded(sound: NewSound, bar: int, fundamentals: np.ndarray) -> bool:
    """Whether a learning strike of `bar` was heard on that bar: its fundamental band holds the most new
    energy of all the bars' fundamentals (`fundamentals`: `band_masks`) and stands out of the room's noise."""
    energy = fundamentals @ sound.added
    noise_in_band = float(np.median(sound.before)) * max(int(fundamentals[bar].sum()), 1)
    return bool(int(np.argmax(energy)) == bar and energy[bar] > 10.0 * noise_in_band)


def hit_its_bar(sound: NewSound, bar: int, fundamentals: np.ndarray) -> bool:
    """Whether a learning strike of `bar` hit that bar alone: `sounded`, and no other bar's fundamental holds
    nearly as much new energy (a second bar touched; or a voice in the room at that pitch: bench play trial
    7, seed 0, had C5's band at 0.84 of F5's as F5 was struck, and no beater near C5)."""
    energy = fundamentals @ sound.added
    second = np.sort(energy)[-2] if len(energy) > 1 else 0.0
    return sounded(sound, bar, fundamentals) and bool(second < SECOND_FUNDAMENTAL * energy[bar])


def learn(strikes: Sequence[tuple[np.ndarray, float, int]], instrument: Instrument, sample_rate: int,
          known: BarSounds | None = None) -> BarSounds:
    """Signatures from learning strikes: (samples, earliest on-time stroke in seconds into them, bar), on top
    of the bars `known` learned already. The last strike of a bar that passed the check is kept; bars
    without one borrow from the nearest that has."""
    band = analysis_band(instrument, sample_rate)
    fundamentals, flanks = band_masks(instrument, sample_rate, band)
    spectra: dict[int, np.ndarray] = {}
    power: dict[int, float] = {}
    struck = dict(enumerate(known.struck or known.learned)) if known is not None else {}
    if known is not None:
        for i, ok in enumerate(known.learned):
            if ok:
                spectra[i] = known.spectra[i]
                power[i] = known.loudness[i] if known.loudness else 1.0
    for samples, start, index in strikes:
        sound = new_sound_spectrum(samples, sample_rate, start, band)
        struck[index] = sounded(sound, index, fundamentals)
        if hit_its_bar(sound, index, fundamentals) and sound.added.sum() > 0:
            spectra[index] = sound.added / sound.added.sum()
            power[index] = float(sound.added.sum())
    if not spectra:
        raise ValueError("no learning strike was heard on its own bar: the ear cannot tell the bars apart")
    freqs = np.fft.rfftfreq(FFT_SIZE, 1.0 / sample_rate)[band]
    rows, loudness = [], []
    for bar in instrument.bars:
        near = min(spectra, key=lambda i: abs(math.log(instrument.bars[i].frequency / bar.frequency)))
        loudness.append(power[near])
        if bar.index in spectra:
            rows.append(spectra[bar.index])
            continue
        ratio = instrument.bars[near].frequency / bar.frequency
        shifted = np.interp(freqs * ratio, freqs, spectra[near], left=0.0, right=0.0)
        rows.append(shifted / max(float(shifted.sum()), 1e-30))
    learned = tuple(b.index in spectra for b in instrument.bars)
    return BarSounds(sample_rate, band, np.array(rows), learned, fundamentals, flanks, tuple(loudness),
                     struck=tuple(struck.get(b.index, False) for b in instrument.bars))


__all__ = ["SPAN", "BarSounds", "NewSound", "analysis_band", "band_masks", "hit_its_bar", "learn",
           "new_sound_spectrum", "nonnegative_fit", "power_spectrum", "sounded"]
