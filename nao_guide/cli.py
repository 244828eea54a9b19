"""The `nao-guide` command line: a thin parser; every subcommand lives in nao_guide/commands/."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from nao_guide.core.tomlfile import FileProblem
from nao_guide.robot.base import RobotError

COMMAND_MODULES = (
    "nao_guide.commands.sim",
    "nao_guide.commands.bench",
    "nao_guide.commands.naoqi",
    "nao_guide.commands.songs",
    "nao_guide.commands.instrument",
    "nao_guide.commands.keyframes",
    "nao_guide.commands.calibrate",
    "nao_guide.commands.play",
    "nao_guide.commands.demo",
    "nao_guide.commands.soak",
)
"""Each module has `register(subparsers)`; add a line here for a new one."""


def build_parser() -> argparse.ArgumentParser:

    from nao_guide.commands.common import add_instrument_argument, add_robot_argument

    parser = argparse.ArgumentParser(prog="nao-guide", description="A NAO that plays the metallophone. "
                                     "With no command: the terminal guide (in a terminal), else a headless "
                                     "demonstration, both in the embedded simulation unless --robot is given.")
    parser.add_argument("--scenario", metavar="FILE", help="simulation scenario (TOML), see scenarios/")
    parser.add_argument("-o", "--output", default="nao-guide-output",
                        help="folder for the files the app writes (the editor's songs to listen to)")
    add_robot_argument(parser)
    add_instrument_argument(parser)
    parser.add_argument("--lang", choices=("en", "nl"), default="en", help="the robot's language (default en)")
    parser.add_argument("--script", metavar="FILE", help="drive the terminal guide from a file of key presses, "
                        "headless (one step a line: a key, press KEYS, type TEXT, wait S, wait-for SCREEN, "
                        "expect TEXT, screenshot FILE.svg); exit 1 if an `expect` fails")
    parser.add_argument("--visitor", action="store_true", help="simulation: a simulated visitor places the "
                        "instrument and hands over the beaters as the robot asks (watch a whole session)")
    parser.add_argument("--size", metavar="WxH", default="100x30", help="terminal size for --script (100x30)")
    parser.set_defaults(handler=_default)
    sub = parser.add_subparsers(dest="command")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _default(args: argparse.Namespace) -> int:
    """No command: the terminal guide on a terminal (or with --script), else the headless demonstration."""
    if args.script:
        return _run_app(args, script=args.script)
    if sys.stdin.isatty() and sys.stdout.isatty():
        return _run_app(args)
    from nao_guide.commands.common import chosen_instrument, robot_url_from_args, scenario_from_args
    from nao_guide.headless import DEMO_SONG, run_headless
    from nao_guide.robot.connect import is_simulation

    if not is_simulation(robot_url_from_args(args)):
        print("nao-guide: the terminal guide needs a terminal; without one, play a song on the robot with "
              "`nao-guide play SONG --robot URL`", file=sys.stderr)
        return 2
    given = args.scenario or chosen_instrument(args)
    return run_headless(scenario_from_args(args) if given else None, DEMO_SONG, args.lang, sys.stdout)


def _run_app(args: argparse.Namespace, script: str | None = None) -> int:
    from pathlib import Path

    from nao_guide.commands.common import chosen_instrument, robot_url_from_args, scenario_from_args
    from nao_guide.robot.connect import is_simulation

    graphics = script is None and _terminal_shows_graphics()
    from nao_guide.app import AppConfig, NaoGuideApp, run_script

    url = robot_url_from_args(args)
    instrument = chosen_instrument(args)
    if instrument is None and args.scenario and is_simulation(url):
        file = scenario_from_args(args).instrument.file  # the instrument on the scenario's table
        instrument = str(file) if file is not None else None
    config = AppConfig(robot_url=url, scenario=args.scenario, instrument=instrument, lang=args.lang,
                       graphics=graphics, visitor=args.visitor,
                       audio=script is None, output_dir=Path(args.output), connect_at_start=script is None and
                       bool(url))
    app = NaoGuideApp(config)
    if script is not None:
        try:
            width, height = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            print(f"nao-guide: --size {args.size!r}: write it like 100x30", file=sys.stderr)
            return 2
        return run_script(app, Path(script), size=(width, height))
    try:
        app.run()
    finally:
        if app.session is not None:
            print("nao-guide: the robot is going to rest ...", file=sys.stderr, flush=True)
        app.shutdown()
    return int(app.return_code or 0)


def _terminal_shows_graphics() -> bool:
    """Whether the terminal shows sixel or kitty graphics. textual-image asks it once, at import, before Textual
    takes the terminal over; a terminal that does not answer, or answers oddly, gets half-block previews."""
    errors: tuple[type[Exception], ...] = (ImportError, OSError, ValueError)  # ValueError: a garbled answer
    if sys.platform != "win32":
        import termios

        errors = (*errors, termios.error)  # setting the terminal up to read its answer failed
    try:
        from textual_image.renderable import Image, SixelImage, TGPImage
    except errors:
        return False
    return Image in (SixelImage, TGPImage)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except FileProblem as exc:
        print(f"nao-guide: {exc}", file=sys.stderr)
        return 2
    except RobotError as exc:  # lost connection, hot motor, wrong address or login: the message says what to do
        print(f"nao-guide: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("nao-guide: stopped", file=sys.stderr)
        return 130


def entry() -> None:
    """The console script. libqi's threads can crash the interpreter while it tears down after a dropped
    connection, so a process that used qi leaves without that teardown, once its output is flushed."""
    code = main()
    if "qi" in sys.modules:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
