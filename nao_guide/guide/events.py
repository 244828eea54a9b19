"""What comes out of the guide: the stages, the events a UI shows (frozen dataclasses, stamped with robot
time) and the session's result. The simulated visitor's hooks (SimHooks) hear the same events.

The performer's events (performer/events.py: NoteStruck, ServoProgress, Paused (a Problem), ...) are part of
the family: the guide passes them on as they are."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.placement import Advice
from nao_guide.performer import HeadMark, NoteStruck, PerformanceReport, PlayEvent, Problem, ServoProgress
from nao_guide.robot.base import EyeState


class Stage(StrEnum):
    CONNECT = "connect"
    PLACEMENT = "placement"
    GRIP = "grip"
    CALIBRATE = "calibrate"
    PLAY = "play"
    REST = "rest"
    DONE = "done"


# --- events out ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StageChanged:
    time: float
    stage: Stage


@dataclass(frozen=True)
class Said:
    time: float
    key: str
    """The prompt's key in nao_guide/prompts.py ("advice.closer", "good", ...); "performer" for words of the
    performer's own (while playing)."""
    text: str
    advice: Advice | None = None
    """The structured instruction behind the words, if any (what the arrow shows, what the visitor follows)."""


@dataclass(frozen=True, eq=False)
class Preview:
    time: float
    bgr: np.ndarray
    green_px: tuple[float, float]
    """Where the instrument's centre should be: the centre of the accepted region's nominal pose
    (AcceptedRegion.nominal_pose()) projected through this frame's camera pose and the detector's calibration.
    Fixed while the head is still; at a good position the blue cross lies on it (within a few pixels). The
    image centre if the target cannot be projected (behind the camera)."""
    blue_px: tuple[float, float] | None
    """Where the instrument's centre is seen (None: not seen)."""
    advice: Advice | None = None
    keypoints_px: np.ndarray | None = None
    heads: tuple[HeadMark, ...] = ()
    found: bool = False
    """The instrument was found (False with a blue cross: only a rough estimate, partly out of view)."""
    target_outline: tuple[tuple[float, float], ...] = ()
    """Where the instrument should stand: its key-points' outline at the region's nominal pose, in this frame
    (empty when it cannot be projected), for the visitor to slide it into."""


@dataclass(frozen=True)
class EyesChanged:
    """What the robot's eye LEDs show now (a UI mirrors them)."""

    time: float
    state: EyeState


@dataclass(frozen=True)
class Pointed:
    """The robot points the way with this arm while it says a long move to that side (guide/pointing.py)."""

    time: float
    side: Side


@dataclass(frozen=True)
class Placed:
    time: float
    seconds: float
    """Robot time from "please put the metallophone in front of me" to "good position"."""


@dataclass
class GuideResult:
    placed: bool = False
    placement_seconds: float = math.nan
    played: bool = False
    """A song was played to its end."""
    stopped: bool = False
    reason: str = ""
    """Why the session ended early, in plain words ("" when it went through)."""
    report: PerformanceReport | None = None
    reports: list[PerformanceReport] = field(default_factory=list)
    stop_requested_at: float = math.nan
    arms_safe_at: float = math.nan
    """Robot time the arms were frozen after a stop request (then lifted clear)."""
    advice_given: int = 0
    restarts: int = 0
    regrips: int = 0


@dataclass(frozen=True)
class Finished:
    time: float
    result: GuideResult


GuideEvent = StageChanged | Said | Preview | EyesChanged | Pointed | Placed | Problem | Finished | PlayEvent
Listener = Callable[[GuideEvent], None]


class SimHooks(Protocol):
    """The simulated visitor's side of the session (robot/sim/visitor.py). Never used on a real robot."""

    def heard(self, event: GuideEvent) -> None:
        """Every event the guide emits (the visitor acts only on Said: its key and its Advice)."""

    def update(self, now: float) -> None:
        """Robot time has reached `now`: do what a person would have done by then."""


__all__ = ["EyesChanged", "Finished", "GuideEvent", "GuideResult", "HeadMark", "Listener", "NoteStruck", "Placed",
           "Preview", "Problem", "Said", "ServoProgress", "SimHooks", "Stage", "StageChanged"]
