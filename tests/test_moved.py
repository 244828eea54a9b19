"""Has the instrument moved? The frames asked for while playing, and the decision from the looks."""

import math
import os
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import instrument_pose
from nao_guide.core.vision.detection import Detection
from nao_guide.performer.moved import MoveWatch, WatchConfig
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.world import Simulation

PLACE = (0.21, 0.004, math.radians(-3.0))


def look(t: float, dx: float = 0.0, dy: float = 0.0, turn: float = 0.0, found: bool = True) -> Detection:
    x, y, yaw = PLACE
    T = instrument_pose(x + dx, y + dy, -0.02, yaw + turn)
    return Detection(found, t, T_torso_instrument=T if found else None, mode="track")


def watch(**config: float) -> MoveWatch:
    x, y, yaw = PLACE
    return MoveWatch(instrument_pose(x, y, -0.02, yaw), WatchConfig(**config))  # type: ignore[arg-type]


def test_looks_of_a_still_instrument_never_say_moved() -> None:
    """Noise of half a millimetre, a look spoilt by an arm, one look 3 mm off (a beater in front): no alarm."""
    rng = np.random.default_rng(3)
    w = watch()
    for k in range(200):
        dx, dy = rng.normal(0.0, 0.0005, 2)
        if k == 50:
            dx += 0.003  # one bad look alone
        assert not w.seen(look(k, dx, dy, found=k % 17 != 5)), k
    assert sum(g.found for g in w.glances) < 200 and not any(g.moved for g in w.glances)


@pytest.mark.parametrize(("dx", "dy", "turn"), [(0.003, 0.0, 0.0), (-0.0021, 0.0021, 0.0), (0.0, 0.0,
                                                                                           math.radians(1.0))])
def test_a_push_of_3_mm_or_a_degree_is_caught_in_two_looks(dx: float, dy: float, turn: float) -> None:
    w = watch()
    for k in range(5):
        assert not w.seen(look(k, 0.0004 * (-1) ** k))
    assert not w.seen(look(5, dx, dy, turn))
    assert w.seen(look(6, dx, dy, turn))
    assert w.glances[-1].moved


def test_only_looks_found_afresh_decide_a_move() -> None:
    """A look followed from the last one (optical flow) that puts the instrument away asks for the next look
    to be found afresh; two such followed looks are no alarm (a still instrument's flow drifted 4 mm under
    the moving arms), a push seen by detection twice is."""
    asked: list[int] = []
    x, y, yaw = PLACE
    w = MoveWatch(instrument_pose(x, y, -0.02, yaw), WatchConfig(), doubt=lambda: asked.append(1))
    for k in range(4):
        assert not w.seen(look(k))
    assert not w.seen(look(4, 0.004)) and not w.seen(look(5, 0.004))  # followed looks that drifted
    assert len(asked) == 2
    assert not w.seen(replace(look(6), mode="detect"))  # found afresh: where it was
    assert not w.seen(replace(look(7, 0.004), mode="detect"))
    assert w.seen(replace(look(8, 0.004), mode="detect"))  # pushed: found so twice in a row
    assert len(asked) == 4


def test_the_place_is_the_looks_own_not_the_targeted_pose() -> None:
    """The bars were targeted from a pose 2 mm off what the looks while playing see (the head was turned for
    the servo, the arms were down): that is not a move; a move from the looks' place still is."""
    x, y, yaw = PLACE
    w = MoveWatch(instrument_pose(x - 0.002, y + 0.001, -0.02, yaw), WatchConfig())
    assert not any(w.seen(look(k)) for k in range(6))
    assert w.place is not None and np.allclose(w.place, PLACE)
    assert not w.seen(look(6, 0.003)) and w.seen(look(7, 0.003))


def test_a_push_between_the_first_looks_is_caught() -> None:
    """The place is the first look's until more agree: a push right after it is not taken into the place."""
    w = watch()
    assert not w.seen(look(0))
    assert not w.seen(look(1, 0.003))
    assert w.seen(look(2, 0.003))


