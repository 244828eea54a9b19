"""The guide's head and eyes while it places the instrument: where it looks (core/gaze.py's postures) and
what its eye LEDs show, each told to the robot only when it changes."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from nao_guide.core.gaze import DEFAULT_GAZE, GazeConfig, HeadPosture, clamp_posture, next_search, posture_for
from nao_guide.core.nao_model import HEAD_JOINTS
from nao_guide.guide.events import EyesChanged, GuideEvent
from nao_guide.robot.base import EyeState, Robot


class Looking:
    """Points the head and sets the eyes for a Guide; `wait_until` lets robot time pass (and answers a stop
    request) while the head turns."""

    def __init__(self, robot: Robot, emit: Callable[[GuideEvent], None], wait_until: Callable[[float], None],
                 check_stop: Callable[[], None], gaze: GazeConfig = DEFAULT_GAZE) -> None:
        self.robot = robot
        self.gaze = gaze
        self._emit = emit
        self._wait_until = wait_until
        self._check_stop = check_stop
        self.head: HeadPosture | None = None
        """Where the head was last pointed (None: not yet, or wherever something else left it)."""
        self.eye_state: EyeState | None = None
        self.last_seen: np.ndarray | None = None
        """Where the instrument was seen last, until the search has looked for it once."""

    def toward(self, posture: HeadPosture) -> None:
        """Turn the head to `posture`; only the head moves."""
        if posture != self.head:
            self._check_stop()
            self.head = posture
            end = self.robot.start_trajectory(HEAD_JOINTS, np.array([self.gaze.move_seconds]),
                                              np.array([clamp_posture(posture)]))
            self._wait_until(end)

    def after(self, pose: np.ndarray | None, corners: np.ndarray) -> None:
        """After a look: on with the search when nothing was seen, else the posture that sees it whole."""
        if pose is not None:
            self.last_seen = pose
            self.toward(posture_for(pose, corners, self.gaze))
            return
        last, self.last_seen = self.last_seen, None
        self.toward(next_search(self.head, self.gaze, last))

    def eyes(self, state: EyeState) -> None:
        """Show `state` on the eye LEDs (and tell the UI)."""
        if state != self.eye_state:
            self.eye_state = state
            self.robot.set_eyes(state)
            self._emit(EyesChanged(self.robot.time(), state))


__all__ = ["Looking"]
