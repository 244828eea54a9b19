"""`nao-guide bench vision`: how well and how fast the instrument is found, against the simulation's truth.

Every trial places the instrument (mostly inside the accepted region, some just outside it, a few far enough
out that it is partly out of view), lights the room with one of the thesis' presets perturbed the way real
rooms differ from the day the key-frames were taken (lamp direction, strength and colour, ambient and window
light), and sets the camera's exposure, blur and noise and the clutter on the table at random. Each pipeline
sees the very same frames: ours with the whole key-frame set, ours with one key-frame (overhead light, as
the thesis' baseline), and the thesis' pipeline with the set and with one key-frame (and with the set and our
matcher, for its time). Then the instrument is nudged for a few frames while ours tracks it.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from nao_guide.core.frames import instrument_pose, planar_yaw, rot_z
from nao_guide.core.instrument import Instrument
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.detector import PIPELINES, Detection, InstrumentDetector, PipelineConfig
from nao_guide.core.vision.keyframes import KeyFrameSet, instrument_problem
from nao_guide.core.vision.tracking import InstrumentTracker
from nao_guide.robot.base import CameraImage
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import (
    LIGHT_PRESETS,
    LIGHT_PRESETS_TABLE,
    Lighting,
    Scenario,
    default_scenario,
    resolve_lighting,
    with_overrides,
)
from nao_guide.robot.sim.self_calibration import robot_calibration
from nao_guide.robot.sim.world import VISITOR_DROP_X, VISITOR_DROP_Y, VISITOR_DROP_YAW, Simulation

SUCCESS_MM = 10.0
"""A trial succeeds when the instrument is found and its centre is within this of the truth."""
CLOSE_MM = 5.0
"""The issue's tighter bar, reported beside SUCCESS_MM in the torso and in the camera frame."""
BENCH_PRESETS = tuple(p for p in LIGHT_PRESETS if p != "custom")
SINGLE_KEYFRAME = "overhead"
COMPARED = ("single_keyframe", "baseline", "baseline_single_keyframe", "baseline_our_matcher")
"""The detectors run beside ours on every frame: ours with one key-frame; the thesis' pipeline as the thesis
ran it (OpenCV's brute-force matcher) with the set and with one key-frame; and with the set given our exact
matcher (the same matches, three to four times faster), so that the speed-up is shown both ways."""


@dataclass(frozen=True)
class Conditions:
    """How trials are drawn. Ranges are (low, high), sampled uniformly."""

    near_fraction: float = 0.2
    """Trials just outside the accepted region (the instrument still mostly in view)."""
    out_of_view_fraction: float = 0.06
    """Trials with the instrument so far to one side that it should not be reported found."""
    near_margin: tuple[float, float, float] = (0.010, 0.010, math.radians(5.0))
    """How far beyond the accepted region near trials go: x, y (m), yaw (rad)."""
    out_of_view_y: tuple[float, float] = (0.10, 0.15)
    height: tuple[float, float] = (-0.02, 0.02)
    """Table height offsets (the accepted heights)."""
    intensity_scale: tuple[float, float] = (0.6, 1.4)
    ambient_scale: tuple[float, float] = (0.6, 1.4)
    direction_jitter_deg: float = 25.0
    daylight: tuple[float, float] = (0.4, 1.0)
    """Window light strength for the daylight presets."""
    warmth: tuple[float, float] = (-1.0, 1.0)
    """Lamp colour from cool (-1) to warm (+1)."""
    noise: tuple[float, float] = (1.0, 6.0)
    blur: tuple[float, float] = (0.3, 1.5)
    exposure: tuple[float, float] = (0.7, 1.35)
    clutter: tuple[int, int] = (0, 14)
    trials_per_world: int = 3
    """Trials sharing one built world (clutter, table height and camera settings)."""
    track_frames: int = 3
    track_step: tuple[float, float] = (0.003, math.radians(0.8))
    """Largest nudge per frame while tracking: metres, radians."""


@dataclass
class Trial:
    index: int
    region: str
    lighting: str
    T_true: np.ndarray
    clutter: int
    noise: float
    blur: float
    exposure: float
    height: float


