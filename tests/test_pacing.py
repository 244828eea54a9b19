"""Pacing: when the next instruction is said. A move's first step is not a rest."""

from __future__ import annotations

import numpy as np

from nao_guide.core.frames import instrument_pose
from nao_guide.core.placement import ACCEPTED, Advisor
from nao_guide.guide.pacing import DEFAULT_GUIDE, Pacing

FAR = ACCEPTED.nominal_x + 0.05
"""Five centimetres too far: "closer" is the advice at every pose below."""


def _at(y_mm: float) -> np.ndarray:
    return instrument_pose(FAR, y_mm / 1000.0, ACCEPTED.nominal_height, 0.0)


def test_a_move_s_first_step_is_not_taken_for_a_rest_and_its_end_is() -> None:
    """Still at A, then at S (2 mm on: within the still limit) when the instruction is said; the visitor's move
    then starts with a 4.5 mm step, which ends 2.5 mm from A: still from A, moved from S. That look is a step,
    not a rest; half a second still there is one."""
    cfg, advisor, pacing = DEFAULT_GUIDE, Advisor(), Pacing()
    dt = cfg.look_interval
    t = 0.0
    for pose in (_at(0.0), _at(0.0)):  # A, still
        pacing.decide(advisor.advise(pose), pose, t, advisor, cfg)
        t += dt
    said = _at(2.0)
    advice = advisor.advise(said)
    assert pacing.decide(advice, said, t, advisor, cfg) is not None  # the first instruction
    pacing.said(advice, said, t, advisor, seconds=1.0)
    for _ in range(10):  # heard, not followed yet: nothing new
        t += dt
        assert pacing.decide(advisor.advise(said), said, t, advisor, cfg) is None
    step = _at(-2.5)
    t += dt
    assert pacing.decide(advisor.advise(step), step, t, advisor, cfg) is None  # moving
    keys = []
    while not keys:
        t += dt
        key = pacing.decide(advisor.advise(step), step, t, advisor, cfg)
        keys += [key] if key else []
    assert keys == ["advice.closer.more"]
