"""Scripted runs (`nao-guide --script FILE`): the app headless, driven by a file of key presses, with checks
of what the screen shows; the robot's words are printed after the run."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from textual.app import App

from nao_guide.core.tomlfile import FileProblem, read_text_file
from nao_guide.screens.base import FlowScreen

if TYPE_CHECKING:
    from nao_guide.app.guide_app import NaoGuideApp

SCRIPT_HELP = """\
A script is one step a line (# starts a comment):
  enter | escape | f2 | ctrl+s | up | 1 ...   press that key (Textual's key names)
  press KEY KEY ...                            press several keys
  type TEXT                                    type letters (into the field that has the keyboard)
  wait SECONDS                                 let time pass
  wait-for SCREEN [SECONDS]                    until welcome/placement/grip/play/editor/help is shown (default 300 s)
  wait-for-text TEXT                           until the screen shows TEXT (up to 300 s)
  expect TEXT                                  the screen must show TEXT now (else the run fails)
  screenshot FILE.svg                          save what the screen shows
  quit                                         stop the robot and leave (also done at the end)"""
WAIT_LIMIT = 300.0


class ScriptProblem(ValueError):
    """A script line that cannot be run: says which line and why."""


def screen_text(app: App[Any]) -> str:
    """What the screen shows now, as plain text (lines). Textual 8.2 has no public way to read the composed
    screen as text (its own `export_screenshot` reads the same private compositor, for SVG), so this one
    line reaches into it."""
    return "\n".join(strip.text for strip in app.screen._compositor.render_strips())


def parse_script(text: str, name: str = "<script>") -> list[tuple[int, str, str]]:
    """(line number, command, argument) for each step; a ScriptProblem for an unknown command."""
    steps = []
    commands = ("press", "type", "wait", "wait-for", "wait-for-text", "expect", "screenshot", "quit")
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(" #", 1)[0].strip() if not raw.lstrip().startswith("#") else ""
        if not line:
            continue
        command, _, arg = line.partition(" ")
        if command not in commands:
            if " " in line:
                raise ScriptProblem(f"{name}:{number}: '{command}' is not a step -- the steps are a key name, "
                                   f"{', '.join(commands)}")
            command, arg = "press", line
        if command == "wait":
            try:
                float(arg)
            except ValueError:
                raise ScriptProblem(f"{name}:{number}: 'wait' needs a number of seconds, not {arg!r}") from None
        steps.append((number, command, arg.strip()))
    return steps


async def drive(pilot: Any, steps: list[tuple[int, str, str]], log: Callable[[str], None]) -> list[str]:
    """Carry out a script's steps; returns the failed expectations (empty: all well)."""
    app = pilot.app
    failures: list[str] = []

    def shown() -> str:
        screen = app.screen
        if isinstance(screen, FlowScreen):
            return screen.FLOW_NAME
        return type(screen).__name__.removesuffix("Screen").lower()

    for number, command, arg in steps:
        if command == "press":
            await pilot.press(*arg.split())
        elif command == "type":
            await pilot.press(*[("space" if ch == " " else ch) for ch in arg])
        elif command == "wait":
            await pilot.pause(float(arg))
        elif command in ("wait-for", "wait-for-text"):
            what, _, limit = arg.partition(" ") if command == "wait-for" else (arg, "", "")
            deadline = time.monotonic() + (float(limit) if limit else WAIT_LIMIT)
            while not (shown() == what if command == "wait-for" else what in screen_text(app)):
                if time.monotonic() > deadline:
                    failures.append(f"line {number}: {what!r} did not come")
                    log(f"line {number}: waited in vain for {what!r}")
                    break
                await asyncio.sleep(0.1)
        elif command == "expect":
            await pilot.pause()
            if arg not in screen_text(app):
                failures.append(f"line {number}: the screen does not show {arg!r}")
                log(f"line {number}: expected {arg!r}, the screen shows:\n{screen_text(app)}")
        elif command == "screenshot":
            path = Path(arg)
            app.save_screenshot(filename=path.name, path=str(path.parent) if str(path.parent) else ".")
            log(f"saved {path}")
        elif command == "quit":
            break
    return failures


def load_script(path: Path) -> list[tuple[int, str, str]]:
    """The steps of a script file: FileProblem if it cannot be read as UTF-8 text, ScriptProblem for a bad step."""
    return parse_script(read_text_file(path), str(path))


def run_script(app: NaoGuideApp, script: Path, size: tuple[int, int] = (100, 30),
               log: Callable[[str], None] = print) -> int:
    """Run the app headless, driven by a script file; 0 if every `expect` held, 1 if not, 2 for a bad script."""
    try:
        steps = load_script(script)
    except (FileProblem, ScriptProblem) as exc:
        log(f"nao-guide: {exc}")
        return 2
    failures: list[str] = []

    async def pilot_run(pilot: Any) -> None:
        failures.extend(await drive(pilot, steps, log))
        await app.action_quit()

    app.run(headless=True, size=size, auto_pilot=pilot_run)
    for text in app.said:
        log(f"robot: {text}")
    for failure in failures:
        log(f"nao-guide: script {failure}")
    return 1 if failures else 0
