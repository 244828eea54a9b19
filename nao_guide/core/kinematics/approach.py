"""Every move ends coming from the same side for each joint, so the gears' play sits the same way at every
hover point: what the servo measured there holds again the next time the arm comes back.

A NAO's gears have play (backlash: up to 1.2° a joint on a worn robot). A joint that last turned up rests
half of it below where one that last turned down rests; measured in the lab world on a worn robot, the head
over one bar landed up to 6 mm apart reached from the left and from the right. A move whose last part runs
every joint the same way, by more than the play, takes it up the same way every time.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from nao_guide.core.kinematics.model import WRIST_YAW
from nao_guide.core.nao_model import Side

APPROACH = math.radians(1.5)
"""How far (rad) each joint's last part of a move runs in its own direction: more than the play of the most
worn robot the servo is built for (1.2°)."""
_PROBE = 1e-4
"""WristYaw turn (rad) that shows which way raises the head."""


def approach_signs(side: Side, head: Callable[[np.ndarray], np.ndarray], goal: np.ndarray,
                   normal: np.ndarray) -> np.ndarray:
    """The direction each of an arm's joints arrives from at `goal`: ShoulderPitch from above (it grows
    downward), the rolls and ElbowYaw one fixed way per arm (mirrored), WristYaw falling, the way the
    strike's downstroke goes, so the strike starts with the play already taken up (a strike that first had
    to cross it came 34 ms late on a v5 robot) and a strike's rebound, which overshoots its hover point and
    comes back down (strike.py), leaves it as a move does."""
    s = float(side.sign)
    signs = np.array([1.0, s, s, s, 1.0])
    probe = np.asarray(goal, float).copy()
    probe[WRIST_YAW] += _PROBE
    if float(np.dot(normal, head(probe) - head(np.asarray(goal, float)))) > 0.0:
        signs[WRIST_YAW] = -1.0  # turning WristYaw up raises the head: it arrives turning down
    return signs


def approached(via: np.ndarray, goal: np.ndarray, signs: np.ndarray, approach: float = APPROACH) -> np.ndarray:
    """The key before `goal` moved, joint by joint, so the last part of the move runs each joint toward
    `goal` in its `signs` direction by at least `approach` (a key that already does is kept)."""
    via = np.asarray(via, float).copy()
    goal = np.asarray(goal, float)
    short = (goal - via) * signs < approach
    via[short] = goal[short] - signs[short] * approach
    return via


__all__ = ["APPROACH", "approach_signs", "approached"]
