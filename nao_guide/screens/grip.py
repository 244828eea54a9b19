"""Grip: which beater the robot asks for, the beater heads it sees on its camera view, and the progress of
its aim check (visual servoing)."""

from __future__ import annotations

from typing import Any, ClassVar

from textual.app import ComposeResult
from textual.binding import BindingType
from textual.widgets import Label, ProgressBar

from nao_guide.screens import keys
from nao_guide.screens.base import CameraScreen
from nao_guide.widgets.camera_view import CameraView
from nao_guide.widgets.preview_image import Overlay

SERVO_STEPS = 12
"""The aim check's progress bar counts looks up to about this many (it is done when the robot says so)."""


class GripScreen(CameraScreen):
    FLOW_NAME = "grip"
    FIRST_WORDS = "beaters_please"
    BINDINGS: ClassVar[list[BindingType]] = keys.GRIP

    def __init__(self) -> None:
        super().__init__()
        self.looks = 0
        self.beaters = {"left": "—", "right": "—"}
        self._asked = ""

    def _show_beaters(self) -> None:
        self.query_one("#beaters", Label).update(
            f"{self.w('left')}: {self.beaters['left']}\n{self.w('right')}: {self.beaters['right']}")

    def side_panel(self) -> ComposeResult:
        yield Label(self.w("beaters"), classes="side-title")
        yield Label(f"{self.w('left')}: —\n{self.w('right')}: —", id="beaters")
        yield Label(self.w("aim"), classes="side-title")
        yield ProgressBar(total=SERVO_STEPS, show_eta=False, id="servo-progress")
        yield Label("", id="servo-status")
        yield Label(self.w("heads"), id="legend")

    def guide_event(self, event: Any) -> None:
        from nao_guide.guide import Preview, Problem, Said, ServoProgress, StageChanged

        if isinstance(event, StageChanged):
            if event.stage.value == "grip":
                self._show_beaters()
                if self.host.last_frame is not None and self.query_one(CameraView).frame is None:
                    self.query_one(CameraView).show(self.host.last_frame, Overlay(centre_cross=False))
            elif event.stage.value == "calibrate":
                self.looks = 0
                self.query_one(ProgressBar).update(progress=0)
            return
        if self.host.stage not in ("grip", "calibrate"):
            return
        if isinstance(event, Said):
            self.log_said(event.text)
            self.instruct(event.text)
            key = event.key
            side = key.rsplit(".", 1)[-1]
            if key.startswith(("beater_request.", "beater_reminder.")) and side in self.beaters:
                self._asked = side
                self.beaters[side] = self.w("asked")
            elif key.startswith(("regrip.", "beater_not_seen.")) and side in self.beaters:
                self.beaters[side] = self.w("held_wrong")
            elif key == "beater_thanks" and self._asked:
                self.beaters[self._asked] = self.w("in_hand")
                self._asked = ""
            elif key in ("aim_ok", "aim_rough"):
                self.query_one(ProgressBar).update(progress=SERVO_STEPS)
                self.query_one("#servo-status", Label).update(self.w(key))
            self._show_beaters()
        elif isinstance(event, Preview):
            heads = tuple((*(m.centre_px or m.expected_px), max(m.radius_px, 4.0) if m.radius_px == m.radius_px
                           else 6.0, m.centre_px is not None) for m in event.heads)
            self.query_one(CameraView).show(event.bgr, Overlay(instrument_px=event.blue_px, heads=heads))
        elif isinstance(event, ServoProgress):
            self.looks += 1
            self.query_one(ProgressBar).update(progress=min(self.looks, SERVO_STEPS - 1))
            self.query_one("#servo-status", Label).update(event.message)
        elif isinstance(event, Problem):
            self.query_one("#servo-status", Label).update(f"[b]{event.message}[/b]")

    def flow_ended(self, stopped: bool, reason: str) -> None:
        if self.host.stage in ("grip", "calibrate", "done"):
            self.instruct(self.ended(stopped, reason))
