"""The guide's state machine (nao_guide/guide/) with the simulated visitor, in a fake world: no MuJoCo, no vision.

The fake world is a clock, an instrument pose and a "camera" that sees the instrument when it is roughly in
front (exactly, plus a little noise), gives a rough estimate when it is partly out of view, and nothing
otherwise. The visitor is the real SimVisitor (robot/sim/visitor.py) acting on that world; it follows only
what the guide says. The whole-simulation session is in tests/test_guide_sim.py.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.gaze import DEFAULT_GAZE
from nao_guide.core.instrument import load_instrument
from nao_guide.core.nao_model import HEAD_JOINTS, READY_POSE, Side, arm_joint_names, mirrored_pose
from nao_guide.core.placement import ACCEPTED, AdviceKind
from nao_guide.core.servo import ArmStatus
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.core.vision.detector import Detection
from nao_guide.core.vision.pose import project_plane
from nao_guide.guide import (
    EyesChanged,
    Finished,
    Guide,
    GuideConfig,
    GuideEvent,
    GuideStopped,
    Placed,
    Pointed,
    Preview,
    Said,
    Stage,
    StageChanged,
)
from nao_guide.robot.base import CameraImage, EyeState
from nao_guide.robot.sim.scenario import Grip, default_scenario, with_overrides
from nao_guide.robot.sim.visitor import STUBBORN, SimVisitor, VisitorConfig

_ALARM_ORDER = itertools.count()


@dataclass
class FakeSim:
    """The bits of robot/sim/world.Simulation the visitor uses."""

    scenario: Any
    time: float = 0.0
    pose: np.ndarray = field(default_factory=lambda: instrument_pose(0.25, 2.5, ACCEPTED.nominal_height, 0.0))
    touched: bool = False
    beaters: dict[Side, Grip] = field(default_factory=dict)
    alarms: list[tuple[float, int, Any]] = field(default_factory=list)

    def at(self, t: float, call: Any) -> None:
        """The world's alarm clock (the visitor's hands move the instrument by it)."""
        heapq.heappush(self.alarms, (t, next(_ALARM_ORDER), call))

    def advance_to(self, t: float) -> None:
        while self.alarms and self.alarms[0][0] <= t:
            due, _, call = heapq.heappop(self.alarms)
            self.time = max(self.time, due)
            call()
        self.time = max(self.time, t)

    def __post_init__(self) -> None:  # the table stands at the scenario's height, as the simulation's does
        self.pose[2, 3] = ACCEPTED.nominal_height + self.scenario.instrument.height

    def instrument_on_table(self) -> np.ndarray:
        return self.pose.copy()

    def place_instrument(self, T: np.ndarray) -> None:
        self.pose = T.copy()

    def touch_head(self) -> None:
        self.touched = True

    def hand_over_beater(self, side: Side, grip: Grip | None = None) -> None:
        self.beaters[side] = grip or Grip()


class FakeRobot:
    """A robot with a clock: waiting advances the fake world's time."""

    def __init__(self, sim: FakeSim) -> None:
        self.sim = sim
        self.stopped_at: list[float] = []
        self.safe_moves: list[float] = []
        self.hands: dict[Side, bool] = {}
        self.rested = False
        self.eyes: list[EyeState] = []
        self.head_moves: list[tuple[float, tuple[float, ...]]] = []
        self.arm_moves: list[tuple[float, float, tuple[str, ...]]] = []
        """(start, end, joints) of every arm move begun without waiting."""

    def time(self) -> float:
        return self.sim.time

    def wait_until(self, t: float) -> None:
        self.sim.advance_to(t)

    def camera_image(self) -> CameraImage:
        self.sim.advance_to((math.floor(self.sim.time * 30 + 1e-9) + 1) / 30)
        return CameraImage(np.zeros((480, 640, 3), np.uint8), self.sim.time, T_torso_camera())

    def head_touched(self) -> bool:
        touched, self.sim.touched = self.sim.touched, False
        return touched

    def set_eyes(self, state: EyeState) -> None:
        self.eyes.append(state)

    def open_hand(self, side: Side) -> None:
        self.hands[side] = False

    def close_hand(self, side: Side) -> None:
        self.hands[side] = True

    def say(self, text: str) -> None:
        pass

    def stop(self) -> None:
        self.stopped_at.append(self.sim.time)

    def joint_positions(self, names: Any) -> np.ndarray:
        return self.commanded_positions(names)  # (at rest where it was told to be)

    def commanded_positions(self, names: Any) -> np.ndarray:
        """The arms stand at the ready pose, the head at home."""
        ready = mirrored_pose(READY_POSE)
        return np.array([ready.get(n, 0.0) for n in names])

    def follow_trajectory(self, names: Any, times: np.ndarray, angles: np.ndarray) -> None:
        self.safe_moves.append(self.sim.time)
        self.sim.advance_to(self.sim.time + float(times[-1]))

    def start_trajectory(self, names: Any, times: np.ndarray, angles: np.ndarray) -> float:
        """A head move takes its time at once here (as follow_trajectory: it has ended on return); an arm
        move is recorded and goes on in its own time (a gesture does not stop the clock)."""
        if tuple(names) != HEAD_JOINTS:
            self.arm_moves.append((self.sim.time, self.sim.time + float(times[-1]), tuple(names)))
            return self.sim.time + float(times[-1])
        self.head_moves.append((self.sim.time, tuple(float(a) for a in angles[-1])))
        self.follow_trajectory(names, times, angles)
        return self.sim.time

    def move_joints(self, names: Any, angles: np.ndarray, duration: float) -> None:
        self.follow_trajectory(names, np.array([duration]), np.atleast_2d(angles))

    command_latency = 0.0
    fault = None

    def set_stiffness(self, chain: str, value: float) -> None:
        pass

    def rest(self) -> None:
        self.rested = True

    def close(self) -> None:
        pass