@dataclass
class Outcome:
    found: bool
    error_mm: float
    yaw_deg: float
    ms: float
    """CPU time of the detecting thread (OpenCV on one thread): the cost on one core, whatever else runs."""
    reason: str
    keyframe: str
    inliers: int
    wall_ms: float = math.nan
    message: str = ""
    camera_error_mm: float = math.nan
    """Centre error in the frame of the true camera: the detector's own error, without the camera's pose on the
    head (which the robot only knows from its encoders and the nominal mount)."""
    camera_yaw_deg: float = math.nan
    """The instrument's turn about its own normal, seen from the true camera: the detector's own yaw error."""


@dataclass
class _Record:
    trials: list[Trial] = field(default_factory=list)
    outcomes: dict[str, list[Outcome]] = field(default_factory=dict)
    track: list[Outcome] = field(default_factory=list)
    track_modes: list[str] = field(default_factory=list)


def _errors(det: Detection, T_true: np.ndarray, T_camera_true: np.ndarray) -> tuple[float, float, float, float]:
    """Centre error (mm) and yaw error (degrees) in the torso frame, and centre error (mm) and turn about the
    instrument's normal (degrees) from the true camera."""
    if not det.found or det.T_torso_instrument is None or det.T_camera_instrument is None:
        return math.nan, math.nan, math.nan, math.nan
    err = float(np.linalg.norm(det.T_torso_instrument[:3, 3] - T_true[:3, 3])) * 1000
    dyaw = planar_yaw(det.T_torso_instrument) - planar_yaw(T_true)
    in_camera = np.linalg.solve(T_camera_true, T_true)
    cam_err = float(np.linalg.norm(det.T_camera_instrument[:3, 3] - in_camera[:3, 3])) * 1000
    turn = in_camera[:3, :3].T @ det.T_camera_instrument[:3, :3]  # the error in the instrument's own frame
    cam_yaw = abs(math.degrees(math.atan2(turn[1, 0], turn[0, 0])))
    return err, abs(math.degrees(math.atan2(math.sin(dyaw), math.cos(dyaw)))), cam_err, cam_yaw


def _timed(detector: InstrumentDetector, truth: tuple[np.ndarray, np.ndarray], run: Callable[[CameraImage], Detection],
           frame: CameraImage) -> tuple[Outcome, Detection]:
    """Run one detection (or tracked frame) and score it; one-time work (synthesised views made on first use,
    then cached) is not counted in its time."""
    before, before_cpu = detector.preparation_s, detector.preparation_cpu_s
    t0, c0 = time.perf_counter(), time.thread_time()
    det = run(frame)
    wall = time.perf_counter() - t0 - (detector.preparation_s - before)
    cpu = time.thread_time() - c0 - (detector.preparation_cpu_s - before_cpu)
    err, yaw, cam_err, cam_yaw = _errors(det, *truth)
    return Outcome(det.found, err, yaw, cpu * 1000, "" if det.found else str(det.reason), det.quality.keyframe,
                   det.quality.inliers, wall * 1000, det.message, cam_err, cam_yaw), det


def _sample_pose(rng: np.random.Generator, region: str, c: Conditions, z: float) -> np.ndarray:
    a = ACCEPTED
    if region == "accepted":
        return instrument_pose(rng.uniform(a.x_min, a.x_max), rng.uniform(-a.y_tolerance, a.y_tolerance), z,
                               rng.uniform(-a.yaw_tolerance, a.yaw_tolerance))
    if region == "near":
        mx, my, myaw = c.near_margin
        while True:
            T = instrument_pose(rng.uniform(a.x_min - mx, a.x_max + mx),
                                rng.uniform(-a.y_tolerance - my, a.y_tolerance + my), z,
                                rng.uniform(-a.yaw_tolerance - myaw, a.yaw_tolerance + myaw))
            if not a.contains(T):
                return T
    side = 1.0 if rng.random() < 0.5 else -1.0
    return instrument_pose(rng.uniform(a.x_min, a.x_max), side * rng.uniform(*c.out_of_view_y), z,
                           rng.uniform(-a.yaw_tolerance, a.yaw_tolerance))


