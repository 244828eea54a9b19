"""How fast an arm can go from one strike to the next, and which arms reach which bar.

An `ArmTiming` gives, per arm and bar, the strike's expected contact delay and duration, the move between
two bars' hover postures, and a settling time; `min_interval` adds them up into the shortest time between
two strikes of one arm. `TargetTiming` (`timing_from_targets`) takes them from the kinematics' bar targets
for a pose; `nominal_arms_and_timing` does that once for the middle of the accepted placement region;
`BarTiming` (`bar_timing`) is a pose-free bound that holds anywhere in that region.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

from nao_guide.core import nao_model as nm
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.nao_model import Side

if TYPE_CHECKING:
    from nao_guide.core.kinematics.strike import Strike as StrikeMotion
    from nao_guide.core.kinematics.targets import BarTarget

ArmMap = Mapping[int, Sequence[Side]]
"""Bar index -> the arms that can strike it, the preferred one first."""


class ArmTiming(Protocol):
    """How long an arm needs: everything in seconds."""

    @property
    def settle(self) -> float:
        """After a move or a strike, before the next strike starts."""
        ...

    def contact_delay(self, side: Side, bar: int) -> float:
        """From starting a strike at a bar's hover to the beater touching the bar."""
        ...

    def strike_duration(self, side: Side, bar: int) -> float:
        """From starting a strike to the command being back at hover."""
        ...

    def move_time(self, side: Side, start: int, goal: int) -> float:
        """Moving the beater head from one bar's hover to another's (0 for the same bar)."""
        ...


def min_interval(timing: ArmTiming, side: Side, start: int, goal: int) -> float:
    """Shortest time from one contact of `side` on bar `start` to its next contact on bar `goal`: the rest
    of the strike, the move (if any), settling, and the next strike up to its contact."""
    tail = timing.strike_duration(side, start) - timing.contact_delay(side, start)
    return tail + timing.move_time(side, start, goal) + timing.settle + timing.contact_delay(side, goal)


@dataclass(frozen=True)
class BarTiming:
    """Timing from the bars' positions alone (no pose, no robot): conservative figures for anywhere in the
    accepted placement region.

    Measured with the kinematics (WristYaw strike with its servo model) at the nominal placement and the
    eight corners of the accepted region: contact 25.4 ms after a strike starts, back at hover after
    75.4 ms (the rebound overshoots hover and comes back down, strike.py: 65.4 ms before); a move between
    two bars' hover postures at full joint speed takes at most 76 ms to the next bar, 86 ms to the one
    after and 123 ms across eight bars: under 72 ms + 0.35 s per metre."""

    bar_x: tuple[float, ...]
    """Each bar's position along the instrument, m."""
    contact: float = 0.026
    strike: float = 0.076
    settle: float = 0.030
    """After a move or a strike, before the next strike starts: the servos catching up with the command."""
    move_base: float = 0.072
    move_per_metre: float = 0.35
    speed_fraction: float = 0.6
    """Share of the joints' top speed moves between bars may use."""

    def contact_delay(self, side: Side, bar: int) -> float:
        return self.contact

    def strike_duration(self, side: Side, bar: int) -> float:
        return self.strike

    def move_time(self, side: Side, start: int, goal: int) -> float:
        if start == goal:
            return 0.0
        distance = abs(self.bar_x[start] - self.bar_x[goal])
        return (self.move_base + self.move_per_metre * distance) / self.speed_fraction


def bar_timing(instrument: Instrument | None = None, **overrides: float) -> BarTiming:
    """`BarTiming` for an instrument's bars (default: the shipped metallophone)."""
    instrument = instrument or load_instrument()
    return BarTiming(bar_x=tuple(b.x for b in instrument.bars), **overrides)


@dataclass(frozen=True)
class TargetTiming:
    """Timing from the bar targets of an actual pose: each arm's own strike at each bar, and moves timed
    from the hover postures at `speed_fraction` of the joints' top speed."""

    targets: tuple[BarTarget, ...]
    settle: float = 0.030
    speed_fraction: float = 0.6
    _moves: dict[tuple[Side, int, int], float] = field(default_factory=dict, compare=False, repr=False)

    def _strike(self, side: Side, bar: int) -> StrikeMotion:
        target = self.targets[bar]
        if side not in target.strikes:
            raise ValueError(f"the {side.value} arm cannot play bar {bar + 1} ({target.note})")
        return target.strike(side)

    def contact_delay(self, side: Side, bar: int) -> float:
        return float(self._strike(side, bar).contact_time)

    def strike_duration(self, side: Side, bar: int) -> float:
        return float(self._strike(side, bar).duration)

    def move_time(self, side: Side, start: int, goal: int) -> float:
        if start == goal:
            return 0.0
        key = (side, start, goal)
        if key not in self._moves:
            names = nm.arm_joint_names(side)
            full = nm.min_duration(names, self.targets[start].q(side), self.targets[goal].q(side))
            self._moves[key] = full / self.speed_fraction
        return self._moves[key]


def timing_from_targets(targets: Sequence[BarTarget], settle: float = 0.030, speed_fraction: float = 0.6
                        ) -> TargetTiming:
    return TargetTiming(tuple(targets), settle, speed_fraction)


def own_side_arms(instrument: Instrument | None = None) -> dict[int, tuple[Side, ...]]:
    """Each bar played by the arm of its own side only (left half left): the split the kinematics reaches
    everywhere in the accepted region (which middle bars both arms reach depends on the pose)."""
    from nao_guide.core.kinematics.arms import default_side

    instrument = instrument or load_instrument()
    n = len(instrument.bars)
    return {b.index: (default_side(b.index, n),) for b in instrument.bars}


def arms_from_targets(targets: Sequence[BarTarget]) -> dict[int, tuple[Side, ...]]:
    """The arms that reach each bar at this pose, the bar's own side first."""
    return {t.index: tuple(t.sides) for t in targets}


_NOMINAL: dict[tuple[str, str], tuple[dict[int, tuple[Side, ...]], TargetTiming]] = {}
_NOMINAL_LOCK = threading.Lock()


def nominal_arms_and_timing(instrument: Instrument | None = None
                            ) -> tuple[dict[int, tuple[Side, ...]], TargetTiming]:
    """Arms and timing with the instrument at the nominal placement (the middle of the accepted region):
    what to expect before the robot has seen where it stands. Solved with the kinematics once per
    instrument file (about half a second) and kept."""
    from nao_guide.core.kinematics.targets import bar_targets
    from nao_guide.core.placement import ACCEPTED

    instrument = instrument or load_instrument()
    key = (str(instrument.source), instrument.name)
    with _NOMINAL_LOCK:
        if key not in _NOMINAL:
            targets = bar_targets(ACCEPTED.nominal_pose(), instrument)
            _NOMINAL[key] = (arms_from_targets(targets), timing_from_targets(targets))
        return _NOMINAL[key]


def with_defaults(instrument: Instrument, arms: ArmMap | None, timing: ArmTiming | None) -> tuple[ArmMap, ArmTiming]:
    """The arms and timing given, the nominal placement's for those not given."""
    if arms is not None and timing is not None:
        return arms, timing
    nominal_arms, nominal_timing = nominal_arms_and_timing(instrument)
    return (arms if arms is not None else nominal_arms), (timing if timing is not None else nominal_timing)


__all__ = ["ArmMap", "ArmTiming", "BarTiming", "TargetTiming", "arms_from_targets", "bar_timing", "min_interval",
           "nominal_arms_and_timing", "own_side_arms", "timing_from_targets", "with_defaults"]