class FakeDetector:
    """Sees the instrument (with ~1 mm noise) when it is roughly in front, a rough estimate when it is partly
    out of view, nothing when it is far off."""

    def __init__(self, sim: FakeSim, seed: int = 0) -> None:
        self.sim = sim
        self.instrument = load_instrument()
        self.calibration = nominal_calibration()
        self.rng = np.random.default_rng(seed)

    def detect(self, frame: Any) -> Detection:
        T = self.sim.pose
        x, y, yaw = float(T[0, 3]), float(T[1, 3]), abs(planar_yaw(T))
        noisy = T.copy()
        if 0.17 <= x <= 0.34 and abs(y) <= 0.07 + 0.2 * (x - 0.17) and yaw <= math.radians(30):
            noisy[:2, 3] += self.rng.normal(0, 0.001, 2)
            return Detection(True, frame.time, T_torso_instrument=noisy, T_torso_camera=frame.T_torso_camera)
        if 0.12 <= x <= 0.40 and abs(y) <= 0.15:
            noisy[:2, 3] += self.rng.normal(0, 0.004, 2)
            return Detection(False, frame.time, T_torso_camera=frame.T_torso_camera, estimate=noisy,
                             message="partly out of view")
        return Detection(False, frame.time, T_torso_camera=frame.T_torso_camera, message="too few matches")


def _world(seed: int, visitor: VisitorConfig | None = None, config: GuideConfig | None = None,
           with_visitor: bool = True, **overrides: object) -> tuple[Guide, FakeRobot, FakeSim, list[GuideEvent]]:
    scenario = with_overrides(default_scenario("twin"), seed=seed, instrument__mode="visitor", beaters__in_hands=False,
                              **overrides)
    sim = FakeSim(scenario)
    robot = FakeRobot(sim)
    events: list[GuideEvent] = []
    hooks = SimVisitor(sim, visitor or VisitorConfig(), seed=seed) if with_visitor else None  # type: ignore[arg-type]
    guide = Guide(robot, FakeDetector(sim, seed), listener=events.append, table=object(),  # type: ignore[arg-type]
                  sim_hooks=hooks, config=config or GuideConfig())
    return guide, robot, sim, events


def _centre_px(guide: Guide, T_torso_instrument: np.ndarray) -> tuple[float, float]:
    T_camera_instrument = np.linalg.inv(T_torso_camera()) @ T_torso_instrument
    u, v = project_plane(T_camera_instrument, np.zeros((1, 2)), guide.detector.calibration)[0]
    return float(u), float(v)


