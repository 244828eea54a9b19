"""`nao-guide bench play`: whole sessions in the simulation, scored by its hit events (ground truth).

Each trial builds a world with a robot profile (hidden joint offsets: the invented v5 or v6 table, not a
measurement of a real robot, or random ones), beaters held off by up to `max_grip_mm` along the stick (and
a little turned and tilted), one of the thesis' lighting presets and the instrument somewhere in the
accepted region. The performer then does what it does for a visitor: finds the instrument, servos both
beaters, and plays the twelve bars up and down and a song from the library at 120 beats a minute, with its
ear on. The same world is played again without servoing, once more
without servoing with the beaters held right (the thesis' condition: only the robot's own calibration is off),
and once with the thesis' own servo instead of ours (`core/servo/thesis.py`: 1 degree of shoulder pitch, then
1 mm sideways per look, heads found with HoughCircles), its looks counted as ours are.

A note is right when its beater touched its bar, once, and nothing else (`scoring`); a touch that belongs to
no note (a beater brushing the bars on its way to the next) is counted as a stray. Beater-head detection
is measured on its own too: frames with the heads placed at random near their hover points, found heads
against the truth, and frames with a beater taken away (it must be reported "not seen").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from nao_guide.assembly import Knowledge, SessionSpec, assemble
from nao_guide.bench.play_detection import measure_detection
from nao_guide.bench.resume import RESUME_KEY, resumed, run_key
from nao_guide.bench.scenarios import PRESETS, PROFILES, GripLimits, random_grips
from nao_guide.core.frames import apply, instrument_pose, planar_yaw
from nao_guide.core.instrument import Instrument, instrument_file, load_instrument
from nao_guide.core.music.abc_writer import song_from_notes
from nao_guide.core.music.song import Tempo
from nao_guide.core.music.songs import Song, SongLibrary
from nao_guide.core.nao_model import Side
from nao_guide.core.player import TooFast, Unplayable, plan_song
from nao_guide.headless import write_json
from nao_guide.performer import DEFAULT_PLAY, PerformanceReport, Performer, PlayConfig
from nao_guide.robot.sim.realism import DEFAULT_REALISM, Realism
from nao_guide.robot.sim.scenario import Grip, Scenario, default_scenario, with_overrides
from nao_guide.robot.sim.scoring import Score as _Score
from nao_guide.robot.sim.scoring import score_report, stray_contacts
from nao_guide.robot.sim.world import Simulation

TEMPO = 120.0


def scale_song(instrument: Instrument) -> Song:
    """Every bar of `instrument` once up and once down, a beat each (the lowest one two at the end)."""
    midis = [b.midi for b in instrument.bars]
    run = midis + midis[-2::-1]
    notes = [(Fraction(k), Fraction(2 if k == len(run) - 1 else 1), (m,)) for k, m in enumerate(run)]
    return song_from_notes(f"All {len(midis)} bars", notes, instrument, unit=Fraction(1, 4),
                           tempo=Tempo(TEMPO))


SCALE = scale_song(load_instrument())
"""Every bar of the shipped instrument once up and once down."""
GRIP_BINS_MM = (5.0, 10.0, 15.0, 20.0, 25.0)
TRIAL_STREAM = 0xBE7C
"""Mixed into the seed so that the trials' draws are their own."""
TRIAL_RECORDS = "trial_records"
"""The JSON's list of every finished trial, whole (what --resume goes on from)."""
THESIS_PLAY = PlayConfig(servo_method="thesis")
"""The performer with the thesis' servo (everything else as ours)."""


@dataclass
class Score(_Score):
    onsets_at_tempo: list[float] = field(default_factory=list)
    """Onset errors (s) of the notes played at TEMPO (a song too fast for the arms is played slower)."""
    strays: int = 0
    """Contacts that belong to no note (`scoring.stray_contacts`)."""
    heard_against_truth: list[tuple[str, str]] = field(default_factory=list)
    """(heard, outcome) of every note the ear checked: what it heard against what the hit events say."""


