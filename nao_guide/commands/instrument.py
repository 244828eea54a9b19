"""`nao-guide instrument list|check`: the metallophones the robot knows, and what it makes of a new one.

    nao-guide instrument list                      # the shipped instruments (and $NAO_GUIDE_INSTRUMENT's)
    nao-guide instrument check my_metallophone.toml
    nao-guide instrument measure --set keyframes/mine -o my_metallophone.toml   # a file proposed from pictures
    nao-guide instrument measure --camera --robot tcp://nao.local:9559 -o mine.toml   # from a picture taken now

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
from nao_guide.commands.instrument_measure import register_measure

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
    register_measure(p_sub)
