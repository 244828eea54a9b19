"""An instrument seen just outside the accepted region is played when every bar is within reach (a lab
robot's camera pose is known only to a few millimetres, so a placement at the region's edge may be seen
past it); one well outside is refused."""

from __future__ import annotations

import math

import pytest

from nao_guide.core.frames import instrument_pose
from nao_guide.core.kinematics import load_reach_table
from nao_guide.core.placement import ACCEPTED, NEAR_MARGIN
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import load_keyframe_set
from nao_guide.performer import Performer
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation


@pytest.mark.parametrize(("beyond", "played"), [(0.004, True), (0.030, False)])
def test_seen_a_little_past_the_side_it_plays_there_if_it_reaches(beyond: float, played: bool) -> None:
    scenario = default_scenario("twin")  # a robot with no errors: what it sees is where it is
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    try:
        y = ACCEPTED.y_tolerance + beyond
        sim.place_instrument(instrument_pose(ACCEPTED.nominal_x, y, ACCEPTED.nominal_height, 0.0))
        calibration = rendered_calibration(scenario.camera, scenario.seed)
        detector = InstrumentDetector.from_set(load_keyframe_set(), calibration)
        performer = Performer(robot, detector, table=load_reach_table())
        perception = performer.perceive()
        assert perception.found and perception.T_torso_instrument is not None
        seen = perception.T_torso_instrument
        assert not ACCEPTED.contains(seen)  # outside the region as seen...
        assert ACCEPTED.near(seen) is (beyond < NEAR_MARGIN.distance)
        assert perception.in_region is played, perception.message  # ... and played there only if near
        assert (performer.T_torso_instrument is not None) is played
    finally:
        robot.close()


@pytest.mark.parametrize(("beyond_deg", "near"), [(2.5, True), (6.0, False)])
def test_seen_turned_a_little_past_the_region_it_is_near(beyond_deg: float, near: bool) -> None:
    """A worn robot's head and camera mount turn what it sees by up to 3 degrees: a placement seen turned
    that much past the region may be inside it (and is played if every bar is within reach)."""
    turn = ACCEPTED.yaw_tolerance + math.radians(beyond_deg)
    seen = instrument_pose(ACCEPTED.nominal_x, 0.0, ACCEPTED.nominal_height, turn)
    assert not ACCEPTED.contains(seen) and ACCEPTED.near(seen) is near

