"""`nao-guide songs ...`: the song library from the command line: list, check, plan, preview, add, remove,
import from MIDI and export to MIDI."""

from __future__ import annotations

import argparse
import sys
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers
    from nao_guide.core.instrument import Instrument
    from nao_guide.core.music.library import SongLibrary
    from nao_guide.core.music.song import Song, SongProblem
    from nao_guide.core.player import PlannedStrike

HIT_SPEED = 1.0
"""Impact speed (m/s) of every strike in a preview: a firm, even touch."""


def _instrument(args: argparse.Namespace) -> Instrument:
    from nao_guide.commands.common import instrument_from_args

    return instrument_from_args(args)


def _library(args: argparse.Namespace) -> SongLibrary:
    from nao_guide.core.music.library import SongLibrary

    return SongLibrary(instrument=_instrument(args))


def _song(args: argparse.Namespace) -> Song:
    return _library(args).load(args.song)


def _problem_lines(problems: tuple[SongProblem, ...] | list[SongProblem], label: str = "") -> list[str]:
    return [f"{p.location()}: {label}{p.plain()}" for p in problems]


def _playability(song: Song, instrument: Instrument, tempo: float | None) -> tuple[bool, str]:
    """(playable, one line for people) at the nominal placement."""
    from nao_guide.core.music.song import MAX_BPM
    from nao_guide.core.player import TooFast, Unplayable, max_tempo, plan_song

    try:
        strikes = plan_song(song, instrument, tempo=tempo)
    except TooFast as exc:
        return False, str(exc)
    except Unplayable as exc:
        return False, str(exc)
    bpm = tempo if tempo is not None else song.tempo.bpm
    fastest = max_tempo(song, instrument)
    limit = f"up to {fastest:g} beats a minute" if fastest != MAX_BPM else f"even at {MAX_BPM:g} beats a minute"
    chord_count = sum(1 for s in strikes if s.chord) // 2
    chords = f", {chord_count} chords of two" if chord_count else ""
    return True, (f"playable at {bpm:g} beats a minute with the instrument in the middle of the accepted "
                  f"region: {len(strikes)} strikes{chords}; the arms keep up {limit}")


