"""The strikes' timing learned from the wrists' encoders: the blow is where the flick is stopped."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nao_guide.bench.play import SCALE, TEMPO, Conditions, before_the_torso, trial_scenario
from nao_guide.core.frames import instrument_pose, rot_y, rot_z, transform
from nao_guide.core.instrument import load_instrument
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.performer.schedule import Action
from nao_guide.performer.wrist import MIN_STRIKES, WATCH_POLL, WristWatch, same_heights

REST = 0.3
FLICK = 2.0
"""rad/s toward the bar (WristYaw up)."""


class Wrist:
    """A wrist that rests, flicks up at FLICK from `begin` and is stopped by the bar at `blow` (it springs
    back a little, then rests on it)."""

    command_latency = 0.0
    """As a robot reports it (the strikes are sent this early)."""

    def __init__(self) -> None:
        self.now = 0.0
        self.begin = self.blow = -1.0
        self.rest = REST

    def angle(self) -> float:
        if self.now < self.begin:
            return self.rest
        flight = min(self.now, self.blow) - self.begin
        back = 0.004 * np.sin(min(self.now - self.blow, 0.01) * 300) if self.now > self.blow else 0.0
        return self.rest + FLICK * flight - back

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self.angle()])


def strike(watch: WristWatch, wrist: Wrist, side: Side, start: float, late: float) -> None:
    """One strike begun at `start`, planned to meet the bar 60 ms later, that meets it `late` after that."""
    names = arm_joint_names(side)
    times = np.arange(1, 25) * 0.005
    angles = np.tile(np.zeros(5), (len(times), 1))
    angles[:, 4] = REST + np.concatenate([np.linspace(0.0, 0.3, 12), np.linspace(0.3, 0.0, 12)])
    angles[-1, 4] = REST
    note = SimpleNamespace(planned=SimpleNamespace(side=side, bar=2), onset=start + 0.06)
    watch.started(Action(start, "strike", (side,), (0,), names, times, angles), SimpleNamespace(notes=[note]))
    wrist.begin, wrist.blow = start + 0.02, start + 0.06 + late
    for t in np.arange(start - 0.01, start + times[-1] + 0.01, WATCH_POLL):
        wrist.now = float(t)
        watch.tick(wrist.now)


class Waits:
    """What `WristWatch.reading` asks of the performer's motion: who to call at every poll, how often."""

    def __init__(self) -> None:
        self.polls: list[float | None] = []

    def watch(self, tick: object, poll: float | None = None) -> None:
        self.polls.append(poll)


def test_each_arm_learns_how_late_its_blows_come() -> None:
    wrist = Wrist()
    watch = WristWatch(wrist)  # type: ignore[arg-type]
    strike(watch, wrist, Side.LEFT, 0.0, 0.013)  # not reading: not counted
    waits = Waits()
    with watch.reading(waits):  # type: ignore[arg-type]
        for k in range(MIN_STRIKES + 2):
            strike(watch, wrist, Side.LEFT, 1.0 + k, 0.013)
        for k in range(MIN_STRIKES - 1):  # too few to go by
            strike(watch, wrist, Side.RIGHT, 20.0 + k, 0.013)
    assert waits.polls == [WATCH_POLL, None]  # polled finely while reading, then as before
    late = watch.lateness()
    assert set(late) == {Side.LEFT}
    assert late[Side.LEFT] == pytest.approx(0.013, abs=WATCH_POLL / 2 + 1e-3)
    assert watch.lateness() == {}  # forgotten: the next strikes are timed with it taken in
    # Read while the robot believed its commands took 25 ms, blows 13 ms late; now it measures 20 ms: sent
    # 5 ms later than then, they would come 18 ms late (lab trial 0: 27.5 ms while learning, then 20.7).
    watch.latency_at[Side.LEFT] = 0.025
    assert watch.late_now(0.020)[Side.LEFT] == pytest.approx(
        watch.late[Side.LEFT] + 0.005)


