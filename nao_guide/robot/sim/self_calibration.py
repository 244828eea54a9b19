"""The calibration a simulated robot's owner would have made: `nao-guide calibrate`, run once in that world.

A real NAO's camera is off its datasheet (focal length, principal point, lens), so perception uses the
calibration measured on that robot, never the nominal matrix. In the simulation the same holds: the
renderer's camera matrix is ground truth, which perception may not read. `robot_calibration` shows the
scene's checkerboard to the simulated robot at varied poses, calibrates from what its camera sees, and keeps
the result on disk (like the owner's file), so the next session with the same robot does not calibrate again.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.core.kinematics import default_cache_dir
from nao_guide.core.vision.calibration import Calibration, load_calibration, save_calibration
from nao_guide.robot.calibration import DEFAULT_VIEWS, calibrate_robot, look_up

if TYPE_CHECKING:
    from nao_guide.core.vision.calibration import CalibrationResult
    from nao_guide.robot.base import Robot
    from nao_guide.robot.sim.scenario import Scenario
    from nao_guide.robot.sim.world import Simulation

CALIBRATION_SEED = 0
"""Seed of the board poses the simulated owner holds up (the same person, every robot)."""
CACHE_VERSION = 1
"""Part of every cache key: raise it when the calibration procedure changes, so old files are not reused."""

_memo: dict[str, Calibration] = {}


def calibrate_in_simulation(sim: Simulation, robot: Robot, views: int, seed: int,
                            progress: Callable[[str], None] | None = None,
                            name: str = "calibrated") -> CalibrationResult:
    """A simulated person shows the scene's checkerboard at `views` poses in front of the raised head, and the
    robot calibrates from what its camera sees; the head goes back and the board away afterwards. (The poses
    are chosen with the camera's true intrinsics, as a person would keep the board in view: only where to hold
    it, never what the calibration finds.)"""
    from nao_guide.core.nao_model import HEAD_JOINTS
    from nao_guide.robot.sim import scene
    from nao_guide.robot.sim.calibration_board import BoardHolder, board_poses, lowest_board_z
    from nao_guide.robot.sim.camera_lens import rendered_calibration

    truth = rendered_calibration(sim.scenario.camera, sim.scenario.seed)
    head = look_up(robot)
    holder = BoardHolder(sim, board_poses(robot.camera_image().T_torso_camera, truth.camera_model(), views, seed,
                                          lowest_board_z(sim)))
    try:
        return calibrate_robot(robot, views, scene.BOARD_INNER_CORNERS, scene.BOARD_SQUARE, holder, progress, name)
    finally:
        holder.put_away()
        robot.move_joints(HEAD_JOINTS, head, 1.0)


def camera_identity(scenario: Scenario) -> str:
    """Which simulated camera this is, as a robot's serial number would say: its lens and intrinsics settings,
    and its seed when those let each robot's camera differ (an intrinsics spread). Two scenarios with the same
    identity have the same camera geometry, so one calibration serves both (noise or exposure do not change
    where a point is imaged)."""
    camera = scenario.camera
    key = {"version": CACHE_VERSION, "distortion": camera.distortion, "focal_error_pct": camera.focal_error_pct,
           "principal_error_px": camera.principal_error_px,
           "seed": scenario.seed if camera.own_intrinsics else None}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def robot_calibration(scenario: Scenario, views: int = DEFAULT_VIEWS, cache_dir: Path | None = None,
                      progress: Callable[[str], None] | None = None) -> Calibration:
    """The calibration of the simulated robot of `scenario`: read from the cache, else measured in a world of
    its own (the same robot, camera and room, so the session's own world is not disturbed) and written there
    atomically."""
    from nao_guide.robot.sim.robot import SimRobot
    from nao_guide.robot.sim.world import Simulation

    identity = camera_identity(scenario)
    name = f"sim-{identity}-{views}"
    path = (cache_dir or default_cache_dir()) / "calibration" / f"{name}.yaml"
    if name in _memo and cache_dir is None:
        return _memo[name]
    if path.exists():
        calibration = load_calibration(path)
    else:
        if progress is not None:
            progress(f"calibrating the simulated robot's camera ({views} checkerboard views)")
        sim = Simulation(replace(scenario, name=f"{scenario.name}-calibration"))
        robot = SimRobot(sim)
        try:
            result = calibrate_in_simulation(sim, robot, views, CALIBRATION_SEED,
                                             name=f"calibrated (simulation {identity})")
        finally:
            robot.close()
        save_calibration(result.calibration, path, views=result.views)
        calibration = load_calibration(path)
    if cache_dir is None:
        _memo[name] = calibration
    return calibration


__all__ = ["CACHE_VERSION", "CALIBRATION_SEED", "calibrate_in_simulation", "camera_identity", "robot_calibration"]
