"""Helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nao_guide.core.atomic import write_text_atomic

if TYPE_CHECKING:
    from typing import TypeAlias

    from nao_guide.core.instrument import Instrument
    from nao_guide.robot.sim.scenario import Scenario

    Subparsers: TypeAlias = argparse._SubParsersAction[argparse.ArgumentParser]
    """The type of `parser.add_subparsers()` (argparse keeps the class private)."""


INSTRUMENT_ENV = "NAO_GUIDE_INSTRUMENT"
"""The instrument every command uses when --instrument is not given (a museum sets it once)."""


def add_instrument_argument(parser: argparse.ArgumentParser) -> None:
    """--instrument FILE|NAME: the metallophone the robot plays, and in the simulation the one on its table."""
    parser.add_argument("--instrument", metavar="FILE", default=None,
                        help=f"the metallophone: an instrument file (TOML) or a shipped one's name (`nao-guide "
                             f"instrument list`); default: ${INSTRUMENT_ENV} if set, else the scenario's, else "
                             "the shipped twelve-bar one")


def chosen_instrument(args: argparse.Namespace) -> str | None:
    """--instrument, else $NAO_GUIDE_INSTRUMENT, else None (the scenario's, or the shipped one)."""
    return getattr(args, "instrument", None) or os.environ.get(INSTRUMENT_ENV) or None


def instrument_from_args(args: argparse.Namespace, scenario: Scenario | None = None) -> Instrument:
    """The instrument chosen (`chosen_instrument`), else the one `scenario`'s table has, else the shipped one.
    Pass the scenario from `scenario_from_args`: it already has the chosen instrument on its table."""
    from nao_guide.core.instrument import load_instrument

    chosen = chosen_instrument(args)
    if chosen:
        return load_instrument(chosen)
    return scenario.instrument.load_instrument() if scenario is not None else load_instrument()


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario named by --scenario (default: the built-in one), with --lighting applied if given, and
    the chosen instrument (`chosen_instrument`) on its table."""
    from nao_guide.core.instrument import instrument_file
    from nao_guide.robot.sim.scenario import default_scenario, load_scenario, with_overrides

    scenario = load_scenario(args.scenario) if getattr(args, "scenario", None) else default_scenario()
    lighting = getattr(args, "lighting", None)
    if lighting:
        scenario = with_overrides(scenario, lighting__preset=lighting)
    chosen = chosen_instrument(args)
    if chosen:
        scenario = with_overrides(scenario, instrument__file=instrument_file(chosen))
    return scenario


def progress_to_stderr(message: str) -> None:
    """A long command's progress: on stderr, at once, so stdout stays the result (JSON, a transcript)."""
    print(message, file=sys.stderr, flush=True)


def print_json(result: dict[str, Any], json_path: str | None) -> None:
    """Print a benchmark's JSON and, if asked, also write it to a file."""
    import json

    text = json.dumps(result, indent=2)
    print(text)
    if json_path:
        write_text_atomic(Path(json_path), text + "\n")


def add_robot_argument(parser: argparse.ArgumentParser, default_help: str = "the embedded simulation") -> None:
    """--robot URL: a NAO at tcp://HOST:9559 or tcps://HOST:9503 (default: $NAO_GUIDE_ROBOT, else `default_help`)."""
    parser.add_argument("--robot", metavar="URL", default=None,
                        help=f"a NAO: tcp://HOST:9559, or tcps://HOST:9503 for NAOqi 2.9 (default: $NAO_GUIDE_ROBOT "
                             f"if set, else {default_help}); a login comes from NAO_GUIDE_NAOQI_USER/"
                             "NAO_GUIDE_NAOQI_PASSWORD or the owner-only login file, never the command line")


def robot_url_from_args(args: argparse.Namespace) -> str | None:
    """The --robot URL, else $NAO_GUIDE_ROBOT, else None (the embedded simulation); give it to
    nao_guide.robot.connect.robot_session / open_robot."""
    from nao_guide.robot.connect import default_robot_url

    return getattr(args, "robot", None) or default_robot_url()
