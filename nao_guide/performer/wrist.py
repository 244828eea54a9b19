"""When this robot's strikes really meet the bar: WristYaw's encoders read through the learning strikes.

The strike is a flick of WristYaw, and when it meets the bar (the note's onset) depends on how fast that
joint follows its command. The prediction (`schedule.expected_contact`) runs the command through the
shipped servo model, the simulated twin's; a real arm, loaded, warm and softer near its target (its torque
saturates), follows later: in the lab world the notes came 12 to 19 ms late (median, bench play), and with
the lab's soft servo and torque limits taken away, 4 ms. A linear servo model fitted to the readings does
not mend that (a saturating servo is not one: fitted to the readings before the blow, it put the notes 6
to 11 ms early). What the readings do show is the blow itself: the wrist flicks toward the bar at full
speed until the bar stops the head, and its speed falls to nothing from one reading to the next. So while
the robot plays its bars once to learn their sound, it reads its wrists every few milliseconds through
each strike, and each arm's strikes then start earlier (or later) by the median of (the moment its flick
was stopped - the predicted contact).

Where the flick was stopped tells how high the head really waits at that bar: at the angle its wrist had
when the blow stopped it, the real head was on the bar's top (`Blow`), where the servo's estimate may put it
still above the bar. That difference, bar by bar and arm by arm (`height_errors`, with the estimate as it is
then: a later servo changes it), is what the estimate gets wrong there (a posture between its looks, the
arm's lag through the flick): the strikes after it wait that much higher (`corrected_targets`). A blow can
only show a head lower than the estimate says (an arm that goes on pressing the head into the bar stops
later, and would look higher). A bar the ear did not hear struck had its head too high: it waits lower.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.frames import apply
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics.model import WRIST_YAW
from nao_guide.core.nao_model import BEATER_HEAD_RADIUS, Side, arm_joint_names
from nao_guide.core.servo import ArmEstimate
from nao_guide.performer.motion import Motion
from nao_guide.performer.records import PerformanceReport
from nao_guide.performer.schedule import Action
from nao_guide.robot.base import Robot

WATCH_POLL = 0.004
"""How often (s of robot time) the wrists are read while a learning strike runs."""
STOPPED = 0.3
"""The flick is stopped where its speed falls below this share of its fastest so far."""
MIN_FLICK = 0.5
"""... once it has reached at least this (rad/s): slower, it is not a blow."""
MIN_STRIKES = 4
"""Strikes an arm must have been read through before its strikes are timed anew."""
MAX_SHIFT = 0.04
"""A blow seen more than this (s) from its prediction is not the blow (a miss, a bad reading): left out."""
PRESSED = 0.5
"""When its flick is stopped, a head has pressed its bar down this share of the bar's give."""
HELD = 0.2
"""A wrist that turned toward the bar at less than this share of its command's fastest never flicked: the
head lay on the bar, or all but (measured in the lab, bench play trials 1 and 4, seed 0: free flicks and
blows reached 0.23 to 0.34 of the command's speed; a worn arm's head lying on the lowest bar, 0.06, and
resting just above it, 0.14)."""
MISSED_STEP = 0.0015
"""A flick not stopped by its bar: its head waits this much (m) lower than where it would just have
reached the bar at the flick's deepest."""
SAME_HEIGHTS = 0.0015
"""A new perception of the instrument that puts every bar's top within this (m) of where the blows were felt
keeps their heights: slid or turned on the table (or seen again with a detection's scatter) the bars are
as high as they were; tilted or lifted, they are not."""
HISTORY = 400
"""Strikes of each arm kept read (a song's worth several times over)."""
MAX_HEIGHT_ERROR = 0.006
"""Height errors (m) are taken up to this size (a larger one is a bad reading, or a servo to do again)."""


