"""`nao-guide bench search`: is the instrument found where a visitor first puts it down?

Each placement is bench vision's drop-off (26-36 cm away, up to 12 cm to a side and 25 degrees turned, a
bench light preset perturbed, clutter, the camera's grain, blur and exposure at random), searched as the
guide searches: the head at each of the gaze's search postures in turn until a frame shows the instrument,
by the key-frames (found) or by the bars' colours (a rough estimate). Scored against the simulation's truth:
in the true camera's frame (the detector's own error) and in the torso frame (with the head's and the
camera mount's errors a lab robot's encoders do not show). The arms do not move.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from nao_guide.bench.vision import BENCH_PRESETS, SUCCESS_MM, Conditions, drop_offs, median_p95, true_poses
from nao_guide.core.gaze import DEFAULT_GAZE, GazeConfig, clamp_posture
from nao_guide.core.nao_model import HEAD_JOINTS
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import KeyFrameSet
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import Scenario, default_scenario
from nao_guide.robot.sim.world import Simulation

DEFAULT_DROP_OFFS = 200


@dataclass(frozen=True)
class Search:
    """One drop-off searched."""

    preset: str
    kind: str
    """"found" (the key-frames), "rough" (the bars' colours) or "" (not seen at all)."""
    looks: int
    """Frames taken until it was seen (or all the postures')."""
    camera_error_mm: float
    torso_error_mm: float
    cpu_ms: float
    """Detection time of all the looks, one thread."""


def _error_mm(T: np.ndarray, true: np.ndarray) -> float:
    return float(np.linalg.norm(T[:3, 3] - true[:3, 3])) * 1000


def search_one(detector: InstrumentDetector, robot: SimRobot, sim: Simulation, preset: str,
               gaze: GazeConfig = DEFAULT_GAZE) -> Search:
    """Look from each search posture until the instrument is seen; score what was seen."""
    cpu = 0.0
    for looks, posture in enumerate(gaze.search, start=1):
        robot.move_joints(HEAD_JOINTS, np.array(clamp_posture(posture)), gaze.move_seconds)
        sim.settle_camera()
        frame = robot.camera_image()
        c0 = time.thread_time()
        det = detector.detect(frame)
        cpu += time.thread_time() - c0
        T_torso = det.T_torso_instrument if det.found else det.estimate
        if T_torso is None:
            continue
        T_true, T_camera_true = true_poses(sim)
        in_camera = np.linalg.solve(frame.T_torso_camera, T_torso)
        return Search(preset, "found" if det.found else "rough", looks,
                      _error_mm(in_camera, np.linalg.solve(T_camera_true, T_true)), _error_mm(T_torso, T_true),
                      cpu * 1000)
    return Search(preset, "", len(gaze.search), math.nan, math.nan, cpu * 1000)


def run_search_benchmark(kset: KeyFrameSet, drop_offs_count: int = DEFAULT_DROP_OFFS, seed: int = 0,
                         base: Scenario | None = None, progress: Callable[[str], None] | None = None,
                         gaze: GazeConfig = DEFAULT_GAZE) -> dict[str, object]:
    """Search every drop-off; the JSON-ready figures."""
    say = progress or (lambda _m: None)
    base = base or default_scenario("lab")
    instrument = base.instrument.load_instrument()
    detector = InstrumentDetector.from_set(kset, instrument=instrument)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    searches: list[Search] = []
    try:
        for i, sim, robot, calibration, preset in drop_offs(drop_offs_count, seed, Conditions(), base):
            detector.calibration = calibration
            robot.move_joints(HEAD_JOINTS, np.zeros(len(HEAD_JOINTS)), gaze.move_seconds)
            searches.append(search_one(detector, robot, sim, preset, gaze))
            s = searches[-1]
            say(f"drop-off {i + 1}/{drop_offs_count} ({preset}): {s.kind or 'not seen'} after {s.looks} looks"
                + (f", {s.camera_error_mm:.1f} mm off in the camera's frame" if s.kind else ""))
    finally:
        cv2.setNumThreads(threads)
    return summarize(searches, seed, gaze)


def _rates(searches: list[Search]) -> dict[str, float | int | None]:
    n = len(searches)
    seen = [s for s in searches if s.kind]
    good = [s for s in seen if s.camera_error_mm <= SUCCESS_MM]
    return {"drop_offs": n, "found_rate": round(len(good) / n, 4) if n else None,
            "wrong_rate": round((len(seen) - len(good)) / n, 4) if n else None,
            "by_key_frames": sum(s.kind == "found" for s in good), "by_colours": sum(s.kind == "rough" for s in good)}


def summarize(searches: list[Search], seed: int, gaze: GazeConfig = DEFAULT_GAZE) -> dict[str, object]:
    """found_rate: seen, and within SUCCESS_MM of the truth in the true camera's frame; wrong_rate: seen
    farther off than that."""
    seen = [s for s in searches if s.kind]
    out: dict[str, object] = {"seed": seed, **_rates(searches)}
    out["found_rate_without_dark"] = _rates([s for s in searches if s.preset != "dark"])["found_rate"]
    out["position_error_mm"] = median_p95([s.camera_error_mm for s in seen])
    out["position_error_mm_max"] = round(max((s.camera_error_mm for s in seen), default=math.nan), 2)
    out["torso_position_error_mm"] = median_p95([s.torso_error_mm for s in seen])
    out["looks"] = median_p95([float(s.looks) for s in seen])
    out["search_cpu_ms"] = median_p95([s.cpu_ms for s in searches])
    out["by_lighting"] = {p: _rates([s for s in searches if s.preset == p]) for p in BENCH_PRESETS}
    out["postures"] = [list(p) for p in gaze.search]
    out["notes"] = ("found_rate counts a drop-off found when some look saw it (by the key-frames or the bars' "
                    "colours) within 10 mm of the truth in the true camera's frame; the torso-frame error adds "
                    "the lab robot's head and camera-mount errors, which no detector sees")
    return out


__all__ = ["DEFAULT_DROP_OFFS", "Search", "run_search_benchmark", "search_one", "summarize"]
