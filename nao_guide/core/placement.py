"""Where the robot accepts the instrument: the region every bar is reachable in and every key-point visible.

The thesis accepted an instrument centre 150-175 mm in front of the torso. With NAO's bottom camera at
zero head angles (DESIGN.md section 4) an instrument that close cannot show all four key-points: its near
corners fall below and beside the image. We keep the thesis' 25 mm depth, its 10 mm sideways and 5 degree
tolerances, and move the window out to 190-215 mm with the bars' top 20 mm below the torso origin: the widest
such window where the key-points and both hovering beater heads stay in view and every bar is within reach
(checked by tests/test_scene.py and the kinematics' reach table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from nao_guide.core.frames import instrument_pose, planar_yaw


@dataclass(frozen=True)
class RegionMargin:
    """How far beyond the accepted region a pose may be seen and still be played, if every bar is in reach."""

    distance: float = 0.008
    """Metres, along x, y and in height: the camera's mount and head-joint errors bias a lab robot's
    estimate by 2-9 mm (bench vision)."""
    yaw: float = math.radians(3.0)
    """Radians: a worn robot's head joints (up to 1.5 degrees) and the camera's mount (up to 1.5) turn what
    it sees by up to 3 degrees (bench play lab trial 11, seed 0, a worn robot: a placement turned 4.5
    degrees seen at 7.6, and refused at a margin of 2)."""


NEAR_MARGIN = RegionMargin()
TABLE_JUDGED_WITHIN = RegionMargin(0.05, math.radians(15.0))
"""The table's height is judged only from a pose this near the region: seen from farther (a visitor's first
put-down, 26-36 cm away) the camera's unknown mount and head errors tilt the estimate by centimetres (demo
visit 39, seed 0: "the table is 2 cm too high" at the first look)."""
EXACT = RegionMargin(0.0, 0.0)
"""The region itself."""


@dataclass(frozen=True)
class AcceptedRegion:
    """Instrument-centre tolerances in the torso frame, metres and radians."""

    x_min: float = 0.190
    x_max: float = 0.215
    y_tolerance: float = 0.010
    yaw_tolerance: float = math.radians(5.0)
    nominal_height: float = -0.020
    """Bars' top surface (torso z) on a table of the right height."""
    height_tolerance: float = 0.020
    """Heights the kinematics covers around the nominal one (a different table)."""

    @property
    def nominal_x(self) -> float:
        return (self.x_min + self.x_max) / 2

    def nominal_pose(self) -> np.ndarray:
        return instrument_pose(self.nominal_x, 0.0, self.nominal_height, 0.0)

    def contains(self, T_torso_instrument: np.ndarray) -> bool:
        return self._within(T_torso_instrument, EXACT)

    def near(self, T_torso_instrument: np.ndarray, margin: RegionMargin = NEAR_MARGIN) -> bool:
        """Whether a pose is in the region grown by `margin` on every side: a pose seen
        just outside may be inside (the camera's pose on the head is only known to a few millimetres), and
        the robot plays there if every bar is within reach (the caller checks that)."""
        return self._within(T_torso_instrument, margin)

    def _within(self, T_torso_instrument: np.ndarray, m: RegionMargin) -> bool:
        x, y, z = T_torso_instrument[:3, 3]
        return bool(
            self.x_min - m.distance <= x <= self.x_max + m.distance
            and abs(y) <= self.y_tolerance + m.distance
            and abs(planar_yaw(T_torso_instrument)) <= self.yaw_tolerance + m.yaw
            and abs(z - self.nominal_height) <= self.height_tolerance + m.distance
        )

    def corners(self) -> list[np.ndarray]:
        """The eight extreme placements (x, y, yaw) at the nominal height."""
        return [
            instrument_pose(x, y, self.nominal_height, yaw)
            for x in (self.x_min, self.x_max)
            for y in (-self.y_tolerance, self.y_tolerance)
            for yaw in (-self.yaw_tolerance, self.yaw_tolerance)
        ]