def test_in_the_lab_the_notes_come_on_time_once_the_wrists_are_read() -> None:
    """The lab arm's wrist follows later than the strike's servo model (soft near its target, its torque
    saturating). Read through the learning strikes (15-18 ms late on this trial), the scale still came 6-16
    ms late (median by arm): a third of it the robot's measure of its command latency, 27.5 ms while it
    learnt and 20.7 ms after (`late_now`), the rest not yet understood. Read through the scale too, the next
    play came within 5 ms (median) while strikes ended at the bar's give, 6.2 ms late since they aim 4.5 mm
    through it (within 8 here). Each arm's sag is learnt on the way: an arm sent to a bar then hangs where its
    command means it to."""
    from nao_guide.assembly import Knowledge, SessionSpec, assemble
    from nao_guide.robot.sim.scoring import score_report

    scenario, _ = trial_scenario(0, 0, Conditions())
    parts = assemble(SessionSpec(scenario=scenario), Knowledge.load())
    try:
        assert parts.sim is not None
        before_the_torso(parts.sim)
        performer = parts.performer(servo_enabled=True)
        assert performer.prepare()
        learnt = dict(performer.wrists.late)
        assert set(learnt) == {Side.LEFT, Side.RIGHT} and all(0.005 < late < 0.03 for late in learnt.values())
        first = score_report(performer.play(SCALE, TEMPO), parts.sim.hits.events)
        assert first.right == len(first.notes) and performer.wrists.late != learnt  # the scale's blows were read
        assert performer.T_torso_instrument is not None
        errors = performer.wrists.height_errors(performer.estimates, performer.T_torso_instrument, performer.instrument)
        assert {side for side, _ in errors} == {Side.LEFT, Side.RIGHT}  # every arm felt its bars
        hits = len(parts.sim.hits.events)
        score = score_report(performer.play(SCALE, TEMPO), parts.sim.hits.events[hits:])
        assert score.right == len(score.notes)
        assert all(0.005 < late < 0.045 for late in performer.wrists.late.values())
        assert abs(float(np.median(score.onset_errors()))) < 0.008
        targets = performer.targets()
        heads = performer._timing(targets).heads
        for side, bar in ((Side.LEFT, 2), (Side.RIGHT, 9)):  # its sag learnt, an arm sent to a bar hangs there
            assert performer.motion.sag.samples(side) > 0
            goal = targets[bar].q(side)
            performer.motion.settle(performer._travel({side: goal}, heads, 0.6, 0.3))
            held = parts.sim.encoder_angles(arm_joint_names(side))
            goal = goal + np.eye(5)[4] * performer.motion.wrist_turn.get(side, 0.0)  # turned for the creep
            assert float(np.max(np.abs(held - goal))) < np.radians(0.1)
    finally:
        parts.close()


def blow_at(watch: WristWatch, wrist: Wrist, side: Side, bar: int, hover: np.ndarray, start: float,
            late: float | None) -> None:
    """A learning strike at `bar` from the posture `hover`, stopped by the bar `late` after its prediction
    (None: held where it was from the start, a head lying on its bar)."""
    names = arm_joint_names(side)
    times = np.arange(1, 25) * 0.005
    angles = np.tile(hover, (len(times), 1))
    angles[:, 4] = hover[4] + np.concatenate([np.linspace(0.0, 0.3, 12), np.linspace(0.3, 0.0, 12)])
    angles[-1] = hover
    note = SimpleNamespace(planned=SimpleNamespace(side=side, bar=bar), onset=start + 0.06)
    watch.started(Action(start, "strike", (side,), (0,), names, times, angles), SimpleNamespace(notes=[note]))
    wrist.begin, wrist.blow = (start + 0.02, start + 0.06 + late) if late is not None else (math.inf, math.inf)
    for t in np.arange(start - 0.01, start + times[-1] + 0.01, WATCH_POLL):
        wrist.now = float(t)
        watch.tick(wrist.now)