def _jittered_lighting(rng: np.random.Generator, preset: str, c: Conditions, base: Lighting) -> Lighting:
    """The preset's lamp, turned, tinted and dimmed a little at random; the base scenario's kind of lamp (a
    lab's spot) and bar finish stay."""
    p = LIGHT_PRESETS_TABLE[preset]
    d = np.array(p.direction, float)
    d /= np.linalg.norm(d)
    # Tilt the lamp direction by a random angle about a random horizontal axis, keeping it pointing down.
    axis = rot_z(rng.uniform(0, 2 * math.pi)) @ np.array([1.0, 0.0, 0.0])
    ang = math.radians(rng.uniform(0, c.direction_jitter_deg))
    d = d * math.cos(ang) + np.cross(axis, d) * math.sin(ang) + axis * np.dot(axis, d) * (1 - math.cos(ang))
    if d[2] > -0.2:
        d[2] = -0.2
    warm = rng.uniform(*c.warmth)
    colour = (1.0, float(np.clip(0.93 - 0.05 * warm, 0, 1)), float(np.clip(0.88 - 0.12 * warm, 0, 1)))
    daylight = rng.uniform(*c.daylight) if p.daylight > 0 else 0.0
    return replace(base, preset=preset, direction=(float(d[0]), float(d[1]), float(d[2])),
                   intensity=float(min(3.0, p.intensity * rng.uniform(*c.intensity_scale))), colour=colour,
                   ambient=float(min(1.0, p.ambient * rng.uniform(*c.ambient_scale))), daylight=daylight)


def _summary(outcomes: list[Outcome], trials: list[Trial], track: list[Outcome] | None) -> dict[str, object]:
    """The issue's figures for one pipeline over the in-view trials, plus the out-of-view check."""
    in_view = [(o, t) for o, t in zip(outcomes, trials, strict=True) if t.region != "out_of_view"]
    out = [(o, t) for o, t in zip(outcomes, trials, strict=True) if t.region == "out_of_view"]

    def ok(o: Outcome) -> bool:
        return o.found and o.error_mm < SUCCESS_MM

    def rate(items: list[tuple[Outcome, Trial]]) -> float | None:
        return round(sum(ok(o) for o, _ in items) / len(items), 4) if items else None

    def share(close: Callable[[Outcome], bool], items: list[tuple[Outcome, Trial]] = in_view) -> float | None:
        return round(sum(o.found and close(o) for o, _ in items) / len(items), 4) if items else None

    found = [o for o, _ in in_view if o.found]
    reasons: dict[str, int] = {}
    for o, _ in in_view:
        if not o.found:
            reasons[o.reason] = reasons.get(o.reason, 0) + 1
    result: dict[str, object] = {
        "trials": len(in_view),
        "success_rate": rate(in_view),
        "found_rate": round(len(found) / len(in_view), 4) if in_view else None,
        "within_5mm_rate": share(lambda o: o.error_mm < CLOSE_MM),
        "position_error_mm": median_p95([o.error_mm for o in found]),
        "camera_frame": {"success_rate": share(lambda o: o.camera_error_mm < SUCCESS_MM),
                         "within_5mm_rate": share(lambda o: o.camera_error_mm < CLOSE_MM),
                         "position_error_mm": median_p95([o.camera_error_mm for o in found]),
                         "yaw_error_deg": median_p95([o.camera_yaw_deg for o in found]),
                         "by_lighting": {p: share(lambda o: o.camera_error_mm < CLOSE_MM,
                                                  [(o, t) for o, t in in_view if t.lighting == p])
                                         for p in BENCH_PRESETS}},
        "yaw_error_deg": median_p95([o.yaw_deg for o in found]),
        "detect_ms": median_p95([o.ms for o, _ in in_view]),
        "track_ms": median_p95([o.ms for o in track]) if track else median_p95([o.ms for o, _ in in_view]),
        "detect_wall_ms": median_p95([o.wall_ms for o, _ in in_view]),
        "by_lighting": {p: rate([(o, t) for o, t in in_view if t.lighting == p]) for p in BENCH_PRESETS},
        "by_region": {r: rate([(o, t) for o, t in in_view if t.region == r]) for r in ("accepted", "near")},
        "not_found_reasons": reasons,
        "out_of_view": {"trials": len(out),
                        "correct_rate": round(sum((not o.found) or ok(o) for o, _ in out) / len(out), 4)
                        if out else None},
        "failures": [{"trial": t.index, "lighting": t.lighting, "region": t.region,
                      "found": o.found, "error_mm": None if math.isnan(o.error_mm) else round(o.error_mm, 2),
                      "reason": o.reason, "message": o.message, "keyframe": o.keyframe, "inliers": o.inliers}
                     for o, t in in_view if not ok(o)][:25],
    }
    return result


