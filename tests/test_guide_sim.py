"""The guide in the MuJoCo simulation: one whole headless session with the simulated visitor, and the stop
key while the aim is checked and while a song is played (the beaters clear of the bars and the arms still within
300 ms of simulated time, by the simulation's truth)."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np
import pytest

from nao_guide.assembly import Knowledge
from nao_guide.core.music.songs import parse_song
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set
from nao_guide.guide import Guide, GuideEvent, NoteStruck, Preview, Said, ServoProgress, Stage, StageChanged
from nao_guide.headless import demo_scenario, run_session
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.ear import SimEar
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation

SHORT = parse_song("X:1\nT:Three notes\nM:4/4\nL:1/4\nQ:1/4=100\nK:C\nE D C E | D C z2 |]\n", "<short>")


def test_a_whole_session_with_the_simulated_visitor(table: Any) -> None:
    out = io.StringIO()
    summary = run_session(demo_scenario(), SHORT, "en", out, Knowledge(table, load_keyframe_set(DEFAULT_SET)))
    assert summary["placed"], out.getvalue()
    assert summary["placement_seconds"] <= 120
    assert summary["played"] and summary["song_right"], out.getvalue()
    assert summary["ground_truth"] == {"right": 6, "wrong": 0, "missed": 0, "notes": 6}
    text = "\n".join(summary["transcript"])
    for words in ("Please put the metallophone", "good position", "beater in my left hand", "touches the head",
                  "plays note 6/6"):
        assert words in text


def test_at_the_middle_of_the_region_the_blue_cross_is_on_the_green_one() -> None:
    """The green cross is where a well-placed instrument's centre shows up (not the image centre, which is
    well above it): put there, the detected centre falls on it, and the robot says "good"."""
    scenario = default_scenario("twin")
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    sim.place_instrument(ACCEPTED.nominal_pose())
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET),
                                           rendered_calibration(scenario.camera, scenario.seed))
    events: list[GuideEvent] = []
    guide = Guide(robot, detector)

    def listen(event: GuideEvent) -> None:
        events.append(event)
        if isinstance(event, Said) and event.key == "press_head":
            guide.press_continue()

    guide.listener = listen
    try:
        assert guide.place()
    finally:
        robot.close()
    previews = [e for e in events if isinstance(e, Preview)]
    assert previews and len({p.green_px for p in previews}) == 1  # fixed: the head is still
    green = previews[0].green_px
    assert green[1] > 240 + 40  # well below the image centre
    for p in previews:
        assert p.found and p.blue_px is not None
        assert math.dist(p.blue_px, green) <= 3.0
    assert "good" in [e.key for e in events if isinstance(e, Said)]


def _guide(scenario: Any, table: Any, events: list[GuideEvent]) -> tuple[Guide, SimRobot]:
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET),
                                           rendered_calibration(scenario.camera, scenario.seed))
    guide = Guide(robot, detector, listener=events.append, table=table, ear=SimEar(sim))
    guide.place = lambda: True  # type: ignore[method-assign]  # placed and gripped already (the scenario)
    guide.grip = lambda *a, **k: True  # type: ignore[method-assign]
    return guide, robot


@pytest.mark.parametrize("when", ["servo", "play"])
def test_the_stop_key_leaves_the_beaters_clear_and_the_arms_still_within_300_ms_on_the_body(
        table: Any, when: str) -> None:
    from nao_guide.bench.stopping import LIMIT_S, StopWatch

    events: list[GuideEvent] = []
    guide, robot = _guide(default_scenario("twin"), table, events)
    watches: list[StopWatch] = []

    def stop_at(event: GuideEvent) -> None:
        events.append(event)
        due = (when == "servo" and isinstance(event, Preview) and event.heads) or \
              (when == "play" and isinstance(event, NoteStruck) and event.index == 2)
        if due and not watches:
            assert robot.sim is not None
            watches.append(StopWatch(robot.sim, guide.detector.instrument, robot.time()))
            watches[0].start()
            guide.request_stop()

    guide.listener = stop_at
    result = guide.run(SHORT)
    assert watches, "the stop was never requested"
    assert result.stopped and not result.played
    assert robot.sim is not None
    robot.sim.advance_to(watches[0].pressed_at + 2.6)
    assert watches[0].done
    assert watches[0].safe_after() <= LIMIT_S  # the truth: clear by 10 mm, every arm joint below 0.05 rad/s
    assert watches[0].strikes_after() == 0
    assert result.arms_safe_at - watches[0].pressed_at <= LIMIT_S  # and the robot's own account agrees
    stages = [e.stage for e in events if isinstance(e, StageChanged)]
    assert (Stage.PLAY in stages) == (when == "play")
    assert [e.key for e in events if isinstance(e, Said)][-1] == "stopped"
    if when == "servo":
        assert any(isinstance(e, ServoProgress) for e in events)
    robot.close()


def test_a_beater_held_far_off_is_asked_for_again_and_then_the_aim_is_good(table: Any) -> None:
    from nao_guide.robot.sim.scenario import Grip, with_overrides
    from nao_guide.robot.sim.visitor import SimVisitor
    from nao_guide.robot.sim.world import initial_instrument_pose

    scenario = with_overrides(default_scenario("twin"), beaters__in_hands=False,
                              beaters__left=Grip(along_mm=40, around_deg=35, tilt_deg=25))
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET),
                                           rendered_calibration(scenario.camera, scenario.seed))
    visitor = SimVisitor(sim)  # hands the beaters over; asked again, it holds the left one better
    sim.place_instrument(initial_instrument_pose(scenario))  # already in place (a fixed scenario)
    events: list[GuideEvent] = []
    guide = Guide(robot, detector, listener=events.append, table=table, sim_hooks=visitor)
    assert guide.grip()
    assert guide.calibrate() is True
    keys = [e.key for e in events if isinstance(e, Said)]
    asked_again = [k for k in keys if k in ("regrip.left", "beater_not_seen.left")]
    assert len(asked_again) == 1 and guide.result.regrips == 1
    assert keys[-1] == "aim_ok"
    assert not any(k.endswith(".right") and k != "beater_request.right" for k in keys)
    robot.close()


@pytest.mark.parametrize(("x", "y", "yaw_deg"), [(0.30, 0.11, 20.0), (0.29, -0.11, -22.0), (0.35, 0.0, 8.0)])
def test_the_guide_finds_an_instrument_put_down_to_a_side_or_far_away_moving_only_its_head(
        x: float, y: float, yaw_deg: float) -> None:
    """A visitor's first put-down (off to the left, to the right, far): the guide looks from its search
    postures until it sees the instrument, within 10 mm of the truth in the true camera's frame; the arms
    stay still."""
    from nao_guide.core.frames import instrument_pose
    from nao_guide.core.nao_model import SIDES, arm_joint_names
    from nao_guide.guide import GuideStopped
    from nao_guide.robot.sim.self_calibration import robot_calibration

    scenario = default_scenario("lab")
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    z = float(sim.instrument_on_table()[2, 3])
    sim.place_instrument(instrument_pose(x, y, z, math.radians(yaw_deg)))
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET), robot_calibration(scenario))
    guide = Guide(robot, detector)
    arms = tuple(n for side in SIDES for n in arm_joint_names(side))
    before = robot.commanded_positions(arms)
    errors_mm: list[float] = []
    detect = detector.detect

    def looking(frame: Any, first_look: bool = True) -> Any:
        det = detect(frame, first_look)
        pose = det.T_torso_instrument if det.found else det.estimate
        if pose is not None:
            seen_in_camera = np.linalg.solve(frame.T_torso_camera, pose)
            truth = np.linalg.solve(sim.true_camera_pose(), sim.true_instrument_pose())
            errors_mm.append(1000 * float(np.linalg.norm(seen_in_camera[:3, 3] - truth[:3, 3])))
            guide.request_stop()
        return det

    detector.detect = looking  # type: ignore[method-assign]
    try:
        with pytest.raises(GuideStopped):
            guide.place()
    finally:
        robot.close()
    assert errors_mm and errors_mm[0] <= 10.0
    assert np.array_equal(robot.commanded_positions(arms), before)
