"""A beater creeping in the hand, blow by blow, followed from the wrists and taken off the wrist.

Each blow pushes the head up: the bar's reaction turns the stick a little about the grip (measured in the
lab world: a song's onsets drifted from 3 to 30 ms late over the fifty strikes of one arm's passage, its
last notes missed, and only the re-servo the misses called for brought the head back down). The servo's
estimate holds at its looks; after them the head rises by a share of a degree a strike. Every blow read
through the wrist (wrist.py) says how far below the bar's top the estimate had the head when the bar
stopped it; over the strikes since the arm's last servo that height sinks by the creep at each strike. A
straight line through those heights (least squares, once there are `CreepConfig.min_blows`) gives the
creep's rate, and every later command of that arm turns its WristYaw toward the bar by the creep expected
by then (`Motion.wrist_turn`, at most `CreepConfig.max_turn`): the head waits, and meets the bar, where the
estimate has it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import arm_model
from nao_guide.core.nao_model import BEATER_HEAD_RADIUS, Side
from nao_guide.core.servo import ArmEstimate
from nao_guide.performer.records import DEFAULT_CREEP, CreepConfig
from nao_guide.performer.wrist import StrikeRead, head_above

MIN_FIT = 4
"""Fewest points a line and its slope's spread are fitted to (np.polyfit's covariance needs more than 3)."""
FULL = 0.999
"""A turn this share of `max_turn` has reached it (the rounding of the clamp)."""


@dataclass
class Creep:
    """Each arm's creep: its rate (m a strike) and the strikes since its last servo."""

    config: CreepConfig = DEFAULT_CREEP
    rate: dict[Side, float] = field(default_factory=dict)
    since: dict[Side, float] = field(default_factory=dict)
    """When each arm was last servoed (robot time): its head was where the estimate has it then."""
    _heights: dict[tuple[Side, float], float | None] = field(default_factory=dict)
    """Each finished strike's height at its stop (by arm and start), as the estimate since the last servo has it."""

    def servoed(self, side: Side, now: float) -> None:
        """`side` was servoed at robot time `now`: its head is where the (new) estimate has it (its rate is
        kept: the hand and the beater are the same)."""
        self.since[side] = now
        self._heights = {k: h for k, h in self._heights.items() if k[0] is not side}

    def learn(self, side: Side, reads: list[StrikeRead], estimate: ArmEstimate, T_torso_instrument: np.ndarray,
              instrument: Instrument, now: float) -> float:
        """The rate (m a strike) from the blows among `reads` (the arm's strikes since its last servo, in
        order) that ended before `now`: minus the slope of the heights the estimate had the head at when
        each was stopped, against its number."""
        points = []
        for k, read in enumerate(reads):
            if read.end >= now:
                continue
            key = (side, read.start)
            if key not in self._heights:
                stopped = read.stopped()
                q = None if stopped is None else read.posture(stopped)
                self._heights[key] = None if q is None else head_above(estimate, q, T_torso_instrument, instrument,
                                                                        read.bar)
            height = self._heights[key]
            if height is not None:
                points.append((k, height))
        if len(points) >= max(self.config.min_blows, MIN_FIT):
            k, h = np.array(points).T
            if float(np.ptp(k)) > 0:
                fit, cov = np.polyfit(k, h, 1, cov=True)
                slope, spread = float(fit[0]), math.sqrt(max(float(cov[0, 0]), 0.0))
                # A fall the blows' scatter could make is no creep (a beater that does not creep is left alone).
                fall = -slope if -slope > self.config.significance * spread else 0.0
                self.rate[side] = float(np.clip(fall, 0.0, self.config.max_rate))
        return self.rate.get(side, 0.0)

    def turn(self, side: Side, strikes: int, reads: list[StrikeRead], estimate: ArmEstimate) -> float:
        """WristYaw turn (rad) that takes `strikes` strikes' creep off `side`'s head: toward the bar (the way
        its flicks turn), by the rise over the head's distance from the forearm axis."""
        rate = self.rate.get(side, 0.0)
        if rate <= 0.0 or not reads:
            return 0.0
        last = reads[-1]
        q = last.hover + estimate.joint_offsets
        radius = float(np.linalg.norm(estimate.head(last.hover) - arm_model(side).pose(q).grip))
        angle = min(rate * strikes / max(radius, BEATER_HEAD_RADIUS), self.config.max_turn)
        return last.sign * angle


def turns(creep: Creep, history: Mapping[Side, list[StrikeRead]], estimates: Mapping[Side, ArmEstimate],
          T_torso_instrument: np.ndarray, instrument: Instrument, now: float) -> dict[Side, float]:
    """Each servoed arm's WristYaw turn for its creep now, its rate learnt from the blows read so far."""
    out = {}
    for side, estimate in estimates.items():
        reads = [r for r in history.get(side, []) if r.start >= creep.since.get(side, -math.inf)]
        creep.learn(side, reads, estimate, T_torso_instrument, instrument, now)
        out[side] = creep.turn(side, len(reads), reads, estimate)
    return out


def crept_too_far(wrist_turn: Mapping[Side, float], config: CreepConfig = DEFAULT_CREEP) -> set[Side]:
    """The arms whose creep has used up the turn allowed: their aim is to be checked again (a servo)."""
    return {side for side, turn in wrist_turn.items() if abs(turn) >= config.max_turn * FULL}


__all__ = ["DEFAULT_CREEP", "FULL", "Creep", "CreepConfig", "crept_too_far", "turns"]
