"""Beater-bar contacts: with the lab's contact a strike touches for a few milliseconds and the head bounces
off while the arm still drives it down; with today's (no [contacts] keys) the hit events are as before."""

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.robot.sim.aim import strike_bar
from nao_guide.robot.sim.contacts import LAB_CONTACTS, Contacts
from nao_guide.robot.sim.scenario import default_scenario, scenario_from_text, with_overrides
from nao_guide.robot.sim.world import Simulation

QUIET = with_overrides(default_scenario("twin"), camera__noise=0.0, camera__blur=0.0, scene__count=0)
DOWN_TIME = 0.03
"""strike_bar's flick: down for 30 ms (aimed well past the bar), back up for 30 ms."""


def _strike(contacts: Contacts, bar: int = 3) -> tuple[list, list[tuple[float, bool, float]], float]:
    """Strike `bar` with the left beater; the hit events, and per physics step of the flick
    (time after the flick starts, head touching a bar, head's vertical speed)."""
    s = Simulation(with_overrides(QUIET, contacts=contacts))
    side = nm.Side.LEFT
    head = s.model.geom(side.prefix + "BeaterHead").id
    bars = {s.model.geom(f"bar{b.index}").id for b in s.instrument.bars}
    trace: list[tuple[float, bool, float]] = []
    step = s.step

    def traced_step(n: int = 1) -> None:
        for _ in range(n):
            before = s.true_beater_head(side)
            step(1)
            pairs = s.data.contact.geom[: s.data.ncon]
            touching = any(head in (a, b) and ({a, b} & bars) for a, b in pairs)
            trace.append((s.time, touching, (s.true_beater_head(side)[2] - before[2]) / s.dt))

    s.step = traced_step  # type: ignore[method-assign]
    t0 = strike_bar(s, side, bar, down_time=DOWN_TIME)
    events = s.hits.since(t0)
    s.close()
    return events, [(t - t0, on, vz) for t, on, vz in trace if t >= t0], t0


def _touches(trace: list[tuple[float, bool, float]]) -> list[tuple[float, float]]:
    spans: list[list[float]] = []
    prev = False
    for t, on, _ in trace:
        if on and not prev:
            spans.append([t, t])
        if on:
            spans[-1][1] = t
        prev = on
    return [(a, b) for a, b in spans]


def test_lab_contacts_touch_for_a_few_ms_and_the_head_bounces():
    events, trace, _ = _strike(Contacts(**LAB_CONTACTS))
    assert [(e.kind, e.bar) for e in events] == [("bar", 3)]
    touches = _touches(trace)
    first_start, first_end = touches[0]
    dt = trace[1][0] - trace[0][0]
    first = first_end - first_start + dt
    assert 0.001 <= first <= 0.005, touches
    assert np.isclose(events[0].first_touch, first) and events[0].touches == len(touches) > 1
    # It left the bar while the arm still drove it down: a bounce, not the arm lifting it.
    assert touches[1][0] - first_end > dt and first_end < DOWN_TIME
    after = [vz for t, on, vz in trace if first_end < t < touches[1][0]]
    assert max(after) > 0.05, after  # moving up, m/s


def test_todays_contacts_press_for_tens_of_ms_and_keep_their_hit_events():
    events, _, _ = _strike(Contacts())
    assert [(e.kind, e.bar) for e in events] == [("bar", 3)]
    assert 0.015 <= events[0].until - events[0].time <= 0.045
    assert events[0].first_touch > 0.005  # pressed on, no bounce
    # Explicitly writing today's values in the file gives the same strike.
    same = scenario_from_text("[contacts]\ntimeconst_ms = 4.0\ndampratio = 0.6")
    again, _, _ = _strike(same.contacts)
    assert [(e.kind, e.bar) for e in again] == [("bar", 3)]
    assert np.isclose(again[0].speed, events[0].speed, rtol=0.05)
