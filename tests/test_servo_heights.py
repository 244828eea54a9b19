"""What the wrists felt at each bar, and how late each arm's blows come, taken into the bar targets."""

from __future__ import annotations

import numpy as np
import pytest

from nao_guide.core.nao_model import Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import ArmEstimate, geometry
from nao_guide.core.servo.geometry import bar_height_errors, corrected_targets

LEFT, RIGHT = Side.LEFT, Side.RIGHT


def test_height_errors_between_and_beyond_the_bars_felt() -> None:
    errors = {(LEFT, 1): 0.002, (LEFT, 3): -0.002, (RIGHT, 8): 0.001}
    np.testing.assert_allclose(bar_height_errors(errors, LEFT, 6), [0.002, 0.002, 0.0, -0.002, -0.002, -0.002])
    np.testing.assert_allclose(bar_height_errors(errors, RIGHT, 12), np.full(12, 0.001))
    np.testing.assert_array_equal(bar_height_errors({}, LEFT, 4), np.zeros(4))


def test_a_head_felt_lower_waits_higher_and_a_late_wrist_holds_longer(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """Where the blows said the real head waits 2 mm lower than its estimate, the estimate's head is put
    2 mm higher (and the strike planned from where the real head is); an arm whose blows come 15 ms late
    holds each strike's bottom 15 ms longer."""
    T = ACCEPTED.nominal_pose()
    estimates: dict[Side, ArmEstimate | None] = {LEFT: ArmEstimate(LEFT), RIGHT: ArmEstimate(RIGHT)}
    plain = corrected_targets(T, instrument, estimates, table, lower_by=0.005)
    felt = corrected_targets(T, instrument, estimates, table, lower_by=0.005, height_errors={(LEFT, 2): 0.002},
                             lateness={LEFT: 0.015})
    normal = T[:3, 2]
    for bar in (0, 2, 4):
        rise = normal @ (ArmEstimate(LEFT).head(felt[bar].q(LEFT)) - ArmEstimate(LEFT).head(plain[bar].q(LEFT)))
        assert rise == pytest.approx(0.002, abs=1e-4)
        assert felt[bar].strike(LEFT).duration == pytest.approx(plain[bar].strike(LEFT).duration + 0.015, abs=0.006)
        assert felt[bar].strike(LEFT).depth == pytest.approx(plain[bar].strike(LEFT).depth, abs=1e-4)
    for bar in (7, 9):
        np.testing.assert_allclose(felt[bar].q(RIGHT), plain[bar].q(RIGHT))
        assert felt[bar].strike(RIGHT).duration == plain[bar].strike(RIGHT).duration


def test_a_hover_out_of_reach_waits_higher_and_still_strikes(table, instrument, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Placed 2 cm farther and 1 cm lower than the nominal pose, the middle bars' hover lowered by 12 mm is out
    of either arm's reach; the arms then wait higher over them (HOVER_RAISES), no higher than the hover point
    itself, and strike from there."""
    T = ACCEPTED.nominal_pose().copy()
    T[0, 3] += 0.02
    T[2, 3] -= 0.01
    estimates: dict[Side, ArmEstimate | None] = dict.fromkeys((LEFT, RIGHT))
    monkeypatch.setattr(geometry, "HOVER_RAISES", (0.0,))
    low = corrected_targets(T, instrument, estimates, table, lower_by=0.012)
    assert [t.index for t in low if not t.sides] == [5, 6]
    monkeypatch.undo()
    raised = corrected_targets(T, instrument, estimates, table, lower_by=0.012)
    assert all(t.sides for t in raised)
    normal = T[:3, 2]
    for bar in (5, 6):
        target = raised[bar]
        head = ArmEstimate(target.side).head(target.q())
        height = normal @ (head - target.surface)
        assert instrument.hover_height - 0.012 < height <= instrument.hover_height + 1e-4
        assert target.strike().depth > 0.0