ACCEPTED = AcceptedRegion()


# --- advice: one instruction at a time ---------------------------------------------------------------------
#
# Sides are named from the ROBOT's point of view, always: the person stands across the table facing the
# robot, so the robot's left is their right. Prompts say "to my left" (the robot speaking), never "left"
# alone. Turns are named as seen from above, which is the same for the person and the robot: "clockwise"
# lowers the instrument's yaw (yaw is + counter-clockwise seen from above, DESIGN.md section 3).


class AdviceKind(StrEnum):
    NOT_SEEN = "not_seen"
    """No estimate at all: put it right in front of me."""
    CLOSER = "closer"
    """Toward the robot (torso -x)."""
    FARTHER = "farther"
    """Away from the robot (torso +x)."""
    LEFT = "left"
    """To the robot's left (torso +y): the person's right."""
    RIGHT = "right"
    """To the robot's right (torso -y): the person's left."""
    CLOCKWISE = "clockwise"
    """Turn it clockwise seen from above (yaw decreases)."""
    ANTICLOCKWISE = "anticlockwise"
    """Turn it anticlockwise seen from above (yaw increases)."""
    GOOD = "good"
    """In the region: stop moving it."""
    TABLE_HIGH = "table_high"
    """The bars are higher than the arms can play, wherever it is slid: the table must be lower."""
    TABLE_LOW = "table_low"
    """The bars are lower than the arms can play: the table must be higher."""


MOVES = (AdviceKind.CLOSER, AdviceKind.FARTHER, AdviceKind.LEFT, AdviceKind.RIGHT)
TURNS = (AdviceKind.CLOCKWISE, AdviceKind.ANTICLOCKWISE)


@dataclass(frozen=True)
class Advice:
    """One instruction for the person moving the instrument. Plain words are rendered elsewhere
    (nao_guide/prompts.py); this carries what to do and how much."""

    kind: AdviceKind
    amount: float = 0.0
    """Centimetres for a move, degrees for a turn, 0 otherwise; already rounded to what people can do."""
    rough: bool = False
    """The pose it comes from is only a rough estimate (the instrument is partly out of view, or seen by its
    bars' colours only) ..."""
    by_colours: bool = False
    """... seen whole by its bars' colours, too far or turned for the key-frames (not "partly seen")."""
    also: Advice | None = None
    """A second move said in the same sentence ("... to my right and nine centimetres closer to me"): while
    two axes are both outside the region, one instruction fixes both."""

    @property
    def unit(self) -> str:
        return "cm" if self.kind in MOVES else "deg" if self.kind in TURNS else ""

    @property
    def axis(self) -> str:
        """"x", "y", "yaw" or "" (not a move)."""
        if self.kind in (AdviceKind.CLOSER, AdviceKind.FARTHER):
            return "x"
        if self.kind in (AdviceKind.LEFT, AdviceKind.RIGHT):
            return "y"
        return "yaw" if self.kind in TURNS else ""

    def motion(self) -> tuple[float, float, float]:
        """What following it exactly does to the instrument centre in the torso frame: (dx m, dy m, dyaw rad),
        the second move's included."""
        own = self.own_motion()
        if self.also is None:
            return own
        other = self.also.motion()
        return (own[0] + other[0], own[1] + other[1], own[2] + other[2])

    def parts(self) -> list[Advice]:
        """This move and the ones said with it, in the order they are said."""
        return [self] + (self.also.parts() if self.also is not None else [])

    def own_motion(self) -> tuple[float, float, float]:
        """`motion` without the second move."""
        cm = self.amount / 100.0
        return {
            AdviceKind.CLOSER: (-cm, 0.0, 0.0),
            AdviceKind.FARTHER: (cm, 0.0, 0.0),
            AdviceKind.LEFT: (0.0, cm, 0.0),
            AdviceKind.RIGHT: (0.0, -cm, 0.0),
            AdviceKind.CLOCKWISE: (0.0, 0.0, -math.radians(self.amount)),
            AdviceKind.ANTICLOCKWISE: (0.0, 0.0, math.radians(self.amount)),
        }.get(self.kind, (0.0, 0.0, 0.0))

    def describe(self) -> str:
        """A short label for logs and the preview's arrow ("closer 3 cm")."""
        if not self.unit:
            return self.kind.value
        unit = "cm" if self.unit == "cm" else "°"
        own = f"{self.kind.value} {self.amount:g} {unit}".replace(" °", "°")
        return own if self.also is None else f"{own} + {self.also.describe()}"


