"""`nao-guide bench stop`: how long after the stop key the robot is really safe, measured on the body.

The stop key is pressed at a random moment of a song (an alarm of the simulation's clock sets the stop
request, as the terminal's key does from its own thread). From that moment the simulation's truth is read
every 2 ms: the robot is safe from the first moment after which both beater heads stay at least 10 mm
clear of every bar and every arm joint turns slower than 0.05 rad/s, to the end of the watch. A beater
touching the instrument after the press (a stroke that begins after it) is counted as a strike after the
press. The worlds are bench play's trials (robot profiles, grips, lighting); each plays its song once
through first (perceiving, servoing, the learning strikes), then once for every press.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge, SessionSpec, assemble
from nao_guide.bench.play import TEMPO, Conditions, before_the_torso, playable_song, shipped_songs, trial_scenario
from nao_guide.core.frames import apply
from nao_guide.core.instrument import Instrument
from nao_guide.core.nao_model import BEATER_HEAD_RADIUS, SIDES, arm_joint_names
from nao_guide.performer import Performer
from nao_guide.robot.sim.world import Simulation

CLEAR_MM = 10.0
"""Both beater heads at least this far from every bar ..."""
STILL_RAD_S = 0.05
"""... and every arm joint slower than this: safe."""
SAMPLE_S = 0.002
"""The truth is read this often after the press."""
WATCH_S = 2.5
"""... for this long (the robot must be safe well within it, and stay so)."""
LIMIT_S = 0.300
"""The figure to stay under (issue 17)."""
DEFAULT_PRESSES = 100
DEFAULT_WORLDS = 10


def bar_clearance(sim: Simulation, instrument: Instrument, head_torso: np.ndarray) -> float:
    """Metres from a beater head's surface to the nearest bar's top face (negative: pressed into it), in the
    true instrument pose."""
    p = apply(np.linalg.inv(sim.true_instrument_pose()), head_torso)
    gaps = []
    for bar in instrument.bars:
        dx = max(abs(float(p[0]) - bar.x) - bar.width / 2, 0.0)
        dy = max(abs(float(p[1])) - bar.length / 2, 0.0)
        gaps.append(math.sqrt(dx * dx + dy * dy + float(p[2]) ** 2) * (1.0 if p[2] >= 0 else -1.0))
    return min(gaps) - BEATER_HEAD_RADIUS


@dataclass
class StopWatch:
    """Reads the truth every SAMPLE_S from the press for WATCH_S (alarms of the simulation's clock)."""

    sim: Simulation
    instrument: Instrument
    pressed_at: float
    samples: list[tuple[float, bool]] = field(default_factory=list)
    """(time, safe) at each reading."""
    lowest_mm: float = math.inf
    """The heads' least clearance over the watch."""

    def start(self) -> None:
        self.sim.at(self.pressed_at, self._read)

    def _read(self) -> None:
        sim = self.sim
        clear = min(bar_clearance(sim, self.instrument, sim.true_beater_head(side)) for side in SIDES) * 1000.0
        names = [n for side in SIDES for n in arm_joint_names(side)]
        still = float(np.max(np.abs(sim.true_joint_velocities(names)))) < STILL_RAD_S
        self.lowest_mm = min(self.lowest_mm, clear)
        self.samples.append((sim.time, clear >= CLEAR_MM and still))
        if sim.time < self.pressed_at + WATCH_S:
            sim.at(sim.time + SAMPLE_S, self._read)

    @property
    def done(self) -> bool:
        return bool(self.samples) and self.samples[-1][0] >= self.pressed_at + WATCH_S - SAMPLE_S

    def safe_after(self) -> float:
        """Seconds from the press to the first reading after which every reading is safe (inf: never)."""
        if not self.samples or not self.samples[-1][1]:
            return math.inf
        k = len(self.samples)
        while k > 0 and self.samples[k - 1][1]:
            k -= 1
        return max(0.0, self.samples[k][0] - self.pressed_at)

    def strikes_after(self) -> int:
        return len(self.contacts_after())

    def contacts_after(self) -> list[tuple[float, str, int | None]]:
        """(ms after the press, kind, bar) of every stroke that began after the press."""
        return [(round((hit.time - self.pressed_at) * 1000.0, 1), hit.kind, hit.bar)
                for hit in self.sim.hits.since(self.pressed_at) if hit.time > self.pressed_at]


@dataclass(frozen=True)
class Press:
    world: int
    at_s: float
    """Seconds into the song."""
    safe_s: float
    strikes_after: int
    lowest_mm: float
    contacts: tuple[tuple[float, str, int | None], ...] = ()
    """(ms after the press, kind, bar) of each of them: one in flight when the key was pressed touches
    within the motors' delay."""


def _presses_in_world(index: int, seed: int, presses: int, knowledge: Knowledge, rng: np.random.Generator,
                      say: Callable[[str], None]) -> list[Press]:
    scenario, _ = trial_scenario(index, seed, Conditions())
    parts = assemble(SessionSpec(scenario=scenario), knowledge)
    out: list[Press] = []
    try:
        sim = parts.sim
        if sim is None:
            raise RuntimeError("bench stop runs in the simulation only")
        before_the_torso(sim)
        performer: Performer = parts.performer()
        song = playable_song(shipped_songs(knowledge.instrument), index, knowledge.instrument)
        performer.play(song, TEMPO, slower=True)  # perceived, servoed, the bars' sounds learnt
        start = sim.time
        performer.play(song, TEMPO, slower=True)
        length = sim.time - start
        while len(out) < presses:
            performer.clear_stop()
            begin = sim.time
            watch = StopWatch(sim, knowledge.instrument, begin + float(rng.uniform(0.05, 0.95)) * length)
            sim.at(watch.pressed_at, performer.request_stop)
            watch.start()
            report = performer.play(song, TEMPO, slower=True)
            sim.advance_to(watch.pressed_at + WATCH_S + SAMPLE_S)
            if not report.stopped:  # this play was shorter than the one measured (no re-servo): again, earlier
                length = min(length, watch.pressed_at - begin)
                continue
            out.append(Press(index, round(watch.pressed_at - begin, 3), watch.safe_after(), watch.strikes_after(),
                             round(watch.lowest_mm, 1), tuple(watch.contacts_after())))
            p = out[-1]
            say(f"world {index}, press at {p.at_s:.2f} s: safe after {p.safe_s * 1000:.0f} ms, "
                f"{p.strikes_after} strikes after, lowest {p.lowest_mm:.1f} mm")
    finally:
        parts.close()
    return out


def run_stop_benchmark(presses: int = DEFAULT_PRESSES, worlds: int = DEFAULT_WORLDS, seed: int = 0,
                       knowledge: Knowledge | None = None,
                       progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """`presses` stop presses spread over `worlds` worlds; the JSON-ready figures."""
    say = progress or (lambda _m: None)
    knowledge = knowledge or Knowledge.load(simulated=True)
    rng = np.random.default_rng([seed, 17])
    every: list[Press] = []
    for w in range(worlds):
        count = presses // worlds + (1 if w < presses % worlds else 0)
        if count:
            every.extend(_presses_in_world(w, seed, count, knowledge, rng, say))
    return summarize(every, seed)


def _ms(seconds: float) -> float:
    return round(float(seconds) * 1000.0, 1)


def summarize(presses: list[Press], seed: int) -> dict[str, Any]:
    safe = np.array([p.safe_s for p in presses], float)
    finite = safe[np.isfinite(safe)]
    return {
        "seed": seed, "presses": len(presses), "worlds": len({p.world for p in presses}),
        "safe_ms": {"median": _ms(np.median(safe)) if len(safe) else None,
                    "max": _ms(np.max(safe)) if len(safe) else None,
                    "p95": _ms(np.percentile(safe, 95)) if len(safe) else None},
        "never_safe": int(len(safe) - len(finite)),
        "within_limit": int(np.sum(safe <= LIMIT_S)),
        "strikes_after_press": int(sum(p.strikes_after for p in presses)),
        "lowest_clearance_mm": min((p.lowest_mm for p in presses), default=None),
        "safe_means": f"both beater heads >= {CLEAR_MM:g} mm from every bar and every arm joint < "
                      f"{STILL_RAD_S:g} rad/s (the simulation's truth), from then on",
        "per_press": [{"world": p.world, "at_s": p.at_s, "safe_ms": _ms(p.safe_s) if math.isfinite(p.safe_s) else None,
                       "strikes_after": p.strikes_after, "lowest_mm": p.lowest_mm,
                       "contacts_after": [list(c) for c in p.contacts]} for p in presses],
    }


__all__ = ["CLEAR_MM", "DEFAULT_PRESSES", "DEFAULT_WORLDS", "LIMIT_S", "STILL_RAD_S", "Press", "StopWatch",
           "bar_clearance", "run_stop_benchmark", "summarize"]