def test_one_bad_first_look_is_not_the_place() -> None:
    """A first look 8 mm off the targeted pose (a beater in front) is not taken as the place, nor a move."""
    w = watch()
    assert not w.seen(look(0, 0.008))
    assert not any(w.seen(look(k, 0.0003)) for k in range(1, 8))
    assert w.place is not None and abs(w.place[0] - PLACE[0]) < 0.0005


def test_a_push_before_the_place_is_set_is_caught_against_the_targeted_pose() -> None:
    w = watch()
    assert not w.seen(look(0, 0.008))
    assert w.seen(look(1, 0.008))


@pytest.fixture(scope="module")
def robot():  # type: ignore[no-untyped-def]
    r = SimRobot(Simulation(with_overrides(default_scenario("lab"), seed=4)))
    yield r
    r.close()


def test_a_frame_asked_for_comes_later_and_shows_the_world_at_its_exposure(robot) -> None:  # type: ignore[no-untyped-def]
    """Over the lab's Wi-Fi a frame takes hundreds of milliseconds: the robot moves its arm meanwhile, and the
    frame shows the arm where it was when the frame was exposed."""
    side = nm.Side.LEFT
    names = nm.arm_joint_names(side)
    start = robot.joint_positions(names)
    before = robot.camera_image()
    asked = robot.time()
    pending = robot.request_image()
    assert not pending.ready()
    robot.wait_until(pending.exposure + 0.001)
    goal = start + np.array([-0.35, 0.25] + [0.0] * (len(start) - 2))
    robot.follow_trajectory(names, np.array([0.15]), np.atleast_2d(goal))  # the arm swings after the exposure
    while not pending.ready():
        robot.wait_until(robot.time() + 0.01)
    assert 0.03 < robot.time() - asked < 1.5  # 2.5 frames a second, 30-80 ms of latency, a frame lost now and then
    late = pending.take()
    assert asked <= late.time == pending.exposure < robot.time()
    after = robot.camera_image()
    changed = lambda a, b: int((np.abs(a.bgr.astype(int) - b.bgr.astype(int)).max(axis=2) > 60).sum())  # noqa: E731
    assert changed(after, before) > 2000  # the arm is elsewhere now
    assert changed(late, before) < changed(after, before) / 20  # the late frame shows it where it was


def test_alarms_run_in_time_order_as_the_world_passes_them() -> None:
    sim = Simulation(default_scenario("twin"))
    try:
        seen: list[tuple[str, float]] = []
        t0 = sim.time
        sim.at(t0 + 0.05, lambda: seen.append(("b", sim.time)))
        sim.at(t0 + 0.02, lambda: seen.append(("a", sim.time)))
        sim.at(t0 - 1.0, lambda: seen.append(("now", sim.time)))
        sim.advance(0.1)
        assert [k for k, _ in seen] == ["now", "a", "b"]
        assert seen[1][1] == pytest.approx(t0 + 0.02, abs=2 * sim.dt)
        assert seen[2][1] == pytest.approx(t0 + 0.05, abs=2 * sim.dt)
    finally:
        sim.close()


def test_bench_moved_catches_a_3_mm_push_while_playing_in_the_lab() -> None:
    """A small bench moved trial in the lab (2.5 frames a second over Wi-Fi, the arms in front of the bars):
    the instrument pushed 3 mm at the fifth note is caught, and nothing before it was taken for a move."""
    from dataclasses import replace

    from nao_guide.assembly import Knowledge
    from nao_guide.bench.moved import PushLimits, moved_trial, summarize
    from nao_guide.bench.play import SCALE, Conditions
    from nao_guide.performer.records import DEFAULT_PLAY

    record = moved_trial(0, 0, Knowledge.load(), Conditions(realism="lab"),
                         PushLimits(smallest=0.003, largest=0.003, first_note=4, last_note=4), song=SCALE,
                         servo=False, config=replace(DEFAULT_PLAY, listen=False))
    assert record["ready"] and record["pushed"] and record["push_mm"] == 3.0
    assert record["caught"], record
    assert record["seen_after_s"] < 3.0 and record["false_alarms"] == 0
    assert record["looks_found"] >= 4
    figures = summarize([record], 0)
    assert figures["caught_rate"] == 1.0 and figures["false_alarms"] == 0 and figures["missed_pushes_mm"] == []
