"""A scripted guide for the app's tests: the real Guide's events and controls, no robot, no simulation."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from nao_guide.app import AppConfig, NaoGuideApp, Session
from nao_guide.core.nao_model import Side
from nao_guide.core.placement import Advice, AdviceKind
from nao_guide.guide import (
    EyesChanged,
    GuideResult,
    GuideStopped,
    HeadMark,
    NoteStruck,
    Placed,
    Preview,
    Said,
    ServoProgress,
    Stage,
    StageChanged,
)
from nao_guide.robot.base import CannotConnect
from nao_guide.widgets.preview_image import sample_card

CARD = sample_card()
WAIT = 10.0
"""Longest a fake guide waits for a key before failing the test."""


class FakeHands:
    def __init__(self) -> None:
        self.moves: list[tuple[float, float, float]] = []
        self.continues = 0

    def move(self, dx: float, dy: float, dyaw: float) -> None:
        self.moves.append((dx, dy, dyaw))

    def press_continue(self) -> bool:
        self.continues += 1
        return False  # the guide's own continue then


class FakeGuide:
    """Emits what the real Guide emits at each stage; waits for the continue key where it would."""

    def __init__(self, listener: Callable[[Any], None]) -> None:
        self.listener = listener
        self._continue = threading.Event()
        self._stop = threading.Event()
        self.stop_requested_at = float("nan")
        self.halted_at = float("nan")
        self.played: list[str] = []
        self.result = GuideResult()
        self.t = 0.0
        self.note_delay = 0.0

    def _emit(self, event: Any) -> None:
        self.listener(event)

    def _stage(self, stage: Stage) -> None:
        self._emit(StageChanged(self.t, stage))

    def _say(self, key: str, text: str, advice: Advice | None = None) -> None:
        self._emit(Said(self.t, key, text, advice))

    def _wait_continue(self) -> None:
        self._continue.clear()
        deadline = time.monotonic() + WAIT
        while not self._continue.wait(0.01):
            if self._stop.is_set():
                raise GuideStopped()
            if time.monotonic() > deadline:
                raise AssertionError("the fake guide waited in vain for the continue key")

    def place(self) -> bool:
        self._stage(Stage.PLACEMENT)
        self._say("place_request", "Please put the metallophone in front of me.")
        self._emit(EyesChanged(self.t, "searching"))
        closer = Advice(AdviceKind.CLOSER, 2.0)
        self._emit(Preview(self.t, CARD, (320.0, 240.0), (330.0, 200.0), closer, found=True,
                           target_outline=((230.0, 180.0), (200.0, 300.0), (440.0, 300.0), (410.0, 180.0))))
        self._emit(EyesChanged(self.t, "seen"))
        self._say("advice.closer", "Please move it two centimetres closer to me.", closer)
        self._wait_continue()
        self._emit(EyesChanged(self.t, "good"))
        self._emit(Placed(self.t, 12.0))
        self._say("good", "That is a good position. Stop moving it.", Advice(AdviceKind.GOOD))
        self.result.placed = True
        return True

    def grip(self) -> bool:
        self._stage(Stage.GRIP)
        for side in (Side.LEFT, Side.RIGHT):
            self._say(f"beater_request.{side.value}", f"Please put a beater in my {side.value} hand.")
            self._wait_continue()
            self._say("beater_thanks", "Thank you.")
        return True

    def calibrate(self) -> bool:
        self._stage(Stage.CALIBRATE)
        heads = (HeadMark(Side.LEFT, (250.0, 300.0), (252.0, 298.0), 9.0),
                 HeadMark(Side.RIGHT, (390.0, 300.0), None, 9.0))
        self._emit(Preview(self.t, CARD, (320.0, 240.0), None, heads=heads, found=True))
        self._emit(ServoProgress(self.t, "left head seen, right head not seen", heads=heads))
        self._say("aim_ok", "My aim is good.")
        return True

    def play(self, song: Any, tempo: float | None = None) -> Any:
        self._stage(Stage.PLAY)
        self._say("play_start", f"Now I will play {song.title}.")
        notes = [e for e in song.events if e.pitches][:6]
        for i, e in enumerate(notes):
            if self._stop.is_set():
                raise GuideStopped()
            self._emit(NoteStruck(self.t, e.bars[0], i, len(notes), e.names[0]))
            self._stop.wait(self.note_delay)  # a stop ends the wait at once
        self.played.append(song.title)
        self._say("play_done", f"That was {song.title}.")
        return None

    def rest(self) -> None:
        self._stage(Stage.REST)

    def press_continue(self) -> None:
        self._continue.set()

    def request_stop(self) -> None:
        if not self._stop.is_set():
            self.stop_requested_at = time.monotonic()
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def halt(self) -> None:
        self.halted_at = time.monotonic()
        self._say("stopped", "I stopped.")


class FakeConnector:
    """Gives a session with a FakeGuide (and fake hands, as in the simulation)."""

    def __init__(self, fail: str = "") -> None:
        self.fail = fail
        self.guides: list[FakeGuide] = []
        self.hands = FakeHands()

    def __call__(self, config: AppConfig, listener: Callable[[Any], None], progress: Callable[[str], None]
                 ) -> Session:
        progress("connecting (fake) ...")
        if self.fail:
            raise CannotConnect(self.fail)

        def new_guide() -> FakeGuide:
            guide = FakeGuide(listener)
            self.guides.append(guide)
            return guide

        return Session(robot=None, guide=new_guide(), hands=self.hands, description="fake",
                       new_guide=new_guide)


def make_app(tmp: Path, connector: FakeConnector | None = None, lang: str = "en") -> NaoGuideApp:
    config = AppConfig(songs_dir=tmp / "songs", draft_path=tmp / "draft.json", audio=False, output_dir=tmp,
                       lang=lang)
    return NaoGuideApp(config, connector=connector or FakeConnector())


def blank(image: np.ndarray) -> bool:
    return not image.any()
