"""`nao-guide sim bench`: how fast the simulated world renders and runs."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply
from nao_guide.core.kinematics.arms import default_bars
from nao_guide.core.kinematics.trajectory import plan
from nao_guide.robot.sim.aim import aim
from nao_guide.robot.sim.scenario import Scenario, default_scenario
from nao_guide.robot.sim.world import Simulation


def run_sim_benchmark(scenario: Scenario, frames: int = 60, seconds: float = 10.0,
                      progress: Callable[[str], None] | None = None) -> dict[str, object]:
    """Render `frames` camera frames and run `seconds` of physics with both arms moving."""
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    sim = Simulation(scenario)
    build_s = time.perf_counter() - t0
    twin = Simulation(default_scenario("twin")) if scenario.realism != "twin" else None
    # Today's world is rendered turn about with this one: the ratio holds however busy the machine is.
    clean: list[float] = []
    full: list[float] = []
    twin_clean: list[float] = []
    twin_full: list[float] = []
    timed = [(sim, clean, full)] + ([(twin, twin_clean, twin_full)] if twin is not None else [])
    for world, _, _ in timed:
        world.render_camera()  # the first frame creates the GL context: not part of the figure
    for i in range(frames):
        for world, renders, camera_frames in timed:
            t = time.perf_counter()
            world.render_clean()
            renders.append(time.perf_counter() - t)
            t = time.perf_counter()
            world.render_camera()  # render and the camera's effects, without waiting for delivery
            camera_frames.append(time.perf_counter() - t)
        if (i + 1) % 20 == 0:
            say(f"rendered {i + 1}/{frames} frames")
    if twin is not None:
        twin.close()
    # Physics: both arms sweep between two bars' hover points for `seconds` of simulated time.
    targets: dict[nm.Side, list[np.ndarray]] = {}
    for side in nm.SIDES:
        pose = sim.true_instrument_pose()
        bars = default_bars(side, len(sim.instrument.bars))
        targets[side] = [aim(sim, side, apply(pose, sim.instrument.hover_point(b))) for b in (bars[0], bars[-1])]
    start_sim, t = sim.time, time.perf_counter()
    k = 0
    while sim.time - start_sim < seconds:
        for side in nm.SIDES:
            names = nm.arm_joint_names(side)
            q = targets[side][k % 2]
            sim.start_trajectory(plan(names, sim.commanded[sim.motors.indices(names)], [0.4], q[None]))
        sim.advance(0.5)
        k += 1
    wall = time.perf_counter() - t
    say(f"ran {sim.time - start_sim:.1f} s of physics in {wall:.2f} s")
    sim.close()
    ms = lambda xs: {"median": round(float(np.median(xs)) * 1000, 2),  # noqa: E731
                     "p95": round(float(np.percentile(xs, 95)) * 1000, 2)}
    return {
        "frames": frames,
        "image_size": [nm.IMAGE_WIDTH, nm.IMAGE_HEIGHT],
        "render_ms_per_frame": ms(clean),
        "camera_frame_ms": ms(full),
        "physics_timestep_ms": sim.dt * 1000,
        "physics_seconds": round(sim.time - start_sim, 3),
        "physics_real_time_factor": round((sim.time - start_sim) / wall, 2),
        "scene_build_s": round(build_s, 3),
        "against_twin": None if not twin_clean else {
            "twin_render_ms": ms(twin_clean)["median"],
            "camera_frame_vs_twin_render": round(float(np.median(full) / np.median(twin_clean)), 3),
            "camera_frame_vs_twin_camera_frame": round(float(np.median(full) / np.median(twin_full)), 3),
        },
    }
