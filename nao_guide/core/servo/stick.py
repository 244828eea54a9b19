"""How far the beater's stick passes above the bars it is not striking, as the servo's estimate has it.

The hand holds the stick at the grip point, on the forearm axis, so where the estimate puts the head also
says where the stick runs: from the grip to the head. A beater turned or tilted in the hand runs its stick
lower on one side than the model's; the thesis' level stick then lies across the bars beside the one
struck (bench play, a beater turned 8 and tilted 9 degrees: it rested on the lowest bar for seconds while
the head hovered three bars away, and the head could not get down to its own bar).
"""

from __future__ import annotations

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply, inverse
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import arm_model
from nao_guide.core.kinematics.strike import Strike
from nao_guide.core.servo.estimate import ArmEstimate

STICK_SAMPLES = 24
"""Points along the stick (grip to where it enters the head) checked against the bars."""
FAR = 1.0
"""Clearance reported where the stick passes over no other bar (m): as good as none in the way."""


def stick_points(estimate: ArmEstimate, q: np.ndarray) -> np.ndarray:
    """Points along the stick's axis (torso frame), from the grip to the head's surface, for command `q`."""
    grip = arm_model(estimate.side).pose(np.asarray(q, float) + estimate.joint_offsets).grip
    head = estimate.head(q)
    length = float(np.linalg.norm(head - grip))
    end = max(0.0, 1.0 - nm.BEATER_HEAD_RADIUS / length) if length > 0 else 0.0
    t = np.linspace(0.0, end, STICK_SAMPLES)[:, None]
    return np.asarray(grip + t * (head - grip))


def stick_clearance(estimate: ArmEstimate, q: np.ndarray, T_torso_instrument: np.ndarray,
                    instrument: Instrument, bar: int) -> float:
    """Least gap (m) between the stick's surface and the top of any bar but `bar`, for the arm commanded
    with `q` (negative: the stick would be in the bar); `FAR` where it passes over none of them."""
    points = apply(inverse(T_torso_instrument), stick_points(estimate, q))
    r = nm.BEATER_STICK_RADIUS
    best = FAR
    for b in instrument.bars:
        if b.index == bar:
            continue
        over = (np.abs(points[:, 0] - b.x) <= 0.5 * b.width + r) & (np.abs(points[:, 1]) <= 0.5 * b.length + r)
        if over.any():
            best = min(best, float(np.min(points[over, 2])) - r)
    return best


def contact_posture(estimate: ArmEstimate, strike: Strike, T_torso_instrument: np.ndarray) -> np.ndarray:
    """The strike's first commanded posture with the estimated head down on its bar's top (the bar stops
    the head there: the command's follow-through below it is never reached), or its deepest one."""
    heights = [float(apply(inverse(T_torso_instrument), estimate.head(q))[2]) for q in strike.angles]
    touching = [k for k, h in enumerate(heights) if h <= nm.BEATER_HEAD_RADIUS]
    return np.asarray(strike.angles[touching[0] if touching else int(np.argmin(heights))])


def strike_clearance(estimate: ArmEstimate, strike: Strike, T_torso_instrument: np.ndarray,
                     instrument: Instrument, bar: int) -> float:
    """The stick's least gap over the other bars while the arm waits over `bar` and when its head meets it."""
    return min(stick_clearance(estimate, strike.hover, T_torso_instrument, instrument, bar),
               stick_clearance(estimate, contact_posture(estimate, strike, T_torso_instrument),
                               T_torso_instrument, instrument, bar))


__all__ = ["FAR", "STICK_SAMPLES", "contact_posture", "stick_clearance", "stick_points", "strike_clearance"]
