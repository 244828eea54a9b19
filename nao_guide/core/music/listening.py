"""Which bar sounded? Check each note by ear: a short recording around its onset -> right, wrong or missed.

A stroke adds power to the bars it touched. The new power of a note is its spectrum just after the earliest
moment an on-time stroke may come against the spectrum just before (`bar_sounds.new_sound_spectrum`: earlier
notes ringing on, still or fading, add nothing), split over the bars' learned signatures (`BarSounds`):
each bar's share says how loud it sounded. A bar sounded when its share stands out of the room's noise; the
note is right when its bar (or every bar of its chord) sounded and nothing else sounded with it, missed when
nothing sounded, or only another note's bar, or the sound came too late, and wrong when another bar sounded
with it or instead of it, or it was damped at once (a beater left lying on it). A bar whose sound starts
well after the loudest one's is not part of this stroke (a beater brushing a bar on its way off) and does not
make the note wrong.

Pure: it takes samples and returns a verdict. Where the samples come from (the simulation's microphone,
later a real robot's) is the caller's business.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from nao_guide.core.instrument import Instrument
from nao_guide.core.music.bar_sounds import (
    FFT_SIZE,
    SPAN,
    BarSounds,
    NewSound,
    learn,
    new_sound_spectrum,
)


class Heard(StrEnum):
    RIGHT = "right"
    WRONG = "wrong"
    MISSED = "missed"


@dataclass(frozen=True)
class ListeningConfig:
    early: float = 0.060
    """A stroke this much before the onset still counts as on time (the new sound is measured from here)..."""
    late: float = 0.060
    """... and one this much after it; a new sound that starts later is not this note (it came late)."""
    sustain_gap: float = 0.070
    """A bar that sounded must still ring this long after the latest on-time stroke..."""
    sustain_length: float = 0.050
    muted_ratio: float = 0.03
    """... with at least this share of what a free strike of it keeps then (`BarSounds.sustain`, over
    windows this long): one with a beater left on it dies at once."""
    silent_ratio: float = 100.0
    """... and down to within this factor (20 dB) of the room's noise in its band (so silent, but for the
    other bars' ringing leaking in)."""
    band: float = 0.025
    """Half-width of a bar's fundamental band in the damping check, as a share of the frequency."""
    min_gain_db: float = 0.0
    """A bar sounded when its share of the new power is at least this much over the room's noise power in
    the whole analysis band (a tone fills few bins of it: a stroke at the simulated 0.3 m/s gains 10-30 dB)..."""
    soft_gain_db: float = -6.0
    """... or, for a bar expected, at least this much, standing `stands_out_db` over every bar not expected
    (the noise splits over all the bars alike): in bench play the softest right notes came 0.3 and 0.8 dB
    under the noise, 10.7 and 17.5 dB over every other bar, and the missed notes 19 dB and more under it."""
    stands_out_db: float = 10.0
    other_gain_db: float = 3.0
    """A bar not expected sounded only at least this much over the noise (bench play: in a soft stroke, 6.7
    dB over the noise, a bar no beater touched came 1.9 dB over it with its fundamental standing out)."""
    second_ratio: float = 0.4
    """A second bar struck at least this share as hard as the hardest (`BarSounds.strength`) sounded
    too (a beater on two bars strikes both about alike; a brush of a neighbour on the way off is 15 dB
    softer, and later)."""
    fundamental_share: float = 0.05
    """A bar not expected sounded only when its own fundamental's band holds at least this share of the new
    power its signature puts there (a share the split gives a bar only for sharing overtones with the one
    struck, or for the broad splash of a stroke's attack, has none)..."""
    peak_contrast: float = 1.5
    """... standing this many times above its flanks, bin for bin."""
    min_jump: float = 5.0
    """A sound's steepest rise (of its signature's bins that grew from one short frame to the next: a bar
    struck again in anti-phase loses power at its fundamental while its other partials jump) tells when it
    was struck only when it is this many times the median rise (a stroke's jump, not a fading sound's noise)."""
    together: float = 0.030
    """A second bar's sound that starts more than this after the loudest one's is another stroke."""
    frame: float = 0.016
    """Short frames (s) that tell when each bar's sound starts..."""
    hop: float = 0.004
    """... this far apart."""

    @property
    def listen_before(self) -> float:
        """How long before the onset the recording must start for a verdict."""
        return self.early + SPAN

    @property
    def listen_after(self) -> float:
        """How long after the onset the recording must go on for a verdict."""
        return max(SPAN - self.early, self.late + self.sustain_gap + self.sustain_length) + 0.01