PLAY_PROFILES = (*PROFILES, "worn")
"""The profiles of a guided visit's robot, and an old robot's (robot/sim/imprecision.py)."""


@dataclass(frozen=True)
class Conditions:
    profiles: tuple[str, ...] = PLAY_PROFILES
    """Robot profiles the trials cycle through."""
    max_grip_mm: float = 25.0
    """Beaters slide along the stick by up to this (mm, each side drawn on its own) ..."""
    max_turn_deg: float = 10.0
    max_tilt_deg: float = 10.0
    """... and are turned about the forearm and tilted in the hand by up to these (degrees; issue 13)."""
    placement_margin: float = 0.9
    """Share of the accepted region's tolerances that placements are drawn from."""
    height_mm: float = 15.0
    thesis_servo: bool = True
    """Also play each trial with the thesis' servo (a fourth session per trial)."""
    realism: Realism = DEFAULT_REALISM
    """The world the trials start from: "lab", "ideal" or "twin" (robot/sim/realism.py)."""
    instrument: str | None = None
    """The instrument on the table and played: a file or a shipped one's name (None: the shipped one)."""

    def load_instrument(self) -> Instrument:
        return load_instrument(self.instrument)


@dataclass
class Trial:
    index: int
    profile: str
    lighting: str
    grips_mm: dict[str, float]
    song: str
    servo: dict[str, Any] = field(default_factory=dict)
    without_servo: dict[str, Any] = field(default_factory=dict)
    grip_right_without_servo: dict[str, Any] = field(default_factory=dict)
    thesis_servo: dict[str, Any] = field(default_factory=dict)


def trial_scenario(index: int, seed: int, conditions: Conditions = Conditions()) -> tuple[Scenario, dict[str, float]]:
    from nao_guide.core.placement import ACCEPTED

    rng = np.random.default_rng([seed, index, TRIAL_STREAM])
    c = conditions
    grips = random_grips(rng, GripLimits(c.max_grip_mm, c.max_turn_deg, c.max_tilt_deg))
    along = {side.value: grip.along_mm for side, grip in grips.items()}
    m = c.placement_margin
    x = float(rng.uniform(ACCEPTED.x_min + (1 - m) * 0.5 * (ACCEPTED.x_max - ACCEPTED.x_min),
                          ACCEPTED.x_max - (1 - m) * 0.5 * (ACCEPTED.x_max - ACCEPTED.x_min)))
    scenario = with_overrides(
        default_scenario(c.realism), name=f"bench-play-{index}", seed=seed * 1000 + index,
        robot__profile=c.profiles[index % len(c.profiles)],
        beaters__left=grips[Side.LEFT], beaters__right=grips[Side.RIGHT],
        lighting__preset=PRESETS[(index * 7 + seed) % len(PRESETS)],
        instrument__x=x, instrument__y=float(rng.uniform(-m, m) * ACCEPTED.y_tolerance),
        instrument__yaw_deg=float(rng.uniform(-m, m) * math.degrees(ACCEPTED.yaw_tolerance)),
        instrument__height=float(rng.uniform(-c.height_mm, c.height_mm)) / 1000.0,
        instrument__file=instrument_file(c.instrument) if c.instrument else None,
    )
    return scenario, along


def shipped_songs(instrument: Instrument | None = None) -> list[Song]:
    """The songs that come with nao-guide that `instrument` has every note of, in the library's order."""
    library = SongLibrary(instrument=instrument)
    return [e.song for e in library.entries() if e.song is not None and e.origin == "shipped"]


