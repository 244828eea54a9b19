"""`nao-guide virtual-nao`, `nao-guide check-robot` and `nao-guide bench naoqi`: NAOqi from the command line.

    nao-guide virtual-nao [--port 9559] [--scenario FILE]     the simulation, served as a NAO
    nao-guide check-robot --robot tcp://nao.local:9559 [--move]   is this robot ready to play?
    nao-guide bench naoqi [--robot URL]                        frames per second and command latency (JSON)
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.commands.common import (
    add_instrument_argument,
    add_robot_argument,
    print_json,
    progress_to_stderr,
    robot_url_from_args,
    scenario_from_args,
)

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers


def _err(message: str) -> None:
    print(f"nao-guide: {message}", file=sys.stderr, flush=True)


# --- virtual-nao ------------------------------------------------------------------------------------------
def _cmd_virtual_nao(args: argparse.Namespace) -> int:
    from nao_guide.robot.naoqi.names import load_credentials
    from nao_guide.robot.virtual_nao import TlsFiles, VirtualNao, serve

    if bool(args.tls_cert) != bool(args.tls_key):
        _err("--tls-cert and --tls-key go together")
        return 2
    tls: TlsFiles | bool = TlsFiles(Path(args.tls_cert), Path(args.tls_key)) if args.tls_cert else bool(args.tls)
    login = None
    if args.require_login:
        try:
            login = load_credentials(args.host)
        except ValueError as exc:
            _err(str(exc))
            return 2
        if login is None:
            _err("--require-login: set NAO_GUIDE_NAOQI_USER and NAO_GUIDE_NAOQI_PASSWORD (or write the login file) "
                 "to the login the virtual NAO should accept")
            return 2
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: serving on {args.host}: anyone who can reach this computer can drive the virtual NAO",
              file=sys.stderr)
    nao = VirtualNao(scenario_from_args(args), host=args.host, port=args.port, login=login, tls=tls,
                     words_per_second=args.speech_rate)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        return serve(nao, lambda line: print(line, flush=True), stop)
    except OSError as exc:
        _err(str(exc))
        return 2


# --- check-robot ------------------------------------------------------------------------------------------
EXERCISE_SECONDS = 4.0
"""--move: the arms rise and come back over this long, slowly (a quarter of their top speed at most)."""


def _cmd_check_robot(args: argparse.Namespace) -> int:
    import time

    import cv2
    import numpy as np

    from nao_guide.core import nao_model as nm
    from nao_guide.robot.connect import robot_session
    from nao_guide.robot.naoqi.robot import OPTIONAL_SERVICES, QiRobot

    url = robot_url_from_args(args)
    say = lambda line: print(line, flush=True)  # noqa: E731
    t0 = time.monotonic()
    with robot_session(url, scenario_from_args(args)) as robot:
        say(f"connected to {url or 'the embedded simulation'} in {(time.monotonic() - t0) * 1000:.0f} ms")
        joints = list(nm.JOINTS)
        angles = robot.joint_positions(joints)
        say("joints (encoders, degrees): " + ", ".join(f"{j} {np.degrees(a):+.1f}" for j, a in zip(joints, angles,
                                                                                                   strict=True)))
        if isinstance(robot, QiRobot):  # a NAO's own: motor temperatures and the services it offers
            hot = [f"{j} {c:.0f} °C (status {s})" for j, (c, s) in robot.motor_temperatures().items() if s]
            say("motor temperatures: " + (", ".join(hot) if hot else "all normal"))
            missing = [s for s in OPTIONAL_SERVICES if s not in robot.service_names]
            if missing:
                say(f"note: no {', '.join(missing)} on this robot (nao-guide does without)")
        t1 = time.monotonic()
        frames = [robot.camera_image() for _ in range(args.frames)]
        elapsed = time.monotonic() - t1
        w, h = frames[-1].size
        say(f"camera: {w}x{h}, {len(frames)} frames in {elapsed:.2f} s ({len(frames) / elapsed:.1f} per second); "
            f"camera {frames[-1].T_torso_camera[2, 3] * 1000:.0f} mm above the torso origin")
        if args.snapshot:
            out = Path(args.snapshot)
            out.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(out), frames[-1].bgr):
                raise SystemExit(f"could not write {out}: use a .png file name in a folder you can write to")
            say(f"saved the last frame to {out}")
        robot.say("Hello! I am ready to play.")
        say('said: "Hello! I am ready to play."')
        if args.move:
            for side in nm.SIDES:
                robot.set_stiffness(side.prefix + "Arm", 1.0)
            pose = nm.mirrored_pose(nm.READY_POSE)
            names = list(pose)
            ready = np.array(list(pose.values()))
            raised = ready.copy()
            for k, n in enumerate(names):
                if n.endswith("ShoulderPitch"):
                    raised[k] -= 0.4
            say(f"moving: both arms rise and come back over {EXERCISE_SECONDS:.0f} s")
            robot.move_joints(names, ready, 1.0)
            times = np.array([EXERCISE_SECONDS / 2, EXERCISE_SECONDS])
            robot.follow_trajectory(names, times, np.array([raised, ready]))
            error = np.abs(robot.joint_positions(names) - ready).max()
            say(f"arms back at the ready pose: largest encoder error {np.degrees(error):.1f} degrees")
            robot.rest()
            say("rested: arms relaxed")
    return 0


# --- bench naoqi ---------------------------------------------------------------------------------------------
def _cmd_bench_naoqi(args: argparse.Namespace) -> int:
    from nao_guide.bench.naoqi import run_naoqi_benchmark

    if args.frames < 2 or args.calls < 10:
        _err("bench naoqi: --frames must be at least 2 and --calls at least 10")
        return 2
    result = run_naoqi_benchmark(robot_url_from_args(args), args.scenario, frames=args.frames, calls=args.calls,
                                 with_strikes=not args.no_strikes,
                                 progress=progress_to_stderr)
    print_json(result, args.json)
    return 0


def register_bench(bench: Subparsers) -> None:
    b = bench.add_parser("naoqi", help="camera frames per second and command latency through libqi "
                                       "(a virtual NAO on loopback unless --robot is given)")
    add_robot_argument(b, default_help="a virtual NAO started for the benchmark")
    b.add_argument("--scenario", metavar="FILE", help="scenario of the virtual NAO")
    b.add_argument("--frames", type=int, default=40, help="camera frames to fetch (default 40)")
    b.add_argument("--calls", type=int, default=300, help="calls per latency figure (default 300)")
    b.add_argument("--no-strikes", action="store_true",
                   help="skip striking every bar (done on a virtual NAO only: it is aimed with ground truth)")
    b.add_argument("--json", metavar="FILE", help="also write the JSON here")
    b.set_defaults(handler=_cmd_bench_naoqi)


def register(sub: Subparsers) -> None:
    v = sub.add_parser("virtual-nao", help="serve the simulation as a NAO over NAOqi (libqi), for QiRobot and "
                                           "Choregraphe-style scripts")
    v.add_argument("--port", type=int, default=9559, help="port (default 9559, NAOqi's; 0 picks a free one)")
    v.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this computer only)")
    v.add_argument("--scenario", metavar="FILE", help="simulation scenario (TOML), see scenarios/")
    add_instrument_argument(v)
    v.add_argument("--tls", action="store_true", help="speak tcps:// like NAOqi 2.9 (self-signed certificate)")
    v.add_argument("--tls-cert", metavar="PEM", help="certificate for tcps:// (with --tls-key)")
    v.add_argument("--tls-key", metavar="PEM", help="private key for tcps://")
    v.add_argument("--require-login", action="store_true",
                   help="ask clients for the login in NAO_GUIDE_NAOQI_USER/NAO_GUIDE_NAOQI_PASSWORD or the login file")
    v.add_argument("--speech-rate", type=float, default=3.0, metavar="WORDS_PER_S",
                   help="how long say() lasts (default 3 words per second; 0: at once)")
    v.set_defaults(handler=_cmd_virtual_nao)

    c = sub.add_parser("check-robot", help="connect to a robot, read its joints and motors, fetch camera frames, "
                                           "say hello; --move also moves the arms")
    add_robot_argument(c)
    c.add_argument("--scenario", metavar="FILE", help="scenario, for the embedded simulation")
    add_instrument_argument(c)
    c.add_argument("--frames", type=int, default=5, help="camera frames to fetch (default 5)")
    c.add_argument("--snapshot", metavar="FILE.png", help="save the last camera frame")
    c.add_argument("--move", action="store_true", help="raise both arms slowly and bring them back, then rest")
    c.set_defaults(handler=_cmd_check_robot)