@dataclass(frozen=True)
class AdviceConfig:
    """How advice is chosen. Metres and radians."""

    inner_x: float = 0.011
    """"Good" is first said only inside this half-width around the region's middle distance (the region's
    half-width is 12.5 mm)..."""
    inner_y: float = 0.0085
    """... this far to the side (region: 10 mm)..."""
    inner_yaw: float = math.radians(4.5)
    """... and turned at most this much (region: 5 degrees). Once good, it stays good anywhere in the region
    (hysteresis): a small nudge does not bring the instructions back."""
    order: tuple[str, ...] = ("y", "yaw", "x")
    """Axes in the order they are fixed: sideways first (far out to the side, the instrument leaves the view
    when brought closer), then the turn, then the distance."""
    fine_turn_deg: float = 5.0
    """Turns are asked for in steps of this many degrees ("a little")..."""
    coarse_step_cm: float = 5.0
    """... moves in whole centimetres up to `whole_cm_below`, in steps of this beyond..."""
    whole_cm_below: float = 20.0
    """... (a step rounds by up to half of itself: on top of the visitor's own error, more to put right)."""
    closer_at_most_cm: float = 15.0
    """A move toward the robot asks for at most this much at a time: asked for more, the visitor's own error
    (a fifth of the amount) can slide it past the region, under the robot's chin and out of every view
    (demo visit 21: twenty-five centimetres asked after a move the wrong way, lost, 20 s to find it again);
    asked for this much, it lands in view and the rest is one short instruction, which a move that long
    needed anyway."""
    combine: bool = True
    """While another axis is outside the region too, say its move in the same sentence (`Advice.also`): a
    visitor's first put-down is off on two or three axes, one at a time took five to eleven instructions..."""
    most_in_one: int = 3
    """... at most this many moves in one sentence (every axis: two left the third for an instruction of its
    own, about eight seconds of a visit)."""


DEFAULT_ADVICE = AdviceConfig()


def _round_cm(error_m: float, step_cm: float, whole_below: float = 10.0) -> float:
    cm = abs(error_m) * 100.0
    amount = float(round(cm)) if cm < whole_below else step_cm * round(cm / step_cm)
    return max(1.0, amount)


def _round_deg(error_rad: float, step_deg: float) -> float:
    return max(step_deg, step_deg * round(abs(math.degrees(error_rad)) / step_deg))


