"""Beater-head detection on its own, for `nao-guide bench play`: frames with the heads placed at random near
their hover points, ours and HoughCircles (the thesis') on the same frames against the truth, and frames
with a beater taken away (it must be reported "not seen")."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from nao_guide.bench.scenarios import PRESETS
from nao_guide.core.frames import apply, inverse
from nao_guide.core.kinematics import Correction, bar_targets, default_bars, load_reach_table, outermost_bar
from nao_guide.core.nao_model import SIDES, arm_joint_names
from nao_guide.core.vision.beater import HOUGH, OURS, detect_heads, sphere_features
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.self_calibration import robot_calibration
from nao_guide.robot.sim.world import Simulation

HEADS_APART = 0.06
"""The two heads' hover points are at least this far apart (m): nearer, the random offsets could put one
ball into the other (seed 7's first frame had them 15 mm apart), which playing never does."""


def measure_detection(frames: int, seed: int, progress: Callable[[str], None]) -> dict[str, Any]:
    """Both methods on the same frames: heads at random offsets from their hover points (the search is
    centred on the hover point), every lighting preset, lens distortion none/v5/v6; one frame in five has a
    beater taken away."""
    table = load_reach_table()
    rng = np.random.default_rng([seed, 0xDE7])
    results: dict[str, dict[str, list[Any]]] = {m.method: {"errors": [], "missed": [], "false": []}
                                                 for m in (OURS, HOUGH)}
    timing: dict[str, float] = {OURS.method: 0.0, HOUGH.method: 0.0}
    absent_frames = 0
    present = 0
    for k in range(frames):
        scenario = with_overrides(default_scenario(), seed=seed * 1000 + k,
                                  lighting__preset=PRESETS[k % len(PRESETS)],
                                  camera__distortion=("none", "v5", "v6")[k % 3])
        sim = Simulation(scenario)
        robot = SimRobot(sim)
        try:
            calibration = robot_calibration(scenario)
            offsets = {s: Correction(cartesian_offset=rng.uniform(-0.02, 0.02, 3) * np.array([1.0, 1.0, 0.6]))
                       for s in SIDES}
            targets = bar_targets(sim.true_instrument_pose(), sim.instrument, table=table, corrections=offsets)
            n = len(sim.instrument.bars)  # a bar of each arm's own, not its outermost
            own = {s: [b for b in default_bars(s, n) if b != outermost_bar(s, n)] for s in SIDES}
            bars = {s: int(rng.integers(own[s][0], own[s][-1] + 1)) for s in SIDES}
            if any(s not in targets[bars[s]].sides for s in SIDES) or \
                    np.linalg.norm(targets[bars[SIDES[0]]].hover - targets[bars[SIDES[1]]].hover) < HEADS_APART:
                continue
            for side in SIDES:
                robot.move_joints(arm_joint_names(side), targets[bars[side]].q(side), 0.5)
            robot.wait_until(robot.time() + 0.2)
            absent = SIDES[k // 5 % 2] if k % 5 == 4 else None
            if absent is not None:
                sim.take_beater(absent)
                absent_frames += 1
            image = robot.camera_image()
            expected = {s: targets[bars[s]].hover for s in SIDES}
            truth_cam = {s: apply(inverse(sim.true_camera_pose()), sim.true_beater_head(s)) for s in SIDES}
            for config in (OURS, HOUGH):
                t0 = time.perf_counter()
                seen = detect_heads(image.bgr, image.T_torso_camera, calibration, expected, config)
                timing[config.method] += time.perf_counter() - t0
                r = results[config.method]
                for side in SIDES:
                    if side is absent:
                        if seen[side].found:
                            r["false"].append(k)
                        continue
                    if not seen[side].found or seen[side].features is None or seen[side].position_torso is None:
                        r["missed"].append(k)
                        continue
                    truth = sphere_features(truth_cam[side], calibration)
                    r["errors"].append(np.concatenate([seen[side].features - truth,
                                                       seen[side].position_torso - sim.true_beater_head(side)]))
            present += 2 - (absent is not None)
        finally:
            robot.close()
        if (k + 1) % 10 == 0:
            progress(f"beater frames {k + 1}/{frames}")
    out: dict[str, Any] = {"heads": present, "absent": absent_frames}
    for method, r in results.items():
        e = np.array(r["errors"]).reshape(-1, 6)
        centre = np.hypot(e[:, 0], e[:, 1]) if len(e) else np.zeros(0)
        position = np.linalg.norm(e[:, 3:], axis=1) * 1000 if len(e) else np.zeros(0)
        out[method] = {
            "found_rate": round(len(e) / max(present, 1), 4),
            "false_rate": round(len(r["false"]) / max(absent_frames, 1), 4),
            "centre_error_px": _stats(centre),
            "radius_error_px": _stats(np.abs(e[:, 2])) if len(e) else _stats(np.zeros(0)),
            "radius_bias_px": round(float(e[:, 2].mean()), 3) if len(e) else math.nan,
            "position_error_mm": _stats(position),
            "ms_per_frame": round(1000 * timing[method] / max(frames, 1), 1),
        }
    return out


def _stats(x: np.ndarray) -> dict[str, float]:
    if len(x) == 0:
        return {"median": math.nan, "p95": math.nan}
    return {"median": round(float(np.median(x)), 3), "p95": round(float(np.percentile(x, 95)), 3)}


__all__ = ["measure_detection"]
