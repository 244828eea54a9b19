"""The visitor's hands in the terminal guide, in the simulation: a person at the keyboard moves the
instrument with the arrow keys, and the continue key hands over the beater the robot asks for, or touches
the robot's head.

It is the guide's `sim_hooks` (guide.SimHooks): the keys only queue what to do (any thread), and it is done
on the guide's own thread when the guide lets time pass (`update`), so the simulation is never used from
two threads at once. Like every simulated visitor it may use the simulation's ground truth (where the
instrument is, to move it); the robot's own code never does.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.nao_model import Side
from nao_guide.robot.sim.scenario import Grip
from nao_guide.robot.sim.world import Simulation

ASKS_FOR_BEATER = ("beater_request.", "beater_reminder.")
"""Prompt keys (nao_guide/prompts.py) with which the robot asks for the beater of a side."""
REGRIP = ("regrip.", "beater_not_seen.")
"""The robot asks for a beater again: the person then hands it over held right."""
MAX_OFFSET = 0.25
"""The instrument stays on the table: at most this far from the torso, metres."""


class KeyboardVisitor:
    """Queues key presses and carries them out in the simulated world."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self._lock = threading.Lock()
        self._moves: list[tuple[float, float, float]] = []
        self._continue = False
        self._asked: Side | None = None
        self._handed: set[Side] = set()
        self._regrip: set[Side] = set()

    # --- the keys (any thread) ---------------------------------------------------------------------------
    def move(self, dx: float, dy: float, dyaw: float) -> None:
        """Slide the instrument by dx, dy (metres, torso frame) and turn it by dyaw (radians, anticlockwise)."""
        with self._lock:
            self._moves.append((dx, dy, dyaw))

    def press_continue(self) -> bool:
        """Hand over the beater asked for, or touch the robot's head; always done by the hands."""
        with self._lock:
            self._continue = True
        return True

    # --- the guide's side (its thread) -------------------------------------------------------------------
    def heard(self, event: Any) -> None:
        key = str(getattr(event, "key", ""))
        for prefix in ASKS_FOR_BEATER + REGRIP:
            if key.startswith(prefix):
                side = Side(key.rsplit(".", 1)[-1])
                if prefix in REGRIP:
                    self._regrip.add(side)
                if prefix in ASKS_FOR_BEATER:
                    self._asked = side
        if key == "beater_thanks":
            self._asked = None

    def update(self, now: float) -> None:
        with self._lock:
            moves, self._moves = self._moves, []
            cont, self._continue = self._continue, False
        if moves:
            T = self.sim.instrument_on_table()
            x, y, z = (float(v) for v in T[:3, 3])
            yaw = planar_yaw(T)
            for dx, dy, dyaw in moves:
                x, y, yaw = x + dx, y + dy, yaw + dyaw
            x = float(np.clip(x, 0.05, MAX_OFFSET + 0.1))
            y = float(np.clip(y, -MAX_OFFSET, MAX_OFFSET))
            yaw = float(np.clip(yaw, -np.pi / 2, np.pi / 2))
            self.sim.place_instrument(instrument_pose(x, y, z, yaw))
        if cont:
            side = self._asked
            if side is not None:
                grip = Grip() if side in self._regrip or side in self._handed else self.sim.scenario.beaters[side]
                self.sim.hand_over_beater(side, grip)
                self._handed.add(side)
            self.sim.touch_head()