def _target_px(guide: Guide) -> tuple[float, float]:
    """Where the middle of the accepted region shows up in the (fixed) camera."""
    return _centre_px(guide, ACCEPTED.nominal_pose())


def _inner_px(guide: Guide) -> float:
    """How far from the green cross the blue one can be at a "good" position: the advisor's inner tolerance
    box (x, y, yaw about the centre, which does not move it) in pixels."""
    cfg = guide.advisor.config
    return max(math.dist(_target_px(guide), _centre_px(guide, instrument_pose(
        ACCEPTED.nominal_x + dx, dy, ACCEPTED.nominal_height, 0.0)))
        for dx in (-cfg.inner_x, cfg.inner_x) for dy in (-cfg.inner_y, cfg.inner_y)) + 2.0


def _said(events: list[GuideEvent]) -> list[Said]:
    return [e for e in events if isinstance(e, Said)]


@pytest.mark.parametrize("seed", range(6))
def test_a_visitor_following_the_advice_gets_it_into_a_good_position(seed: int) -> None:
    guide, _robot, sim, events = _world(seed)
    assert guide.place()
    placed = [e for e in events if isinstance(e, Placed)]
    assert len(placed) == 1 and placed[0].seconds < 120
    assert ACCEPTED.contains(sim.pose)  # the truth agrees
    keys = [s.key for s in _said(events)]
    assert keys[0] == "place_request" and "good" in keys and keys[-1] == "press_head"
    assert keys.index("good") < keys.index("press_head")
    # every frame went out as a preview, the green cross fixed where the region's middle shows up (the head is
    # still), well below the image centre; at the good position the blue cross is on it, give or take the
    # advisor's inner tolerance
    previews = [e for e in events if isinstance(e, Preview)]
    assert previews and {p.green_px for p in previews} == {_target_px(guide)}
    assert _target_px(guide)[1] > 240 + 40
    assert any(p.blue_px is not None and p.found for p in previews)
    good = [p for p in previews if p.advice is not None and p.advice.kind is AdviceKind.GOOD]
    assert good and all(p.blue_px is not None and math.dist(p.blue_px, p.green_px) <= _inner_px(guide) for p in good)
    # the target outline: the instrument's corner key-points where it should stand, round the green cross
    outline = np.array(previews[0].target_outline)
    assert outline.shape == (4, 2) and all(np.array_equal(p.target_outline, outline) for p in previews)
    gu, gv = _target_px(guide)
    assert outline[:, 0].min() < gu < outline[:, 0].max() and outline[:, 1].min() < gv < outline[:, 1].max()


def test_the_eyes_show_searching_seen_good_and_then_nothing_in_particular() -> None:
    guide, robot, _sim, events = _world(1)
    assert guide.place()
    assert robot.eyes[0] == "searching" and robot.eyes[-1] == "neutral"
    assert robot.eyes.index("seen") < robot.eyes.index("good")
    assert all(a != b for a, b in itertools.pairwise(robot.eyes))  # told only when they change
    assert [e.state for e in events if isinstance(e, EyesChanged)] == robot.eyes  # the UI mirrors them


def test_an_instrument_that_leaves_the_view_is_looked_for_before_it_is_asked_for() -> None:
    """Seen once, then gone (moved out of the turned head's view): the head goes round its search postures
    before the robot says it cannot see the metallophone."""
    guide, robot, sim, events = _world(0, config=GuideConfig(placement_limit=30.0), with_visitor=False)
    sim.pose = instrument_pose(0.30, 0.05, ACCEPTED.nominal_height, 0.2)
    looks: list[str] = []

    def listen(event: GuideEvent) -> None:
        events.append(event)
        if isinstance(event, Preview) and "told" in looks:
            looks.append("seen" if event.blue_px is not None else "unseen")
            seen = looks.count("seen")
            if seen < 8:  # being moved after the first instruction ...
                sim.pose = instrument_pose(0.30 - 0.004 * seen, 0.05, ACCEPTED.nominal_height, 0.2)
            elif seen == 8:  # ... out of the view
                sim.pose = instrument_pose(0.30, 0.8, ACCEPTED.nominal_height, 0.0)
        if isinstance(event, Said) and event.advice is not None and event.advice.axis and "told" not in looks:
            looks.append("told")
        if isinstance(event, Said) and event.key.startswith("advice.not_seen"):
            looks.append("asked")

    guide.listener = listen
    guide.place()
    gone, first_ask = looks.index("unseen"), looks.index("asked")
    assert set(looks[gone:first_ask]) == {"unseen"} and first_ask - gone >= len(DEFAULT_GAZE.search)
    turned = [tuple(a) for _, a in robot.head_moves]
    assert set(DEFAULT_GAZE.search) <= set(turned)


