"""Placement advice (core/placement.py): one instruction at a time, never leading away, stable "good"."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.placement import ACCEPTED, DEFAULT_ADVICE, MOVES, TURNS, Advice, AdviceKind, Advisor, advise

Z = ACCEPTED.nominal_height

xs = st.floats(0.12, 0.40)
ys = st.floats(-0.15, 0.15)
yaws = st.floats(-math.radians(40), math.radians(40))


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    return instrument_pose(x, y, Z, yaw)


def _apply(T: np.ndarray, advice: Advice) -> np.ndarray:
    dx, dy, dyaw = advice.motion()
    return _pose(T[0, 3] + dx, T[1, 3] + dy, planar_yaw(T) + dyaw)


def _errors(T: np.ndarray) -> tuple[float, float, float]:
    return (abs(T[0, 3] - ACCEPTED.nominal_x), abs(T[1, 3]), abs(planar_yaw(T)))


@given(xs, ys, yaws)
@settings(max_examples=300, deadline=None)
def test_following_any_advice_exactly_never_leads_away(x: float, y: float, yaw: float) -> None:
    T = _pose(x, y, yaw)
    advice = advise(T)
    after = _apply(T, advice)
    before_e, after_e = _errors(T), _errors(after)
    if advice.kind is AdviceKind.GOOD:
        assert ACCEPTED.contains(T)
        return
    moved = {("x", "y", "yaw").index(a.axis) for a in advice.parts()}
    assert len(moved) == len(advice.parts()) <= DEFAULT_ADVICE.most_in_one  # each axis once
    for axis in moved:
        assert after_e[axis] < before_e[axis], (advice, before_e, after_e)
    for other in set(range(3)) - moved:  # an axis not in the instruction is left alone
        assert math.isclose(after_e[other], before_e[other], abs_tol=1e-9)


@given(xs, ys, yaws)
@settings(max_examples=200, deadline=None)
def test_a_further_move_is_said_only_while_its_axis_is_outside_the_region(x: float, y: float, yaw: float) -> None:
    T = _pose(x, y, yaw)
    advice = Advisor().advise(T)
    region = {"x": (ACCEPTED.x_max - ACCEPTED.x_min) / 2, "y": ACCEPTED.y_tolerance, "yaw": ACCEPTED.yaw_tolerance}
    error = dict(zip(("x", "y", "yaw"), _errors(T), strict=True))
    if advice.axis:  # every other axis outside the region is in the same sentence, and only those
        assert {a.axis for a in advice.parts()[1:]} == {a for a in error if a != advice.axis and error[a] > region[a]}


def test_two_moves_an_instruction_when_configured_so() -> None:
    T = _pose(0.30, -0.08, math.radians(18))
    assert len(Advisor().advise(T).parts()) == 3
    two = Advisor(config=replace(DEFAULT_ADVICE, most_in_one=2)).advise(T)
    assert [a.axis for a in two.parts()] == ["y", "yaw"]


def test_the_table_is_judged_only_near_the_region() -> None:
    """Far off, the height estimate is centimetres out (the camera's mount and head errors grow with the
    distance): a high-looking pose there is guided closer; near the region the table is said to be too high."""
    high = ACCEPTED.nominal_height + ACCEPTED.height_tolerance + 0.005
    far = instrument_pose(0.32, 0.0, high, 0.0)
    assert Advisor().advise(far).kind is AdviceKind.CLOSER
    near = instrument_pose(ACCEPTED.nominal_x, 0.0, high, 0.0)
    assert Advisor().advise(near).kind is AdviceKind.TABLE_HIGH


@given(xs, ys, yaws)
@settings(max_examples=150, deadline=None)
def test_following_the_advice_over_and_over_reaches_good(x: float, y: float, yaw: float) -> None:
    advisor = Advisor()
    T = _pose(x, y, yaw)
    for _ in range(30):
        advice = advisor.advise(T)
        if advice.kind is AdviceKind.GOOD:
            assert ACCEPTED.contains(T)
            return
        T = _apply(T, advice)
    raise AssertionError(f"no good position after 30 instructions, last {advice}")


@given(st.floats(ACCEPTED.x_min, ACCEPTED.x_max), st.floats(-ACCEPTED.y_tolerance, ACCEPTED.y_tolerance),
       st.floats(-ACCEPTED.yaw_tolerance, ACCEPTED.yaw_tolerance))
@settings(max_examples=200, deadline=None)
def test_inside_the_region_once_good_stays_good(x: float, y: float, yaw: float) -> None:
    advisor = Advisor()
    assert advisor.advise(ACCEPTED.nominal_pose()).kind is AdviceKind.GOOD
    assert advisor.advise(_pose(x, y, yaw)).kind is AdviceKind.GOOD  # a nudge inside the region: still good


@given(st.floats(-0.0079, 0.0079), st.floats(-0.0069, 0.0069), st.floats(-math.radians(3.4), math.radians(3.4)))
@settings(max_examples=200, deadline=None)
def test_the_inner_part_of_the_region_is_good_from_scratch(dx: float, y: float, yaw: float) -> None:
    assert advise(_pose(ACCEPTED.nominal_x + dx, y, yaw)).kind is AdviceKind.GOOD


@given(xs, ys, yaws)
@settings(max_examples=200, deadline=None)
def test_good_is_said_only_inside_the_region_and_amounts_are_what_people_can_do(x: float, y: float,
                                                                               yaw: float) -> None:
    T = _pose(x, y, yaw)
    advice = advise(T)
    if advice.kind is AdviceKind.GOOD:
        assert ACCEPTED.contains(T)
    elif advice.kind in MOVES:
        assert advice.amount >= 1 and float(advice.amount).is_integer()
        assert advice.amount < DEFAULT_ADVICE.whole_cm_below or advice.amount % DEFAULT_ADVICE.coarse_step_cm == 0
    elif advice.kind in TURNS:
        assert advice.amount >= 5 and advice.amount % 5 == 0


def test_no_estimate_is_not_seen_and_a_rough_one_never_good() -> None:
    assert advise(None).kind is AdviceKind.NOT_SEEN
    assert Advisor().advise(ACCEPTED.nominal_pose(), rough=True).kind is not AdviceKind.GOOD
    far = instrument_pose(0.32, 0.05, ACCEPTED.nominal_height, 0.3)  # seen by its colours: advice, never good
    advice = Advisor().advise(far, rough=True, by_colours=True)
    assert advice.rough and advice.by_colours and advice.kind is not AdviceKind.GOOD
    assert not Advisor().advise(far, by_colours=True).by_colours  # only a rough estimate is one by colours


def test_sides_are_the_robots_own() -> None:
    # + y is the robot's left (torso frame): an instrument off to the robot's left must go to its right
    assert advise(_pose(ACCEPTED.nominal_x, 0.05, 0.0)) == Advice(AdviceKind.RIGHT, 5.0)
    assert advise(_pose(ACCEPTED.nominal_x, -0.03, 0.0)) == Advice(AdviceKind.LEFT, 3.0)
    assert advise(_pose(0.30, 0.0, 0.0)).kind is AdviceKind.CLOSER
    assert advise(_pose(0.15, 0.0, 0.0)).kind is AdviceKind.FARTHER
    # + yaw is anticlockwise seen from above: turned anticlockwise, it must be turned clockwise
    assert advise(_pose(ACCEPTED.nominal_x, 0.0, math.radians(12))) == Advice(AdviceKind.CLOCKWISE, 10.0)


def test_one_axis_at_a_time_without_flip_flopping() -> None:
    advisor = Advisor()
    first = advisor.advise(_pose(0.30, 0.04, math.radians(10)))
    assert first.kind is AdviceKind.RIGHT  # sideways first
    # half-way there, and the turn got a little worse: still the sideways move, not the turn
    again = advisor.advise(_pose(0.30, 0.02, math.radians(14)))
    assert again.kind is AdviceKind.RIGHT and again.amount == 2.0


@given(st.floats(ACCEPTED.height_tolerance + 0.002, 0.04), st.booleans(),
       st.floats(ACCEPTED.x_min - 0.05, ACCEPTED.x_max + 0.05), st.floats(-0.06, 0.06))
@settings(max_examples=60, deadline=None)
def test_a_table_of_the_wrong_height_is_said_so_wherever_it_stands(off: float, high: bool, x: float,
                                                                   y: float) -> None:
    """No slide or turn fixes bars too high or too low for the arms: near the region (within 5 cm, where the
    height is judged) that is the advice, never "good"."""
    z = ACCEPTED.nominal_height + (off if high else -off)
    advice = Advisor().advise(instrument_pose(x, y, z, 0.0))
    assert advice.kind is (AdviceKind.TABLE_HIGH if high else AdviceKind.TABLE_LOW)
    assert advice.amount >= 1.0  # centimetres, rounded as people measure
    inside = ACCEPTED.nominal_height + (1 if high else -1) * 0.9 * ACCEPTED.height_tolerance
    assert Advisor().advise(instrument_pose(ACCEPTED.nominal_x, 0.0, inside, 0.0)).kind is AdviceKind.GOOD


def test_a_long_way_toward_the_robot_is_asked_fifteen_centimetres_at_a_time() -> None:
    """25 cm too far (after a move the wrong way): asked 15 closer, it lands where it is seen, and the rest
    is asked next; a move away from the robot is asked whole."""
    far = instrument_pose(ACCEPTED.nominal_x + 0.25, 0.0, ACCEPTED.nominal_height, 0.0)
    first = advise(far)
    assert first.kind is AdviceKind.CLOSER and first.amount == DEFAULT_ADVICE.closer_at_most_cm == 15.0
    dx = first.motion()[0]
    after = instrument_pose(ACCEPTED.nominal_x + 0.25 + dx, 0.0, ACCEPTED.nominal_height, 0.0)
    assert advise(after) == Advice(AdviceKind.CLOSER, 10.0)
    near = instrument_pose(ACCEPTED.nominal_x - 0.25, 0.0, ACCEPTED.nominal_height, 0.0)
    assert advise(near) == Advice(AdviceKind.FARTHER, 25.0)
