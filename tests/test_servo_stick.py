"""The stick kept clear of the bars beside the one struck, with a beater turned and tilted in the hand."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.kinematics import BarTarget
from nao_guide.core.nao_model import Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import ArmEstimate, geometry
from nao_guide.core.servo.geometry import REACHED, STICK_CLEARANCE, corrected_targets
from nao_guide.core.servo.stick import FAR, stick_clearance, stick_points, strike_clearance

LEFT, RIGHT = Side.LEFT, Side.RIGHT
TURNED = np.concatenate([np.radians([-0.6, 1.7, -1.6, -1.2, -0.9]), np.array([-21.1, -16.5, -22.8]) / 1000])
"""What the servo estimated of a left beater turned 8 and tilted 9 degrees in the hand (bench play trial 1,
seed 0): its stick lay on the lowest bar while the head waited over the fourth and fifth."""


def test_the_stick_runs_from_the_grip_to_the_estimated_head(table, instrument) -> None:  # type: ignore[no-untyped-def]
    estimate = ArmEstimate(LEFT, theta=TURNED)
    q = corrected_targets(ACCEPTED.nominal_pose(), instrument, {LEFT: estimate, RIGHT: None}, table)[3].q(LEFT)
    points = stick_points(estimate, q)
    direction = estimate.head(q) - points[0]
    for p in points[1:]:
        offset = p - points[0]
        assert np.linalg.norm(np.cross(offset, direction)) < 1e-9  # on the line from the grip to the head
    assert np.linalg.norm(estimate.head(q) - points[-1]) == pytest.approx(0.0125, abs=1e-6)  # to the head's surface


def test_a_turned_beater_is_lifted_clear_of_the_other_bars(table, instrument, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Without the check, the turned beater's stick would lie in the lowest bar over bars 3 and 4; with it,
    every bar's posture leaves the stick at least STICK_CLEARANCE over the other bars, waiting and at contact,
    with the estimated head where it was (the two spare joint motions lift the stick)."""
    T = ACCEPTED.nominal_pose()
    estimate = ArmEstimate(LEFT, theta=TURNED)
    estimates: dict[Side, ArmEstimate | None] = {LEFT: estimate, RIGHT: None}
    monkeypatch.setattr(geometry, "STICK_CLEARANCE", -1.0)
    plain = corrected_targets(T, instrument, estimates, table, lower_by=0.005)
    monkeypatch.undo()
    cleared = corrected_targets(T, instrument, estimates, table, lower_by=0.005)

    def gaps(targets: tuple[BarTarget, ...]) -> dict[int, float]:
        return {t.index: strike_clearance(estimate, t.strike(LEFT), T, instrument, t.index)
                for t in targets if LEFT in t.sides}

    before, after = gaps(plain), gaps(cleared)
    assert before[3] < 0 and before[4] < 0
    assert before.keys() == after.keys()
    for bar, gap in after.items():
        assert gap >= STICK_CLEARANCE, bar
        assert cleared[bar].solutions[LEFT].error <= REACHED
        np.testing.assert_allclose(estimate.head(cleared[bar].q(LEFT)), estimate.head(plain[bar].q(LEFT)), atol=5e-4)
        if before[bar] >= STICK_CLEARANCE:  # a posture already clear is left as it was
            np.testing.assert_array_equal(cleared[bar].q(LEFT), plain[bar].q(LEFT))


def test_a_beater_held_right_clears_the_bars_and_the_end_bars_have_none_beneath(table, instrument) -> None:  # type: ignore[no-untyped-def]
    T = ACCEPTED.nominal_pose()
    estimates: dict[Side, ArmEstimate | None] = {LEFT: ArmEstimate(LEFT), RIGHT: ArmEstimate(RIGHT)}
    targets = corrected_targets(T, instrument, estimates, table, lower_by=0.005)
    n = len(instrument.bars)
    for target in targets:
        for side in target.sides:
            gap = stick_clearance(ArmEstimate(side), target.q(side), T, instrument, target.index)
            assert gap >= STICK_CLEARANCE
            if target.index == (0 if side is LEFT else n - 1):
                assert gap == FAR  # the stick points away from the row
