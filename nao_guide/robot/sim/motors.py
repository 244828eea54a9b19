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
        """Where each joint's output sits in its gear play relative to the motor: -backlash/2 .. +backlash/2."""
        self._output: np.ndarray | None = None
        """The output side of each gear train (before the calibration offset and the move's error)."""
        self._move_error = np.zeros(len(self.names))
        self._index = {n: i for i, n in enumerate(self.names)}
        self._lower = np.array([nm.JOINTS[n].lower for n in self.names])
        self._upper = np.array([nm.JOINTS[n].upper for n in self.names])

    def indices(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return np.array([self._index[n] for n in names], dtype=int)

    def start_move(self, names: list[str] | tuple[str, ...], keys: np.ndarray) -> None:
        """A new move through the commanded `keys` (one row per key, the first where the joints are): each
        joint it moves gets its own error for this move. (The play is taken up as the motor turns: true_target.)"""
        idx = self.indices(names)
        keys = np.atleast_2d(np.asarray(keys, float))
        moving = np.any(np.abs(keys - keys[0]) > 0.0, axis=0)
        if self.noise > 0:
            self._move_error[idx[moving]] = self._rng.normal(0.0, self.noise, int(moving.sum()))

    def hidden_error(self) -> np.ndarray:
        """True angle minus encoder angle for every joint (radians), which no sensor reveals."""
        return self.offset + self._play + self._move_error

    def true_target(self, commanded_all: np.ndarray) -> np.ndarray:
        """Actuator targets (true joint angles) for commanded angles of all joints, within the stops. The gears'
        play is a dead band: the output stays where it is until the motor, turning, pushes it from one side,
        so a joint that last moved up sits half the play below its command, and one that turns back first
        crosses the play without moving."""
        half = self.backlash / 2
        commanded_all = np.asarray(commanded_all, float)
        if self._output is None:
            self._output = commanded_all + self._play
        self._output = np.clip(self._output, commanded_all - half, commanded_all + half)
        self._play = self._output - commanded_all
        return np.clip(commanded_all + self.hidden_error(), self._lower, self._upper)

    def place(self, idx: np.ndarray, commanded: np.ndarray) -> None:
        """Joints set to `commanded` from outside a move (a test's teleport): their play stays as it is."""
        if self._output is not None:
            self._output[idx] = commanded[idx] + self._play[idx]

    def encoder(self, true_all: np.ndarray) -> np.ndarray:
        """What the joint sensors read for the true angles of all joints."""
        return true_all - self.hidden_error()