def _session(scenario: Scenario, songs: list[Song], servo: bool, knowledge: Knowledge,
             config: PlayConfig = DEFAULT_PLAY) -> tuple[Score, list[PerformanceReport], Performer]:
    parts = assemble(SessionSpec(scenario=scenario), knowledge)
    try:
        sim = parts.sim
        if sim is None:
            raise RuntimeError("bench play runs in the simulation only")
        before_the_torso(sim)
        performer = parts.performer(servo_enabled=servo, config=config)
        reports = []
        score = Score()
        for song in songs:
            report = play_at_tempo(performer, song)
            reports.append(report)
            notes = score_report(report, sim.hits.events).notes
            score.notes.extend(notes)
            checks = {n.index: n.check.heard.value for n in report.notes if n.check is not None}
            score.heard_against_truth.extend((checks[n.index], n.outcome) for n in notes if n.index in checks)
            if report.tempo == TEMPO:
                score.onsets_at_tempo.extend(n.onset_error for n in notes if not math.isnan(n.onset_error))
            planned = report.planned or len(plan_song(song, tempo=TEMPO))
            score.notes.extend(_unplayed(planned - report.played))
        played = reports + performer.tunings  # the learning strikes are notes too, not strays
        score.strays = len(stray_contacts(played, sim.hits.events))
        return score, reports, performer
    finally:
        parts.close()


def play_at_tempo(performer: Performer, song: Song) -> PerformanceReport:
    """`song` at TEMPO, or at the fastest tempo the arms as they stand can play it; a song with a bar out of
    reach with this grip is a report of nothing played (every note of it is missed)."""
    try:
        return performer.play(song, TEMPO, slower=True)
    except Unplayable as exc:
        return PerformanceReport(song.title, TEMPO, planned=0, messages=[str(exc)])


def before_the_torso(sim: Simulation) -> None:
    """The trial's placement is drawn in the accepted region, which is in the robot's torso frame; a leaning
    robot's torso is not where the world's frame would put it (up to 10 mm off), so the instrument is slid
    on the table to stand where it was drawn relative to the real torso (level, at the table's height), as
    a person the robot guided would leave it."""
    on_table, torso = sim.instrument_on_table(), sim.true_torso_pose()
    x, y, _ = apply(torso, on_table[:3, 3])
    sim.place_instrument(instrument_pose(float(x), float(y), float(on_table[2, 3]),
                                         planar_yaw(on_table) + math.atan2(torso[1, 0], torso[0, 0])))


def _unplayed(count: int) -> list[Any]:
    from nao_guide.robot.sim.scoring import NoteScore

    return [NoteScore(-1, "missed", math.nan, ()) for _ in range(max(0, count))]


def _summary(score: Score, reports: list[PerformanceReport], performer: Performer) -> dict[str, Any]:
    heard = {k: sum(r.heard[k] for r in reports) for k in ("right", "wrong", "missed")}
    iterations = ({s.value: r.iterations for s, r in performer.servo_result.reports.items()}
                  if performer.servo_result is not None else {})
    return {
        "notes": len(score.notes), "right": score.right, "wrong": score.wrong, "missed": score.missed,
        "onset_errors_ms": [round(float(e) * 1000, 2) for e in score.onsets_at_tempo],
        "tempi": [r.tempo for r in reports],
        "servo_iterations": iterations, "servo_looks": performer.servo_looks,
        "strays": score.strays, "heard": heard, "pauses": sum(r.pauses for r in reports),
        "heard_checked": len(score.heard_against_truth),
        "heard_agree": sum(h == t for h, t in score.heard_against_truth),
        "heard_right_but_not": sum(h == "right" and t != "right" for h, t in score.heard_against_truth),
        "reservos": sum(r.reservos for r in reports),
        "messages": [m for r in reports for m in r.messages],
        "watch_looks": len(performer.glances), "moved_alarms": sum(g.moved for g in performer.glances),
    }


