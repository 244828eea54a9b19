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
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.nao_model import Side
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


@dataclass
class _Strike:
    start: float
    end: float
    """When the robot began the command and when it ends (robot time)."""
    contact: float
    """When the blow was predicted (robot time: the note's onset)."""
    sign: float
    """+1 if the flick turns WristYaw up, -1 if down."""
    reads: list[tuple[float, float]] = field(default_factory=list)

    def stopped(self) -> float | None:
        """When the flick was stopped, if it was: in the first reading interval whose speed fell below
        STOPPED of the fastest before it, or the one before (whose speed fell less), as far in as the
        wrist travelled there at its fastest."""
        if len(self.reads) < 3:
            return None
        t = np.array([r[0] for r in self.reads])
        travel = self.sign * np.diff([r[1] for r in self.reads])
        speed = travel / np.maximum(np.diff(t), 1e-9)
        fastest = np.maximum.accumulate(speed)
        after = np.nonzero((fastest >= MIN_FLICK) & (speed < STOPPED * fastest))[0]
        if not len(after) or after[0] == 0:
            return None
        k = int(after[0])
        return float(t[k - 1] + (max(travel[k - 1], 0.0) + max(travel[k], 0.0)) / fastest[k - 1])


class WristWatch:
    """While `reading`, reads the wrists through the strikes it is told of (`started`, then `tick` as time
    passes), and says how much later than predicted each arm's strikes met the bar (`lateness`)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._strikes: dict[Side, list[_Strike]] = {}
        self._on = False

    @contextmanager
    def reading(self, motion: Motion) -> Iterator[None]:
        """Read the strikes started meanwhile, `motion`'s waits polling every WATCH_POLL for it."""
        self._on = True
        motion.watch(self.tick, WATCH_POLL)
        try:
            yield
        finally:
            self._on = False
            motion.watch(None)

    def started(self, action: Action, report: PerformanceReport) -> None:
        """The strike `action` (one arm's, or a chord's) began at its time; each note's blow is due at its
        onset. Nothing while not `reading`."""
        if not self._on:
            return
        assert action.times is not None and action.angles is not None
        for i in action.notes:
            side = report.notes[i].planned.side
            wrist = action.angles[:, action.names.index(side.prefix + "WristYaw")]
            deepest = wrist[int(np.argmax(np.abs(wrist - wrist[-1])))]  # it ends on the hover it began from
            self._strikes.setdefault(side, []).append(_Strike(
                action.time, action.time + float(action.times[-1]), report.notes[i].onset,
                1.0 if deepest > wrist[-1] else -1.0))

    def tick(self, now: float) -> None:
        """Read the wrists of the strikes running now."""
        for side, strikes in self._strikes.items():
            if strikes and strikes[-1].start <= now <= strikes[-1].end:
                strikes[-1].reads.append((now, float(self.robot.joint_positions((side.prefix + "WristYaw",))[0])))

    def lateness(self) -> dict[Side, float]:
        """How much later (s) than predicted each arm's strikes met the bar: the median over its strikes
        whose blow was seen (arms with too few are left out). The strikes are forgotten: the next ones are
        predicted with this taken in."""
        out = {}
        for side, strikes in self._strikes.items():
            shifts = [t - s.contact for s in strikes if (t := s.stopped()) is not None]
            shifts = [d for d in shifts if abs(d) <= MAX_SHIFT]
            if len(shifts) >= MIN_STRIKES:
                out[side] = float(np.median(shifts))
        self._strikes.clear()
        return out


__all__ = ["MAX_SHIFT", "MIN_FLICK", "MIN_STRIKES", "STOPPED", "WATCH_POLL", "WristWatch"]
