"""The whole session headless, in the simulation, with a simulated visitor: `nao-guide demo`.

    code = run_headless(scenario=None, song=None, lang="en", out=sys.stdout)    # one session, 0: all right

`run_headless` is THE headless entry: `nao-guide demo` calls it, and `nao-guide` with no terminal (no TTY:
CI, a pipe) falls back to it with its defaults (the demo scenario, the demo song, English). It prints a
transcript (simulated time, what the robot said and did, what the visitor did) and a summary; the exit code
is 0 only if the instrument was placed and the song was played with every note right, scored by the
simulation's hit events (ground truth, labelled as such; the guide itself never sees it).

Many random sessions (`nao-guide demo --random N`) are a benchmark: bench/demo.py.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from nao_guide.assembly import Knowledge, SessionSpec, assemble
from nao_guide.core.atomic import write_text_atomic
from nao_guide.core.instrument import Instrument
from nao_guide.core.music.song import Song
from nao_guide.guide import (
    DEFAULT_GUIDE,
    Finished,
    GuideConfig,
    GuideEvent,
    GuideResult,
    NoteStruck,
    Placed,
    Pointed,
    Problem,
    Said,
    ServoProgress,
    StageChanged,
)

DEMO_SONG = "hot_cross_buns"
"""Short (4 measures, 17 notes), so a scenario does not take long."""


def demo_scenario() -> Any:
    """The default demo: the visitor brings the instrument and hands over the beaters (grips a little off)."""
    from nao_guide.robot.sim.scenario import Grip, default_scenario, with_overrides

    return with_overrides(default_scenario(), name="demo", seed=7, instrument__mode="visitor",
                          beaters__in_hands=False, beaters__left=Grip(along_mm=6.0, around_deg=2.0),
                          beaters__right=Grip(along_mm=-8.0, tilt_deg=1.5))


@dataclass
class Transcript:
    """Lines of a session as they happen, written to `out` (None: kept only)."""

    out: IO[str] | None = None
    lines: list[str] = field(default_factory=list)
    start: float = 0.0

    def add(self, t: float, who: str, what: str) -> None:
        line = f"[{t - self.start:7.1f} s] {who:8s} {what}"
        self.lines.append(line)
        if self.out is not None:
            print(line, file=self.out, flush=True)


def _describe(event: GuideEvent) -> tuple[str, str] | None:
    if isinstance(event, Said):
        return "robot", f'says: "{event.text}"' + (f"  [{event.advice.describe()}]" if event.advice else "")
    if isinstance(event, StageChanged):
        return "stage", event.stage.value
    if isinstance(event, Pointed):
        return "robot", f"points the way with its {event.side.value} arm"
    if isinstance(event, Placed):
        return "robot", f"good position {event.seconds:.1f} s after asking for the metallophone"
    if isinstance(event, ServoProgress):
        return ("servo", event.message) if not event.heads else None
    if isinstance(event, NoteStruck):
        side = event.side.value if event.side else ""
        return "robot", f"plays note {event.index + 1}/{event.total} {event.note} ({side} arm)"
    if isinstance(event, Problem):
        return "problem", event.message
    if isinstance(event, Finished):
        return "robot", "session over"
    return None


def run_session(scenario: Any, song: Song, lang: str = "en", out: IO[str] | None = None,
                knowledge: Knowledge | None = None, visitor_config: Any = None,
                guide_config: GuideConfig = DEFAULT_GUIDE) -> dict[str, Any]:
    """One headless session; returns its summary (see `run_headless`). `knowledge`: the reach table and
    key-frames when a run of many sessions has loaded them already."""
    from nao_guide.robot.sim.scoring import score_report
    from nao_guide.robot.sim.visitor import DEFAULT_VISITOR, SimVisitor

    wall = time.perf_counter()
    known = knowledge or Knowledge.load(instrument=scenario.instrument.load_instrument(), simulated=True)
    parts = assemble(SessionSpec(scenario=scenario, prepare_views=True), known)
    sim = parts.sim
    try:
        if sim is None:
            raise RuntimeError("the headless session runs in the simulation only")
        transcript = Transcript(out, start=sim.time)
        visitor = SimVisitor(sim, visitor_config or DEFAULT_VISITOR,
                             log=lambda t, what: transcript.add(t, "visitor", what))
        asked_at: list[float] = []

        def listen(event: GuideEvent) -> None:
            if isinstance(event, Said) and event.key == "place_request":
                asked_at.append(event.time)
            line = _describe(event)
            if line is not None:
                transcript.add(event.time, *line)

        guide = parts.guide(listener=listen, lang=lang, sim_hooks=visitor, config=guide_config)
        result = guide.run(song)
        truth = _ground_truth(result, sim, score_report)
        summary = _summary(scenario, song, result, truth, sim.time, time.perf_counter() - wall, visitor.moves)
    finally:
        parts.close()
    summary["transcript"] = transcript.lines
    return summary


def _ground_truth(result: GuideResult, sim: Any, score_report: Any) -> dict[str, Any] | None:
    report = result.report
    if report is None:
        return None
    score = score_report(report, sim.hits.events)
    missing = max(0, report.planned - report.played)
    return {"right": score.right, "wrong": score.wrong, "missed": score.missed + missing,
            "notes": report.planned}


def _summary(scenario: Any, song: Song, result: GuideResult, truth: dict[str, Any] | None, sim_seconds: float,
             wall_seconds: float, visitor_moves: int) -> dict[str, Any]:
    song_right = bool(truth is not None and result.played and truth["notes"] > 0
                      and truth["right"] == truth["notes"] and truth["wrong"] == 0 and truth["missed"] == 0)
    return {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "lighting": scenario.lighting.preset,
        "profile": scenario.robot.profile,
        "grips_mm": {"left": scenario.beaters.left.along_mm, "right": scenario.beaters.right.along_mm},
        "placed": result.placed,
        "placement_seconds": None if math.isnan(result.placement_seconds) else round(result.placement_seconds, 2),
        "advice_given": result.advice_given,
        "visitor_moves": visitor_moves,
        "restarts": result.restarts,
        "regrips": result.regrips,
        "song": song.title,
        "played": result.played,
        "ground_truth": truth,
        "song_right": song_right,
        "stopped": result.stopped,
        "reason": result.reason,
        "simulated_seconds": round(sim_seconds, 1),
        "wall_seconds": round(wall_seconds, 1),
        "ok": bool(result.placed and song_right),
    }


def summary_lines(s: dict[str, Any]) -> list[str]:
    placed = (f"placed after {s['placement_seconds']:.1f} s ({s['advice_given']} instructions, "
              f"{s['visitor_moves']} moves by the visitor)" if s["placed"] else f"not placed ({s['reason']})")
    gt = s["ground_truth"]
    played = ("not played" if gt is None else
              f"{s['song']}: GROUND TRUTH (simulation's hit events) {gt['right']} right, {gt['wrong']} wrong, "
              f"{gt['missed']} missed of {gt['notes']} notes")
    return [f"summary: {placed}; {played}; {s['simulated_seconds']:.0f} s simulated, {s['wall_seconds']:.0f} s "
            f"wall; {'OK' if s['ok'] else 'NOT OK'}"]


def load_song(song: str | Song | None, instrument: Instrument | None = None) -> Song:
    """A song by name (None: DEMO_SONG), read against `instrument` (default: the shipped one)."""
    if isinstance(song, Song):
        return song
    from nao_guide.core.music.library import SongLibrary

    return SongLibrary(instrument=instrument).load(song or DEMO_SONG)


def run_headless(scenario: Any = None, song: str | Song | None = None, lang: str = "en",
                 out: IO[str] | None = sys.stdout, json_path: Path | str | None = None) -> int:
    """One whole session with the simulated visitor, transcript and summary on `out`; returns the exit code
    (0: placed, and the song played with every note right by the simulation's ground truth; 1 otherwise).
    `scenario`: a Scenario (None: `demo_scenario()`; a fixed-placement scenario is switched to the visitor
    bringing the instrument); `song`: a library name, a Song or None (DEMO_SONG)."""
    from nao_guide.robot.sim.scenario import with_overrides

    sc = scenario if scenario is not None else demo_scenario()
    if sc.instrument.mode != "visitor" or sc.beaters.in_hands:
        sc = with_overrides(sc, instrument__mode="visitor", beaters__in_hands=False)
    summary = run_session(sc, load_song(song, sc.instrument.load_instrument()), lang, out)
    if out is not None:
        for line in summary_lines(summary):
            print(line, file=out, flush=True)
    if json_path is not None:
        write_json(Path(json_path), summary)
    return 0 if summary["ok"] else 1


def write_json(path: Path, data: dict[str, Any]) -> None:
    """A summary as indented JSON, written atomically (its folder made if need be)."""
    write_text_atomic(path, json.dumps(data, indent=2) + "\n")