DEFAULT_LISTENING = ListeningConfig()


@dataclass(frozen=True)
class NoteCheck:
    heard: Heard
    expected: tuple[int, ...]
    """The bar(s) that should have sounded (two for a chord)."""
    sounded: tuple[int, ...]
    """The bars judged to have sounded with the stroke, the hardest struck first."""
    gain_db: float
    """The loudest bar's new power over the room's noise power in the analysis band."""


def check_note(samples: np.ndarray, sample_rate: int, onset: float, expected: tuple[int, ...],
               instrument: Instrument, sounds: BarSounds, allowed: tuple[int, ...] = (),
               config: ListeningConfig = DEFAULT_LISTENING, ringing: tuple[int, ...] = ()) -> NoteCheck:
    """Did the bar(s) `expected` sound at `onset` (seconds into `samples`), on time, and keep ringing, and
    nothing else? `sounds`: the bars' signatures as this robot hears them (`bar_sounds.learn`). Bars in
    `allowed` (notes due just after this one) may sound without making it wrong; bars in `ringing` (struck
    by the notes just before) only when as loud as the loudest expected one: a bar still ringing swells
    and fades (bench play, the recorded glockenspiel: D6 struck half a second before came back 2 to 4 dB
    under the bar struck, no beater near it). The recording should start `config.listen_before` before the
    onset and go on `config.listen_after` past it."""
    if sounds.sample_rate != sample_rate:
        raise ValueError(f"the bar sounds were learned at {sounds.sample_rate} Hz, the recording is {sample_rate} Hz")
    sound = new_sound_spectrum(np.asarray(samples, float), sample_rate, onset - config.early, sounds.band)
    shares = sounds.split(sound)
    db = 10.0 * np.log10(np.maximum(shares, 1e-30) / sound.noise)
    gain_db = float(db.max())
    strength = sounds.strength(shares)
    others = max((float(db[i]) for i in range(len(db)) if i not in expected), default=-math.inf)
    heard = [int(i) for i in np.argsort(-strength)
             if (i in expected and (db[i] >= config.min_gain_db or (
                 db[i] >= config.soft_gain_db and db[i] >= others + config.stands_out_db)))
             or (i not in expected and db[i] >= max(config.min_gain_db, config.other_gain_db)
                 and _rang_itself(sound, int(i), shares[i], sounds, config))]
    if not heard:
        return NoteCheck(Heard.MISSED, expected, (), gain_db)
    # A bar expected that sounded is part of the stroke however hard (a chord's two arms strike unlike).
    loud = [i for i in heard if i in expected or strength[i] >= config.second_ratio * strength[heard[0]]]
    struck = strokes(samples, sample_rate, onset, loud, sounds, config)
    first = struck[loud[0]].first
    sounded = tuple(i for i in loud if not struck[i].first > first + config.together)
    if first > onset + config.late or struck[loud[0]].last < onset - config.early - config.frame / 2:
        return NoteCheck(Heard.MISSED, expected, sounded, gain_db)  # it came early or late: not this note
    loudest = max(float(db[i]) for i in expected)
    unexpected = [i for i in sounded if i not in expected and i not in allowed
                  and not (i in ringing and db[i] < loudest)]
    if all(i in sounded for i in expected) and not unexpected:
        if _damped(samples, sample_rate, onset, expected, instrument, sounds, config,
                   sound.noise / len(sound.before)):
            return NoteCheck(Heard.WRONG, expected, sounded, gain_db)
        return NoteCheck(Heard.RIGHT, expected, sounded, gain_db)
    if not unexpected:  # only part of a chord, or only a neighbouring note: this one did not sound
        return NoteCheck(Heard.MISSED, expected, sounded, gain_db)
    return NoteCheck(Heard.WRONG, expected, sounded, gain_db)