@dataclass
class StrikeRead:
    start: float
    end: float
    """When the robot began the command and when it ends (robot time)."""
    contact: float
    """When the blow was predicted (robot time: the note's onset)."""
    sign: float
    """+1 if the flick turns WristYaw up, -1 if down."""
    bar: int
    hover: np.ndarray
    """The arm's posture before and after the flick."""
    latency: float = 0.0
    """The command latency it was sent early by (the robot's measure then)."""
    command_speed: float = math.inf
    """The command's fastest turn toward the bar (rad/s)."""
    reads: list[tuple[float, float]] = field(default_factory=list)

    def posture(self, at: float | None = None) -> np.ndarray | None:
        """The arm's posture at time `at` of the flick (None: at its deepest reading); None with too few
        readings."""
        if len(self.reads) < 3:
            return None
        q = self.hover.copy()
        if at is None:
            q[WRIST_YAW] = max((r[1] for r in self.reads), key=lambda a: self.sign * a)
        else:
            q[WRIST_YAW] = float(np.interp(at, [r[0] for r in self.reads], [r[1] for r in self.reads]))
        return q

    def held(self) -> bool:
        """Whether the wrist never flicked: it turned toward the bar at less than HELD of its command's speed
        (something held the head from the start)."""
        return len(self.reads) >= 3 and bool(np.max(self._speeds()[2]) < HELD * self.command_speed)

    def _speeds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The readings' times, the wrist's turn toward the bar from each to the next, and its speed then."""
        t = np.array([r[0] for r in self.reads])
        travel = self.sign * np.diff([r[1] for r in self.reads])
        return t, travel, travel / np.maximum(np.diff(t), 1e-9)

    def stopped(self) -> float | None:
        """When the flick was stopped, if it was: in the first reading interval whose speed fell below
        STOPPED of the fastest before it, or the one before (whose speed fell less), as far in as the
        wrist travelled there at its fastest."""
        if len(self.reads) < 3:
            return None
        t, travel, speed = self._speeds()
        fastest = np.maximum.accumulate(speed)
        after = np.nonzero((fastest >= MIN_FLICK) & (speed < STOPPED * fastest))[0]
        if not len(after) or after[0] == 0:
            return None
        k = int(after[0])
        return float(t[k - 1] + (max(travel[k - 1], 0.0) + max(travel[k], 0.0)) / fastest[k - 1])


@dataclass(frozen=True)
class Blow:
    """What one strike's wrist readings say of its bar: the arm's posture when the flick was stopped (at its
    deepest, for a head that did not reach the bar), and how high the real head was above the bar's top
    there (m; at most that high, or, `reached` False, at least that high)."""

    posture: np.ndarray
    height: float
    reached: bool


def _blow(strike: StrikeRead, instrument: Instrument, heard: Sequence[bool] | None) -> Blow | None:
    """A blow stopped on a bar heard struck: the head was on the bar (pressing into its give) when the flick
    was stopped (a stiff arm goes on pressing the head into the bar after). A bar the ear did not hear: the
    head stayed above it even at the flick's deepest. Otherwise: nothing known."""
    if heard is not None and not heard[strike.bar]:
        q = strike.posture()
        return None if q is None else Blow(q, 0.0, strike.held())
    stopped = strike.stopped()
    q = None if stopped is None else strike.posture(stopped)
    return None if q is None else Blow(q, -PRESSED * instrument.give, True)


def head_above(estimate: ArmEstimate, q: np.ndarray, T_torso_instrument: np.ndarray, instrument: Instrument,
               bar: int) -> float:
    """How high (m) `estimate` has the head's lowest point above `bar`'s top with the arm at `q`."""
    top = apply(T_torso_instrument, instrument.sweet_spot(bar))
    return float(T_torso_instrument[:3, 2] @ (estimate.head(q) - top)) - BEATER_HEAD_RADIUS


def same_heights(T_a: np.ndarray, T_b: np.ndarray, instrument: Instrument) -> bool:
    """Do the two instrument poses put every bar's top at the same height (along the first pose's normal,
    within SAME_HEIGHTS)? The heights the blows felt hold for both then."""
    spots = np.array([instrument.sweet_spot(k) for k in range(len(instrument.bars))])
    normal = T_a[:3, 2]
    return float(np.max(np.abs(apply(T_a, spots) @ normal - apply(T_b, spots) @ normal))) <= SAME_HEIGHTS


