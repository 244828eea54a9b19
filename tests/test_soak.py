"""`nao-guide soak` (nao_guide/bench/soak.py): its verdicts over a day's visits, and the leak counters it reads."""

from __future__ import annotations

import gc
from typing import Any

from nao_guide.bench.soak import open_files, resident_mb, summarize
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation, live_worlds


def _rows(n: int, grow_mb: float = 0.0, slower: float = 1.0, threads_end: int = 3) -> list[dict[str, Any]]:
    return [{"visit": i + 1, "wall_s": 60.0 * (slower if i >= n - 20 else 1.0), "rss_mb": 900.0 + grow_mb * i / n,
             "threads": threads_end if i == n - 1 else 3, "open_files": 6, "worlds_alive": 0, "song": "x",
             "placed": True, "played": i != 5, "song_right": i != 5, "reason": "no touch on my head" if i == 5 else ""}
            for i in range(n)]


def test_a_steady_day_passes_and_a_leaky_or_slowing_one_does_not() -> None:
    steady = summarize(_rows(60), seed=0)
    assert steady["rss_mb"]["within_limit"] and steady["wall_s"]["within_limit"]
    assert steady["threads"] == {"after_visit_10": 3, "end": 3} and steady["ended_without_a_reason"] == []
    assert steady["placed_and_played"] == 59  # visit 6 ended, with its reason said
    leaky = summarize(_rows(60, grow_mb=120.0), seed=0)
    assert leaky["rss_mb"]["growth"] > 50 and not leaky["rss_mb"]["within_limit"]
    slowing = summarize(_rows(60, slower=1.2), seed=0)
    assert slowing["wall_s"]["ratio"] == 1.2 and not slowing["wall_s"]["within_limit"]
    threads = summarize(_rows(60, threads_end=5), seed=0)
    assert threads["threads"]["end"] != threads["threads"]["after_visit_10"]
    short = summarize(_rows(5), seed=0)  # too few visits for a verdict: none is made up
    assert short["rss_mb"]["growth"] is None and short["wall_s"]["ratio"] is None


def test_the_counters_read_this_process_and_a_closed_world_is_not_counted_alive() -> None:
    assert resident_mb() > 10 and open_files() > 2
    gc.collect()  # (worlds other tests left unreachable are not alive)
    before = live_worlds()
    sim = Simulation(default_scenario("twin"))
    assert live_worlds() == before + 1
    sim.close()
    del sim
    gc.collect()
    assert live_worlds() == before