@dataclass(frozen=True)
class Stroke:
    """When a bar's sound started near a note's onset, told two ways: where its power first rose halfway
    to its peak, and where it rose most steeply. A bar struck again while it rings may get no louder (the
    first way finds no start), a bar whose overtones build up slowly rises most steeply late (the second
    way finds it late); a stroke is on time when either way says so."""

    first: float
    """The earlier of the two, seconds into the recording."""
    last: float
    """The later of the two."""


def _rang_itself(sound: NewSound, bar: int, share: float, sounds: BarSounds, config: ListeningConfig) -> bool:
    """Whether the new sound has `bar`'s own fundamental in it: its band holds a good part of what the
    bar's signature puts there for its share, as a narrow peak above the flanks either side. A share the
    split gives a bar for overtones it has in common with the one struck, or for the broad splash of a
    stroke's attack, has no such peak."""
    own, flanks = sounds.fundamentals[bar], sounds.flanks[bar]
    energy = float(sound.added[own].sum())
    density = energy / max(int(own.sum()), 1)
    beside = float(sound.added[flanks].sum()) / max(int(flanks.sum()), 1)
    return (energy >= config.fundamental_share * share * float(sounds.spectra[bar][own].sum())
            and density >= config.peak_contrast * beside)


def strokes(samples: np.ndarray, sample_rate: int, onset: float, bars: list[int], sounds: BarSounds,
            config: ListeningConfig = DEFAULT_LISTENING) -> dict[int, Stroke]:
    """When each of `bars` started to sound near `onset` (seconds into `samples`), from its signature's
    power in short frames."""
    frame = max(16, round(config.frame * sample_rate))
    hop = max(1, round(config.hop * sample_rate))
    a = max(0, round((onset - config.early - 4 * config.frame) * sample_rate))
    b = min(len(samples) - frame, round((onset + config.late + 2 * config.together) * sample_rate))
    begins = np.arange(a, max(a, b) + 1, hop)
    x = np.asarray(samples, float)
    frames = np.stack([x[k:k + frame] for k in begins]) * np.hanning(frame)
    power = np.abs(np.fft.rfft(frames, axis=1)) ** 2
    # Each signature summed into the short frames' coarse bins.
    fine = np.fft.rfftfreq(FFT_SIZE, 1.0 / sample_rate)[sounds.band]
    index = np.minimum(np.round(fine * frame / sample_rate).astype(int), power.shape[1] - 1)
    centres = (begins + frame / 2) / sample_rate
    rises = np.maximum(np.diff(power, axis=0), 0.0) if len(power) > 1 else np.zeros_like(power)
    out: dict[int, Stroke] = {}
    for bar in bars:
        weights = np.bincount(index, weights=sounds.spectra[bar], minlength=power.shape[1])
        level = power @ weights
        peak = int(np.argmax(level))
        base = float(level[:peak + 1].min())
        half = int(np.nonzero(level[:peak + 1] >= base + 0.5 * (level[peak] - base))[0][0])
        rise = rises @ weights
        steepest = int(np.argmax(rise))
        if rise[steepest] >= config.min_jump * float(np.median(rise)):  # a jump, not a fading sound's noise
            times = sorted((float(centres[half]), float(centres[steepest + 1])))
        else:
            times = [float(centres[half])] * 2
        out[bar] = Stroke(times[0], times[1])
    return out


