"""Joints that sit short of their commands under the arm's weight (the encoders see it, the model does not):
the servo still converges in a few looks."""

from __future__ import annotations

import math

import numpy as np

from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import apply, inverse
from nao_guide.core.kinematics.sag import SagMap
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import ArmEstimate, ArmStatus, ServoStep, VisualServo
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
    head = REAL[side].head(held)
    features = sphere_features(apply(inverse(CAMERA), head), CALIBRATION)
    return HeadSighting(side, True, features[:2], features[:2], features[2], apply(inverse(CAMERA), head), head,
                        features, 0.9, 0.2)


def test_a_sagging_arm_converges_in_a_few_looks(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """With every joint sagging (its encoders reading it) and the sag read taken off the commands sent, as the
    performer's motion does (SagMap: nothing is known of it before the first look), each arm converges
    in two looks at its E bar, its real head within 2.5 mm of the hover point. (A step from the
    command rather than the angles held fell short by the first look's sag, 7 to 10 mm in the lab world.)"""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    sags = SagMap()
    step = servo.first()
    last: dict[Side, np.ndarray] = {}
    now = 0.0
    while isinstance(step, ServoStep):
        sent = {s: sags.command(s, c.q, now) for s, c in step.commands.items()}
        held = {s: q + sag(s, q) for s, q in sent.items()}
        for s in held:
            sags.observe(s, now, sent[s], held[s])
        if step.phase == "servo":
            last.update(held)
        step = servo.update(step, CAMERA, {s: sighting(s, q) for s, q in held.items()}, held)
        now += 1.0
    assert step.ok, step.messages
    for side in SIDES:
        assert step.reports[side].status is ArmStatus.OK
        assert step.reports[side].iterations <= 2  # from the command: 3
        hover = apply(T, instrument.hover_point(servo.points[side]))
        assert np.linalg.norm(REAL[side].head(last[side]) - hover) < 0.0025
