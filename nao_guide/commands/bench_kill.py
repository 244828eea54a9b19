"""`nao-guide bench kill`: SIGKILL at random moments of saving a user's file; the file must always be one
version or the other, complete."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_bench_kill(args: argparse.Namespace) -> int:
    from nao_guide.bench.killing import run_kill_benchmark

    if args.kills < 1:
        print("nao-guide bench kill: --kills must be at least 1", file=sys.stderr)
        return 2
    result = run_kill_benchmark(args.kills, args.seed, progress=progress_to_stderr)
    print_json(result, args.json)
    return 0 if result["corrupt"] == 0 else 1


def register_bench(bench: Subparsers) -> None:
    from nao_guide.bench.killing import DEFAULT_KILLS, KINDS

    p = bench.add_parser("kill", help="the process killed (SIGKILL) while it saves a user's file "
                         f"({', '.join(KINDS)}): nothing corrupt or half-written, ever")
    p.add_argument("--kills", type=int, default=DEFAULT_KILLS,
                   help=f"kills, the kinds in turn (default {DEFAULT_KILLS})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_kill)
