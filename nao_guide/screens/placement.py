"""Placement: the robot's camera view with a fixed green cross (where it wants the instrument) and a blue
cross on the instrument, the next move as an arrow and in big words. In the simulation the arrow keys
move the instrument, as a visitor would."""

from __future__ import annotations

import math
from typing import Any, ClassVar

from textual.app import ComposeResult
from textual.binding import BindingType
from textual.widgets import Label

from nao_guide.core.placement import Advice
from nao_guide.robot.base import EYE_COLOURS, EyeState
from nao_guide.screens import keys
from nao_guide.screens.base import CameraScreen
from nao_guide.widgets.camera_view import CameraView
from nao_guide.widgets.preview_image import Overlay

STEP = 0.01
"""One arrow key press moves the instrument this far (m)."""
TURN = math.radians(3.0)
"""One [ or ] turns it this much."""
ARROWS = {"closer": ((0.0, 1.0), "↓"), "farther": ((0.0, -1.0), "↑"), "left": ((-1.0, 0.0), "←"),
          "right": ((1.0, 0.0), "→"), "clockwise": (None, "↻"), "anticlockwise": (None, "↺"),
          "good": (None, "✔"), "not_seen": (None, "?")}
"""Advice kind -> (direction on the camera image, x right and y down; the glyph beside the words). The
image shows what the robot sees: its left is the image's left, closer to it is lower in the image."""


def advice_arrow(advice: Advice | None) -> tuple[tuple[float, float] | None, str]:
    """The arrow's direction on the image and the glyph for a piece of advice (none for no advice)."""
    return ARROWS.get(advice.kind.value, (None, "")) if advice is not None else (None, "")


class PlacementScreen(CameraScreen):
    FLOW_NAME = "placement"
    FIRST_WORDS = "first_words"
    BINDINGS: ClassVar[list[BindingType]] = keys.PLACEMENT

    def side_panel(self) -> ComposeResult:
        yield Label(self.w("where"), classes="side-title")
        yield Label(self.w("waiting"), id="status")
        yield Label("", id="eyes")
        yield Label(self.w("crosses"), id="legend")
        yield Label("", id="keys-help")

    def on_mount(self) -> None:
        self._keys_help()

    def on_screen_resume(self) -> None:
        self._keys_help()

    def _keys_help(self) -> None:
        simulated = self.host.keys_move_instrument
        if self.host.config.simulated_visitor:
            text = self.w("keys_visitor")
        elif simulated:
            text = self.w("keys_sim")
        else:
            text = self.w("keys_nao")
        self.query_one("#keys-help", Label).update(text)

    def guide_event(self, event: Any) -> None:
        from nao_guide.guide import EyesChanged, Placed, Preview, Problem, Said, StageChanged

        if isinstance(event, StageChanged) and event.stage.value == "placement":
            self._keys_help()
            self.query_one("#status", Label).update(self.w("looking"))
        if isinstance(event, EyesChanged):
            self.query_one("#eyes", Label).update(self.eyes_words(event.state))
        if self.host.stage not in ("placement", "connect"):
            if isinstance(event, Said):
                self.log_said(event.text)
            return
        if isinstance(event, Said):
            _, glyph = advice_arrow(event.advice)
            self.instruct(f"{glyph}  {event.text}" if glyph else event.text)
            self.log_said(event.text)
        elif isinstance(event, Preview) and not event.heads:
            direction, _ = advice_arrow(event.advice)
            overlay = Overlay(target_px=event.green_px, instrument_px=event.blue_px, arrow=direction,
                              target_outline=event.target_outline)
            self.query_one(CameraView).show(event.bgr, overlay)
            if event.blue_px is None:
                status = self.w("not_seen")
            elif not event.found:
                status = self.w("rough")
            else:
                status = self.w("seen")
            self.query_one("#status", Label).update(status)
        elif isinstance(event, Placed):
            self.query_one("#status", Label).update(self.w("good", seconds=f"{event.seconds:.0f}"))
        elif isinstance(event, Problem):
            self.query_one("#status", Label).update(f"[b]{event.message}[/b]")

    def eyes_words(self, state: EyeState) -> str:
        """The robot's eyes as the screen mirrors them: a dot of their colour and what it means."""
        return self.w("eyes", colour=f"#{EYE_COLOURS[state]:06x}", state=self.w(f"eyes.{state}"))

    def flow_ended(self, stopped: bool, reason: str) -> None:
        self.instruct(self.ended(stopped, reason))

    def action_move(self, forward: int, left: int) -> None:
        if not self.host.move_instrument(forward * STEP, left * STEP, 0.0):
            self.notify(self._hands_elsewhere(), timeout=3)

    def action_turn(self, direction: int) -> None:
        if not self.host.move_instrument(0.0, 0.0, direction * TURN):
            self.notify(self._hands_elsewhere(), timeout=3)

    def _hands_elsewhere(self) -> str:
        if self.host.config.simulated_visitor:
            return "The simulated visitor moves the metallophone."
        return "Move the metallophone with your hands: the robot tells you how."
