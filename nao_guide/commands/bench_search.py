"""`nao-guide bench search`: where a visitor first puts the instrument down, found by the head's search?"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument, print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_bench_search(args: argparse.Namespace) -> int:
    from nao_guide.bench.search import run_search_benchmark
    from nao_guide.commands.common import scenario_from_args
    from nao_guide.core.vision.keyframes import default_set_name, load_keyframe_set

    if args.drop_offs < 1:
        print("nao-guide bench search: --drop-offs must be at least 1", file=sys.stderr)
        return 2
    base = scenario_from_args(args)
    instrument = base.instrument.load_instrument()
    kset = load_keyframe_set(args.keyframes or default_set_name(instrument), instrument)
    result = run_search_benchmark(kset, args.drop_offs, args.seed, base, progress_to_stderr)
    print_json(result, args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    from nao_guide.bench.search import DEFAULT_DROP_OFFS

    p = bench.add_parser("search", help="where a visitor first puts the instrument down: found by the head's "
                         "search (key-frames or the bars' colours), against the simulation's truth")
    p.add_argument("--drop-offs", type=int, default=DEFAULT_DROP_OFFS,
                   help=f"placements to search (default {DEFAULT_DROP_OFFS})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--keyframes", metavar="SET", help="key-frame set (default: the shipped one for the instrument)")
    p.add_argument("--scenario", metavar="FILE", help="base scenario (default: the lab's)")
    add_instrument_argument(p)
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_search)