def _times_faster(slow: object, fast: object) -> float | None:
    """How many times the median detection of `fast` fits in `slow`'s (two summaries)."""
    assert isinstance(slow, dict) and isinstance(fast, dict)
    a, b = slow["detect_ms"]["median"], fast["detect_ms"]["median"]
    return round(a / b, 2) if a is not None and b else None


def median_p95(xs: list[float]) -> dict[str, float | None]:
    v = np.array([x for x in xs if not math.isnan(x)], float)
    if not len(v):
        return {"median": None, "p95": None}
    return {"median": round(float(np.median(v)), 3), "p95": round(float(np.percentile(v, 95)), 3)}


def run_vision_benchmark(kset: KeyFrameSet, trials: int = 300, seed: int = 0, pipeline: str = "ours",
                         conditions: Conditions | None = None, base: Scenario | None = None,
                         progress: Callable[[str], None] | None = None,
                         save_failures: Path | None = None, drop_off_trials: int = 0) -> dict[str, object]:
    """Run the trials and return the JSON-ready figures (see the module's docstring). `drop_off_trials` more
    place the instrument where a visitor first puts it down (world.VISITOR_DROP_*), for ours only: what the
    guide can see before it talks the visitor into place."""
    say = progress or (lambda _m: None)
    c = conditions or Conditions()
    base = base or default_scenario()
    instrument = base.instrument.load_instrument()
    wrong = instrument_problem(kset, instrument)
    if wrong is not None:
        raise wrong.exception()
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the figures are for one core
    try:
        primary = PIPELINES[pipeline]
        thesis = PIPELINES["thesis"]
        one = kset.only(SINGLE_KEYFRAME)
        detectors: dict[str, InstrumentDetector] = {
            "primary": _detector(kset, primary, instrument), "single_keyframe": _detector(one, primary, instrument),
            "baseline": _detector(kset, thesis, instrument),
            "baseline_single_keyframe": _detector(one, thesis, instrument),
            "baseline_our_matcher": _detector(kset, replace(thesis, features=replace(thesis.features,
                                                                                    matching="ratio")), instrument),
        }
        rec = _run(detectors, trials, seed, c, base, say, save_failures)
        drop = _drop_off(detectors["primary"], drop_off_trials, seed, c, base, say) if drop_off_trials else None
    finally:
        cv2.setNumThreads(threads)
    result: dict[str, object] = {"pipeline": pipeline, "keyframes": kset.name, "keyframe_count": len(kset),
                                 "seed": seed}
    result.update(_summary(rec.outcomes["primary"], rec.trials, rec.track))
    tracked_ok = [o for o in rec.track if o.found and o.error_mm < SUCCESS_MM]
    result["tracking"] = {
        "frames": len(rec.track),
        "success_rate": round(len(tracked_ok) / len(rec.track), 4) if rec.track else None,
        "tracked_fraction": round(rec.track_modes.count("track") / len(rec.track_modes), 4) if rec.track_modes
        else None,
        "position_error_mm": median_p95([o.error_mm for o in rec.track if o.found]),
        "yaw_error_deg": median_p95([o.yaw_deg for o in rec.track if o.found]),
        "camera_frame_position_error_mm": median_p95([o.camera_error_mm for o in rec.track if o.found]),
        "camera_frame_yaw_error_deg": median_p95([o.camera_yaw_deg for o in rec.track if o.found]),
    }
    for key in COMPARED:
        summary = _summary(rec.outcomes[key], rec.trials, None)
        summary["pipeline"] = "thesis" if key.startswith("baseline") else pipeline
        summary["keyframe_count"] = 1 if key.endswith("single_keyframe") else len(kset)
        result[key] = summary
    result["faster_than_thesis"] = {key: _times_faster(result[key], result) for key in
                                    ("baseline", "baseline_our_matcher")}
    if drop is not None:
        result["drop_off"] = drop
    result["conditions"] = {k: v for k, v in asdict(c).items()}
    result["notes"] = ("success: found and centre within 10 mm of the truth, over trials with the instrument in "
                       "view (accepted and near-accepted placements); out_of_view: correct when not reported found "
                       "(or found within 10 mm); *_ms: CPU time of the detecting thread with OpenCV on one thread "
                       "(the cost on one core, whatever else the machine runs; detect_wall_ms is the elapsed time), "
                       "without the one-time making of synthesised views (cached on disk); the thesis pipeline has "
                       "no tracking mode, so its track_ms is its per-frame detection time")
    return result


