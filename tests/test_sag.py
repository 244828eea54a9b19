"""The arms' sag, learnt from their encoders (core/kinematics/sag.py): what is learnt, where it holds, and
that a command for a posture makes the arm hold that posture."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.kinematics.sag import SagConfig, SagMap
from nao_guide.core.nao_model import Side

LEFT = Side.LEFT
POSTURE = np.radians([80.0, 30.0, -100.0, -70.0, 70.0])
SAG = np.radians([0.8, -0.4, 0.2, 0.4, 0.25])


def field(q: np.ndarray) -> np.ndarray:
    """A sag that changes with the posture as a loaded arm's does: the shoulder most, more held out."""
    return np.radians([0.3 + 0.6 * math.cos(q[0]), -0.4 * math.cos(q[1]), 0.15, 0.4, 0.25])


def test_nothing_learnt_nothing_taken_off() -> None:
    sag = SagMap()
    np.testing.assert_array_equal(sag.command(LEFT, POSTURE, 0.0), POSTURE)
    np.testing.assert_array_equal(sag.posture(LEFT, POSTURE, 0.0), POSTURE)


def test_a_still_arm_teaches_its_sag() -> None:
    sag = SagMap()
    assert sag.observe(LEFT, 1.0, POSTURE - SAG, POSTURE)
    np.testing.assert_allclose(sag.command(LEFT, POSTURE, 2.0), POSTURE - SAG, atol=1e-12)
    np.testing.assert_allclose(sag.posture(LEFT, POSTURE - SAG, 2.0), POSTURE, atol=1e-12)
    assert sag.samples(Side.RIGHT) == 0  # each arm its own
    np.testing.assert_array_equal(sag.command(Side.RIGHT, POSTURE, 2.0), POSTURE)


def test_a_held_arm_or_a_disabled_map_learns_nothing() -> None:
    """A joint degrees from its command is pressed on something or still moving, not sagging."""
    sag = SagMap()
    assert not sag.observe(LEFT, 1.0, POSTURE, POSTURE + np.radians([5.0, 0, 0, 0, 0]))
    assert not sag.observe(LEFT, 1.0, POSTURE, np.full(5, np.nan))
    assert sag.samples(LEFT) == 0
    off = SagMap(SagConfig(enabled=False))
    assert not off.observe(LEFT, 1.0, POSTURE - SAG, POSTURE)
    np.testing.assert_array_equal(off.command(LEFT, POSTURE, 2.0), POSTURE)


def test_between_postures_it_interpolates_beyond_them_the_nearest_holds() -> None:
    sag = SagMap()
    a, b = POSTURE, POSTURE + np.radians([20.0, 0, 0, 0, 0])
    sag.observe(LEFT, 0.0, a - field(a), a)
    sag.observe(LEFT, 0.0, b - field(b), b)
    np.testing.assert_allclose(sag.sag(LEFT, a, 0.0), field(a), atol=math.radians(0.01))
    np.testing.assert_allclose(sag.sag(LEFT, b, 0.0), field(b), atol=math.radians(0.01))
    middle = sag.sag(LEFT, 0.5 * (a + b), 0.0)
    np.testing.assert_allclose(middle, 0.5 * (field(a) + field(b)), atol=math.radians(0.01))
    far = POSTURE - np.radians([60.0, 0, 0, 0, 0])
    np.testing.assert_allclose(sag.sag(LEFT, far, 0.0), field(a), atol=math.radians(0.001))


def test_warming_motors_the_new_sag_wins() -> None:
    """The same posture, read again minutes later with softer motors: the recent reading counts most."""
    sag = SagMap(SagConfig(half_life=60.0))
    sag.observe(LEFT, 0.0, POSTURE - SAG, POSTURE)
    sag.observe(LEFT, 600.0, POSTURE - 2 * SAG, POSTURE)
    np.testing.assert_allclose(sag.sag(LEFT, POSTURE, 600.0), 2 * SAG, rtol=0.01)


def test_only_the_latest_samples_are_kept() -> None:
    sag = SagMap(SagConfig(max_samples=4))
    for i in range(10):
        sag.observe(LEFT, float(i), POSTURE - SAG, POSTURE)
    assert sag.samples(LEFT) == 4


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-20.0, 20.0), min_size=5, max_size=5))
def test_a_command_holds_its_posture(delta_deg: list[float]) -> None:
    """Learnt over the postures a song's bars need, the command for any posture among them makes the arm
    (command plus its real sag) hold that posture within 0.05 degrees (the sag itself is up to 0.9)."""
    sag = SagMap(SagConfig(max_samples=64))
    grid = [POSTURE + np.radians([d0, d1, 0.0, 0.0, 0.0]) for d0 in range(-30, 31, 10) for d1 in range(-30, 31, 10)]
    for q in grid:
        sag.observe(LEFT, 0.0, q - field(q), q)
    wanted = POSTURE + np.radians(delta_deg)
    command = sag.command(LEFT, wanted, 0.0)
    held = command + field(wanted)
    assert float(np.max(np.abs(held - wanted))) < math.radians(0.05)
    np.testing.assert_allclose(sag.posture(LEFT, command, 0.0), wanted, atol=math.radians(0.05))


def test_many_postures_at_once_as_each_alone() -> None:
    """A trajectory's keys are taken off in one call, each as it would be alone."""
    sag = SagMap()
    for d in (-10.0, 0.0, 10.0):
        q = POSTURE + np.radians([d, 0.0, 0.0, 0.0, 0.0])
        sag.observe(LEFT, 0.0, q - field(q), q)
    keys = np.array([POSTURE + np.radians([d, 0.0, 0.0, 0.0, 0.0]) for d in (-12.0, -3.0, 4.0, 15.0)])
    np.testing.assert_allclose(sag.command(LEFT, keys, 1.0), [sag.command(LEFT, k, 1.0) for k in keys])
