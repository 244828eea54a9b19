"""`nao-guide instrument list|check`: the metallophones the robot knows, and what it makes of a new one.

    nao-guide instrument list                      # the shipped instruments (and $NAO_GUIDE_INSTRUMENT's)
    nao-guide instrument check my_metallophone.toml
    nao-guide instrument measure --set keyframes/mine -o my_metallophone.toml   # a file proposed from pictures

`check` reads an instrument file (a mistake names the line and the fix), then says what the robot would do
with it: its bars, whether its key-points stay in the camera's picture and the arms reach every bar where
it should stand, which shipped songs
it has every note of, and which key-frame set it would be found by.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import INSTRUMENT_ENV

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers
    from nao_guide.core.instrument import Instrument


def _describe(instrument: Instrument) -> str:
    bars = instrument.bars
    pitch = (bars[1].x - bars[0].x) * 1000
    return (f"{instrument.name}: {len(bars)} bars, {bars[0].note} to {bars[-1].note}, {pitch:.1f} mm apart "
            f"({instrument.source})")


def _cmd_list(args: argparse.Namespace) -> int:
    from nao_guide.core.instrument import DEFAULT_INSTRUMENT, load_instrument, shipped_instruments

    for key, path in shipped_instruments().items():
        tag = " (the default)" if key == DEFAULT_INSTRUMENT else ""
        print(f"{key:14s} {_describe(load_instrument(path))}{tag}")
    chosen = os.environ.get(INSTRUMENT_ENV)
    if chosen:
        print(f"${INSTRUMENT_ENV} chooses {chosen}: {_describe(load_instrument(chosen))}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from nao_guide.core.instrument import load_instrument
    from nao_guide.core.music.library import SongLibrary
    from nao_guide.core.region_fit import fit_region
    from nao_guide.core.tomlfile import FileProblem
    from nao_guide.core.vision.keyframes import default_set_name, instrument_problem, load_keyframe_set
    from nao_guide.core.vision.view import hidden_keypoints

    instrument = load_instrument(args.file)
    print(_describe(instrument))
    print(f"  notes: {' '.join(instrument.notes)}")
    left, right = instrument.corners[0, 0], instrument.corners[2, 0]
    print(f"  key-points: outer corners at x = {left * 1000:+.1f} and {right * 1000:+.1f} mm; geometry "
          f"{instrument.geometry_id}")
    hidden = hidden_keypoints(instrument)
    print("  in view: " + ("all four key-points, wherever it stands" if not hidden else
                           f"NOT the {', '.join(hidden)} corner{'s' if len(hidden) > 1 else ''} at the edges of where "
                           "it should stand -- name "
                           "reference bars nearer the middle, or shorter ones ([keypoints] bars)"))
    print("  measuring the arms' reach ...", file=sys.stderr, flush=True)
    fit = fit_region(instrument)  # what every session does with it
    if fit.fits and fit.message():
        print(f"  place: {fit.message()}")
    print(f"  reach: {fit.span.message()}")
    entries = SongLibrary(instrument=instrument).entries()
    fits = [e for e in entries if e.ok]
    print(f"  songs: {len(fits)} of {len(entries)} have a bar for every note")
    for e in entries:
        if not e.ok and e.problem is not None:
            print(f"    {e.name}: {e.problem.plain()}")
    name = default_set_name(instrument)
    try:
        kset = load_keyframe_set(name)
    except FileProblem:
        print(f"  key-frames: no set '{name}' yet -- capture one with `nao-guide keyframes capture --instrument "
              f"{instrument.source}` (in the simulation) or from the robot (README: your own metallophone)")
    else:
        wrong = instrument_problem(kset, instrument)
        print(f"  key-frames: {kset.folder}" + (f" -- but {wrong.message}" if wrong else f", {len(kset)} of them"))
    return 0 if fit.fits else 1


def _cmd_measure(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nao_guide.core.atomic import write_text_atomic
    from nao_guide.core.instrument_draft import draft_text
    from nao_guide.core.vision.keyframes import load_keyframe_set
    from nao_guide.core.vision.measure import CannotMeasure, combine, measure_bars

    kset = load_keyframe_set(args.set)
    wanted = {Path(i).name for i in args.images}
    frames = [f for f in kset.frames if not wanted or f.image in wanted or f.lighting in wanted]
    if not frames:
        print(f"nao-guide instrument measure: no key-frame {', '.join(sorted(wanted))} in {kset.folder}; it has "
              f"{', '.join(f.image for f in kset.frames)}", file=sys.stderr)
        return 2
    pitch = args.pitch_mm / 1000 if args.pitch_mm else None
    top = args.bars_top_mm / 1000 if args.bars_top_mm is not None else None
    done, used = [], []
    for f in frames:
        try:
            m = measure_bars(kset.read_image(f), f.corners, kset.calibration, f.T_torso_camera, top, pitch,
                             f.torso_tilt)
        except CannotMeasure as exc:
            print(f"  {f.image}: {exc}", file=sys.stderr)
            continue
        print(f"  {f.image}: {len(m.bars)} bars, {m.pitch * 1000:.1f} mm apart", file=sys.stderr)
        done.append(m)
        used.append(f.image)
    if not done:
        print("nao-guide instrument measure: no key-frame showed the bars well enough -- take one in brighter "
              "light with the whole instrument in view", file=sys.stderr)
        return 1
    m = combine(done)
    text = draft_text(m, f"{kset.folder} ({', '.join(used)})", args.name or "")
    if args.output:
        write_text_atomic(Path(args.output), text)
        print(f"{len(m.bars)} bars, {m.pitch * 1000:.1f} mm apart, {m.width * 1000:.1f} mm wide: proposed in "
              f"{args.output} -- name the notes, check the sizes, then `nao-guide instrument check {args.output}`")
    else:
        print(text, end="")
    return 0


def register(sub: Subparsers) -> None:
    p = sub.add_parser("instrument", help="the metallophones: list the shipped ones, check an instrument file")
    p_sub = p.add_subparsers(dest="instrument_command", required=True)
    lst = p_sub.add_parser("list", help="the shipped instruments")
    lst.set_defaults(handler=_cmd_list)
    chk = p_sub.add_parser("check", help="read an instrument file and say what the robot makes of it: bars, "
                           "key-points in view, reach, songs, key-frames (exit 1 if no place in front of the robot "
                           "has every bar in reach and every key-point in view)")
    chk.add_argument("file", metavar="FILE", help="an instrument file (TOML) or a shipped one's name")
    chk.set_defaults(handler=_cmd_check)
    mea = p_sub.add_parser("measure", help="propose an instrument file from key-frames with their corners marked: "
                           "bar count, pitch, widths, lengths, colours measured in the pictures")
    mea.add_argument("images", metavar="IMAGE", nargs="*", help="key-frames of the set to measure (file or light "
                     "names; default: all of them, each size the median over those that agree)")
    mea.add_argument("--set", required=True, metavar="SET", help="the key-frame set (folder or name) they are in")
    mea.add_argument("-o", "--output", metavar="FILE.toml", help="write the proposal here (default: print it)")
    mea.add_argument("--name", help="the instrument's name in the file")
    mea.add_argument("--pitch-mm", type=float, metavar="MM", help="the pitch measured with a ruler: sets the size")
    mea.add_argument("--bars-top-mm", type=float, metavar="MM", help="the bars' top above (+) or below (-) the "
                     "torso, if known (default: where the robot expects it, -20)")
    mea.set_defaults(handler=_cmd_measure)
