"""`nao-guide bench ...`: the benchmarks, each printing JSON (and writing it with --json FILE).

A feature adds its benchmark by putting a `register_bench(bench_subparsers)` function in its command
module and naming that module in BENCHMARK_MODULES.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import TYPE_CHECKING

from nao_guide.commands.common import print_json

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers

BENCHMARK_MODULES: tuple[str, ...] = ("nao_guide.commands.bench", "nao_guide.commands.naoqi",
                                      "nao_guide.commands.bench_vision", "nao_guide.commands.bench_moved",
                                      "nao_guide.commands.bench_search", "nao_guide.commands.bench_stop",
                                      "nao_guide.commands.bench_kill", "nao_guide.commands.bench_fuzz",
                                      "nao_guide.commands.play")
"""Modules with `register_bench(bench_subparsers)`; add a line here for a new benchmark."""


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _cmd_bench_ik(args: argparse.Namespace) -> int:
    from nao_guide.bench.ik import run_ik_benchmark

    if args.placements < 1:
        print("nao-guide bench ik: --placements must be at least 1", file=sys.stderr)
        return 2
    print_json(run_ik_benchmark(args.placements, args.seed, _progress), args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    from nao_guide.bench.ik import DEFAULT_PLACEMENTS, DEFAULT_SEED

    ik = bench.add_parser("ik", help="IK accuracy and speed over every bar of random accepted placements")
    ik.add_argument("--placements", type=int, default=DEFAULT_PLACEMENTS,
                    help=f"random accepted placements to test (default {DEFAULT_PLACEMENTS})")
    ik.add_argument("--seed", type=int, default=DEFAULT_SEED, help="seed of the random placements")
    ik.add_argument("--json", metavar="FILE", help="also write the JSON here")
    ik.set_defaults(handler=_cmd_bench_ik)


def register(sub: Subparsers) -> None:
    bench = sub.add_parser("bench", help="benchmarks (JSON on stdout, progress on stderr)")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True)
    for name in BENCHMARK_MODULES:
        importlib.import_module(name).register_bench(bench_sub)
