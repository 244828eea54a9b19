"""`nao-guide bench vision`: find the instrument in random placements, lights and clutter; JSON figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument, print_json, progress_to_stderr

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers

DEFAULT_TRIALS = 300


def _cmd_bench_vision(args: argparse.Namespace) -> int:
    from nao_guide.bench.vision import Conditions, run_vision_benchmark
    from nao_guide.commands.common import scenario_from_args
    from nao_guide.core.vision.detector import PIPELINES
    from nao_guide.core.vision.keyframes import default_set_name, load_keyframe_set

    if args.trials < 1:
        print("nao-guide bench vision: --trials must be at least 1", file=sys.stderr)
        return 2
    if args.pipeline not in PIPELINES:
        print(f"nao-guide bench vision: unknown pipeline {args.pipeline!r}; use one of {', '.join(PIPELINES)}",
              file=sys.stderr)
        return 2
    base = scenario_from_args(args)
    instrument = base.instrument.load_instrument()
    kset = load_keyframe_set(args.keyframes or default_set_name(instrument), instrument)
    conditions = Conditions(track_frames=args.track_frames)
    result = run_vision_benchmark(kset, args.trials, args.seed, args.pipeline, conditions, base,
                                  progress_to_stderr,
                                  Path(args.save_failures) if args.save_failures else None, args.drop_off)
    print_json(result, args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    from nao_guide.core.vision.detector import PIPELINES

    p = bench.add_parser("vision", help="instrument detection and tracking against the simulation's truth, "
                         "ours beside the thesis' pipeline")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, help=f"placements to try (default {DEFAULT_TRIALS})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--keyframes", metavar="SET", help="key-frame set (default: the shipped one for the shipped "
                   "instrument, else the one named after the instrument's file)")
    add_instrument_argument(p)
    p.add_argument("--pipeline", default="ours", choices=tuple(PIPELINES),
                   help="the pipeline measured (the thesis' baseline is always measured beside it)")
    p.add_argument("--track-frames", type=int, default=3, help="frames tracked after each detection (default 3)")
    p.add_argument("--drop-off", type=int, default=30, metavar="N",
                   help="more trials where a visitor first puts the instrument down, for ours (default 30)")
    p.add_argument("--scenario", metavar="FILE", help="base scenario the trials vary (default: the built-in one)")
    p.add_argument("--save-failures", metavar="DIR", help="write the frames the measured pipeline got wrong here")
    p.add_argument("--json", metavar="FILE", help="also write the JSON here")
    p.set_defaults(handler=_cmd_bench_vision)
