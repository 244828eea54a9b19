"""`nao-guide soak`: visits back to back in one process, and what a long day leaks (bench/soak.py)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_soak(args: argparse.Namespace) -> int:
    from nao_guide.bench.soak import run_soak

    if args.visits < 1:
        print("nao-guide soak: --visits must be at least 1", file=sys.stderr)
        return 2
    base = None
    if args.scenario:
        from nao_guide.robot.sim.scenario import load_scenario

        base = load_scenario(args.scenario)
    result = run_soak(args.visits, args.seed, base, args.json, progress_to_stderr)
    print_json({k: v for k, v in result.items() if k != "per_visit"}, None)
    return 0


def register(sub: Subparsers) -> None:
    p = sub.add_parser("soak", help="visits back to back in one process (headless, simulated visitor, songs from "
                       "the library): memory, threads, open files and worlds alive after each")
    p.add_argument("--visits", type=int, default=200, help="visits (default 200)")
    p.add_argument("--scenario", metavar="FILE", help="every visit in this scenario (default: random ones, as "
                   "`demo --random`)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="the figures with every visit's row, written after each visit")
    p.set_defaults(handler=_cmd_soak)
