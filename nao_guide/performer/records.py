"""What the performer is configured with and what it reports: the play settings and the performance report
(its events are in events.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol, get_args

import numpy as np

from nao_guide.core.kinematics.bar_move import DEFAULT_MOVE, MoveConfig
from nao_guide.core.kinematics.sag import DEFAULT_SAG, SagConfig
from nao_guide.core.music.listening import DEFAULT_LISTENING, Heard, ListeningConfig, NoteCheck
from nao_guide.core.player import PlannedStrike
from nao_guide.core.servo import DEFAULT_SERVO, ServoConfig
from nao_guide.core.servo.thesis import DEFAULT_THESIS_SERVO, ThesisServoConfig
from nao_guide.core.vision.beater import OURS as BEATER_OURS
from nao_guide.core.vision.beater import BeaterDetectorConfig
from nao_guide.core.vision.detector import Detection
from nao_guide.performer.moved import DEFAULT_WATCH, WatchConfig

ServoMethod = Literal["ours", "thesis"]
""""ours": `core.servo.VisualServo`; "thesis": the thesis' 1 degree / 1 mm steps with HoughCircles
(`core.servo.thesis`), a baseline for `bench play`."""
SERVO_METHODS: tuple[ServoMethod, ...] = get_args(ServoMethod)


class Ear(Protocol):
    """A microphone: samples of the robot-clock interval [start, end) and their rate."""

    def listen(self, start: float, end: float) -> tuple[np.ndarray, int]: ...


@dataclass(frozen=True)
class CreepConfig:
    """How a beater's creep in the hand is followed (performer/creep.py). Metres, radians."""

    min_blows: int = 8
    """Blows felt since the arm's last servo before its creep is measured (fewer: the last rate, else none)."""
    significance: float = 2.0
    """The heights' fall is taken as creep only when this many times its standard error (the blows scatter
    by a millimetre: over eight of them a fall of 0.15 mm a strike comes of that alone)..."""
    max_rate: float = 0.0005
    """The most creep taken per strike (m of head height): more is not a beater creeping but a bad reading."""
    max_turn: float = math.radians(3.0)
    """The most WristYaw is turned for it (about 9 mm at the head; the targets keep 8 degrees of WristYaw's
    range for the flick, which takes about 5): an arm that got there is servoed again before its next song."""


DEFAULT_CREEP = CreepConfig()