def band_energy(samples: np.ndarray, sample_rate: int, start: float, length: float, frequency: float,
                config: ListeningConfig = DEFAULT_LISTENING) -> float:
    """Energy of `samples` in the fundamental band of a bar at `frequency` over [start, start + length) s."""
    a = max(0, round(start * sample_rate))
    x = np.asarray(samples[a:a + round(length * sample_rate)], float)
    if len(x) < 8:
        return 0.0
    size = 1 << math.ceil(math.log2(max(len(x), 4096)))
    window = np.hanning(len(x))
    power = np.abs(np.fft.rfft((x - x.mean()) * window, size)) ** 2 / max(float((window ** 2).sum()), 1e-12)
    freqs = np.fft.rfftfreq(size, 1.0 / sample_rate)
    return float(power[(freqs >= frequency * (1 - config.band)) & (freqs <= frequency * (1 + config.band))].sum())


def learn_bar_sounds(strikes: Sequence[tuple[np.ndarray, float, int]], instrument: Instrument, sample_rate: int,
                     config: ListeningConfig = DEFAULT_LISTENING, known: BarSounds | None = None) -> BarSounds:
    """The bars' signatures from learning strikes, (samples, onset in seconds into them, bar) each, on top of
    the bars `known` learned already, and how much of each bar's ringing a free strike keeps
    (`BarSounds.sustain`, for the damping check)."""
    sounds = learn([(x, onset - config.early, bar) for x, onset, bar in strikes], instrument, sample_rate, known)
    kept: dict[int, float] = ({i: k for i, k in enumerate(known.sustain) if known.learned[i]}
                              if known is not None and known.sustain else {})
    for samples, onset, bar in strikes:
        if sounds.learned[bar] and not (known is not None and known.learned[bar]):
            struck, later = _struck_and_later(samples, sample_rate, onset, instrument.bars[bar].frequency, config)
            if struck > 0 and not math.isnan(later):
                kept[bar] = min(1.0, later / struck)
    if not kept:
        return sounds
    sustain = [kept.get(b.index, float(np.median(list(kept.values())))) for b in instrument.bars]
    return replace(sounds, sustain=tuple(sustain))


def _struck_and_later(samples: np.ndarray, sample_rate: int, onset: float, frequency: float,
                      config: ListeningConfig) -> tuple[float, float]:
    """A fundamental band's most energy over a `sustain_length` window starting anywhere an on-time stroke
    may, and its energy `sustain_gap` after the latest one (NaN: the recording is too short)."""
    length = config.sustain_length
    late = onset + config.late + config.sustain_gap
    starts = np.arange(onset - config.early, onset + config.late + 1e-9, 0.01)
    struck = max(band_energy(samples, sample_rate, float(t), length, frequency, config) for t in starts)
    if round((late + length) * sample_rate) > len(samples):
        return struck, math.nan
    return struck, band_energy(samples, sample_rate, late, length, frequency, config)


def _damped(samples: np.ndarray, sample_rate: int, onset: float, bars: tuple[int, ...], instrument: Instrument,
            sounds: BarSounds, config: ListeningConfig, noise_per_bin: float) -> bool:
    """Whether any of `bars` stopped ringing soon after it was struck: its fundamental band's energy after
    the latest on-time stroke against the most it had just after a stroke, below `muted_ratio` of what a
    free strike keeps (`sounds.sustain`) and down to near the room's noise (`noise_per_bin`: its power in
    one FFT_SIZE bin): a bar struck again while it rings may get quieter (the new vibration partly
    cancelling the old one) but does not fall silent."""
    for b in bars:
        f = instrument.bars[b].frequency
        struck, later = _struck_and_later(samples, sample_rate, onset, f, config)
        if math.isnan(later):
            return False  # the recording is too short to tell
        keeps = sounds.sustain[b] if sounds.sustain else 1.0
        quiet = noise_per_bin * 2.0 * config.band * f / (sample_rate / FFT_SIZE)
        if later < config.muted_ratio * keeps * struck and later < config.silent_ratio * quiet:
            return True
    return False


__all__ = ["DEFAULT_LISTENING", "Heard", "ListeningConfig", "NoteCheck", "Stroke", "band_energy", "check_note",
           "learn_bar_sounds", "strokes"]
