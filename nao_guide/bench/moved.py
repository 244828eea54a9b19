"""`nao-guide bench moved`: is a pushed instrument caught while the robot plays, and is a still one never
taken for moved?

Each trial is a `bench play` trial (robot, grips, lamp, placement), played with our servo. Once the robot
has got ready (perceived, servoed, learnt its bars) it plays a song, and at a drawn note of it the
simulated visitor pushes the instrument across the table by 3 to 8 mm in a drawn direction, turned by up
to a degree. The push is caught when the song pauses with "the instrument moved" after it; every such
pause before the push is a false alarm. The robot never reads the truth: it decides from its own looks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge, SessionSpec, assemble
from nao_guide.bench.play import (
    Conditions,
    before_the_torso,
    play_at_tempo,
    playable_song,
    shipped_songs,
    trial_scenario,
)
from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.music.song import Song
from nao_guide.performer import NoteStruck, Paused, PlayEvent
from nao_guide.performer.moved import INSTRUMENT_MOVED
from nao_guide.performer.records import DEFAULT_PLAY, PlayConfig
from nao_guide.robot.sim.scoring import score_report

PUSH_STREAM = 41
"""Seed stream of the pushes (distance, direction, turn, the note)."""


@dataclass(frozen=True)
class PushLimits:
    smallest: float = 0.003
    largest: float = 0.008
    """The push's distance is drawn between these (m)."""
    turn: float = math.radians(1.0)
    """... and its turn within ± this (rad)."""
    first_note: int = 4
    last_note: int = 14
    """The push comes at a note drawn between these (of the song, from 0)."""


@dataclass(frozen=True)
class Push:
    distance: float
    direction: float
    turn: float
    note: int


def draw_push(index: int, seed: int, limits: PushLimits = PushLimits()) -> Push:
    rng = np.random.default_rng([seed, index, PUSH_STREAM])
    return Push(float(rng.uniform(limits.smallest, limits.largest)), float(rng.uniform(-math.pi, math.pi)),
                float(rng.uniform(-limits.turn, limits.turn)), int(rng.integers(limits.first_note,
                                                                                 limits.last_note + 1)))


def moved_trial(index: int, seed: int, knowledge: Knowledge, conditions: Conditions | None = None,
                limits: PushLimits = PushLimits(), song: Song | None = None, servo: bool = True,
                config: PlayConfig = DEFAULT_PLAY) -> dict[str, Any]:
    """One trial: its push, whether and how soon it was caught, the false alarms, the looks (`song`: instead
    of the trial's; `servo`, `config`: a test's shorter session)."""
    scenario, _ = trial_scenario(index, seed, conditions or Conditions())
    push = draw_push(index, seed, limits)
    pushed_at: list[float] = []
    moved_pauses: list[float] = []
    parts = assemble(SessionSpec(scenario=scenario), knowledge)
    try:
        sim = parts.sim
        assert sim is not None, "bench moved runs in the simulation only"
        before_the_torso(sim)

        def push_now() -> None:
            T = sim.instrument_on_table()
            sim.place_instrument(instrument_pose(
                float(T[0, 3]) + push.distance * math.cos(push.direction),
                float(T[1, 3]) + push.distance * math.sin(push.direction), float(T[2, 3]),
                planar_yaw(T) + push.turn))
            pushed_at.append(sim.time)

        armed = [False]

        def hear(event: PlayEvent) -> None:
            if isinstance(event, Paused) and event.message.startswith(INSTRUMENT_MOVED):
                moved_pauses.append(event.time)
            if armed[0] and isinstance(event, NoteStruck) and event.index == push.note:
                armed[0] = False
                push_now()

        performer = parts.performer(progress=hear, servo_enabled=servo, config=config)
        ready = performer.prepare()
        instrument = parts.detector.instrument
        song = song or playable_song(shipped_songs(instrument), index, instrument)
        armed[0] = ready
        report = play_at_tempo(performer, song) if ready else None
        caught = [t for t in moved_pauses if pushed_at and t >= pushed_at[0]]
        false_alarms = [t for t in moved_pauses if not pushed_at or t < pushed_at[0]]
        score = score_report(report, sim.hits.events) if report is not None else None
        return {
            "index": index, "profile": scenario.robot.profile, "lighting": scenario.lighting.preset,
            "song": song.title, "ready": ready, "pushed": bool(pushed_at),
            "push_mm": round(push.distance * 1000, 2), "turn_deg": round(math.degrees(push.turn), 2),
            "caught": bool(caught), "seen_after_s": round(caught[0] - pushed_at[0], 2) if caught else None,
            "false_alarms": len(false_alarms), "looks": len(performer.glances),
            "looks_found": sum(g.found for g in performer.glances),
            "right": score.right if score is not None else 0, "notes": len(score.notes) if score is not None else 0,
        }
    finally:
        parts.close()


def summarize(trials: list[dict[str, Any]], seed: int) -> dict[str, Any]:
    pushed = [t for t in trials if t["pushed"]]
    caught = [t for t in pushed if t["caught"]]
    after = [t["seen_after_s"] for t in caught]
    missed = sorted(t["push_mm"] for t in pushed if not t["caught"])
    return {
        "trials": len(trials), "seed": seed, "pushes": len(pushed), "caught": len(caught),
        "caught_rate": len(caught) / len(pushed) if pushed else math.nan,
        "missed_pushes_mm": missed,
        "seen_after_s": {"median": float(np.median(after)), "max": float(max(after))} if after else None,
        "false_alarms": sum(t["false_alarms"] for t in trials),
        "looks": sum(t["looks"] for t in trials), "looks_found": sum(t["looks_found"] for t in trials),
        "notes_right": sum(t["right"] for t in trials), "notes": sum(t["notes"] for t in trials),
        "not_ready": [t["index"] for t in trials if not t["ready"]],
    }


def run_moved_benchmark(trials: int, seed: int = 0, conditions: Conditions | None = None,
                        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    knowledge = Knowledge.load(instrument=(conditions or Conditions()).load_instrument(), simulated=True,
                               progress=progress)
    done = []
    for i in range(trials):
        t = moved_trial(i, seed, knowledge, conditions)
        done.append(t)
        if progress is not None:
            seen = (f"caught after {t['seen_after_s']} s" if t["caught"] else "NOT caught" if t["pushed"]
                    else "not pushed: the robot did not get ready to play")
            progress(f"trial {i} ({t['profile']}, {t['lighting']}): pushed {t['push_mm']} mm, {t['turn_deg']:+} deg "
                     f"-> {seen}; {t['false_alarms']} false alarm(s); {t['looks_found']}/{t['looks']} looks")
    result = summarize(done, seed)
    result["trial_records"] = done
    return result


__all__ = ["Push", "PushLimits", "draw_push", "moved_trial", "run_moved_benchmark", "summarize"]
