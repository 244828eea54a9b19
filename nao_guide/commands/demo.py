"""`nao-guide demo`: the whole session headless in the simulation, a simulated visitor doing what the robot says.

    nao-guide demo [--scenario FILE] [--song SONG] [--lang en|nl] [--json FILE]
    nao-guide demo --random 50 --seed 0 --json demo50.json       # many random scenarios, a summary JSON

One session prints its transcript (simulated time, what the robot said and did, what the visitor did) and a
summary; it exits 0 only if the instrument was placed and the song was played with every note right (scored
by the simulation's hit events: ground truth, which the guide never sees). The entry for code is
nao_guide.headless.run_headless; the random run is nao_guide.bench.demo.run_random.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument
from nao_guide.robot.sim.realism import DEFAULT_REALISM, REALISMS

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_demo(args: argparse.Namespace) -> int:
    from nao_guide.commands.common import chosen_instrument, progress_to_stderr, scenario_from_args
    from nao_guide.headless import DEMO_SONG, run_headless

    if args.random is not None:
        if args.random < 1:
            print("nao-guide demo: --random must be at least 1", file=sys.stderr)
            return 2
        if args.scenario:
            print("nao-guide demo: --random makes its own scenarios; leave out --scenario", file=sys.stderr)
            return 2
        from nao_guide.bench.demo import run_random
        from nao_guide.bench.resume import RESUME_KEY, CannotResume, sole_writer

        try:
            with sole_writer(args.json):
                summary = run_random(args.random, args.seed, args.song or DEMO_SONG, args.lang,
                                     progress=progress_to_stderr, json_path=args.json,
                                     realism=args.realism, resume=args.resume,
                                     instrument=chosen_instrument(args))
        except CannotResume as exc:
            print(f"nao-guide demo: {exc}", file=sys.stderr)
            return 2
        brief = {k: v for k, v in summary.items() if k not in ("sessions", RESUME_KEY)}
        print(json.dumps(brief, indent=2))
        ok = summary["placed_in_every_one"] and summary["songs_right"] == summary["scenarios"]
        return 0 if ok else 1
    scenario = scenario_from_args(args) if args.scenario or chosen_instrument(args) else None
    return run_headless(scenario, args.song or DEMO_SONG, args.lang, sys.stdout, args.json)


def register(sub: Subparsers) -> None:
    p = sub.add_parser("demo", help="the whole session headless: a simulated visitor places the instrument "
                       "and hands over the beaters as the robot asks, then it plays")
    p.add_argument("--scenario", metavar="FILE", help="simulation scenario (TOML), see scenarios/; the visitor "
                   "brings the instrument (its drop-off is seeded by the scenario)")
    add_instrument_argument(p)
    p.add_argument("--song", metavar="SONG", help="a song's name or title from `nao-guide songs list`, or a .abc "
                   "file (default: hot_cross_buns, short)")
    p.add_argument("--lang", choices=("en", "nl"), default="en", help="the robot's language (default en)")
    p.add_argument("--json", metavar="FILE", help="also write the summary (with the transcript) as JSON")
    p.add_argument("--random", type=int, metavar="N", help="N random scenarios (visitor drop-off, lighting, "
                   "robot profile, grips) instead of one; prints a summary JSON")
    p.add_argument("--seed", type=int, default=0, help="seed of the random scenarios (default 0)")
    p.add_argument("--resume", action="store_true", help="--random: go on from the scenarios the --json file "
                   "holds (only if the same run, the same code, made it)")
    p.add_argument("--realism", choices=REALISMS, default=DEFAULT_REALISM,
                   help="--random: the world of the scenarios: lab (every effect a real NAO has; the default),"
                   " ideal (every effect off) or twin (the world the robot's own "
                   "models describe, for testing one algorithm)")
    p.set_defaults(handler=_cmd_demo)