@dataclass(frozen=True)
class PlayConfig:
    """How the performer plays. Seconds, metres, radians."""

    hover_height: float = 0.025
    """Beater-head centre above a bar between strikes. The servo works at the instrument's hover height (the
    thesis' 2 cm); playing waits 5 mm higher, which widens the heights a strike forgives: measured in the
    simulation, a head from 12 mm low to 1 mm high still strikes cleanly from 25 mm, from 6 mm low to 1 mm
    high from 20 mm."""
    lower_by: float = 0.008
    """The head waits this much below `hover_height`: a strike that falls short is a missed note, one a few
    millimetres deeper only sounds louder. Since the arms' sag is taken off their commands (sag.py) the head
    waits where the estimate puts it, no longer the sag's 3-5 mm lower; measured in the lab (bench play's
    eight trials, 446 notes, with the blows' heights and the late wrists' longer hold): 423 right and 8
    stray contacts at 5.5 mm, 431 and 26 at 7 mm, 435 and 42 at 8 mm (without the sag taken off, 431 and 28
    at 5.5 mm)."""
    settle: float = 0.12
    """After a servo move, at least this long before a frame is taken..."""
    settle_max: float = 1.0
    """... and until the encoders stop moving (the joints creep to their command for a while after a
    move: a frame taken too early sees the head where it will not stay), at most this long."""
    settle_rate: float = math.radians(0.05)
    """Encoders moving less than this (rad) from one poll to the next count as still."""
    servo_move_speed: float = 0.3
    """Share of the joints' top speed for servo moves (slow: the head must not swing onto the bars)."""
    move_speed: float = 0.6
    """Share of the joints' top speed for moves into place before playing (planned like the moves between
    bars: from the servo's last bar to the song's first, a plain move dragged the head across the bars)."""
    moves: MoveConfig = DEFAULT_MOVE
    """Moves between bars while playing: lifted and timed so the lagging arm clears the bars in between."""
    sag: SagConfig = DEFAULT_SAG
    """How the arms' sag under gravity is learnt from their encoders and taken off their commands."""
    creep: CreepConfig = DEFAULT_CREEP
    """How each beater's creep in the hand is followed from its blows and taken off its wrist."""
    start_gap: float = 0.4
    """From the arms reaching their first bars to the first strike."""
    poll: float = 0.02
    """Longest wait between checks for a stop request (robot time)."""
    watch: bool = True
    """Watch the instrument while playing, and pause when it has moved ..."""
    moved: WatchConfig = DEFAULT_WATCH
    """... as this says (performer/moved.py)."""
    wait_for_instrument: float = 60.0
    """How long to wait for a person to put the instrument back before giving up."""
    perceive_frames: int = 6
    """Frames tried to find the instrument before giving up."""
    listen: bool = True
    """Check notes by ear when there is an ear."""
    misses_to_reservo: int = 2
    """Missed or wrong notes of one arm (on any of its bars) that make the robot re-servo that arm: in a
    lab a beater creeps in the hand and the arms warm up, so one arm's aim drifts over all its bars."""
    servo: ServoConfig = DEFAULT_SERVO
    servo_method: ServoMethod = "ours"
    """Which servo checks the aim: ours, or the thesis' (which finds the heads with HoughCircles,
    whatever `beater` says, as the thesis did)."""
    thesis_servo: ThesisServoConfig = DEFAULT_THESIS_SERVO
    """The thesis' servo, when `servo_method` is "thesis"."""
    beater: BeaterDetectorConfig = BEATER_OURS
    listening: ListeningConfig = DEFAULT_LISTENING

    def __post_init__(self) -> None:
        if self.servo_method not in SERVO_METHODS:
            raise ValueError(f"unknown servo method {self.servo_method!r}; use one of: {', '.join(SERVO_METHODS)}")


DEFAULT_PLAY = PlayConfig()


@dataclass(frozen=True)
class Perception:
    found: bool
    T_torso_instrument: np.ndarray | None
    in_region: bool
    message: str
    detection: Detection | None = None


@dataclass
class NotePlayed:
    """One planned strike as played."""

    planned: PlannedStrike
    index: int
    onset: float
    """When the beater was to touch the bar, robot clock."""
    started: float = math.nan
    """When its strike motion was started, robot clock."""
    check: NoteCheck | None = None


@dataclass
class PerformanceReport:
    title: str
    tempo: float
    notes: list[NotePlayed] = field(default_factory=list)
    planned: int = 0
    completed: bool = False
    stopped: bool = False
    stop_requested_at: float = math.nan
    stopped_at: float = math.nan
    """Robot time the arms were frozen after a stop request."""
    pauses: int = 0
    reservos: int = 0
    messages: list[str] = field(default_factory=list)
    heard: dict[str, int] = field(default_factory=lambda: {h.value: 0 for h in Heard})

    @property
    def played(self) -> int:
        return sum(1 for n in self.notes if not math.isnan(n.started))

    def next_unplayed(self) -> int:
        """The first note not struck yet (len(notes) when all were)."""
        return next((n.index for n in self.notes if math.isnan(n.started)), len(self.notes))

    def summary(self, checked_by_ear: bool) -> str:
        text = f"played {self.played} of {self.planned} strikes"
        if checked_by_ear:
            h = self.heard
            text += f"; heard {h['right']} right, {h['wrong']} wrong, {h['missed']} missed"
        return text


class PerformanceStopped(Exception):
    """Raised inside the performer when a stop was requested; play() catches it."""


__all__ = ["DEFAULT_PLAY", "SERVO_METHODS", "Ear", "NotePlayed", "Perception", "PerformanceReport",
           "PerformanceStopped", "PlayConfig", "ServoMethod"]