def test_a_long_move_to_a_side_is_pointed_with_that_arm_and_the_head_searches_only_with_the_arms_still() -> None:
    """Each instruction with a sideways part of 5 cm or more is pointed, with that side's arm, as it is said;
    no other; no look round for the instrument while an arm is out; placement ends with the arms back."""
    pointed_said = searched = 0
    for seed in range(6):
        guide, robot, _sim, events = _world(seed)
        searches: list[tuple[float, bool]] = []
        after = guide.looking.after

        def looked(pose: Any, corners: Any, guide: Guide = guide, searches: list[tuple[float, bool]] = searches,
                   after: Any = after) -> None:
            if pose is None:
                searches.append((guide.robot.time(), guide.pointing.moving(guide.robot.time())))
            after(pose, corners)

        guide.looking.after = looked  # type: ignore[method-assign]
        assert guide.place()
        pointed = [e for e in events if isinstance(e, Pointed)]
        for said in _said(events):
            side = next((Side.LEFT if p.kind is AdviceKind.LEFT else Side.RIGHT for p in said.advice.parts()
                         if p.axis == "y" and p.amount >= 5.0), None) if said.advice is not None else None
            shown = [e.side for e in pointed if e.time == said.time]
            assert shown == ([side] if side is not None else []), said.text
            pointed_said += side is not None
        assert [(e.time, arm_joint_names(e.side)) for e in pointed] == [(t, n) for t, _, n in robot.arm_moves]
        assert not any(moving for _, moving in searches)
        searched += len(searches)
        placed = next(e for e in events if isinstance(e, Placed))
        assert all(end <= placed.time for _, end, _ in robot.arm_moves)
    assert pointed_said >= 3 and searched  # the visitors' put-downs needed both


def test_a_problem_shows_in_the_eyes() -> None:
    guide, robot, _sim, _events = _world(0, config=GuideConfig(placement_limit=20.0), with_visitor=False)
    assert not guide.place()
    assert robot.eyes == ["searching", "problem"]


def test_instructions_are_paced_not_nagging() -> None:
    cfg = GuideConfig()
    for seed in range(4):
        guide, _robot, _sim, events = _world(seed)
        guide.place()
        advice = [s for s in _said(events) if s.advice is not None or s.key.startswith("advice.")]
        for a, b in itertools.pairwise(advice):
            heard = a.time + len(a.text.split()) / cfg.words_per_second
            if b.key != "good":  # "stop moving it" is said at once
                assert b.time - heard >= cfg.min_gap - 1e-6, (a.text, b.text)
            if b.key.endswith(".again"):  # the same words again: only after a while without a move
                assert b.time - heard >= cfg.repeat_after - 1e-6


def test_nobody_there_reminds_now_and_then_and_gives_up_politely() -> None:
    cfg = GuideConfig(placement_limit=60.0)
    guide, _robot, _sim, events = _world(0, config=cfg, with_visitor=False)
    assert not guide.place()
    said = _said(events)
    reminders = [s for s in said if s.key.startswith("advice.not_seen")]
    assert 3 <= len(reminders) <= 7  # about every repeat_after seconds over a minute
    gaps = np.diff([s.time for s in reminders])
    assert np.all(gaps >= cfg.repeat_after)
    assert said[-1].key == "give_up" and guide.result.reason


