"""`nao-guide sim ...`: the simulated world from the command line (`nao-guide demo` is commands/demo.py)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_instrument_argument, print_json, scenario_from_args

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _cmd_snapshot(args: argparse.Namespace) -> int:
    import cv2

    from nao_guide.robot.sim.robot import SimRobot
    from nao_guide.robot.sim.world import Simulation

    robot = SimRobot(Simulation(scenario_from_args(args)))
    frame = robot.camera_image()
    image = frame.bgr if args.view == "camera" else robot.sim.render_view()[..., ::-1]
    what = "the bottom camera's view" if args.view == "camera" else "an onlooker's view of the room"
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), image):
        raise SystemExit(f"could not write {out}: use a .png or .jpg file name in a folder you can write to")
    print(f"saved {what} ({image.shape[1]}x{image.shape[0]}, t={frame.time:.3f} s) to {out}")
    robot.close()
    return 0


def _cmd_strike(args: argparse.Namespace) -> int:
    from nao_guide.core import nao_model as nm
    from nao_guide.core.music.synth import render_performance, write_wav
    from nao_guide.robot.sim.aim import strike_bar
    from nao_guide.robot.sim.world import Simulation

    sim = Simulation(scenario_from_args(args))
    try:
        bar = sim.instrument.bar(args.bar)
    except KeyError as exc:
        raise SystemExit(str(exc.args[0])) from exc
    side = nm.Side(args.arm)
    print(f"TEST HELPER: aiming with the simulation's ground truth (no perception) at {bar.note}, {side.value} arm")
    start = strike_bar(sim, side, bar.index)
    events = sim.hits.since(start)
    for e in events:
        where = ",".join(sim.instrument.bars[b].note for b in e.bars) or "-"
        print(f"  t={e.time - start:+.3f} s  {e.side.value:5s} {e.kind:9s} bar={where:6s} speed={e.speed:.2f} m/s")
    if not events:
        print("  no contact")
    hits = [(e.time - start, sim.instrument.bars[e.bar], e.speed) for e in events if e.clean and e.bar is not None]
    if args.output:
        path = write_wav(args.output, render_performance(hits, sim.instrument))
        print(f"wrote {path}")
    sim.close()
    return 0 if any(e.clean and e.bar == bar.index for e in events) else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from nao_guide.bench.sim import run_sim_benchmark

    result = run_sim_benchmark(scenario_from_args(args), frames=args.frames, seconds=args.seconds,
                               progress=lambda msg: print(msg, file=sys.stderr))
    print_json(result, args.json)
    return 0


def _cmd_tour(args: argparse.Namespace) -> int:
    from nao_guide.robot.sim.tour import run_demo

    return run_demo(scenario_from_args(args), Path(args.output), print)


def register(sub: Subparsers) -> None:
    from nao_guide.robot.sim.scenario import LIGHT_PRESETS

    sim = sub.add_parser("sim", help="the simulated world: snapshots, test strikes, a tour, benchmark")
    sim_sub = sim.add_subparsers(dest="sim_command", required=True)
    tour = sim_sub.add_parser("tour", help="TEST HELPER: look, strike every bar with ground truth, record it")
    tour.add_argument("--scenario", metavar="FILE")
    add_instrument_argument(tour)
    tour.add_argument("-o", "--output", default="nao-guide-output", help="folder for the image and sound")
    tour.set_defaults(handler=_cmd_tour)

    snap = sim_sub.add_parser("snapshot", help="save the bottom camera's image")
    snap.add_argument("--scenario", metavar="FILE")
    add_instrument_argument(snap)
    snap.add_argument("--lighting", choices=LIGHT_PRESETS, help="override the scenario's lighting preset")
    snap.add_argument("--view", choices=("camera", "room"), default="camera",
                      help="the robot's bottom camera (default) or an onlooker's view for people")
    snap.add_argument("-o", "--output", required=True, metavar="FILE.png")
    snap.set_defaults(handler=_cmd_snapshot)

    strike = sim_sub.add_parser("strike", help="TEST HELPER: strike one bar using ground truth, print hits")
    strike.add_argument("--scenario", metavar="FILE")
    add_instrument_argument(strike)
    strike.add_argument("--bar", required=True, help="note of the bar, e.g. E5")
    strike.add_argument("--arm", choices=("left", "right"), required=True)
    strike.add_argument("-o", "--output", metavar="FILE.wav", help="write the sound of the strike")
    strike.set_defaults(handler=_cmd_strike)

    bench = sim_sub.add_parser("bench", help="render time per frame and physics real-time factor (JSON)")
    bench.add_argument("--scenario", metavar="FILE")
    add_instrument_argument(bench)
    bench.add_argument("--frames", type=int, default=60)
    bench.add_argument("--seconds", type=float, default=10.0, help="simulated seconds of physics")
    bench.add_argument("--json", metavar="FILE", help="also write the JSON here")
    bench.set_defaults(handler=_cmd_bench)
