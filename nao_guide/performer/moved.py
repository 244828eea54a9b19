"""Has the instrument moved? Decided from the looks the robot takes while it plays.

Over Wi-Fi a NAO's frame takes a few hundred milliseconds to come (2.5 frames a second in the thesis), longer
than the gaps between notes, so a look is asked for and the robot strikes on until the frame is there
(`Robot.request_image`); the frame is followed by the tracker only where the gap before the next strike
leaves time for it.

What a look says is compared with what the looks said before, not with the pose the bars were targeted
from: the camera's pose on the head and the head's joints are off by a few millimetres and a degree, the
same in every look while the head is still, and comparing looks with looks takes that away. The first
looks set the instrument's place while playing (their median); a move is a shift of the place, or a turn,
seen in several looks in a row (one look can be spoilt by a beater in front of the bars, a blurred frame or
the torso swaying after a stroke). The first look is checked against the place the bars were targeted
from, with a wider tolerance, so that a move before it is caught too.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.frames import planar_yaw
from nao_guide.core.vision.detection import CameraFrame, Detection
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.tracking import InstrumentTracker, TrackingConfig
from nao_guide.robot.base import PendingImage, Robot

INSTRUMENT_MOVED = "the instrument moved"
"""How the pause it causes begins (a benchmark tells these pauses from the others by it)."""
PROCESS_MARGIN = 1.5
"""A frame is followed only in a gap this many times the longest it has taken to follow one ..."""
PROCESS_SLACK = 0.02
"""... plus this (s) before the next strike or move."""


@dataclass(frozen=True)
class WatchConfig:
    interval: float = 0.8
    """Ask for a frame at most this often while playing (s)."""
    distance: float = 0.002
    """The instrument moved when its centre is this far from its place while playing (m) ..."""
    yaw: float = math.radians(0.9)
    """... or turned this much from it (a push turned by a degree is caught; at 0.8, bench play's beaters
    brushing the bars 62 times without the servo turned the still instrument's tracked pose by 0.81 degrees
    in two looks in a row) ..."""
    looks: int = 2
    """... in this many looks in a row."""
    reference_looks: int = 3
    """The instrument's place while playing is the first look's, then the median of the first this many
    (each within `distance` and `yaw` of the place so far)."""
    targeted_distance: float = 0.006
    targeted_yaw: float = math.radians(2.0)
    """The first look may be this far from, or turned this much from, where the bars were targeted (found
    with the arms down: raised, they lean the torso by a millimetre or two)."""
    track_cost: float = 0.03
    detect_cost: float = 0.3
    """What following the instrument on a frame, and finding it on one, are taken to cost before they have
    been timed (s of this computer's time)."""


DEFAULT_WATCH = WatchConfig()


@dataclass
class Glance:
    """One look while playing: what it showed and how far that is from the instrument's place."""

    time: float
    found: bool
    shift: float = math.nan
    turn: float = math.nan
    mode: str = ""
    moved: bool = False
    """This look decided that the instrument has moved."""


@dataclass
class MoveWatch:
    """The looks while playing, and the decision whether the instrument moved."""

    T_targeted: np.ndarray
    config: WatchConfig = field(default_factory=WatchConfig)
    glances: list[Glance] = field(default_factory=list)
    doubt: Callable[[], None] | None = None
    """Asks for the next look to be followed straight from the frame the instrument was found on (the
    Lookout's tracker rewound). Given it, a look followed from look to look that puts the instrument away
    does not count, it only asks for that: optical flow carried over a second of the arms moving in front of
    the bars put the still instrument 4 mm off and turned 0.9 degrees, twice in a row (bench play lab trial
    15, worn, seed 0). Without it, every look counts."""
    _doubted: bool = False
    _seen: list[np.ndarray] = field(default_factory=list)
    _place: np.ndarray | None = None
    _beyond: int = 0

    def __post_init__(self) -> None:
        self._targeted = _pose(self.T_targeted)

    @property
    def place(self) -> np.ndarray | None:
        """The instrument's place while playing (x, y, yaw in the torso frame), once the first looks set it."""
        return self._place

    def seen(self, det: Detection) -> bool:
        """Take one look's detection; True when the instrument has moved."""
        if not det.found or det.T_torso_instrument is None:
            self.glances.append(Glance(det.time, False, mode=det.mode))
            return False  # an arm in front of the bars is not a reason to stop
        pose, c = _pose(det.T_torso_instrument), self.config
        if self._place is None:
            shift, turn = _apart(pose, self._targeted)
            far = not _within(shift, turn, c.targeted_distance, c.targeted_yaw)
        else:
            shift, turn = _apart(pose, self._place)
            far = not _within(shift, turn, c.distance, c.yaw)
        if not far and len(self._seen) < c.reference_looks:  # the place: the median of the first looks
            self._seen.append(pose)
            self._place = np.median(np.array(self._seen), axis=0)
        if far:
            self._beyond += int(self.doubt is None or det.mode == "detect" or self._doubted)
            if self.doubt is not None:
                self.doubt()  # the next look from the frame it was found on (and the one after, while it stays away)
        else:
            self._beyond = 0
        self._doubted = far and self.doubt is not None
        glance = Glance(det.time, True, shift, turn, det.mode, moved=self._beyond >= c.looks)
        self.glances.append(glance)
        return glance.moved


def same_place(T_a: np.ndarray, T_b: np.ndarray, config: WatchConfig = DEFAULT_WATCH) -> bool:
    """Two perceptions of the instrument as close as one perception scatters from the next with the head
    moved between them (the tolerance of the first look while playing): the instrument has not moved."""
    return _within(*_apart(_pose(T_a), _pose(T_b)), config.targeted_distance, config.targeted_yaw)


def _within(shift: float, turn: float, distance: float, yaw: float) -> bool:
    """A shift (m) and turn (rad) both within their tolerances."""
    return shift <= distance and turn <= yaw


def _pose(T: np.ndarray) -> np.ndarray:
    """(x, y, yaw) of an instrument pose in the torso frame."""
    return np.array([T[0, 3], T[1, 3], planar_yaw(T)])


def _apart(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """How far apart two (x, y, yaw) places are: distance (m) and turn (rad)."""
    turn = abs(math.remainder(float(a[2] - b[2]), math.tau))
    return float(np.hypot(a[0] - b[0], a[1] - b[1])), turn


class Lookout:
    """Asks for frames while the robot plays and follows the instrument on them where the gaps allow."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, config: WatchConfig,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.robot, self.config = robot, config
        self.tracker = InstrumentTracker(detector, TrackingConfig(verify_every_s=0.0))
        """Follows the instrument from where it was found; a full detection only when that fails."""
        self._clock = clock
        self._pending: PendingImage | None = None
        self._asked = -math.inf
        self.cost: dict[str, float] = {"track": config.track_cost, "detect": config.detect_cost}
        """The longest following a frame, and finding the instrument on one, have taken (this computer's
        time), at least the configured costs."""

    def seed(self, frame: CameraFrame, det: Detection) -> None:
        """Start from a detection made with the arms out of the view (the tracker follows it from there)."""
        self.tracker.start(frame, det)

    def reset(self) -> None:
        """Forget a frame asked for (after a pause the view is another)."""
        self._pending = None
        self._asked = -math.inf

    def poll(self, gap: float) -> Detection | None:
        """Called before each strike, move or listen, `gap` s before it: asks for a frame when one is due, and
        returns what a frame that has come shows when following it fits in the gap."""
        now = self.robot.time()
        if self._pending is None:
            if now - self._asked >= self.config.interval:
                self._pending, self._asked = self.robot.request_image(), now
            return None
        mode = "track" if self.tracker.tracking else "detect"
        if not self._pending.ready() or gap <= PROCESS_MARGIN * self.cost[mode] + PROCESS_SLACK:
            return None
        image, self._pending = self._pending.take(), None
        t0 = self._clock()
        det = self.tracker.update(image)
        self.cost[det.mode] = max(self.cost[det.mode], self._clock() - t0)
        return det


__all__ = ["DEFAULT_WATCH", "INSTRUMENT_MOVED", "Glance", "Lookout", "MoveWatch", "WatchConfig", "same_place"]
