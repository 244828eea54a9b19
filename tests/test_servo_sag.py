"""Joints that sit short of their commands under the arm's weight (the encoders see it, the model does not):
the servo learns the sag from every look and still converges in a few looks, and its targets hold."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import apply, inverse
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import ArmEstimate, ArmStatus, ServoStep, VisualServo, corrected_targets, playable_bars
from nao_guide.core.servo.sag import MAX_SAG, JointSag
from nao_guide.core.vision.beater import HeadSighting, sphere_features
from nao_guide.core.vision.calibration import nominal_calibration

CAMERA = T_torso_camera()
CALIBRATION = nominal_calibration()


def real_arm(side: Side, joints_deg: list[float], head_mm: list[float]) -> ArmEstimate:
    return ArmEstimate(side, np.concatenate([np.radians(joints_deg), np.array(head_mm) / 1000.0]))


REAL = {Side.LEFT: real_arm(Side.LEFT, [1.5, -1.0, 2.0, -2.5, 0.5], [4.0, 15.0, -5.0]),
        Side.RIGHT: real_arm(Side.RIGHT, [-1.2, 1.6, -1.0, 2.2, -0.8], [-3.0, -12.0, 6.0])}


def sag(side: Side, q: np.ndarray) -> np.ndarray:
    """A sag like the lab world's (and a NAO's): the shoulder most, more with the arm stretched out, a few
    tenths of a degree elsewhere."""
    s = side.sign
    return np.radians([0.9 * math.cos(q[0]) + 0.3, -0.4 * s * math.cos(q[1]), 0.15 * s, 0.4 * s, 0.2 * s])


def sighting(side: Side, held: np.ndarray) -> HeadSighting:
    head = REAL[side].held_head(held)
    features = sphere_features(apply(inverse(CAMERA), head), CALIBRATION)
    return HeadSighting(side, True, features[:2], features[:2], features[2], apply(inverse(CAMERA), head), head,
                        features, 0.9, 0.2)


def test_a_sagging_arm_converges_in_a_few_looks_and_its_targets_hold(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """With every joint sagging (its encoders reading it), each arm converges within three looks at its E
    bar, and every corrected target puts the real head, sagging there, within 2 mm of its hover point.
    (Rebasing each command on the angles read instead added the sag back at every look: 8 looks and 3 to
    5 mm off in the lab world.)"""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    step = servo.first()
    while isinstance(step, ServoStep):
        held = {s: c.q + sag(s, c.q) for s, c in step.commands.items()}
        step = servo.update(step, CAMERA, {s: sighting(s, q) for s, q in held.items()}, held)
    assert step.ok, step.messages
    for side in SIDES:
        assert step.reports[side].status is ArmStatus.OK
        assert step.reports[side].iterations <= 3
    targets = corrected_targets(T, instrument, step.estimates, table)
    for target in targets:
        for side in target.sides:
            if target.index in playable_bars(side, len(targets)):
                q = target.q(side)
                miss = np.linalg.norm(REAL[side].held_head(q + sag(side, q)) - target.hover)
                assert miss < 0.002, f"bar {target.index} ({side.value}): {miss * 1000:.1f} mm"


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=5, max_size=5), st.floats(-0.2, 0.2))
def test_the_sag_between_two_postures_seen_is_between_theirs(start: list[float], step: float) -> None:
    """A sag that changes smoothly is told between two postures seen within a tenth of the change, is
    that posture's own at a posture seen, and is zero before any look."""
    assert JointSag().at(np.zeros(5)) == pytest.approx(np.zeros(5))
    a = np.array(start)
    b = a + np.radians([3.0, 2.0, 0.0, 1.0, 0.0]) * (1 + step)

    def true(q: np.ndarray) -> np.ndarray:
        return np.radians(0.5 + 0.3 * np.sin(q))

    known = JointSag().with_look(a, a + true(a)).with_look(b, b + true(b))
    assert known.at(a) == pytest.approx(true(a), abs=math.radians(0.03))
    middle = (a + b) / 2
    low, high = np.minimum(true(a), true(b)), np.maximum(true(a), true(b))
    told = known.at(middle)
    slack = 0.1 * (high - low) + 1e-9
    assert np.all(told >= low - slack) and np.all(told <= high + slack)


def test_a_joint_held_back_says_nothing_of_the_sag() -> None:
    """A joint far from its command (resting on a stop), or held at one angle though commanded to two,
    is not sagging: such looks are left out, for that joint only."""
    q = np.radians([60.0, 10.0, -100.0, -40.0, 20.0])
    sag = np.radians([0.8, -0.3, 0.1, 0.4, 0.2])
    far = q.copy()
    far[2] -= MAX_SAG * 2  # commanded past a stop the joint sits at
    held = far + sag
    held[2] = q[2]
    known = JointSag().with_look(q, q + sag).with_look(far, held)
    assert known.at(far)[2] == pytest.approx(sag[2])
    assert known.at(far)[0] == pytest.approx(sag[0])
    stop = math.radians(-104.0)
    pinned = JointSag()
    for command in np.radians([-104.5, -105.0, -105.6]):
        c = q.copy()
        c[2] = command
        h = c + sag
        h[2] = stop
        pinned = pinned.with_look(c, h)
    assert pinned.at(q)[2] == 0.0
    assert pinned.at(q)[0] == pytest.approx(sag[0])
