"""A re-servo that does not see a head it played with keeps the arm's aim; one that finds the beater wrong
does not."""

from __future__ import annotations

import math

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.servo import ArmEstimate, ArmReport, ArmStatus, ServoMessage, ServoResult
from nao_guide.performer.servoing import kept_aim

LEFT, RIGHT = Side.LEFT, Side.RIGHT


def test_a_head_not_seen_again_keeps_its_aim_and_a_wrong_grip_does_not() -> None:
    played = {LEFT: ArmEstimate(LEFT, theta=np.full(8, 0.01)), RIGHT: ArmEstimate(RIGHT, theta=np.full(8, 0.02))}
    result = ServoResult({LEFT: ArmEstimate(LEFT), RIGHT: ArmEstimate(RIGHT)}, {
        LEFT: ArmReport(ArmStatus.NOT_SEEN, 4, math.nan, ServoMessage("not_seen", LEFT)),
        RIGHT: ArmReport(ArmStatus.REGRIP, 3, 2.0, ServoMessage("regrip", RIGHT, "too_far_out", 30.0)),
    })
    kept = kept_aim(result, played)
    assert kept.reports[LEFT].status is ArmStatus.NOT_CONVERGED
    assert kept.reports[LEFT].message == ServoMessage("not_over_bar", LEFT)
    assert kept.usable()[LEFT] is played[LEFT]
    assert kept.reports[RIGHT] == result.reports[RIGHT] and not kept.ok  # the wrong grip is still asked for
    first = kept_aim(result, {})  # a first servo has no aim to keep
    assert first.reports == result.reports
