"""`nao-guide soak`: a museum's day in one process -- visits back to back, headless, with the simulated
visitor and a song from the library each time, the simulation as fast as it goes -- and after every visit
what a long run leaks: resident memory, threads, open files, worlds (MuJoCo models and renderers) still
alive, and what went wrong.

    figures = run_soak(200, seed=0, json_path="soak.json")

The verdicts are the ones a museum needs (issue 17): memory grows at most 50 MB from visit 10 to the last;
threads and open files are the same at the end as after visit 10; the last 20 visits are as fast as visits
10 to 30 (median wall time within 10 %); every visit ended placed and played, or with a stated reason.
"""

from __future__ import annotations

import gc
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge
from nao_guide.bench.demo import random_scenario
from nao_guide.bench.play import shipped_songs
from nao_guide.headless import run_session, write_json
from nao_guide.robot.sim.scenario import Scenario, with_overrides
from nao_guide.robot.sim.world import live_worlds

BASELINE_VISIT = 10
"""Figures are compared with those after this visit (the caches are warm by then)."""
MEMORY_GROWTH_MB = 50.0
SLOWER_BY = 0.10
LAST = 20
EARLY = (10, 30)
SONG_STREAM = 0x50AC
"""Mixed into the seed for the songs' draws."""


def resident_mb() -> float:
    """This process's resident memory now (Linux /proc; the peak from getrusage elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def open_files() -> int:
    """File descriptors open now (-1 where the system does not tell)."""
    try:
        return len(os.listdir("/proc/self/fd"))
    except OSError:
        return -1


def _visit_scenario(index: int, seed: int, base: Scenario | None) -> Scenario:
    if base is None:
        return random_scenario(index, seed)
    return with_overrides(base, name=f"soak-{index}", seed=int(seed * 1000 + index), instrument__mode="visitor",
                          beaters__in_hands=False)


def run_soak(visits: int, seed: int = 0, base: Scenario | None = None, json_path: Path | str | None = None,
             progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """`visits` visits in this process; the figures (also written to `json_path` after every visit)."""
    say = progress or (lambda _m: None)
    knowledge = Knowledge.load(simulated=True)
    songs = shipped_songs(knowledge.instrument)
    rng = np.random.default_rng([seed, SONG_STREAM])
    rows: list[dict[str, Any]] = []
    for i in range(visits):
        song = songs[int(rng.integers(len(songs)))]
        t0 = time.perf_counter()
        s = run_session(_visit_scenario(i, seed, base), song, "en", None, knowledge)
        gc.collect()
        rows.append({"visit": i + 1, "wall_s": round(time.perf_counter() - t0, 2), "rss_mb": round(resident_mb(), 1),
                     "threads": threading.active_count(), "open_files": open_files(), "worlds_alive": live_worlds(),
                     "song": song.title, "placed": s["placed"], "played": s["played"], "song_right": s["song_right"],
                     "reason": s["reason"]})
        r = rows[-1]
        say(f"visit {i + 1}/{visits}: {r['wall_s']:.0f} s, {r['rss_mb']:.0f} MB, {r['threads']} threads, "
            f"{r['open_files']} files, {r['worlds_alive']} worlds; "
            + ("placed and played" if r["played"] else f"ended: {r['reason'] or 'no reason given'}"))
        if json_path is not None:
            write_json(Path(json_path), summarize(rows, seed))
    return summarize(rows, seed)


def summarize(rows: list[dict[str, Any]], seed: int) -> dict[str, Any]:
    """The verdicts over the visits so far (those that need more visits are None until there are enough)."""
    n = len(rows)
    base = rows[BASELINE_VISIT - 1] if n >= BASELINE_VISIT else None
    last = rows[-1] if rows else None
    early = [r["wall_s"] for r in rows[EARLY[0] - 1:EARLY[1]]]
    late = [r["wall_s"] for r in rows[-LAST:]] if n >= EARLY[1] + LAST else []
    growth = round(last["rss_mb"] - base["rss_mb"], 1) if base and last else None
    ratio = round(float(np.median(late)) / float(np.median(early)), 3) if late and early else None
    unexplained = [r["visit"] for r in rows if not r["played"] and not r["reason"]]
    return {
        "seed": seed, "visits": n,
        "rss_mb": {"after_visit_10": base["rss_mb"] if base else None, "end": last["rss_mb"] if last else None,
                   "growth": growth, "within_limit": None if growth is None else growth <= MEMORY_GROWTH_MB},
        "threads": {"after_visit_10": base["threads"] if base else None, "end": last["threads"] if last else None},
        "open_files": {"after_visit_10": base["open_files"] if base else None,
                       "end": last["open_files"] if last else None},
        "worlds_alive_end": last["worlds_alive"] if last else None,
        "wall_s": {"median_visits_10_30": round(float(np.median(early)), 2) if early else None,
                   "median_last_20": round(float(np.median(late)), 2) if late else None, "ratio": ratio,
                   "within_limit": None if ratio is None else ratio <= 1.0 + SLOWER_BY},
        "placed_and_played": sum(1 for r in rows if r["played"]),
        "songs_right": sum(1 for r in rows if r["song_right"]),
        "ended_without_a_reason": unexplained,
        "per_visit": rows,
    }


__all__ = ["open_files", "resident_mb", "run_soak", "summarize"]
