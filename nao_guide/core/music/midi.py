"""MIDI in and out (mido): a MIDI file's melody becomes a song for the metallophone; a song becomes a
MIDI file any music program opens.

Importing takes one voice: a track named like a melody (melody, lead, voice, vocal, solo, tune) if there
is one, else the highest-sounding of the tracks with many notes (at least a third as many as the busiest
track); within it, where notes sound together, the highest one (or the highest two with `keep_chords`:
the robot has two beaters). Onsets are put on the coarsest grid that fits them (half, third, quarter,
sixth, eighth or twelfth of a beat, within a small tolerance), so a song exported by this module comes
back exactly. Then the melody is moved so every note lands on a bar: not at all if it fits, else by the
fewest octaves, else into another key (the fewest semitones); if no shift fits, the import is refused
and the notes that have no bar are named with where they are. The report says what was chosen.
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import mido
from mido.midifiles.meta import KeySignatureError

from nao_guide.core.atomic import write_atomic
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.music.abc_syntax import key_signature
from nao_guide.core.music.abc_writer import song_from_notes
from nao_guide.core.music.song import Meter, Song, Tempo, format_beats, note_name
from nao_guide.core.tomlfile import FileProblem

TICKS_PER_BEAT = 480
GLOCKENSPIEL = 9
"""General MIDI program 10 (0-based 9): the closest sound to a metallophone."""
VELOCITY = 90
DRUM_CHANNEL = 9
MELODY_NAMES = re.compile(r"melod|lead|voice|vocal|solo|tune|zang|stem|chant", re.IGNORECASE)
GRIDS = (Fraction(1, 2), Fraction(1, 3), Fraction(1, 4), Fraction(1, 6), Fraction(1, 8), Fraction(1, 12))
"""Onset grids tried, coarsest first, in beats (quarter notes)."""
GRID_TOLERANCE = Fraction(1, 24)
"""An onset this close to a grid line (in beats) is on it."""
BUSY_SHARE = Fraction(1, 3)


class MidiProblem(FileProblem):
    """A MIDI file that cannot become a song; the message says why and what to try."""


@dataclass(frozen=True)
class MidiNote:
    start: Fraction
    """In beats (quarter notes) from the start of the file."""
    end: Fraction
    pitch: int
    velocity: int


@dataclass(frozen=True)
class Voice:
    """The notes of one track (and channel)."""

    track: int
    channel: int
    name: str
    notes: tuple[MidiNote, ...]

    @property
    def mean_pitch(self) -> float:
        return sum(n.pitch for n in self.notes) / len(self.notes) if self.notes else 0.0

    def label(self) -> str:
        name = f" '{self.name}'" if self.name else ""
        return f"track {self.track}{name} (channel {self.channel + 1}, {len(self.notes)} notes)"


@dataclass(frozen=True)
class MidiImport:
    """What `import_midi` made and why."""

    song: Song
    voice: Voice
    shift: int
    """Semitones the melody was moved by."""
    report: tuple[str, ...]
    """Lines for people: which voice, how it was moved, what was left out."""


def _voices(midi: mido.MidiFile, path: Path) -> list[Voice]:
    names: dict[int, str] = {}
    found: dict[tuple[int, int], list[MidiNote]] = defaultdict(list)
    for index, track in enumerate(midi.tracks):
        tick = 0
        sounding: dict[tuple[int, int], list[tuple[int, int]]] = defaultdict(list)
        for msg in track:
            tick += msg.time
            if msg.type == "track_name" and index not in names:
                names[index] = str(msg.name).strip()
            elif msg.type == "note_on" and msg.velocity > 0:
                sounding[(msg.channel, msg.note)].append((tick, msg.velocity))
            elif msg.type in ("note_off", "note_on"):
                starts = sounding.get((msg.channel, msg.note))
                if starts:
                    start, velocity = starts.pop(0)
                    found[(index, msg.channel)].append(_note(start, tick, msg.note, velocity, midi))
        for (channel, pitch), starts in sounding.items():  # never switched off: ends with the track
            for start, velocity in starts:
                found[(index, channel)].append(_note(start, max(tick, start + 1), pitch, velocity, midi))
    voices = [Voice(track, channel, names.get(track, ""), tuple(sorted(notes, key=lambda n: (n.start, n.pitch))))
              for (track, channel), notes in sorted(found.items()) if channel != DRUM_CHANNEL]
    if not voices:
        raise MidiProblem(path, "the file has no notes (drums on channel 10 are not a melody)",
                          fix="choose a MIDI file with a tune in it")
    return voices


def _note(start: int, end: int, pitch: int, velocity: int, midi: mido.MidiFile) -> MidiNote:
    return MidiNote(Fraction(start, midi.ticks_per_beat), Fraction(end, midi.ticks_per_beat), pitch, velocity)


def _choose(voices: list[Voice], track: int | None, path: Path) -> tuple[Voice, str]:
    if track is not None:
        chosen = [v for v in voices if v.track == track]
        if not chosen:
            listing = "; ".join(v.label() for v in voices)
            raise MidiProblem(path, f"track {track} has no notes", fix=f"the tracks with notes: {listing}")
        notes = tuple(sorted((n for v in chosen for n in v.notes), key=lambda n: (n.start, n.pitch)))
        return Voice(track, chosen[0].channel, chosen[0].name, notes), "as asked"
    named = [v for v in voices if MELODY_NAMES.search(v.name)]
    if named:
        return max(named, key=lambda v: len(v.notes)), "its name says it is the melody"
    if len(voices) == 1:
        return voices[0], "the only track with notes"
    busiest = max(len(v.notes) for v in voices)
    busy = [v for v in voices if len(v.notes) >= busiest * BUSY_SHARE]
    return max(busy, key=lambda v: v.mean_pitch), "the highest of the tracks with many notes"


def _grid(starts: list[Fraction]) -> Fraction:
    for grid in GRIDS:
        if all(abs(s - round(s / grid) * grid) <= GRID_TOLERANCE for s in starts):
            return grid
    return GRIDS[-1]


def _skyline(notes: tuple[MidiNote, ...], grid: Fraction, keep: int) -> tuple[list[tuple[Fraction, Fraction,
                                                                                        tuple[int, ...]]], int]:
    """(onset, end, pitches) with the highest `keep` notes at each onset; and how many notes were left out."""
    by_onset: dict[Fraction, list[MidiNote]] = defaultdict(list)
    for n in notes:
        by_onset[round(n.start / grid) * grid].append(n)
    out = []
    dropped = 0
    for onset in sorted(by_onset):
        group = sorted(by_onset[onset], key=lambda n: -n.pitch)
        pitches = tuple(sorted({n.pitch for n in group})[-keep:])
        dropped += len(group) - len(pitches)
        end = max(round(n.end / grid) * grid for n in group)
        out.append((onset, max(end, onset + grid), pitches))
    melody = []
    for i, (onset, end, pitches) in enumerate(out):
        following = out[i + 1][0] if i + 1 < len(out) else end
        melody.append((onset, min(end, following), pitches))
    return melody, dropped


def _best_shift(pitches: list[int], instrument: Instrument) -> tuple[int, list[int]]:
    """(shift, pitches that still have no bar): no shift, else fewest octaves, else fewest semitones."""
    bars = {b.midi for b in instrument.bars}
    candidates = sorted(range(-60, 61), key=lambda s: (s != 0, s % 12 != 0, abs(s), s < 0))
    best: tuple[int, list[int]] | None = None
    for shift in candidates:
        missing = [p for p in pitches if p + shift not in bars]
        if not missing:
            return shift, []
        if best is None or len(missing) < len(best[1]):
            best = (shift, missing)
    assert best is not None
    return best


def _tempo_and_meter(midi: mido.MidiFile, first: Fraction) -> tuple[float, Meter, int]:
    """The tempo in effect at the first melody note (quarter notes a minute), the first time signature,
    and how many tempo changes the file has."""
    tempos: list[tuple[int, int]] = []
    meter = Meter()
    signature_found = False
    for track in midi.tracks:
        tick = 0
        for msg in track:
            tick += msg.time
            if msg.type == "set_tempo":
                tempos.append((tick, msg.tempo))
            elif msg.type == "time_signature" and not signature_found:
                meter = Meter(f"{msg.numerator}/{msg.denominator}", Fraction(msg.numerator, msg.denominator))
                signature_found = True
    tempos.sort()
    tempo = 500000
    for tick, value in tempos:
        if Fraction(tick, midi.ticks_per_beat) <= first:
            tempo = value
    bpm = round(mido.tempo2bpm(tempo), 2)
    return min(max(bpm, 20.0), 400.0), meter, max(0, len({v for _, v in tempos}) - 1)


def import_midi(path: Path | str, instrument: Instrument | None = None, *, title: str | None = None,
                composer: str = "", track: int | None = None, grid: Fraction | None = None,
                keep_chords: bool = False) -> MidiImport:
    """The melody of a MIDI file as a song on `instrument`'s bars (see the module's description).

    `grid` (in beats, e.g. Fraction(1, 4) for sixteenth notes) overrides the automatic onset grid."""
    path = Path(path)
    instrument = instrument or load_instrument()
    try:
        midi = mido.MidiFile(str(path))
    except (OSError, EOFError, ValueError, KeyError, IndexError, KeySignatureError) as exc:
        raise MidiProblem(path, f"cannot read it as a MIDI file ({exc})", fix="give a .mid file") from exc
    if midi.type == 2:
        raise MidiProblem(path, "a type 2 MIDI file (independent sequences) cannot be read as one tune",
                          fix="save it as a type 0 or type 1 file")
    voices = _voices(midi, path)
    voice, why = _choose(voices, track, path)
    starts = [n.start for n in voice.notes]
    step = grid or _grid(starts)
    melody, dropped = _skyline(voice.notes, step, 2 if keep_chords else 1)
    origin = melody[0][0] if melody else Fraction(0)
    bpm, meter, changes = _tempo_and_meter(midi, origin)
    pitches = [p for _, _, ps in melody for p in ps]
    span = max(pitches) - min(pitches)
    reach = instrument.bars[-1].midi - instrument.bars[0].midi
    shift, missing = _best_shift(pitches, instrument)
    if missing:
        where = _where(melody, set(missing), meter)
        size = (f"it spans {span} semitones ({note_name(min(pitches))} to {note_name(max(pitches))}) and the "
                f"bars {reach}; " if span > reach else "")
        raise MidiProblem(path, f"the melody of {voice.label()} does not fit the bars in any key: {size}"
                          f"at best (moved {_shift_text(shift)}) these notes have no bar: {where}",
                          fix="choose another track with --track, or change the melody so it fits the bars "
                              f"{', '.join(instrument.notes)}")
    # Start at the first note: whole measures of silence go, a part of a measure makes the first
    # measure an upbeat (how a MIDI file holds a pickup: rests before it to fill the measure).
    measure = (meter.length or Fraction(1)) * 4
    lead = origin % measure
    pickup = measure - lead if lead else None
    notes = [(onset - origin, end - onset, tuple(p + shift for p in ps)) for onset, end, ps in melody]
    beats = meter.beats
    unit = Fraction(1, 8) if beats is not None and beats[1] >= 8 else Fraction(1, 4)
    name = title or _title(midi) or path.stem.replace("_", " ").replace("-", " ").strip().capitalize()
    info = (("N", f"imported from {path.name}, {voice.label()}, moved {_shift_text(shift)}"),)
    song = song_from_notes(name, notes, instrument, composer=composer, meter=meter, unit=unit,
                           tempo=Tempo(bpm, Fraction(1, 4)), info=info, pickup=pickup)
    report = [f"melody: {voice.label()}: {why}"]
    others = [v for v in voices if v is not voice and v.track != voice.track]
    if others:
        report.append("left out: " + "; ".join(v.label() for v in others))
    if dropped:
        kept = "two highest notes" if keep_chords else "highest note"
        report.append(f"where notes sound together, kept the {kept}: {dropped} notes left out")
    if pickup:
        report.append(f"the first measure is an upbeat of {_beats(pickup)} (the file fills its measure with "
                      f"{_beats(lead)} of rest)")
    if origin >= measure:
        report.append(f"starts at the first note: {_beats(origin - lead)} of silence before it left out")
    report.append(f"onsets on a grid of {_grid_name(step)}" + ("" if grid else " (the coarsest that fits)"))
    report.append("every note lands on a bar as written" if shift == 0 else
                  f"moved {_shift_text(shift)} so that every note lands on a bar")
    if changes:
        report.append(f"the file changes tempo {changes} times: the song keeps {bpm:g} beats a minute")
    return MidiImport(song=song, voice=voice, shift=shift, report=tuple(report))


def _beats(value: Fraction) -> str:
    return f"{format_beats(value)} beat{'' if value == 1 else 's'}"


_GRID_NAMES = {Fraction(1, 2): "eighth notes", Fraction(1, 3): "eighth-note triplets",
               Fraction(1, 4): "sixteenth notes", Fraction(1, 6): "sixteenth-note triplets",
               Fraction(1, 8): "32nd notes", Fraction(1, 12): "32nd-note triplets"}


def _grid_name(step: Fraction) -> str:
    return _GRID_NAMES.get(step, f"{step} beat")


def _shift_text(shift: int) -> str:
    """17 -> 'up 1 octave and 5 semitones'."""
    if shift == 0:
        return "not at all"
    octaves, semitones = divmod(abs(shift), 12)
    parts = [f"{octaves} octave{'s' if octaves > 1 else ''}"] if octaves else []
    if semitones:
        parts.append(f"{semitones} semitone{'s' if semitones > 1 else ''}")
    return ("up " if shift > 0 else "down ") + " and ".join(parts)


def _where(melody: list[tuple[Fraction, Fraction, tuple[int, ...]]], missing: set[int], meter: Meter) -> str:
    """'F#4 (3 times, first in measure 2, beat 1), ...' for the pitches in `missing`."""
    measure_beats = (meter.length or Fraction(1)) * 4
    seen: dict[int, list[Fraction]] = defaultdict(list)
    for onset, _, pitches in melody:
        for p in pitches:
            if p in missing:
                seen[p].append(onset)
    parts = []
    for p in sorted(seen):
        first = seen[p][0]
        measure, beat = int(first // measure_beats) + 1, first % measure_beats + 1
        times = f"{len(seen[p])} times, first" if len(seen[p]) > 1 else "once,"
        parts.append(f"{note_name(p)} ({times} in measure {measure}, beat {format_beats(beat)})")
    return ", ".join(parts)


def _title(midi: mido.MidiFile) -> str:
    for track in midi.tracks[:1]:
        for msg in track:
            if msg.type == "track_name" and str(msg.name).strip():
                return str(msg.name).strip()
    return ""


def song_to_midi(song: Song, *, bpm: float | None = None, midi_type: int = 1,
                 program: int = GLOCKENSPIEL) -> mido.MidiFile:
    """A MIDI file of the song: tempo, time signature, key, and a note on/off pair per note (type 1: a
    conductor track and a note track; type 0: one track)."""
    if midi_type not in (0, 1):
        raise ValueError(f"MIDI type must be 0 or 1, not {midi_type!r}")
    quarters_per_beat = song.tempo.beat * 4
    quarter_bpm = (bpm if bpm is not None else song.tempo.bpm) * float(quarters_per_beat)
    meta = [mido.MetaMessage("track_name", name=song.title, time=0)]
    beats = song.meter.beats
    if beats is not None:
        meta.append(mido.MetaMessage("time_signature", numerator=beats[0], denominator=beats[1], time=0))
    key = _midi_key(song.key)
    if key:
        meta.append(mido.MetaMessage("key_signature", key=key, time=0))
    meta.append(mido.MetaMessage("set_tempo", tempo=mido.bpm2tempo(quarter_bpm), time=0))
    # An upbeat (a short first measure) is preceded by rests filling its measure, so that the bar lines
    # of every music program fall where the song's do.
    offset = Fraction(0)
    first = [e for e in song.events if e.measure == 0]
    if song.meter.length is not None and first:
        short = song.beats(song.meter.length) - sum((e.duration for e in first), Fraction(0))
        offset = max(short, Fraction(0))
    timed: list[tuple[int, int, mido.Message]] = []
    for event in song.notes:
        start = round((event.onset + offset) * quarters_per_beat * TICKS_PER_BEAT)
        end = max(start + 1, round((event.end + offset) * quarters_per_beat * TICKS_PER_BEAT))
        for pitch in event.pitches:
            timed.append((start, 1, mido.Message("note_on", note=pitch, velocity=VELOCITY, channel=0)))
            timed.append((end, 0, mido.Message("note_off", note=pitch, velocity=0, channel=0)))
    timed.sort(key=lambda t: (t[0], t[1]))  # at one tick, notes end before new ones start
    notes = mido.MidiTrack([mido.Message("program_change", program=program, channel=0, time=0)])
    tick = 0
    for at, _, msg in timed:
        notes.append(msg.copy(time=at - tick))
        tick = at
    out = mido.MidiFile(type=midi_type, ticks_per_beat=TICKS_PER_BEAT)
    if midi_type == 1:
        out.tracks.append(mido.MidiTrack([*meta, mido.MetaMessage("end_of_track", time=0)]))
        notes.insert(0, mido.MetaMessage("track_name", name="Metallophone", time=0))
        notes.append(mido.MetaMessage("end_of_track", time=0))
        out.tracks.append(notes)
    else:
        out.tracks.append(mido.MidiTrack([*meta, *notes, mido.MetaMessage("end_of_track", time=0)]))
    return out


def _midi_key(key: str) -> str | None:
    """mido's name for a major or minor key ('G', 'Am', 'Bb'), or None (modes have none)."""
    m = re.fullmatch(r"\s*([A-G][#b]?)\s*(maj|major|m|min|minor)?\s*", key)
    if not m or key_signature(key) is None:
        return None
    return m.group(1) + ("m" if m.group(2) in ("m", "min", "minor") else "")


def export_midi(song: Song, path: Path | str, *, bpm: float | None = None, midi_type: int = 1) -> Path:
    """Write the song as a MIDI file, atomically."""
    path = Path(path)
    midi = song_to_midi(song, bpm=bpm, midi_type=midi_type)
    write_atomic(path, lambda f: midi.save(file=f))
    return path


__all__ = ["GLOCKENSPIEL", "MidiImport", "MidiNote", "MidiProblem", "Voice", "export_midi", "import_midi",
           "song_to_midi"]
