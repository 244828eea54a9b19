"""`nao-guide demo --random N`: the headless session (headless.py) over many random scenarios, a benchmark
of the whole visit.

    summary = run_random(n, seed, ...)

Each scenario has the visitor drop the instrument off somewhere (seeded), one of the lighting presets, a
v5, v6 (invented joint-error tables, not measured robots) or random robot profile, beaters handed over
with random grips and a little clutter. The summary says whether the instrument was placed in every one,
the seconds from "please put the metallophone in front of me" to "good position" (median, max, p90) and
how many songs were played right.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge
from nao_guide.bench.resume import RESUME_KEY, resumed, run_key
from nao_guide.bench.scenarios import PRESETS, PROFILES, GripLimits, random_grips
from nao_guide.core.instrument import instrument_file, load_instrument
from nao_guide.core.music.song import Song
from nao_guide.core.nao_model import Side
from nao_guide.headless import load_song, run_session, summary_lines, write_json
from nao_guide.robot.sim.realism import DEFAULT_REALISM, Realism
from nao_guide.robot.sim.scenario import Scenario, default_scenario, with_overrides

GRIP_MAX_MM = 15.0
"""Random scenarios: beaters handed over up to this far off along the stick (a person who looked at the
yellow line; the servo corrects up to about 25 mm)."""
GRIP_LIMITS = GripLimits(along_mm=GRIP_MAX_MM, around_deg=4.0, tilt_deg=2.0)
MAX_CLUTTER = 4
"""Fewer than this many objects lie about on the table (0 to 3)."""
SCENARIO_STREAM = 0xDE30
"""Mixed into the seed so that the random demo's draws are its own."""


def random_scenario(index: int, seed: int, realism: Realism = DEFAULT_REALISM,
                    instrument: Path | None = None) -> Scenario:
    """Scenario `index` of a random run: visitor placement (seeded drop-off), one of the lighting presets,
    a v5, v6 (invented joint-error tables, not measured robots) or random robot profile, beaters handed
    over with random grips, a little clutter; in the world of `realism` (the lab unless told), with the
    instrument file `instrument` on the table (None: the shipped one)."""
    rng = np.random.default_rng([seed, index, SCENARIO_STREAM])
    grips = random_grips(rng, GRIP_LIMITS)
    return with_overrides(
        default_scenario(realism), name=f"demo-random-{seed}-{index}", seed=int(seed * 1000 + index),
        instrument__mode="visitor", instrument__file=instrument,
        lighting__preset=PRESETS[int(rng.integers(len(PRESETS)))],
        robot__profile=PROFILES[index % len(PROFILES)], beaters__in_hands=False,
        beaters__left=grips[Side.LEFT], beaters__right=grips[Side.RIGHT],
        scene__count=int(rng.integers(0, MAX_CLUTTER)))


def run_random(n: int, seed: int, song: str | Song | None = None, lang: str = "en",
               progress: Callable[[str], None] | None = None, json_path: Path | str | None = None,
               visitor_config: Any = None, realism: Realism = DEFAULT_REALISM, resume: bool = False,
               instrument: str | None = None) -> dict[str, Any]:
    """n random scenarios; the summary (also written to `json_path` after every scenario, so a long run
    can be watched and is not lost). `resume`: go on from the scenarios `json_path` already holds
    (bench/resume.py: only if it was made by this same run). `instrument`: a file or shipped name (None:
    the shipped one)."""
    def tell(done: int, total: int) -> None:
        if progress is not None and done == total:
            progress(f"reach table {done}/{total}")

    file = instrument_file(instrument) if instrument else None
    the_instrument = load_instrument(file)
    the_song = load_song(song, the_instrument)
    key = run_key("demo --random", seed=seed, song=the_song.title, lang=lang, realism=realism,
                  visitor=repr(visitor_config), instrument=the_instrument.geometry_id)
    kept = resumed(json_path, key, "sessions") if resume else None
    sessions: list[dict[str, Any]] = list(kept["sessions"])[:n] if kept else []
    if sessions and progress is not None:
        progress(f"going on after the {len(sessions)} scenarios in {json_path}")
    knowledge = Knowledge.load(table_progress=tell, instrument=the_instrument, simulated=True,
                               progress=progress)
    summary = _summarized(sessions, n, seed, the_song.title, lang, realism, key)
    for i in range(len(sessions), n):
        s = run_session(random_scenario(i, seed, realism, file), the_song, lang, None, knowledge, visitor_config)
        s.pop("transcript")
        sessions.append(s)
        if progress is not None:
            progress(f"[{i + 1}/{n}] {s['scenario']}: " + summary_lines(s)[0].removeprefix("summary: "))
        summary = _summarized(sessions, n, seed, the_song.title, lang, realism, key)
        if json_path is not None:
            write_json(Path(json_path), summary)
    return summary


def _summarized(sessions: list[dict[str, Any]], n: int, seed: int, song: str, lang: str, realism: Realism,
                key: dict[str, Any]) -> dict[str, Any]:
    summary = summarize_random(sessions, n, seed, song, lang)
    summary["realism"] = realism
    summary[RESUME_KEY] = key
    return summary


def summarize_random(sessions: list[dict[str, Any]], n: int, seed: int, song: str, lang: str) -> dict[str, Any]:
    """The random run's figures over the sessions so far (`n` asked for)."""
    times = np.array([s["placement_seconds"] for s in sessions if s["placed"]], dtype=float)
    notes = sum(s["ground_truth"]["notes"] for s in sessions if s["ground_truth"])
    right = sum(s["ground_truth"]["right"] for s in sessions if s["ground_truth"])
    return {
        "scenarios": len(sessions),
        "requested": n,
        "seed": seed,
        "song": song,
        "lang": lang,
        "placed": sum(1 for s in sessions if s["placed"]),
        "placed_in_every_one": all(s["placed"] for s in sessions),
        "placement_seconds": {
            "median": float(np.median(times)) if len(times) else None,
            "max": float(np.max(times)) if len(times) else None,
            "p90": float(np.percentile(times, 90)) if len(times) else None,
        },
        "songs_right": sum(1 for s in sessions if s["song_right"]),
        "notes": {"planned": notes, "right": right},
        "restarts": sum(s["restarts"] for s in sessions),
        "regrips": sum(s["regrips"] for s in sessions),
        "ok": sum(1 for s in sessions if s["ok"]),
        "wall_seconds": round(sum(s["wall_seconds"] for s in sessions), 1),
        "sessions": sessions,
    }


__all__ = ["GRIP_LIMITS", "GRIP_MAX_MM", "random_scenario", "run_random", "summarize_random"]