class Advisor:
    """Chooses the next instruction from a pose estimate; keeps the little state that stops it flip-flopping.

        advisor = Advisor()
        advice = advisor.advise(T_torso_instrument_or_None, rough=False)

    Rules (tested with hypothesis in tests/test_placement_advice.py):
    - one axis at a time, in `order`; the axis being fixed stays the one asked about until it is inside the
      inner tolerance, so the person is not sent back and forth between two instructions; while another axis
      is outside the region too, its move is said in the same sentence (`combine`);
    - the amount is the error on that axis, rounded to what people can do, never more than twice the error
      (following any advice exactly never leads away from the middle of the region);
    - "good" needs every axis inside the inner tolerance; once good, anywhere in the region stays good.
    """

    def __init__(self, region: AcceptedRegion = ACCEPTED, config: AdviceConfig = DEFAULT_ADVICE) -> None:
        self.region = region
        self.config = config
        self.good = False
        self.axis: str | None = None

    def reset(self) -> None:
        self.good = False
        self.axis = None

    def errors(self, T_torso_instrument: np.ndarray) -> dict[str, float]:
        """Signed error from the middle of the region on each axis (m, m, rad)."""
        x, y, _ = T_torso_instrument[:3, 3]
        return {"x": float(x) - self.region.nominal_x, "y": float(y), "yaw": planar_yaw(T_torso_instrument)}

    def _inner(self, axis: str) -> float:
        c = self.config
        return {"x": c.inner_x, "y": c.inner_y, "yaw": c.inner_yaw}[axis]

    def _outer(self, axis: str) -> float:
        r = self.region
        return {"x": (r.x_max - r.x_min) / 2, "y": r.y_tolerance, "yaw": r.yaw_tolerance}[axis]

    def advise(self, T_torso_instrument: np.ndarray | None, rough: bool = False, by_colours: bool = False) -> Advice:
        if T_torso_instrument is None:
            self.good = False
            self.axis = None
            return Advice(AdviceKind.NOT_SEEN)
        height = float(T_torso_instrument[2, 3]) - self.region.nominal_height
        level = T_torso_instrument.copy()
        level[2, 3] = self.region.nominal_height  # how near it stands on the table, whatever its height
        judged = not rough and self.region.near(level, TABLE_JUDGED_WITHIN)
        if judged and abs(height) > self.region.height_tolerance:  # sliding it will not help
            self.good = False
            self.axis = None
            return Advice(AdviceKind.TABLE_HIGH if height > 0 else AdviceKind.TABLE_LOW,
                          _round_cm(abs(height), self.config.coarse_step_cm))
        err = self.errors(T_torso_instrument)
        if self.good and not rough and self.region.contains(T_torso_instrument):
            return Advice(AdviceKind.GOOD)
        self.good = False
        if self.axis is not None and abs(err[self.axis]) <= self._inner(self.axis):
            self.axis = None
        if self.axis is None:
            order = self.config.order
            outside = [a for a in order if abs(err[a]) > self._outer(a)]
            off_middle = [a for a in order if abs(err[a]) > self._inner(a)]
            pending = outside or off_middle
            if not pending:
                if rough:  # a rough estimate never says good: ask the same way as "not seen" would
                    return Advice(AdviceKind.NOT_SEEN, rough=True)
                self.good = True
                return Advice(AdviceKind.GOOD)
            self.axis = pending[0]
        advice = self._instruction(self.axis, err[self.axis], rough, by_colours and rough)
        partly = rough and not by_colours  # a pose half out of view is too rough to ask two things of
        others = [a for a in self.config.order if a != self.axis and abs(err[a]) > self._outer(a)]
        if not self.config.combine or partly:
            return advice
        chain: Advice | None = None
        for axis in reversed(others[:self.config.most_in_one - 1]):
            chain = replace(self._instruction(axis, err[axis], rough, by_colours and rough), also=chain)
        return replace(advice, also=chain)

    def _instruction(self, axis: str, error: float, rough: bool, by_colours: bool) -> Advice:
        c = self.config
        if axis == "x":
            kind = AdviceKind.CLOSER if error > 0 else AdviceKind.FARTHER
            amount = _round_cm(error, c.coarse_step_cm, c.whole_cm_below)
            if kind is AdviceKind.CLOSER:
                amount = min(amount, c.closer_at_most_cm)
            return Advice(kind, amount, rough, by_colours)
        if axis == "y":
            kind = AdviceKind.RIGHT if error > 0 else AdviceKind.LEFT
            return Advice(kind, _round_cm(error, c.coarse_step_cm, c.whole_cm_below), rough, by_colours)
        kind = AdviceKind.CLOCKWISE if error > 0 else AdviceKind.ANTICLOCKWISE
        return Advice(kind, _round_deg(error, c.fine_turn_deg), rough, by_colours)


def advise(T_torso_instrument: np.ndarray | None, region: AcceptedRegion = ACCEPTED) -> Advice:
    """The advice for one pose with no history (a fresh Advisor)."""
    return Advisor(region).advise(T_torso_instrument)
