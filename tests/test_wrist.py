"""The strikes' timing learned from the wrists' encoders: the blow is where the flick is stopped."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from nao_guide.bench.play import SCALE, TEMPO, Conditions, before_the_torso, trial_scenario
from nao_guide.core.nao_model import Side, arm_joint_names
from nao_guide.performer.schedule import Action
from nao_guide.performer.wrist import MIN_STRIKES, WATCH_POLL, WristWatch

REST = 0.3
FLICK = 2.0
"""rad/s toward the bar (WristYaw up)."""


class Wrist:
    """A wrist that rests, flicks up at FLICK from `begin` and is stopped by the bar at `blow` (it springs
    back a little, then rests on it)."""

    def __init__(self) -> None:
        self.now = 0.0
        self.begin = self.blow = -1.0

    def angle(self) -> float:
        if self.now < self.begin:
            return REST
        flight = min(self.now, self.blow) - self.begin
        back = 0.004 * np.sin(min(self.now - self.blow, 0.01) * 300) if self.now > self.blow else 0.0
        return REST + FLICK * flight - back

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self.angle()])


def strike(watch: WristWatch, wrist: Wrist, side: Side, start: float, late: float) -> None:
    """One strike begun at `start`, planned to meet the bar 60 ms later, that meets it `late` after that."""
    names = arm_joint_names(side)
    times = np.arange(1, 25) * 0.005
    angles = np.tile(np.zeros(5), (len(times), 1))
    angles[:, 4] = REST + np.concatenate([np.linspace(0.0, 0.3, 12), np.linspace(0.3, 0.0, 12)])
    angles[-1, 4] = REST
    note = SimpleNamespace(planned=SimpleNamespace(side=side), onset=start + 0.06)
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


def test_in_the_lab_the_notes_come_on_time_once_the_wrists_are_read() -> None:
    """The lab arm's wrist follows later than the strike's servo model (soft near its target, its torque
    saturating): notes came 12 ms late (median) on this trial's scale; read through the learning strikes,
    within a few milliseconds."""
    from nao_guide.assembly import Knowledge, SessionSpec, assemble
    from nao_guide.robot.sim.scoring import score_report

    scenario, _ = trial_scenario(0, 0, Conditions())
    parts = assemble(SessionSpec(scenario=scenario), Knowledge.load())
    try:
        assert parts.sim is not None
        before_the_torso(parts.sim)
        performer = parts.performer(servo_enabled=True)
        score = score_report(performer.play(SCALE, TEMPO), parts.sim.hits.events)
        assert score.right == len(score.notes)
        assert set(performer.contact_lateness) == {Side.LEFT, Side.RIGHT}
        assert all(0.005 < late < 0.03 for late in performer.contact_lateness.values())
        assert abs(float(np.median(score.onset_errors()))) < 0.006
    finally:
        parts.close()