@pytest.mark.parametrize(("height", "words"), [(0.03, "table_high"), (-0.03, "table_low")])
def test_a_table_of_the_wrong_height_is_said_to_be_so_and_staff_asked(height: float, words: str) -> None:
    """The visitor slides it right, but the table is 3 cm off: the robot says the table is the problem
    (and asks for staff) instead of calling the position good and failing to play."""
    guide, _robot, _sim, events = _world(0, instrument__height=height)
    assert not guide.place()
    keys = [s.key for s in _said(events)]
    assert keys[-1] == words and "good" not in keys
    assert not guide.result.placed and "3 cm too" in guide.result.reason


def test_no_touch_on_the_head_ends_with_words_that_say_so() -> None:
    """Placed, but nobody touches the head: the robot says that is why it stops (not that it could not get
    the instrument into a good place, which it did)."""
    cfg = GuideConfig(touch_limit=20.0)
    guide, _robot, _sim, events = _world(0, visitor=VisitorConfig(touch_seconds=(1000.0, 1001.0)), config=cfg)
    assert not guide.place()
    keys = [s.key for s in _said(events)]
    assert "good" in keys and keys[-1] == "give_up_touch" and "give_up" not in keys
    assert guide.result.placed and guide.result.reason == "no touch on my head"


def test_a_stubborn_visitor_is_rephrased_to_then_asked_to_start_over_and_the_robot_gives_up() -> None:
    cfg = GuideConfig()
    guide, _robot, sim, events = _world(3, visitor=STUBBORN, config=cfg)
    assert not guide.place()
    keys = [s.key for s in _said(events)]
    assert any(k.endswith(".wrong_way") for k in keys)
    assert any(k.endswith(".wrong_way_explicit") for k in keys)  # sides spelt out ("that is your right")
    assert "start_over" in keys
    assert keys[-1] == "give_up"
    assert sim.time <= cfg.placement_limit + 5  # not forever
    assert len(keys) < 60
    assert not guide.result.placed and guide.result.restarts == cfg.max_restarts


def test_grip_asks_for_each_beater_and_the_continue_key_counts_as_a_head_touch() -> None:
    guide, robot, _sim, events = _world(0, with_visitor=False)

    def press(event: GuideEvent) -> None:
        events.append(event)
        if isinstance(event, Said) and event.key.startswith("beater_request."):
            guide.press_continue()

    guide.listener = press
    assert guide.grip()
    keys = [s.key for s in _said(events)]
    assert keys == ["beater_request.left", "beater_thanks", "beater_request.right", "beater_thanks"]
    assert robot.hands == {Side.LEFT: True, Side.RIGHT: True}


def test_grip_with_the_visitor_handing_over_both_beaters() -> None:
    guide, _robot, sim, _events = _world(2)
    assert guide.grip()
    assert set(sim.beaters) == {Side.LEFT, Side.RIGHT}
    assert sim.beaters[Side.LEFT] == sim.scenario.beaters.left  # the scenario's grip offsets


@pytest.mark.parametrize("stage", [Stage.PLACEMENT, Stage.GRIP])
def test_stop_in_any_waiting_stage_makes_the_arms_safe_within_100_ms(stage: Stage) -> None:
    guide, robot, sim, events = _world(1)
    asked: list[float] = []

    def stop_later(event: GuideEvent) -> None:
        events.append(event)
        if isinstance(event, StageChanged) and event.stage is stage and not asked:
            sim.time += 0.7  # some robot time into the stage
            asked.append(sim.time)
            guide.request_stop()

    guide.listener = stop_later
    guide.place = (lambda: True) if stage is Stage.GRIP else guide.place  # type: ignore[method-assign]
    result = guide.run()
    assert result.stopped and not result.played
    assert result.stop_requested_at == pytest.approx(asked[0])
    assert result.arms_safe_at - result.stop_requested_at <= 0.100
    assert robot.stopped_at and robot.stopped_at[0] - asked[0] <= 0.100
    assert not robot.safe_moves and not robot.arm_moves  # at the ready pose already: they stay there
    assert isinstance(events[-1], Finished) and events[-1].result is result
    assert [s.key for s in _said(events)][-1] == "stopped"