class WristWatch:
    """While `reading`, reads the wrists through the strikes it is told of (`started`, then `tick` as time
    passes), and says how much later than predicted each arm's strikes met the bar (`lateness`)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._strikes: dict[Side, list[StrikeRead]] = {}
        self.history: dict[Side, list[StrikeRead]] = {}
        """Every strike read, each arm's last HISTORY (creep.py follows the beaters' creep through them)."""
        self._on = False
        self.blows: dict[tuple[Side, int], Blow] = {}
        """What the last learning strike of each arm at each bar felt of its bar's height..."""
        self._blows_at: np.ndarray | None = None
        """... with the instrument standing here."""
        self.late: dict[Side, float] = {}
        """How much later (s) each arm's strikes meet the bar than the strike's servo model says, when sent
        `latency_at` early: the sum of what `lateness` found each time (the strikes predicted with the sum
        before). Use `late_now`: the robot's measure of its command latency changes as it goes on measuring,
        and what it got wrong when the strikes were read is in `late`."""
        self.latency_at: dict[Side, float] = {}

    @contextmanager
    def reading(self, motion: Motion, on: bool = True) -> Iterator[None]:
        """Read the strikes started meanwhile, `motion`'s waits polling every WATCH_POLL for it (unless not
        `on`: unservoed, many strikes miss their bar, and their timing says nothing)."""
        if not on:
            yield
            return
        self._on = True
        motion.watch(self.tick, WATCH_POLL)
        try:
            yield
        finally:
            self._on = False
            motion.watch(None)

    def started(self, action: Action, report: PerformanceReport, latency: float | None = None) -> None:
        """The strike `action` (one arm's, or a chord's) began at its time, sent `latency` early (default: the
        robot's measure now); each note's blow is due at its onset. Nothing while not `reading`."""
        if not self._on:
            return
        latency = self.robot.command_latency if latency is None else latency
        assert action.times is not None and action.angles is not None
        for i in action.notes:
            side = report.notes[i].planned.side
            wrist = action.angles[:, action.names.index(side.prefix + "WristYaw")]
            deepest = wrist[int(np.argmax(np.abs(wrist - wrist[-1])))]  # it ends on the hover it began from
            hover = action.angles[-1, [action.names.index(n) for n in arm_joint_names(side)]]
            sign = 1.0 if deepest > wrist[-1] else -1.0
            command_speed = float(np.max(sign * np.diff(wrist) / np.diff(action.times))) if len(wrist) > 1 else math.inf
            read = StrikeRead(action.time, action.time + float(action.times[-1]), report.notes[i].onset, sign,
                              report.notes[i].planned.bar, hover.copy(), latency, command_speed)
            self._strikes.setdefault(side, []).append(read)
            kept = self.history.setdefault(side, [])
            kept.append(read)
            del kept[:-HISTORY]

    def tick(self, now: float) -> None:
        """Read the wrists of the strikes running now."""
        for side, strikes in self._strikes.items():
            if strikes and strikes[-1].start <= now <= strikes[-1].end:
                strikes[-1].reads.append((now, float(self.robot.joint_positions((side.prefix + "WristYaw",))[0])))

    def learn(self, T_torso_instrument: np.ndarray | None, instrument: Instrument,
              heard: Sequence[bool] | None = None) -> dict[Side, float]:
        """Take in the strikes read: what each says of its bar's height (`blows`; `heard[bar]`: the ear heard
        that bar struck, if it can tell), and how much later than predicted each arm's strikes met the bar
        (`lateness`)."""
        if T_torso_instrument is not None:
            if self._blows_at is None or not same_heights(self._blows_at, T_torso_instrument, instrument):
                self.blows.clear()
            self._blows_at = T_torso_instrument.copy()
            for side, strikes in self._strikes.items():
                for strike in strikes:
                    blow = _blow(strike, instrument, heard)
                    if blow is not None:
                        self.blows[(side, strike.bar)] = blow
        return self.lateness()

    def height_errors(self, estimates: Mapping[Side, ArmEstimate | None], T_torso_instrument: np.ndarray,
                      instrument: Instrument) -> dict[tuple[Side, int], float]:
        """How much lower (m) each arm's head waits at each bar it struck than its estimate (None: the model)
        says there, from the blows felt with the instrument where it stands (none if it has moved since)."""
        if self._blows_at is None or not same_heights(self._blows_at, T_torso_instrument, instrument):
            return {}
        out = {}
        for (side, bar), blow in self.blows.items():
            believed = head_above(estimates.get(side) or ArmEstimate(side), blow.posture, T_torso_instrument,
                                  instrument, bar)
            # A stopped blow only says the head was at least that low: an arm that goes on pressing the head
            # into the bar (a stiff one, the command well below the top) stops later, and looks higher.
            error = max(believed - blow.height, 0.0) if blow.reached else min(believed, 0.0) - MISSED_STEP
            out[(side, bar)] = float(np.clip(error, -MAX_HEIGHT_ERROR, MAX_HEIGHT_ERROR))
        return out

    def forget(self, side: Side) -> None:
        """`side`'s beater moved in its hand: its blows say nothing of where its head waits now."""
        self.blows = {k: v for k, v in self.blows.items() if k[0] is not side}

    def lateness(self) -> dict[Side, float]:
        """How much later (s) than predicted each arm's strikes met the bar: the median over its strikes
        whose blow was seen (arms with too few are left out), taken into `late`. The strikes are forgotten: the
        next ones are predicted with this taken in (call `learn` to take in their heights too)."""
        out = {}
        for side, strikes in self._strikes.items():
            seen = [(t - s.contact, s.latency) for s in strikes if (t := s.stopped()) is not None]
            seen = [(d, lag) for d, lag in seen if abs(d) <= MAX_SHIFT]
            if len(seen) >= MIN_STRIKES:
                out[side] = float(np.median([d for d, _ in seen]))
                latency = float(np.median([lag for _, lag in seen]))
                self.late[side] = self.late_now(latency).get(side, 0.0) + out[side]
                self.latency_at[side] = latency
        self._strikes.clear()
        return out

    def late_now(self, latency: float) -> dict[Side, float]:
        """`late` for strikes sent `latency` early (the robot's command latency as it measures it now): a
        strike read when that measure was higher met its bar later than the robot then believed."""
        return {side: late + self.latency_at.get(side, latency) - latency for side, late in self.late.items()}


__all__ = [
    "HELD",
    "HISTORY",
    "MAX_HEIGHT_ERROR",
    "MAX_SHIFT",
    "MIN_FLICK",
    "MIN_STRIKES",
    "MISSED_STEP",
    "PRESSED",
    "STOPPED",
    "WATCH_POLL",
    "Blow",
    "StrikeRead",
    "WristWatch",
    "head_above",
]
