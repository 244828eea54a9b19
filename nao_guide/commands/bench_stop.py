"""`nao-guide bench stop`: the stop key pressed at random moments of a song; the time until the beaters are
clear and the arms still, measured on the simulated body."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_bench_stop(args: argparse.Namespace) -> int:
    from nao_guide.bench.stopping import run_stop_benchmark

    if args.presses < 1 or args.worlds < 1:
        print("nao-guide bench stop: --presses and --worlds must be at least 1", file=sys.stderr)
        return 2
    result = run_stop_benchmark(args.presses, min(args.worlds, args.presses), args.seed, progress=progress_to_stderr)
    print_json(result, args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    from nao_guide.bench.stopping import DEFAULT_PRESSES, DEFAULT_WORLDS

    p = bench.add_parser("stop", help="the stop key at random moments of a song: how soon the beaters are clear "
                         "of the bars and the arms still, by the simulation's truth")
    p.add_argument("--presses", type=int, default=DEFAULT_PRESSES,
                   help=f"stop presses (default {DEFAULT_PRESSES})")
    p.add_argument("--worlds", type=int, default=DEFAULT_WORLDS,
                   help=f"bench play's worlds to spread them over (default {DEFAULT_WORLDS})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_stop)