def test_advice_in_said_events_is_what_the_arrow_shows() -> None:
    guide, _robot, _sim, events = _world(4)
    guide.place()
    said = [s for s in _said(events) if s.advice is not None and s.advice.kind is not AdviceKind.GOOD]
    assert said
    previews = [e for e in events if isinstance(e, Preview) and e.advice is not None]
    kinds = {p.advice.kind for p in previews if p.advice is not None}
    assert {s.advice.kind for s in said if s.advice is not None} <= kinds


def test_in_dutch_the_robot_speaks_dutch_and_the_visitor_still_follows() -> None:
    scenario = with_overrides(default_scenario("twin"), seed=5, instrument__mode="visitor", beaters__in_hands=False)
    sim = FakeSim(scenario)
    events: list[GuideEvent] = []
    guide = Guide(FakeRobot(sim), FakeDetector(sim, 5), listener=events.append, table=object(),  # type: ignore[arg-type]
                  sim_hooks=SimVisitor(sim, seed=5), lang="nl")  # type: ignore[arg-type]
    assert guide.place()
    texts = [s.text for s in _said(events)]
    assert "metallofoon" in texts[0] and "De metallofoon staat goed" in " ".join(texts)
    assert not any("Please" in t for t in texts)


def test_the_visitor_decides_from_the_words_alone_never_from_where_the_instrument_is() -> None:
    from nao_guide.core.placement import Advice

    moved = []
    for start in ((0.30, 0.05, 0.2), (0.22, -0.08, -0.3)):
        scenario = with_overrides(default_scenario("twin"), seed=11, instrument__mode="visitor")
        sim = FakeSim(scenario)
        visitor = SimVisitor(sim, seed=11)  # type: ignore[arg-type]
        sim.pose = instrument_pose(start[0], start[1], ACCEPTED.nominal_height, start[2])
        before = sim.pose.copy()
        advice = Advice(AdviceKind.CLOSER, 4.0)
        visitor.heard(Said(0.0, "advice.closer", "Please move it four centimetres closer to me.", advice))
        for t in np.arange(0.0, 20.0, 0.1):
            sim.time = float(t)
            visitor.update(sim.time)
        moved.append((sim.pose[:2, 3] - before[:2, 3], planar_yaw(sim.pose) - planar_yaw(before)))
    (d1, y1), (d2, y2) = moved
    assert np.allclose(d1, d2) and math.isclose(y1, y2)  # the same words: the same move, wherever it stood
    assert -0.06 < d1[0] < -0.02 and abs(d1[1]) < 0.01  # roughly four centimetres toward the robot


def test_halt_is_public_for_a_caller_driving_the_stages_itself() -> None:
    guide, robot, _sim, events = _world(1)
    guide.request_stop()
    with pytest.raises(GuideStopped):
        guide.grip()
    guide.halt()
    assert guide.result.stopped and guide.result.reason == "stopped"
    assert robot.stopped_at and not robot.arm_moves  # stopped; at the ready pose there is nothing to lift
    assert [s.key for s in _said(events)][-1] == "stopped"


@pytest.mark.parametrize(("statuses", "words"), [((ArmStatus.OK, ArmStatus.OK), "aim_ok"),
                                                 ((ArmStatus.OK, ArmStatus.NOT_CONVERGED), "aim_rough")])
def test_the_aim_is_called_good_only_when_both_arms_were_servoed_to_the_end(statuses: tuple[ArmStatus, ...],
                                                                           words: str) -> None:
    """An arm the servo could not bring to its bar within its looks plays on what it learnt; the robot does
    not call its aim good then, and says it will listen (a dark visit had said "My aim is good" and missed
    every note)."""
    from types import SimpleNamespace

    from nao_guide.core.servo import ArmReport, ServoResult

    guide, _robot, _sim, events = _world(1)
    guide.performer.perceive = lambda: SimpleNamespace(found=True, in_region=True)  # type: ignore[method-assign]
    result = ServoResult({}, {side: ArmReport(status, 4, 3.0) for side, status in zip(Side, statuses, strict=True)})
    guide.performer.servo = lambda sides: result  # type: ignore[method-assign, assignment]
    assert guide.calibrate() is True
    assert [s.key for s in _said(events)][-1] == words
