"""`nao-guide play SONG`: find the instrument, servo the beaters, play a song, and say how it went.
`nao-guide bench play`: the same over many simulated sessions, scored against the simulation's truth."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nao_guide.commands.common import (
    add_instrument_argument,
    add_robot_argument,
    chosen_instrument,
    print_json,
    progress_to_stderr,
    robot_url_from_args,
)
from nao_guide.core.atomic import write_text_atomic
from nao_guide.robot.sim.realism import DEFAULT_REALISM, REALISMS

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers
    from nao_guide.performer import PlayEvent
    from nao_guide.robot.base import Robot

EXIT_NOT_PLAYED = 1
"""The robot could not play (instrument not found or out of reach, a beater not seen or held wrong)."""
EXIT_NOT_ALL_RIGHT = 3
"""The song was played to the end, but the robot heard notes wrong or missed (the summary names them)."""
EXIT_NOT_HEARD = 4
"""The song was played to the end, but the robot, with a microphone, could not check its notes by ear (it
could not learn how its bars sound: the summary says why)."""


def _progress(out: Any) -> Any:
    from nao_guide.performer import NoteHeard, NoteStruck

    def show(event: PlayEvent) -> None:
        if isinstance(event, NoteStruck):
            print(f"  {event.index + 1:3d}/{event.total}  {event.note:<3s} {event.side.value if event.side else ''}",
                  file=out, flush=True)
        elif isinstance(event, NoteHeard):
            if event.check is not None and event.check.heard.value != "right":
                print(f"         heard: {event.message}", file=out, flush=True)
        else:
            print(f"{event.kind}: {event.message}", file=out, flush=True)
    return show


def _cmd_play(args: argparse.Namespace) -> int:
    from nao_guide.assembly import Knowledge, SessionSpec, assemble
    from nao_guide.commands.common import instrument_from_args, scenario_from_args
    from nao_guide.core.music.library import SongLibrary
    from nao_guide.core.music.song import MAX_BPM, MIN_BPM
    from nao_guide.core.vision.calibration import load_calibration
    from nao_guide.robot.connect import is_simulation

    url = robot_url_from_args(args)
    simulated = is_simulation(url)
    scenario = scenario_from_args(args) if simulated else None
    instrument = instrument_from_args(args, scenario)
    song = SongLibrary(instrument=instrument).load(args.song)
    if args.tempo is not None and not MIN_BPM <= args.tempo <= MAX_BPM:
        print(f"nao-guide play: --tempo {args.tempo:g} is not a tempo the robot plays -- give {MIN_BPM:g} to "
              f"{MAX_BPM:g} beats a minute, or leave it out for the song's own ({song.tempo.bpm:g})", file=sys.stderr)
        return 2
    if args.wav and not simulated:
        print("nao-guide play: --wav needs the simulation (a real NAO's sound is not recorded yet)", file=sys.stderr)
        return 2
    knowledge = Knowledge.load(args.keyframes, table_progress=lambda done, total: print(
        f"reach table {done}/{total}", file=sys.stderr) if done == total else None, instrument=instrument,
        simulated=simulated, progress=progress_to_stderr)
    calibration = load_calibration(args.calibration) if args.calibration else None
    print(f"{song.describe()}", flush=True)
    with assemble(SessionSpec(url, scenario, calibration), knowledge) as parts:
        robot, sim = parts.robot, parts.sim
        performer = parts.performer(progress=_progress(sys.stdout), servo_enabled=not args.no_servo)
        report = performer.play(song, args.tempo)
        summary = _summary(report, robot, performer.ear_problem)
        for line in summary["lines"]:
            print(line, flush=True)
        if args.wav and sim is not None:
            _write_wav(Path(args.wav), sim)
            print(f"wrote {args.wav}")
        if args.json:
            write_text_atomic(Path(args.json), json.dumps(summary["json"], indent=2) + "\n")
    if not report.completed:
        for message in report.messages:
            print(f"nao-guide play: {message}", file=sys.stderr)
        return EXIT_NOT_PLAYED
    if not_heard_right(report):
        return EXIT_NOT_ALL_RIGHT
    return EXIT_NOT_HEARD if performer.ear_problem is not None else 0


def not_heard_right(report: Any) -> dict[str, list[str]]:
    """The notes the robot heard wrong or missed, by verdict ("E5 (note 2, measure 1)"); empty when every note
    checked by ear was right, or nothing was checked (no microphone)."""
    out: dict[str, list[str]] = {}
    for n in report.notes:
        if n.check is not None and n.check.heard.value != "right":
            p = n.planned
            out.setdefault(n.check.heard.value, []).append(f"{p.note} (note {n.index + 1}, measure {p.measure + 1})")
    return out


def _summary(report: Any, robot: Robot, ear_problem: str | None = None) -> dict[str, Any]:
    lines = [(f"{'played' if report.completed else 'stopped after'} {report.played} of {report.planned} strikes"
              if report.planned else "did not play")
             + (f", {report.pauses} pause(s)" if report.pauses else "")
             + (f", {report.reservos} re-servo(s)" if report.reservos else "")]
    data: dict[str, Any] = {"title": report.title, "tempo_bpm": report.tempo, "planned": report.planned,
                            "played": report.played, "completed": report.completed, "pauses": report.pauses,
                            "reservos": report.reservos, "heard": report.heard}
    if any(n.check is not None for n in report.notes):
        h = report.heard
        lines.append(f"heard: {h['right']} right, {h['wrong']} wrong, {h['missed']} missed")
        bad = not_heard_right(report)
        lines.extend(f"heard {verdict}: {', '.join(notes)}" for verdict, notes in bad.items())
        data["not_heard_right"] = bad
    elif report.played and ear_problem is not None:
        lines.append(f"not checked by ear: {ear_problem}")
        data["not_checked_by_ear"] = ear_problem
    elif report.played:
        lines.append("not checked by ear (no microphone)")
    sim = robot.sim
    if sim is not None:
        import numpy as np

        from nao_guide.robot.sim.scoring import score_report

        score = score_report(report, sim.hits.events)
        errors = np.abs(score.onset_errors()) * 1000
        onset = (f"; onsets off by median {np.median(errors):.1f} ms, p95 {np.percentile(errors, 95):.1f} ms"
                 if len(errors) else "")
        lines.append(f"TEST HELPER (simulation ground truth): {score.right} right, {score.wrong} wrong, "
                     f"{score.missed} missed of {len(score.notes)} notes{onset}")
        data["ground_truth"] = {"right": score.right, "wrong": score.wrong, "missed": score.missed,
                                "onset_error_ms_median": float(np.median(errors)) if len(errors) else math.nan}
    return {"lines": lines, "json": data}


def _write_wav(path: Path, sim: Any) -> None:
    from nao_guide.core.music.synth import render_performance, write_wav

    hits = [(e.time, sim.instrument.bars[b], e.speed) for e in sim.hits.events
            if e.kind in ("bar", "two_bars") for b in e.bars]
    write_wav(path, render_performance(hits, sim.instrument, noise_level=0.002, seed=sim.scenario.seed))


def register(sub: Subparsers) -> None:
    p = sub.add_parser("play", help="find the instrument, check the aim with the camera, play a song")
    p.add_argument("song", metavar="SONG", help="a song's title or name from `nao-guide songs list`, or a .abc file")
    add_robot_argument(p)
    p.add_argument("--scenario", metavar="FILE", help="simulation scenario (TOML), see scenarios/")
    p.add_argument("--tempo", type=float, metavar="BPM", help="beats a minute (default: the song's)")
    p.add_argument("--no-servo", action="store_true",
                   help="play with the arm model as it is, without checking the aim with the camera")
    p.add_argument("--wav", metavar="FILE", help="simulation: write what was played as a WAV file")
    p.add_argument("--json", metavar="FILE", help="write a summary as JSON")
    add_instrument_argument(p)
    p.add_argument("--keyframes", metavar="SET", help="key-frame set to find the instrument by (default: the "
                   "shipped one for the shipped instrument, else the set named after the instrument's file)")
    p.add_argument("--calibration", metavar="FILE", help="camera calibration (OpenCV YAML); default: the "
                   "simulated camera, or the key-frame set's for a real NAO")
    p.set_defaults(handler=_cmd_play)


# --- the benchmark ---------------------------------------------------------------------------------------
def _cmd_bench_play(args: argparse.Namespace) -> int:
    from nao_guide.bench.play import Conditions, run_play_benchmark

    if args.trials is not None and args.trials < 1:
        print("nao-guide bench play: --trials must be at least 1", file=sys.stderr)
        return 2
    profiles = tuple(args.profile) if args.profile else Conditions().profiles
    conditions = Conditions(profiles=profiles, max_grip_mm=args.max_grip, thesis_servo=not args.no_thesis_servo,
                            realism=args.realism, instrument=chosen_instrument(args))
    from nao_guide.bench.play import TRIAL_RECORDS
    from nao_guide.bench.resume import RESUME_KEY, CannotResume, sole_writer

    try:
        with sole_writer(args.json):
            result = run_play_benchmark(args.trials, args.seed, args.detection_frames, conditions, args.notes,
                                        progress=progress_to_stderr,
                                        json_path=Path(args.json) if args.json else None, resume=args.resume)
            if args.json:
                write_text_atomic(Path(args.json), json.dumps(result, indent=2) + "\n")
    except CannotResume as exc:
        print(f"nao-guide bench play: {exc}", file=sys.stderr)
        return 2
    print_json({k: v for k, v in result.items() if k not in (RESUME_KEY, TRIAL_RECORDS)}, None)
    return 0


def register_bench(bench: Subparsers) -> None:
    p = bench.add_parser("play", help="whole simulated sessions with our servo, without servoing and with the "
                         "thesis' servo, scored by the truth")
    p.add_argument("--notes", type=int, default=1200, help="play trials until at least this many notes with "
                   "servoing (default 1200)")
    p.add_argument("--trials", type=int, default=None, help="exactly this many trials instead of --notes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", action="append", choices=("v5", "v6", "random", "worn"),
                   help="robot profile of the trials (repeat for several; default: v5, v6, random and worn in turn): "
                   "v5 and v6 are invented joint-error tables, not measurements of real robots; worn is an "
                   "old robot (offsets up to 4 degrees, backlash 1.2, noise 0.4, head 1.5)")
    p.add_argument("--max-grip", type=float, default=25.0, metavar="MM",
                   help="beaters held off by up to this along the stick (default 25 mm; turned and tilted by up "
                   "to 10 degrees)")
    p.add_argument("--no-thesis-servo", action="store_true",
                   help="skip the sessions with the thesis' servo (1 degree, then 1 mm a look, HoughCircles)")
    p.add_argument("--realism", choices=REALISMS, default=DEFAULT_REALISM,
                   help="the world of the trials: lab (every effect a real NAO has; the default),"
                   " ideal (every effect off) or twin (the world the robot's own "
                   "models describe, for testing one algorithm)")
    add_instrument_argument(p)
    p.add_argument("--detection-frames", type=int, default=60,
                   help="frames for the beater-head detection figures (0: skip)")
    p.add_argument("--json", metavar="FILE", help="also write the JSON here (after every trial, so a long run "
                   "stopped early keeps its figures so far)")
    p.add_argument("--resume", action="store_true", help="go on from the trials the --json file holds (only if "
                   "the same run, the same code, made it)")
    p.set_defaults(handler=_cmd_bench_play)