def run_trials(trials: int | None, seed: int, conditions: Conditions, progress: Callable[[str], None],
               notes: int = 0, pieces: Sequence[Song] | None = None,
               after_trial: Callable[[list[Trial]], None] | None = None,
               done: Sequence[Trial] = ()) -> list[Trial]:
    """`trials` trials, or (trials None) as many as it takes to play at least `notes` notes with servoing.
    Each trial plays `pieces` (default: the scale and a shipped song, a different one each trial);
    `after_trial(done)` is called after each one (to keep a long run's figures so far). `done`: trials 0,
    1, ... already played by an earlier run of the same benchmark (--resume); the next one follows them."""
    instrument = conditions.load_instrument()
    knowledge = Knowledge.load(instrument=instrument, simulated=True, progress=progress)
    songs = shipped_songs(instrument)
    scale = scale_song(instrument)
    out: list[Trial] = list(done)
    i = len(out) - 1
    while True:
        i += 1
        if (trials is not None and i >= trials) or (trials is None and sum(t.servo["notes"] for t in out) >= notes):
            break
        scenario, along = trial_scenario(i, seed, conditions)
        song = playable_song(songs, i, instrument) if pieces is None else pieces[-1]
        played = [scale, song] if pieces is None else list(pieces)
        t0 = time.perf_counter()
        trial = Trial(i, scenario.robot.profile, scenario.lighting.preset, along, song.title)
        score, reports, performer = _session(scenario, played, True, knowledge)
        trial.servo = _summary(score, reports, performer)
        score, reports, performer = _session(scenario, played, False, knowledge)
        trial.without_servo = _summary(score, reports, performer)
        right = with_overrides(scenario, beaters__left=Grip(), beaters__right=Grip())
        score, reports, performer = _session(right, played, False, knowledge)
        trial.grip_right_without_servo = _summary(score, reports, performer)
        if conditions.thesis_servo:
            score, reports, performer = _session(scenario, played, True, knowledge, THESIS_PLAY)
            trial.thesis_servo = _summary(score, reports, performer)
        out.append(trial)
        s, w, g, h = trial.servo, trial.without_servo, trial.grip_right_without_servo, trial.thesis_servo
        thesis = f", thesis' servo {h['right']}/{h['notes']}" if h else ""
        progress(f"trial {i + 1}{f'/{trials}' if trials else ''} ({trial.profile}, {trial.lighting}, grips "
                 f"{along['left']:+.0f}/{along['right']:+.0f} mm, {song.title}): servo {s['right']}/{s['notes']}, "
                 f"without {w['right']}/{w['notes']}, grip right without {g['right']}/{g['notes']}{thesis} "
                 f"({time.perf_counter() - t0:.0f} s)")
        if after_trial is not None:
            after_trial(out)
    return out


def playable_song(songs: list[Song], i: int, instrument: Instrument | None = None) -> Song:
    """The i-th song, or the next after it that the arms can play at TEMPO on `instrument`."""
    instrument = instrument or load_instrument()
    for k in range(len(songs)):
        song = songs[(i + k) % len(songs)]
        try:
            plan_song(song, instrument, tempo=TEMPO)
        except (TooFast, Unplayable):
            continue
        return song
    return scale_song(instrument)


# --- the whole benchmark --------------------------------------------------------------------------------
def _rate(trials: list[Trial], key: str, pick: Callable[[Trial], bool] | None = None, **where: str) -> float:
    """Correct rate of the `key` sessions ("servo", "without_servo", ...) of the trials picked (by a
    function, or by attribute values: profile="v5")."""
    chosen = [t for t in trials if (pick is None or pick(t)) and all(getattr(t, a) == v for a, v in where.items())]
    notes = sum(getattr(t, key)["notes"] for t in chosen)
    right = sum(getattr(t, key)["right"] for t in chosen)
    return round(right / notes, 4) if notes else math.nan


def _by_grip(trials: list[Trial], key: str) -> tuple[dict[str, float], float]:
    """Correct rate of the `key` sessions by the trial's largest grip offset, and the largest offset with
    every bin up to it at 99 % or more."""
    by_grip: dict[str, float] = {}
    max_ok = 0.0
    for lo, hi in zip((0.0, *GRIP_BINS_MM[:-1]), GRIP_BINS_MM, strict=True):
        def inside(t: Trial, lo: float = lo, hi: float = hi) -> bool:
            return lo <= max(abs(v) for v in t.grips_mm.values()) < hi + 1e-9
        rate = _rate(trials, key, inside)
        by_grip[f"{lo:g}-{hi:g}"] = rate
        tried = [r for r in by_grip.values() if not math.isnan(r)]
        if not math.isnan(rate) and all(r >= 0.99 for r in tried):
            max_ok = hi
    return by_grip, max_ok


