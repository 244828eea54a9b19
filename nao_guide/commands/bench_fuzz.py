"""`nao-guide bench fuzz`: mutated real files into every parser people feed; never a traceback."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers

PARSER_NAMES = ("abc", "midi", "scenario", "instrument", "keyframes", "calibration", "script")


def _cmd_bench_fuzz(args: argparse.Namespace) -> int:
    try:
        from nao_guide.bench.fuzz import run_fuzz
    except ImportError as exc:  # Hypothesis comes with the development tools
        print(f"nao-guide bench fuzz: needs Hypothesis ({exc}) -- install the development tools: "
              "pip install -e '.[dev]'", file=sys.stderr)
        return 2
    if args.cases < 1:
        print("nao-guide bench fuzz: --cases must be at least 1", file=sys.stderr)
        return 2
    result = run_fuzz(args.cases, args.seed, tuple(args.parser or PARSER_NAMES), progress_to_stderr)
    print_json(result, args.json)
    return 0 if result["crash_kinds"] == 0 else 1


def register_bench(bench: Subparsers) -> None:
    p = bench.add_parser("fuzz", help="mutated real files into every parser people feed (Hypothesis): a refusal "
                         "must name the file, never a traceback")
    p.add_argument("--cases", type=int, default=10_000, help="inputs a parser (default 10000)")
    p.add_argument("--parser", action="append", choices=PARSER_NAMES, help="only this parser (repeatable)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_fuzz)
