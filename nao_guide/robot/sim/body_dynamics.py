"""What NAO's body does while it plays ([robot.body]): motors that warm with the torque they hold and lose
stiffness, and beaters that turn a little in the hand at every strike. Built only when one of them is on;
the default world never creates it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.robot.sim import nao_links as nl
from nao_guide.robot.sim.body import Body
from nao_guide.robot.sim.hits import HitDetector

HEAT_INTERVAL = 0.01
"""How often the motors' temperatures are brought up to date, s (they change over minutes)."""
CREEP_REFERENCE_SPEED = 0.3
"""Impact speed (m/s) at which a contact turns the grip by grip_creep_deg: the strike motion's. The turn is
the bar's reaction impulse, which grows with the speed: a bounce a few milliseconds after a stroke, at a
third of its speed, turns it a third as far (counted as a whole strike, bounces tripled the creep)."""
CREEP_JITTER = 0.5
"""Each strike turns the grip by grip_creep_deg times 1 ± this (uniformly): no two strikes are alike."""
CREEP_STREAM = 0xC4EE
"""Mixed into the scenario seed for the creep's random draws."""
NOT_A_STRIKE = "resting"
"""Hit kinds that are not a new impact (a beater left lying on a bar does not knock the grip)."""
UP = np.array([0.0, 0.0, 1.0])


class MotorHeat:
    """Per joint: a temperature rise, 0 (cold) .. 1 (fully warm), driven by the square of the torque held
    (copper losses) against the motor's nominal torque, relaxing with the thermal time constant."""

    def __init__(self, body: Body, names: tuple[str, ...]) -> None:
        self.loss = body.warm_stiffness_loss
        self.time_constant = body.warm_time_s
        self.nominal = np.array([nl.NOMINAL_TORQUE_FRACTION * nl.MAX_TORQUE[nl.joint_kind(n)] for n in names])
        self.heat = np.zeros(len(names))

    def update(self, torque: np.ndarray, dt: float) -> None:
        drive = (np.asarray(torque) / self.nominal) ** 2
        self.heat += (dt / self.time_constant) * (drive - self.heat)
        np.clip(self.heat, 0.0, None, out=self.heat)

    @property
    def factor(self) -> np.ndarray:
        """Multiplier on every servo's gain: 1 cold, 1 - loss fully warm."""
        return 1.0 - self.loss * np.minimum(self.heat, 1.0)


class BodyDynamics:
    """Runs after every physics step of a Simulation whose body warms or whose grips creep."""

    def __init__(self, body: Body, model: mujoco.MjModel, data: mujoco.MjData, actuators: np.ndarray,
                 names: tuple[str, ...], hits: HitDetector, grip_points: dict[nm.Side, np.ndarray],
                 seed: int) -> None:
        self.model, self.data, self.hits = model, data, hits
        self._actuators = actuators
        self.heat = MotorHeat(body, names) if body.warm_stiffness_loss > 0.0 else None
        self._heat_steps = max(1, round(HEAT_INTERVAL / float(model.opt.timestep)))
        self._steps = 0
        self.creep = math.radians(body.grip_creep_deg)
        self.creep_total: dict[nm.Side, float] = dict.fromkeys(nm.SIDES, 0.0)
        """How far each beater has turned in the hand since it was last put there, radians."""
        self._rng = np.random.default_rng([seed, CREEP_STREAM])
        self._seen = len(hits.events)
        self._grip = grip_points
        self._beater = {s: model.body(s.prefix + "Beater").id for s in nm.SIDES}
        self._wrist = {s: model.body(s.prefix + "Wrist").id for s in nm.SIDES}

    @property
    def warm(self) -> np.ndarray | None:
        """Gain multiplier per joint (None: the motors do not warm)."""
        return None if self.heat is None else self.heat.factor

    def after_step(self) -> bool:
        """Bring heat and grips up to date; True when the servo gains must be set again."""
        if self.creep > 0.0 and len(self.hits.events) != self._seen:
            for event in self.hits.events[self._seen:]:
                if event.kind != NOT_A_STRIKE:
                    self._turn_grip(event.side, event.speed)
            self._seen = len(self.hits.events)
        self._steps += 1
        if self.heat is None or self._steps % self._heat_steps:
            return False
        self.heat.update(self.data.actuator_force[self._actuators], self._heat_steps * float(self.model.opt.timestep))
        return True

    def regripped(self, side: nm.Side) -> None:
        """A person put the beater back in the hand: its creep starts again."""
        self.creep_total[side] = 0.0

    def _turn_grip(self, side: nm.Side, speed: float) -> None:
        """The bar's reaction pushes the head up: the stick turns about the grip, about the horizontal axis
        across the stick, by this contact's share of creep (its impulse: its speed)."""
        share = speed / CREEP_REFERENCE_SPEED
        angle = self.creep * share * (1.0 + self._rng.uniform(-CREEP_JITTER, CREEP_JITTER))
        b, w = self._beater[side], self._wrist[side]
        stick = self.data.xmat[b].reshape(3, 3)[:, 0]
        across = np.cross(stick, UP)
        norm = float(np.linalg.norm(across))
        if norm < 1e-6:
            return  # a vertical stick has no "up" to turn towards
        axis = self.data.xmat[w].reshape(3, 3).T @ (across / norm)
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, angle)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, turn, self.model.body_quat[b])
        moved = np.zeros(3)
        mujoco.mju_rotVecQuat(moved, self.model.body_pos[b] - self._grip[side], turn)
        self.model.body_quat[b] = quat
        self.model.body_pos[b] = self._grip[side] + moved
        self.creep_total[side] += angle