def _cmd_list(args: argparse.Namespace) -> int:
    library = _library(args)
    entries = library.entries()
    width = max((len(e.name) for e in entries), default=4)
    for origin, heading in (("shipped", "Shipped songs"), ("yours", f"Your songs ({library.user})")):
        group = [e for e in entries if e.origin == origin]
        print(f"{heading}:")
        if not group:
            print("  none yet: `nao-guide songs add FILE.abc` or `nao-guide songs import-midi FILE.mid` adds one")
        for e in group:
            if e.song is None:
                assert e.problem is not None
                what = "not for this instrument" if e.problem.only_missing_bars else "cannot be read"
                print(f"  {e.name:<{width}}  {what}: {e.problem.plain()} ({e.problem.location()})")
                continue
            by = f" ({e.composer})" if e.composer else ""
            print(f"  {e.name:<{width}}  {e.title}{by}: {e.song.measure_count} measures, {e.song.meter.text}, "
                  f"{e.song.tempo.abc()}, {e.song.duration_seconds():.0f} s")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from nao_guide.core.music.abc_notation import check_song
    from nao_guide.core.music.library import FILE

    instrument = _instrument(args)
    entry = _library(args).find(args.song)
    path = entry.path
    if entry.origin != FILE:
        print(f"{args.song}: {path}")
    text = path.read_text(encoding="utf-8", errors="replace").lstrip("\ufeff")
    song, errors = check_song(text, path, instrument)
    if song is None:
        for line in _problem_lines(errors):
            print(line, file=sys.stderr)
        print(f"{len(errors)} problem{'s' if len(errors) != 1 else ''} in {path}", file=sys.stderr)
        return 2
    for line in _problem_lines(song.warnings, "warning: "):
        print(line)
    print(song.describe())
    ok, text = _playability(song, instrument, args.tempo)
    print(text, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def _planned(args: argparse.Namespace) -> tuple[Instrument, Song, list[PlannedStrike]]:
    """The instrument, the song and its strikes at `--tempo` (the instrument in the middle of the region)."""
    from nao_guide.core.player import plan_song

    instrument = _instrument(args)
    song = _library(args).load(args.song)
    return instrument, song, plan_song(song, instrument, tempo=args.tempo)


def _cmd_plan(args: argparse.Namespace) -> int:
    _, song, strikes = _planned(args)
    bpm = args.tempo if args.tempo is not None else song.tempo.bpm
    print(f"{song.title}: {len(strikes)} strikes at {bpm:g} beats ({song.tempo.beat}) a minute, "
          "instrument in the middle of the accepted region")
    for s in strikes:
        beat = song.beat_in_measure(s.event)
        chord = "  (chord)" if s.chord else ""
        print(f"  {s.time:7.3f} s  measure {s.measure + 1:>3} beat {beat!s:<5} {s.note:<4} "
              f"{s.side.value} arm{chord}")
    return 0


def _cmd_preview(args: argparse.Namespace) -> int:
    from nao_guide.core.music.synth import Hit, render_performance, write_wav

    instrument, song, strikes = _planned(args)
    hits = [Hit(s.time, instrument.bars[s.bar], HIT_SPEED) for s in strikes]
    path = write_wav(args.output, render_performance(hits, instrument))
    print(f"wrote {path}: {song.title}, {len(hits)} strikes, {song.duration_seconds(args.tempo):.1f} s")
    return 0


def _cmd_add(args: argparse.Namespace) -> int:
    library = _library(args)
    source = Path(args.file)
    try:
        text = source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        from nao_guide.core.music.library import LibraryProblem

        raise LibraryProblem(source, f"cannot read it ({exc})", fix="give a UTF-8 .abc file") from exc
    from nao_guide.core.music.abc_notation import parse_song

    parse_song(text, source, library.instrument)  # complain about the file the person gave
    entry = library.save(text, args.name or source.stem, overwrite=args.overwrite)
    print(f"added {entry.ref}: {entry.title} -> {entry.path}")
    return 0


def _cmd_remove(args: argparse.Namespace) -> int:
    path = _library(args).remove(args.song)
    print(f"removed {path}")
    return 0


def _cmd_dir(args: argparse.Namespace) -> int:
    from nao_guide.core.music.library import shipped_songs_dir, user_songs_dir

    print(f"your songs:    {user_songs_dir()}")
    print(f"shipped songs: {shipped_songs_dir()}")
    return 0


def _note_value(text: str) -> Fraction:
    """'1/16' (a note value) -> the grid in beats (quarter notes): Fraction(1, 4)."""
    try:
        value = Fraction(text)
    except (ValueError, ZeroDivisionError) as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a note value like 1/16") from exc
    if not Fraction(1, 128) <= value <= 1:
        raise argparse.ArgumentTypeError(f"{text} is not a note value between 1/128 and 1")
    return value * 4


def _cmd_import(args: argparse.Namespace) -> int:
    from nao_guide.core.atomic import write_text_atomic
    from nao_guide.core.music.abc_writer import write_song
    from nao_guide.core.music.midi import import_midi

    instrument = _instrument(args)
    result = import_midi(args.file, instrument, title=args.title, composer=args.composer or "", track=args.track,
                         grid=args.grid, keep_chords=args.chords)
    for line in result.report:
        print(line)
    if args.output:
        out = Path(args.output)
        write_text_atomic(out, write_song(result.song))
        print(f"wrote {out}")
    else:
        entry = _library(args).save(result.song, args.name, overwrite=args.overwrite)
        print(f"added {entry.ref}: {entry.title} -> {entry.path}")
    ok, text = _playability(result.song, instrument, None)
    print(text, file=sys.stdout if ok else sys.stderr)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from nao_guide.core.music.midi import export_midi

    song = _song(args)
    path = export_midi(song, args.output, bpm=args.tempo, midi_type=args.type)
    print(f"wrote {path}: {song.title}, {len(song.notes)} notes, MIDI type {args.type}")
    return 0


def _tempo(text: str) -> float:
    from nao_guide.core.music.song import MAX_BPM, MIN_BPM

    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of beats a minute") from exc
    if not MIN_BPM <= value <= MAX_BPM:
        raise argparse.ArgumentTypeError(f"{value:g} is outside {MIN_BPM:g}..{MAX_BPM:g} beats a minute")
    return value


def register(sub: Subparsers) -> None:
    songs = sub.add_parser("songs", help="the songs: list, check, plan, preview, add, import and export MIDI")
    songs_sub = songs.add_subparsers(dest="songs_command", required=True)

    def command(name: str, help_text: str, handler: object, *, song: bool = True, tempo: bool = False,
                aliases: tuple[str, ...] = ()) -> argparse.ArgumentParser:
        p = songs_sub.add_parser(name, help=help_text, aliases=list(aliases))
        if song:
            p.add_argument("song", metavar="SONG", help="a song's name or title (see `songs list`), or a .abc file")
        if tempo:
            p.add_argument("--tempo", type=_tempo, metavar="BPM", help="beats a minute (default: the song's Q:)")
        add_instrument_argument(p)
        p.set_defaults(handler=handler)
        return p

    command("list", "every song with its title, composer and length", _cmd_list, song=False)
    command("check", "read a song, report every problem with its line and column, check the arms keep up",
            _cmd_check, tempo=True)
    command("plan", "which arm strikes which bar when", _cmd_plan, tempo=True)
    preview = command("preview", "what the song will sound like, as a WAV file", _cmd_preview, tempo=True)
    preview.add_argument("-o", "--output", required=True, metavar="FILE.wav")
    add = command("add", "check a .abc file and add it to your songs", _cmd_add, song=False)
    add.add_argument("file", metavar="FILE.abc")
    add.add_argument("--name", help="the name to keep it under (default: the file's name)")
    add.add_argument("--overwrite", action="store_true", help="replace a song of yours with that name")
    command("remove", "remove one of your songs", _cmd_remove)
    command("dir", "where your songs and the shipped songs are kept", _cmd_dir, song=False)
    imp = command("import-midi", "make a song from a MIDI file's melody", _cmd_import, song=False,
                  aliases=("import",))
    imp.add_argument("file", metavar="FILE.mid")
    imp.add_argument("--track", type=int, help="take the melody from this track (default: chosen, and said)")
    imp.add_argument("--title", help="the song's title (default: from the file)")
    imp.add_argument("--composer", help="who wrote it")
    imp.add_argument("--name", help="the name to keep it under (default: from the title)")
    imp.add_argument("--grid", type=_note_value, metavar="1/16",
                     help="put onsets on this note value (default: the coarsest grid that fits)")
    imp.add_argument("--chords", action="store_true", help="keep the two highest notes where notes sound together")
    imp.add_argument("-o", "--output", metavar="FILE.abc", help="write the song here instead of adding it")
    imp.add_argument("--overwrite", action="store_true", help="replace a song of yours with that name")
    export = command("export-midi", "write a song as a MIDI file", _cmd_export, tempo=True, aliases=("export",))
    export.add_argument("-o", "--output", required=True, metavar="FILE.mid")
    export.add_argument("--type", type=int, choices=(0, 1), default=1, help="MIDI file type (default 1)")