def drop_offs(trials: int, seed: int, c: Conditions, base: Scenario
              ) -> Iterator[tuple[int, Simulation, SimRobot, Calibration, str]]:
    """Placements where a visitor drops the instrument off (world.VISITOR_DROP_*: farther, turned, to a
    side), each lit with a bench preset perturbed: (index, the world, its robot, the robot's calibration as
    `nao-guide calibrate` made it, the preset). Worlds (clutter, camera) are shared by a few placements."""
    rng = np.random.default_rng([seed, 0xD20F])
    i = 0
    while i < trials:
        world_seed = int(rng.integers(0, 2**31))
        scenario = with_overrides(base, seed=world_seed, scene__seed=world_seed,
                                  scene__count=int(rng.integers(c.clutter[0], c.clutter[1] + 1)),
                                  camera__noise=float(rng.uniform(*c.noise)), camera__blur=float(rng.uniform(*c.blur)),
                                  camera__exposure=float(rng.uniform(*c.exposure)))
        calibration = robot_calibration(scenario)
        sim = Simulation(scenario)
        robot = SimRobot(sim)
        try:
            for _ in range(min(c.trials_per_world, trials - i)):
                T = instrument_pose(float(rng.uniform(*VISITOR_DROP_X)), float(rng.uniform(-1, 1) * VISITOR_DROP_Y),
                                    ACCEPTED.nominal_height, float(rng.uniform(-1, 1) * VISITOR_DROP_YAW))
                sim.place_instrument(T)
                preset = BENCH_PRESETS[i % len(BENCH_PRESETS)]
                sim.apply_lighting(resolve_lighting(_jittered_lighting(rng, preset, c, base.lighting)))
                sim.settle_camera()
                yield i, sim, robot, calibration, preset
                i += 1
        finally:
            robot.close()


def _drop_off(detector: InstrumentDetector, trials: int, seed: int, c: Conditions, base: Scenario,
              say: Callable[[str], None]) -> dict[str, object]:
    """What the fine detector sees at the first put-down, the head at home (bench search: the whole search)."""
    outcomes: list[Outcome] = []
    for _, sim, robot, calibration, _ in drop_offs(trials, seed, c, base):
        detector.calibration = calibration
        outcomes.append(_timed(detector, true_poses(sim), detector.detect, robot.camera_image())[0])
    say(f"drop-off placements: {sum(o.found for o in outcomes)}/{trials} found")
    found = [o for o in outcomes if o.found]
    reasons: dict[str, int] = {}
    for o in outcomes:
        if not o.found:
            reasons[o.reason] = reasons.get(o.reason, 0) + 1
    return {
        "trials": trials,
        "found_rate": round(len(found) / trials, 4),
        "wrong_rate": round(sum(o.error_mm >= SUCCESS_MM for o in found) / trials, 4),
        "position_error_mm": median_p95([o.error_mm for o in found]),
        "detect_ms": median_p95([o.ms for o in outcomes]),
        "not_found_reasons": reasons,
        "region": {"x_m": list(VISITOR_DROP_X), "abs_y_max_m": VISITOR_DROP_Y,
                   "abs_yaw_max_deg": round(math.degrees(VISITOR_DROP_YAW), 1)},
    }


def _save_failure(folder: Path, trial: Trial, bgr: np.ndarray, outcome: Outcome) -> None:
    """The frame of a failed trial and its truth, for whoever improves the pipeline."""
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"trial{trial.index:04d}_{trial.lighting}_{trial.region}"
    cv2.imwrite(str(folder / f"{stem}.png"), bgr)
    info = {"T_torso_instrument": np.round(trial.T_true, 6).tolist(), "lighting": trial.lighting,
            "region": trial.region, "noise": trial.noise, "blur": trial.blur, "exposure": trial.exposure,
            "clutter": trial.clutter, "height": trial.height, "outcome": asdict(outcome)}
    (folder / f"{stem}.json").write_text(json.dumps(info, indent=1, default=str) + "\n")


