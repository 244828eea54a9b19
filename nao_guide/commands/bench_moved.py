"""`nao-guide bench moved`: pushes of the instrument while the robot plays, caught or not, and false alarms."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument, chosen_instrument, print_json, progress_to_stderr
from nao_guide.robot.sim.realism import DEFAULT_REALISM, REALISMS

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers

DEFAULT_TRIALS = 12


def _cmd_bench_moved(args: argparse.Namespace) -> int:
    from nao_guide.bench.moved import run_moved_benchmark
    from nao_guide.bench.play import Conditions

    if args.trials < 1:
        print("nao-guide bench moved: --trials must be at least 1", file=sys.stderr)
        return 2
    conditions = Conditions(realism=args.realism, instrument=chosen_instrument(args))
    result = run_moved_benchmark(args.trials, args.seed, conditions, progress_to_stderr)
    print_json(result, args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    p = bench.add_parser("moved", help="the instrument pushed 3 to 8 mm while the robot plays: caught or not, "
                         "and how often a still one is taken for moved")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, help=f"trials (default {DEFAULT_TRIALS})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--realism", choices=REALISMS, default=DEFAULT_REALISM,
                   help="the world of the trials (default: the lab)")
    add_instrument_argument(p)
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_moved)
