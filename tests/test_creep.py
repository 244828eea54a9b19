"""A beater's creep in the hand, followed from the heights its blows were stopped at, taken off the wrist."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from nao_guide.core.frames import apply
from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics import arm_model, bar_targets
from nao_guide.core.nao_model import Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import ArmEstimate
from nao_guide.performer.creep import Creep, CreepConfig, crept_too_far, turns

LEFT, RIGHT = Side.LEFT, Side.RIGHT
BAR, RIGHT_BAR = 2, 9
STEP = math.radians(0.06)
"""Each blow stops the wrist this much farther toward the bar: the head rises a little each strike."""


def reads(count: int, step: float, side: Side = LEFT, start: float = 0.0, scatter: float = 0.0
          ) -> list[SimpleNamespace]:
    """Strikes at BAR (the left arm's) or RIGHT_BAR whose flicks were stopped `step` farther each (a creeping
    beater; `scatter`: each stop off by that much more, rad), read to the end. The left wrist flicks up toward
    the bar, the right one down."""
    bar = BAR if side is LEFT else RIGHT_BAR
    sign = 1.0 if side is LEFT else -1.0
    hover = bar_targets(ACCEPTED.nominal_pose(), load_instrument())[bar].q(side)
    out = []
    rng = np.random.default_rng(3)
    for k in range(count):
        stop = hover.copy()
        stop[4] += sign * (0.05 + k * step + rng.normal(0.0, scatter))

        def posture(at: float | None = None, stop: np.ndarray = stop) -> np.ndarray:
            return stop
        out.append(SimpleNamespace(start=start + k, end=start + k + 0.2, bar=bar, hover=hover, sign=sign,
                                   stopped=lambda: 0.1, posture=posture))
    return out


def heights(strikes: list[SimpleNamespace], estimate: ArmEstimate) -> np.ndarray:
    T = ACCEPTED.nominal_pose()
    top = apply(T, load_instrument().sweet_spot(BAR))
    return np.array([float(T[:3, 2] @ (estimate.head(r.posture()) - top)) - 0.0125 for r in strikes])


def test_the_creep_rate_is_the_fall_of_the_blows_heights_and_the_wrist_turns_it_off() -> None:
    estimate = ArmEstimate(LEFT)
    history = {LEFT: reads(20, STEP)}
    creep = Creep()
    turn = turns(creep, history, {LEFT: estimate}, ACCEPTED.nominal_pose(), load_instrument(), now=100.0)[LEFT]
    fall = -float(np.polyfit(np.arange(20), heights(history[LEFT], estimate), 1)[0])
    assert creep.rate[LEFT] == pytest.approx(fall) and fall > 0
    hover = history[LEFT][-1].hover
    radius = float(np.linalg.norm(estimate.head(hover) - arm_model(LEFT).pose(hover).grip))
    assert turn == pytest.approx(20 * fall / radius)  # toward the bar (the way the flicks turn), 20 strikes' worth
    assert turn == pytest.approx(20 * STEP, rel=0.15)  # ... about what the wrist went on turning


def test_too_few_blows_no_turn_a_servo_starts_the_count_again_and_the_turn_is_bounded() -> None:
    estimate = ArmEstimate(LEFT)
    T, instrument = ACCEPTED.nominal_pose(), load_instrument()
    creep = Creep(CreepConfig(min_blows=8))
    assert turns(creep, {LEFT: reads(7, STEP)}, {LEFT: estimate}, T, instrument, now=100.0)[LEFT] == 0.0
    assert turns(creep, {LEFT: reads(8, STEP)}, {LEFT: estimate}, T, instrument, now=3.0)[LEFT] == 0.0  # unfinished
    right = {RIGHT: ArmEstimate(RIGHT)}
    history = {RIGHT: reads(30, STEP, RIGHT)}
    full = turns(creep, history, right, T, instrument, now=100.0)[RIGHT]
    assert full < 0  # a wrist that flicks down turns down
    creep.servoed(RIGHT, 25.0)  # the servo saw the head where it is after 25 strikes: 5 since, at the rate learnt
    assert turns(creep, history, right, T, instrument, now=100.0)[RIGHT] == pytest.approx(full * 5 / 30)
    steep = Creep(CreepConfig(max_turn=math.radians(1.0)))
    capped = turns(steep, {LEFT: reads(40, 4 * STEP)}, {LEFT: estimate}, T, instrument, now=100.0)
    assert capped[LEFT] == pytest.approx(math.radians(1.0))
    assert crept_too_far(capped, steep.config) == {LEFT}
    assert crept_too_far({LEFT: math.radians(0.5)}, steep.config) == set()


def test_blows_that_only_scatter_are_no_creep_and_a_creep_shows_through_the_scatter() -> None:
    """Stops scattered by 0.4 degrees (about a millimetre at the head) with no trend: no turn; the same scatter
    over the creep's 0.06 degrees a strike: found, within a third."""
    estimate = ArmEstimate(LEFT)
    T, instrument = ACCEPTED.nominal_pose(), load_instrument()
    scatter = math.radians(0.4)
    for count in (8, 12, 20):
        still = turns(Creep(), {LEFT: reads(count, 0.0, scatter=scatter)}, {LEFT: estimate}, T, instrument, 100.0)
        assert still[LEFT] == 0.0, count
    creep = turns(Creep(), {LEFT: reads(40, STEP, scatter=scatter)}, {LEFT: estimate}, T, instrument, 100.0)
    assert creep[LEFT] == pytest.approx(40 * STEP, rel=0.35)