def test_where_the_flick_was_stopped_says_how_high_the_head_waits() -> None:
    """When a blow was stopped the real head was on its bar: the sooner a flick was stopped, the lower the
    head really waited than the estimate says (a stop later says nothing: a stiff arm presses on). A bar the
    ear did not hear waits lower than where the flick would just have reached it, unless its wrist never
    flicked (the head lay on the bar): that one waits higher. The heights hold while the
    bars are as high as where they were felt (slid on the table, not lifted), and an arm whose beater moved in
    its hand forgets them."""
    from nao_guide.core.frames import apply
    from nao_guide.core.instrument import load_instrument
    from nao_guide.core.kinematics import bar_targets
    from nao_guide.core.placement import ACCEPTED
    from nao_guide.core.servo import ArmEstimate
    from nao_guide.performer.wrist import MAX_HEIGHT_ERROR, MISSED_STEP, PRESSED

    instrument = load_instrument()
    T = ACCEPTED.nominal_pose()
    targets = bar_targets(T, instrument)
    wrist = Wrist()
    watch = WristWatch(wrist)  # type: ignore[arg-type]
    hover = {bar: targets[bar].q(Side.LEFT) for bar in (1, 2, 3, 4)}
    with watch.reading(Waits()):  # type: ignore[arg-type]
        for k, (bar, late) in enumerate([(1, -0.025), (2, -0.019), (3, -0.025), (4, None)]):
            wrist.rest = float(hover[bar][4])
            blow_at(watch, wrist, Side.LEFT, bar, hover[bar], 1.0 + k, late)
    watch.learn(T, instrument, heard=[True, True, True, False, False] + [True] * 7)
    errors = watch.height_errors({}, T, instrument)
    assert set(errors) == {(Side.LEFT, 1), (Side.LEFT, 2), (Side.LEFT, 3), (Side.LEFT, 4)}
    model = ArmEstimate(Side.LEFT)
    for bar in (1, 2):
        blow = watch.blows[(Side.LEFT, bar)]
        top = apply(T, instrument.sweet_spot(bar))
        above = float(T[:3, 2] @ (model.head(blow.posture) - top)) - 0.0125
        assert errors[(Side.LEFT, bar)] == pytest.approx(max(above + PRESSED * instrument.give, 0.0))
    with watch.reading(Waits()):  # type: ignore[arg-type]
        wrist.rest = float(hover[2][4])
        blow_at(watch, wrist, Side.LEFT, 2, hover[2], 10.0, -0.013)
    watch.learn(T, instrument)  # no ear: a blow stopped is taken as on its bar
    later = watch.height_errors({}, T, instrument)[(Side.LEFT, 2)]
    assert 0.0 <= later < errors[(Side.LEFT, 2)]  # stopped later: it waited higher (but not above its estimate)
    assert errors[(Side.LEFT, 3)] <= -MISSED_STEP  # not heard: it waits lower from now on
    # Not heard, and its wrist never flicked (held from the start): the head lay on the bar as it waited; it
    # waits as much higher as the estimate had it above the bar there.
    blow = watch.blows[(Side.LEFT, 4)]
    above = float(T[:3, 2] @ (model.head(blow.posture) - apply(T, instrument.sweet_spot(4)))) - 0.0125
    assert above > 0.0 and errors[(Side.LEFT, 4)] == pytest.approx(min(above, MAX_HEIGHT_ERROR))
    slid = T @ transform(None, np.array([0.005, 0.0, 0.0]))  # along the table
    lifted = T @ transform(None, np.array([0.0, 0.0, 0.003]))
    assert watch.height_errors({}, slid, instrument) == pytest.approx(watch.height_errors({}, T, instrument), abs=1e-6)
    assert watch.height_errors({}, lifted, instrument) == {}
    watch.forget(Side.LEFT)
    assert watch.height_errors({}, T, instrument) == {}


@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.3, 0.3))
def test_the_blows_heights_hold_for_the_instrument_slid_or_turned_on_the_table(dx: float, dy: float,
                                                                              turn: float) -> None:
    """Slid or turned on the table (or seen again with a detection's scatter) the bars are as high as they
    were: the heights the blows felt are kept. Lifted 2 mm, or tilted 1 degree along the row of bars (its
    ends 2 mm up and down), they are not."""
    instrument = load_instrument()
    lean = transform(rot_y(math.radians(2.0)))  # a leaning torso sees the table tilted
    T = lean @ instrument_pose(0.2, 0.01, -0.05, 0.02)
    moved = T @ transform(rot_z(turn), np.array([dx, dy, 0.0]))
    assert same_heights(T, moved, instrument)
    assert not same_heights(T, T @ transform(np.eye(3), np.array([0.0, 0.0, 0.002])), instrument)
    assert not same_heights(T, T @ transform(rot_y(math.radians(1.0)), np.zeros(3)), instrument)
