"""Key-frames taken in the simulation, annotated from the scene's geometry (ground truth).

Only the simulation knows where the instrument really is, so annotating a key-frame from the truth lives
here; a real robot's key-frames are marked by a person (`nao-guide keyframes annotate`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from nao_guide.core.frames import apply
from nao_guide.core.instrument import Instrument
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision.keyframes import (
    KeyFrame,
    KeyFrameSet,
    new_keyframe_set,
    save_keyframe_set,
    upsert,
    write_image,
)
from nao_guide.robot.base import CameraImage
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import Lighting, Scenario, default_scenario, resolve_lighting, with_overrides
from nao_guide.robot.sim.self_calibration import robot_calibration
from nao_guide.robot.sim.world import Simulation

THESIS_LIGHTING = (
    "north", "south", "east", "west",
    "north_daylight", "south_daylight", "east_daylight", "west_daylight",
    "overhead", "dark",
)
"""The thesis' ten key-frames (section 4.1.1): a lamp from each side, the same with daylight, overhead, dark."""


SETTLE_FRAMES = 12
"""Frames taken and let go after the light changes, so auto exposure and white balance have settled (each
frame corrects 30 % of the exposure's error: 0.7^12 leaves 1.4 %)."""


def true_corners(sim: Simulation, image: CameraImage) -> np.ndarray:
    """Where the four corner key-points are in a frame, from the true instrument and camera poses."""
    model = rendered_calibration(sim.scenario.camera, sim.scenario.seed).camera_model()
    return model.project(sim.true_camera_pose(), apply(sim.true_instrument_pose(), sim.instrument.corners))


def capture_simulated_set(folder: Path | str, scenario: Scenario | None = None,
                          lighting: Sequence[str] = THESIS_LIGHTING, T_torso_instrument: np.ndarray | None = None,
                          progress: Callable[[str], None] | None = None) -> KeyFrameSet:
    """One key-frame per lighting preset with the instrument at `T_torso_instrument` (default: the middle of
    the accepted region, on the scenario's table), annotated from the truth, saved into `folder` (created or
    extended)."""
    say = progress or (lambda _m: None)
    sim = Simulation(scenario or default_scenario())
    robot = SimRobot(sim)
    try:
        if T_torso_instrument is None:  # the middle of the accepted region, on this room's table
            T_torso_instrument = ACCEPTED.nominal_pose()
            T_torso_instrument[2, 3] += sim.scenario.instrument.height
        sim.place_instrument(T_torso_instrument)
        calibration = robot_calibration(sim.scenario, progress=say)  # the capturing robot's own, as an owner's
        model = calibration.camera_model()
        kset = new_keyframe_set(folder, calibration, sim.instrument)
        for i, name in enumerate(lighting, start=1):
            sim.apply_lighting(resolve_lighting(Lighting(preset=name)))
            for _ in range(SETTLE_FRAMES):  # a person waits for the picture to settle before taking it
                image = robot.camera_image()
            corners = true_corners(sim, image)
            if not np.all(np.isfinite(corners)) or not np.all(model.inside(corners)):
                raise ValueError(f"the instrument's corners are not all in view under '{name}': place it inside "
                                 "the accepted region for key-frames")
            frame = KeyFrame(f"{name}.png", name, corners, "simulation", image.T_torso_camera,
                             torso_tilt=robot.torso_tilt())
            write_image(kset.folder, frame.image, image.bgr)
            upsert(kset, frame)
            say(f"key-frame {i}/{len(lighting)}: {name}")
        save_keyframe_set(kset)
        return kset
    finally:
        robot.close()


def capture_for(instrument: Instrument, folder: Path, progress: Callable[[str], None] | None = None) -> KeyFrameSet:
    """A key-frame set of `instrument` in the default room, as its simulated owner takes one the first time it
    is played (`nao-guide keyframes capture --instrument FILE`)."""
    if progress is not None:
        progress(f"taking key-frames of the {instrument.name} (once; kept in {folder}) ...")
    try:
        return capture_simulated_set(folder, with_overrides(default_scenario(), instrument__file=instrument.source),
                                     progress=progress)
    except ValueError as exc:  # a key-point out of the picture
        raise FileProblem(instrument.source, f"cannot take key-frames of it: {exc}",
                          fix="name reference bars nearer the middle ([keypoints] bars); `nao-guide instrument "
                          "check` says which corners leave the picture") from exc
