"""The head's search postures: every place a visitor first puts the instrument down is seen whole from one of
them, the accepted region from home; the search goes round them."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import instrument_pose
from nao_guide.core.gaze import DEFAULT_GAZE, HOME, LOOK_DOWN, clamp_posture, corners_in_view, next_search, posture_for
from nao_guide.core.instrument import load_instrument
from nao_guide.core.placement import ACCEPTED

DROP_X = (0.26, 0.36)
DROP_Y = 0.12
DROP_YAW = math.radians(25.0)
"""A visitor's first put-down (robot/sim/world.py's VISITOR_DROP_*, which core may not import)."""
CORNERS = load_instrument().corners


@settings(max_examples=300, deadline=None)
@given(st.floats(*DROP_X), st.floats(-DROP_Y, DROP_Y), st.floats(-DROP_YAW, DROP_YAW))
def test_every_first_put_down_is_seen_whole_from_a_search_posture(x: float, y: float, yaw: float) -> None:
    T = instrument_pose(x, y, ACCEPTED.nominal_height, yaw)
    posture = posture_for(T, CORNERS)
    assert posture in DEFAULT_GAZE.search
    assert corners_in_view(T, CORNERS, posture) == len(CORNERS)


@settings(max_examples=100, deadline=None)
@given(st.floats(ACCEPTED.x_min, ACCEPTED.x_max), st.floats(-ACCEPTED.y_tolerance, ACCEPTED.y_tolerance),
       st.floats(-ACCEPTED.yaw_tolerance, ACCEPTED.yaw_tolerance))
def test_the_accepted_region_is_seen_from_home(x: float, y: float, yaw: float) -> None:
    assert posture_for(instrument_pose(x, y, ACCEPTED.nominal_height, yaw), CORNERS) == HOME


def test_from_home_a_third_of_the_put_downs_are_not_seen_whole() -> None:
    """Why the head searches at all: at home many first put-downs are partly out of view."""
    rng = np.random.default_rng(0)
    poses = [instrument_pose(rng.uniform(*DROP_X), rng.uniform(-DROP_Y, DROP_Y), ACCEPTED.nominal_height,
                             rng.uniform(-DROP_YAW, DROP_YAW)) for _ in range(200)]
    whole = np.mean([corners_in_view(T, CORNERS, HOME) == len(CORNERS) for T in poses])
    assert 0.4 < whole < 0.8


def test_the_search_goes_round_every_posture_from_home() -> None:
    seen = [next_search(None)]
    for _ in range(len(DEFAULT_GAZE.search) - 1):
        seen.append(next_search(seen[-1]))
    assert seen[0] == HOME and set(seen) == set(DEFAULT_GAZE.search)
    assert next_search(seen[-1]) == HOME


def test_one_slid_too_close_is_looked_for_down_first_and_seen_better_there() -> None:
    """Overshooting "closer", a visitor takes it out of the view below: the head looks down first."""
    close = instrument_pose(0.17, 0.0, ACCEPTED.nominal_height, math.radians(-7.0))
    assert corners_in_view(close, CORNERS, LOOK_DOWN) > corners_in_view(close, CORNERS, HOME)
    assert posture_for(close, CORNERS) == LOOK_DOWN
    assert next_search(HOME, last_seen=close) == LOOK_DOWN
    assert next_search(LOOK_DOWN, last_seen=close) == HOME  # then round the others
    assert next_search(HOME, last_seen=ACCEPTED.nominal_pose()) == next_search(HOME)


def test_postures_are_within_the_head_joints_limits() -> None:
    for posture in (*DEFAULT_GAZE.search, (3.0, -2.0)):
        yaw, pitch = clamp_posture(posture)
        assert nm.JOINTS["HeadYaw"].clamp(yaw) == yaw and nm.JOINTS["HeadPitch"].clamp(pitch) == pitch
