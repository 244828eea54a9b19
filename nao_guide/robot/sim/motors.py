"""NAO's motors as imprecise as real ones: calibration offsets the encoders do not report, gear backlash
and a little noise on every move. These are what made the thesis' robots miss half the bars."""

from __future__ import annotations

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.robot.sim.scenario import Imprecision, resolve_offsets


class Motors:
    """Maps the angles the robot commands (and believes) to the angles its joints really take."""

    def __init__(self, imprecision: Imprecision, seed: int) -> None:
        self.names = tuple(nm.JOINTS)
        offsets = resolve_offsets(imprecision, seed)
        self.offset = np.array([offsets.get(n, 0.0) for n in self.names])
        self.backlash = imprecision.backlash
        self.noise = imprecision.noise
        self._rng = np.random.default_rng([seed, 7])
        self._play = np.zeros(len(self.names))
        """Where each joint sits inside its gear play: -backlash/2 .. +backlash/2."""
        self._move_error = np.zeros(len(self.names))
        self._last = np.full(len(self.names), np.nan)
        self._index = {n: i for i, n in enumerate(self.names)}

    def indices(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return np.array([self._index[n] for n in names], dtype=int)

    def start_move(self, names: list[str] | tuple[str, ...], start: np.ndarray, goal: np.ndarray) -> None:
        """A new move: draw its error and take up the gear play in the direction of motion."""
        idx = self.indices(names)
        direction = np.sign(np.asarray(goal) - np.asarray(start))
        moving = direction != 0
        self._play[idx[moving]] = -direction[moving] * self.backlash / 2
        if self.noise > 0:
            self._move_error[idx[moving]] = self._rng.normal(0.0, self.noise, int(moving.sum()))

    def hidden_error(self) -> np.ndarray:
        """True angle minus encoder angle for every joint (radians), which no sensor reveals."""
        return self.offset + self._play + self._move_error

    def true_target(self, commanded_all: np.ndarray) -> np.ndarray:
        """Actuator targets (true joint angles) for commanded angles of all joints, within the stops."""
        lo = np.array([nm.JOINTS[n].lower for n in self.names])
        hi = np.array([nm.JOINTS[n].upper for n in self.names])
        return np.clip(commanded_all + self.hidden_error(), lo, hi)

    def encoder(self, true_all: np.ndarray) -> np.ndarray:
        """What the joint sensors read for the true angles of all joints."""
        return true_all - self.hidden_error()