def true_poses(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """The instrument and the camera, where they are from the robot's (leaning) torso."""
    return sim.true_instrument_pose(), sim.true_camera_pose()


def _detector(kset: KeyFrameSet, config: PipelineConfig, instrument: Instrument) -> InstrumentDetector:
    return InstrumentDetector.from_set(kset, config=config, instrument=instrument)


def _run(detectors: dict[str, InstrumentDetector], trials: int, seed: int, c: Conditions, base: Scenario,
         say: Callable[[str], None], save_failures: Path | None) -> _Record:
    rng = np.random.default_rng(seed)
    rec = _Record(outcomes={k: [] for k in detectors})
    n_out = round(trials * c.out_of_view_fraction)
    n_near = round(trials * c.near_fraction)
    regions = ["out_of_view"] * n_out + ["near"] * n_near + ["accepted"] * (trials - n_out - n_near)
    regions = [regions[i] for i in rng.permutation(trials)]
    t_start = time.perf_counter()
    i = 0
    while i < trials:
        world_seed = int(rng.integers(0, 2**31))
        height = float(rng.uniform(*c.height))
        clutter = int(rng.integers(c.clutter[0], c.clutter[1] + 1))
        noise, blur, expo = (float(rng.uniform(*r)) for r in (c.noise, c.blur, c.exposure))
        scenario = with_overrides(base, seed=world_seed, scene__count=clutter, scene__seed=world_seed,
                                  camera__noise=noise, camera__blur=blur, camera__exposure=expo,
                                  instrument__height=height)
        calibration = robot_calibration(scenario)  # this world's robot, as `nao-guide calibrate` measured it
        for detector in detectors.values():
            detector.calibration = calibration
        sim = Simulation(scenario)
        robot = SimRobot(sim)
        try:
            for _ in range(min(c.trials_per_world, trials - i)):
                preset = BENCH_PRESETS[i % len(BENCH_PRESETS)]
                T = _sample_pose(rng, regions[i], c, ACCEPTED.nominal_height + height)
                trial = Trial(i, regions[i], preset, T, clutter, noise, blur, expo, height)
                rec.trials.append(trial)
                sim.place_instrument(T)
                sim.apply_lighting(resolve_lighting(_jittered_lighting(rng, preset, c, base.lighting)))
                sim.settle_camera()
                frame = robot.camera_image()
                tracker = InstrumentTracker(detectors["primary"])
                truth = true_poses(sim)
                primary, _ = _timed(detectors["primary"], truth, tracker.update, frame)
                rec.outcomes["primary"].append(primary)
                wrong = (primary.found and primary.error_mm >= SUCCESS_MM) if regions[i] == "out_of_view" else \
                    not (primary.found and primary.error_mm < SUCCESS_MM)
                if save_failures is not None and wrong:
                    _save_failure(save_failures, trial, frame.bgr, primary)
                for key in COMPARED:
                    rec.outcomes[key].append(_timed(detectors[key], truth, detectors[key].detect, frame)[0])
                if regions[i] != "out_of_view" and tracker.tracking:
                    for _k in range(c.track_frames):
                        step, turn = c.track_step
                        T = T.copy()
                        T[:3, :3] = rot_z(rng.uniform(-turn, turn)) @ T[:3, :3]
                        T[:2, 3] += rng.uniform(-step, step, 2)
                        sim.place_instrument(T)
                        outcome, det = _timed(detectors["primary"], true_poses(sim), tracker.update,
                                              robot.camera_image())
                        rec.track.append(outcome)
                        rec.track_modes.append(det.mode)
                i += 1
                if i % 10 == 0 or i == trials:
                    ok = sum(o.found and o.error_mm < SUCCESS_MM for o in rec.outcomes["primary"])
                    say(f"trial {i}/{trials}: {ok} found within {SUCCESS_MM:g} mm "
                        f"({time.perf_counter() - t_start:.0f} s)")
        finally:
            robot.close()
    return rec
