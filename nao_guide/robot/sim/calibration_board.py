"""A simulated person holding the calibration checkerboard up in front of the robot's camera.

The poses vary the way a calibration needs: near and far, tilted toward each side, covering the middle and
the edges of the image (where lens distortion shows), always wholly in view.
"""

from __future__ import annotations

import math

import numpy as np

from nao_guide.core.camera import CameraModel
from nao_guide.core.frames import apply, rot_x, rot_y, rot_z, transform
from nao_guide.robot.sim import scene
from nao_guide.robot.sim.world import Simulation

DISTANCE_RANGE = (0.20, 0.40)
"""Board centre in front of the camera, metres."""
ABOVE_TABLE = 0.005
"""The board's lowest corner stays this far above the table top, metres."""
TILT_DEG = 40.0
ROLL_DEG = 25.0
EDGE_MARGIN_PX = 6.0
CANDIDATES_PER_POSE = 30
COVERAGE_GRID = (8, 6)


def board_corner_points() -> np.ndarray:
    """The inner corners in the board's frame (origin at its centre, x along the columns), in OpenCV's order."""
    cols, rows = scene.BOARD_INNER_CORNERS
    s = scene.BOARD_SQUARE
    u, v = np.meshgrid(np.arange(cols), np.arange(rows))
    return np.column_stack([(u.ravel() - (cols - 1) / 2) * s, (v.ravel() - (rows - 1) / 2) * s,
                            np.zeros(cols * rows)])


def board_poses(T_torso_camera: np.ndarray, camera: CameraModel, count: int, seed: int,
                min_z: float = -np.inf) -> list[np.ndarray]:
    """`count` poses T_torso_board, each showing the whole board to the camera, with every corner of the board
    above torso height `min_z` (the table top). Chosen greedily from random candidates so that the board's
    corners cover the whole image, its edges and corners included, where lens distortion is largest."""
    rng = np.random.default_rng(seed)
    corners = board_corner_points()
    outline = np.array([[x, y, 0.0] for x in (-1, 1) for y in (-1, 1)]) * np.array([*scene.board_size(), 0]) / 2
    candidates: list[tuple[np.ndarray, np.ndarray]] = []
    tries = 0
    while len(candidates) < CANDIDATES_PER_POSE * count and tries < 200 * CANDIDATES_PER_POSE * count:
        tries += 1
        target = rng.uniform(-0.9, 0.9, 2)
        d = rng.uniform(*DISTANCE_RANGE)
        fx, fy = camera.K[0, 0], camera.K[1, 1]
        centre_cam = np.array([target[0] * camera.width / 2 / fx * d, target[1] * camera.height / 2 / fy * d, d])
        # The board faces the camera (its z toward it), then tilts and rolls.
        R_cam_board = rot_x(math.pi) @ rot_z(math.radians(rng.uniform(-ROLL_DEG, ROLL_DEG)))
        R_cam_board = R_cam_board @ rot_x(math.radians(rng.uniform(-TILT_DEG, TILT_DEG))) \
            @ rot_y(math.radians(rng.uniform(-TILT_DEG, TILT_DEG)))
        T_cam_board = transform(R_cam_board, centre_cam)
        if (T_cam_board[:3, :3] @ np.array([0, 0, 1.0]))[2] > -0.3:
            continue  # seen too edge-on
        T = T_torso_camera @ T_cam_board
        if np.min(apply(T, outline)[:, 2]) < min_z:
            continue
        uv = camera.project(T_torso_camera, apply(T, np.vstack([corners, outline])))
        if np.all(np.isfinite(uv)) and np.all(camera.inside(uv, EDGE_MARGIN_PX)):
            candidates.append((T, uv[: len(corners)]))
    if len(candidates) < count:
        raise ValueError(f"could only find {len(candidates)} board poses in view")
    # Greedy coverage: each next pose puts its corners where the chosen poses have put the fewest.
    gw, gh = COVERAGE_GRID
    hits = np.zeros((gh, gw))
    chosen: list[np.ndarray] = []
    used = np.zeros(len(candidates), bool)
    for _ in range(count):
        best, best_score = -1, -1.0
        for i, (_T, uv) in enumerate(candidates):
            if used[i]:
                continue
            cx = np.clip((uv[:, 0] / camera.width * gw).astype(int), 0, gw - 1)
            cy = np.clip((uv[:, 1] / camera.height * gh).astype(int), 0, gh - 1)
            score = float(np.sum(1.0 / (1.0 + hits[cy, cx])))
            if score > best_score:
                best, best_score = i, score
        used[best] = True
        T, uv = candidates[best]
        cx = np.clip((uv[:, 0] / camera.width * gw).astype(int), 0, gw - 1)
        cy = np.clip((uv[:, 1] / camera.height * gh).astype(int), 0, gh - 1)
        np.add.at(hits, (cy, cx), 1.0)
        chosen.append(T)
    return chosen


def lowest_board_z(sim: Simulation) -> float:
    """Where the board may go down to: just above the table top."""
    return scene.table_top(sim.instrument, sim.scenario.instrument.height) + ABOVE_TABLE


class BoardHolder:
    """Shows the board at the k-th pose before the robot's k-th calibration picture. The instrument is put
    aside meanwhile (it would hide the board's lower corners) and back afterwards."""

    def __init__(self, sim: Simulation, poses: list[np.ndarray]) -> None:
        self.sim = sim
        self.poses = poses
        self._instrument = sim.instrument_on_table()
        aside = self._instrument.copy()
        aside[:3, 3] = (0.0, 0.0, -5.0)
        sim.place_instrument(aside)

    def __call__(self, k: int) -> None:
        self.sim.show_checkerboard(self.poses[k % len(self.poses)])

    def put_away(self) -> None:
        self.sim.show_checkerboard(None)
        self.sim.place_instrument(self._instrument)