def _iterations(trials: list[Trial], key: str) -> dict[str, float]:
    """Looks at the servo point per arm of the `key` sessions: median and max."""
    looks = [n for t in trials for n in getattr(t, key)["servo_iterations"].values()]
    return {"median": float(np.median(looks)) if looks else math.nan, "max": int(max(looks)) if looks else 0}


def _listening(trials: list[Trial]) -> dict[str, Any]:
    """The ear against the hit events over the servo sessions' notes it checked (right, wrong, missed)."""
    checked = sum(t.servo.get("heard_checked", 0) for t in trials)
    agree = sum(t.servo.get("heard_agree", 0) for t in trials)
    return {"checked": checked, "agree": agree, "agreement": round(agree / checked, 4) if checked else math.nan,
            "heard_right_but_not": sum(t.servo.get("heard_right_but_not", 0) for t in trials)}


def _moved_check(trials: list[Trial]) -> dict[str, int]:
    """The looks at the instrument while playing, in every session of every trial, and how many of them
    took the still instrument for moved (each a false alarm: the bench never moves it)."""
    sessions = [d for t in trials for d in (t.servo, t.without_servo, t.grip_right_without_servo, t.thesis_servo)
                if d]
    return {"looks": sum(d["watch_looks"] for d in sessions), "false_alarms": sum(d["moved_alarms"] for d in sessions)}


def _thesis_summary(trials: list[Trial], conditions: Conditions) -> dict[str, Any] | None:
    """The thesis' servo beside ours (None when it was not played)."""
    played = [t for t in trials if t.thesis_servo]
    if not played:
        return None
    by_grip, max_ok = _by_grip(played, "thesis_servo")
    return {"notes": sum(t.thesis_servo["notes"] for t in played),
            "correct_rate": _rate(played, "thesis_servo"),
            "by_profile": {p: _rate(played, "thesis_servo", profile=p) for p in conditions.profiles},
            "by_grip_offset_mm": by_grip, "max_grip_offset_mm": max_ok,
            "servo_iterations": _iterations(played, "thesis_servo"),
            "servo_looks_median": float(np.median([t.thesis_servo["servo_looks"] for t in played])),
            "stray_contacts": sum(t.thesis_servo["strays"] for t in played)}


