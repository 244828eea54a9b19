"""`nao-guide bench stop` (nao_guide/bench/stopping.py): the stop key at random moments of a song, measured on
the simulated body. A tiny run here; the 100 presses are a command (README)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge
from nao_guide.bench.stopping import CLEAR_MM, LIMIT_S, StopWatch, bar_clearance, run_stop_benchmark
from nao_guide.core.frames import apply
from nao_guide.core.instrument import load_instrument
from nao_guide.core.nao_model import BEATER_HEAD_RADIUS
from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation


def test_a_heads_clearance_is_its_surfaces_distance_from_the_nearest_bars_top() -> None:
    sim = Simulation(default_scenario("twin"))
    instrument = load_instrument()
    bar = instrument.bars[3]
    T = sim.true_instrument_pose()
    above = apply(T, np.array([bar.x, 0.0, BEATER_HEAD_RADIUS + 0.020]))
    assert math.isclose(bar_clearance(sim, instrument, above), 0.020, abs_tol=1e-6)
    beside = apply(T, np.array([bar.x, bar.length / 2 + 0.030, 0.040]))  # off the bar's end, up a little
    assert math.isclose(bar_clearance(sim, instrument, beside), math.hypot(0.030, 0.040) - BEATER_HEAD_RADIUS,
                        abs_tol=1e-6)
    pressed = apply(T, np.array([bar.x, 0.0, BEATER_HEAD_RADIUS - 0.002]))
    assert bar_clearance(sim, instrument, pressed) < 0.0
    sim.close()


def test_safe_counts_from_the_first_reading_after_which_every_reading_is_safe() -> None:
    watch = StopWatch(sim=None, instrument=None, pressed_at=1.0)  # type: ignore[arg-type]
    watch.samples = [(1.0, False), (1.1, True), (1.2, False), (1.25, True), (1.3, True)]
    assert math.isclose(watch.safe_after(), 0.25)
    watch.samples.append((1.35, False))
    assert watch.safe_after() == math.inf  # not safe at the end of the watch: never


def test_a_few_presses_in_the_lab_leave_the_beaters_clear_and_the_arms_still_in_time(table: Any) -> None:
    knowledge = Knowledge(table, load_keyframe_set(DEFAULT_SET))
    result = run_stop_benchmark(presses=2, worlds=1, seed=0, knowledge=knowledge)
    assert result["presses"] == 2 and len(result["per_press"]) == 2
    assert result["strikes_after_press"] == 0 and result["never_safe"] == 0
    assert result["safe_ms"]["max"] <= LIMIT_S * 1000
    assert result["within_limit"] == 2
    assert str(CLEAR_MM).rstrip("0").rstrip(".") in result["safe_means"]