def summarize(trials: list[Trial], detection: dict[str, Any] | None, conditions: Conditions, seed: int,
              seconds: float) -> dict[str, Any]:
    onsets = np.abs(np.concatenate([np.array(t.servo["onset_errors_ms"], float) for t in trials] or [np.zeros(0)]))
    by_grip, max_ok = _by_grip(trials, "servo")
    heard_ok = sum(t.servo["heard"]["right"] for t in trials)
    return {
        "trials": len(trials),
        "seed": seed,
        "tempo_bpm": TEMPO,
        "notes": sum(t.servo["notes"] for t in trials),
        "correct_rate": _rate(trials, "servo"),
        "onset_error_ms": {"median": round(float(np.median(onsets)), 2) if len(onsets) else math.nan,
                           "p95": round(float(np.percentile(onsets, 95)), 2) if len(onsets) else math.nan},
        "servo_iterations": _iterations(trials, "servo"),
        "servo_looks_median": float(np.median([t.servo["servo_looks"] for t in trials])) if trials else math.nan,
        "without_servo": {"notes": sum(t.without_servo["notes"] for t in trials),
                          "correct_rate": _rate(trials, "without_servo"),
                          "by_profile": {p: _rate(trials, "without_servo", profile=p)
                                         for p in conditions.profiles}},
        "without_servo_grip_right": {"notes": sum(t.grip_right_without_servo["notes"] for t in trials),
                                     "correct_rate": _rate(trials, "grip_right_without_servo"),
                                     "by_profile": {p: _rate(trials, "grip_right_without_servo", profile=p)
                                                    for p in conditions.profiles}},
        "thesis_servo": _thesis_summary(trials, conditions),
        "by_profile": {p: _rate(trials, "servo", profile=p) for p in conditions.profiles},
        "by_lighting": {p: _rate(trials, "servo", lighting=p) for p in PRESETS
                        if any(t.lighting == p for t in trials)},
        "by_grip_offset_mm": by_grip,
        "max_grip_offset_mm": max_ok,
        "played_slower": sorted({(t.song, tempo) for t in trials for tempo in t.servo["tempi"][1:] if tempo < TEMPO}),
        "stray_contacts": {"count": sum(t.servo["strays"] for t in trials),
                           "per_note": round(sum(t.servo["strays"] for t in trials)
                                             / max(sum(t.servo["notes"] for t in trials), 1), 4),
                           "without_servo": sum(t.without_servo["strays"] for t in trials)},
        "heard": {"right": heard_ok, "wrong": sum(t.servo["heard"]["wrong"] for t in trials),
                  "missed": sum(t.servo["heard"]["missed"] for t in trials)},
        "listening": _listening(trials),
        "reservos": sum(t.servo["reservos"] for t in trials),
        "moved_check": _moved_check(trials),
        "beater_detection": detection,
        "conditions": conditions.__dict__,
        "seconds": round(seconds, 1),
        "failures": [{"trial": t.index, "profile": t.profile, "lighting": t.lighting, "grips_mm": t.grips_mm,
                      "song": t.song, "right": t.servo["right"], "notes": t.servo["notes"],
                      "wrong": t.servo["wrong"], "missed": t.servo["missed"], "messages": t.servo["messages"]}
                     for t in trials if t.servo["right"] < t.servo["notes"]],
    }


def run_play_benchmark(trials: int | None, seed: int = 0, detection_frames: int = 60,
                       conditions: Conditions = Conditions(), notes: int = 1200,
                       progress: Callable[[str], None] | None = None,
                       json_path: Path | None = None, resume: bool = False) -> dict[str, Any]:
    """Run the benchmark: `trials` sessions, or (None) until `notes` notes were played with servoing. With
    `json_path`, the figures of the trials so far are written there after every trial (atomically), so a
    run stopped early is not lost; `resume` goes on from them (bench/resume.py: only the same run's)."""
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    key = run_key("bench play", seed=seed, detection_frames=detection_frames, conditions=conditions.__dict__)
    kept = resumed(json_path, key, TRIAL_RECORDS) if resume else None
    earlier = [Trial(**t) for t in kept[TRIAL_RECORDS]] if kept else []
    spent = float(kept["seconds"]) if kept else 0.0
    if earlier:
        say(f"going on after the {len(earlier)} trials in {json_path}")
    if kept and kept.get("beater_detection") is not None:
        detection = kept["beater_detection"]
    else:
        detection = measure_detection(detection_frames, seed, say) if detection_frames > 0 else None

    def figures(done: list[Trial]) -> dict[str, Any]:
        out = summarize(done, detection, conditions, seed, spent + time.perf_counter() - t0)
        out[RESUME_KEY] = key
        out[TRIAL_RECORDS] = [asdict(t) for t in done]
        return out

    def keep(done: list[Trial]) -> None:
        if json_path is not None:
            write_json(json_path, figures(done))

    return figures(run_trials(trials, seed, conditions, say, notes, after_trial=keep, done=earlier))


__all__ = ["Conditions", "before_the_torso", "measure_detection", "play_at_tempo", "playable_song",
           "run_play_benchmark", "run_trials", "shipped_songs", "summarize", "trial_scenario"]
