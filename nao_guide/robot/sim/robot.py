"""SimRobot: the Robot protocol over the simulation, seeing and moving only as a real NAO can."""

from __future__ import annotations

import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import T_torso_camera
from nao_guide.core.kinematics.trajectory import plan
from nao_guide.core.stance import Tilt, tilt_of
from nao_guide.robot.base import CameraImage, EyeState, RobotError
from nao_guide.robot.latency import LatencyMeter
from nao_guide.robot.sim.body import INERTIAL_NOISE_DEG
from nao_guide.robot.sim.camera_delivery import FrameClock
from nao_guide.robot.sim.world import READY_POSE, Simulation, mirrored_pose

CHAINS = {
    "LArm": nm.arm_joint_names(nm.Side.LEFT),
    "RArm": nm.arm_joint_names(nm.Side.RIGHT),
    "Head": nm.HEAD_JOINTS,
    "Body": tuple(nm.JOINTS),
}
"""NAOqi's chain names for set_stiffness (a single joint name works too)."""
REST_MOVE_TIME = 1.0
"""How long the move to the safe pose takes at most, s."""
MOVE_POLL = 0.01
"""follow_trajectory advances the world this much at a time until the move has ended, s."""
INERTIAL_STREAM = 7
"""The random stream of the inertial unit's noise (its bias is the body's, drawn with the seed)."""


class SimPendingImage:
    """A simulated frame on its way: the world's state is kept at the exposure (an alarm of the simulation)
    and drawn when the frame is taken, so the robot may strike meanwhile."""

    def __init__(self, sim: Simulation, exposure: float, delivery: float) -> None:
        self.sim, self.exposure, self.delivery = sim, exposure, delivery
        self._state: tuple[mujoco.MjData, np.ndarray] | None = None
        sim.at(exposure, self._expose)

    def _expose(self) -> None:
        self._state = (self.sim.snapshot(), self.sim.encoder_angles(nm.HEAD_JOINTS))
        self.exposure = self.sim.time  # the world's step at or just after the frame's time

    def ready(self) -> bool:
        return self._state is not None and self.sim.time >= self.delivery

    def take(self) -> CameraImage:
        self.sim.advance_to(max(self.delivery, self.exposure))
        assert self._state is not None, "the world passed the exposure without its alarm"
        state, (yaw, pitch) = self._state
        return CameraImage(self.sim.render_camera(state), self.exposure, T_torso_camera(float(yaw), float(pitch)))


class SimRobot:
    """A simulated NAO. Its clock is the simulation's: waiting and moving advance the world. `sim` is the
    world itself, the simulation's own controls (the Robot protocol's SimControls)."""

    def __init__(self, sim: Simulation | None = None) -> None:
        self.sim: Simulation = sim or Simulation()
        self.spoken: list[str] = []
        self.eyes: list[tuple[float, EyeState]] = []
        """What the eye LEDs were told to show, with the simulated time."""
        self.stiffness = dict.fromkeys(nm.JOINTS, 1.0)
        self._frames = FrameClock(self.sim.scenario.camera, self.sim.scenario.seed)
        self._latency = LatencyMeter(0.0)
        self._imu_noise = np.random.default_rng([self.sim.scenario.seed, INERTIAL_STREAM])

    # --- seeing ----------------------------------------------------------------------------------------
    def camera_image(self) -> CameraImage:
        """The next frame to arrive at the scenario's frame rate; its time is the exposure's, the call returns
        when it is delivered (later, with [camera] latency); the pose comes from the head's encoders, as on a
        NAO."""
        return self.request_image().take()

    def request_image(self) -> SimPendingImage:
        """The next frame to be exposed, delivered [camera] latency after; the world runs on meanwhile."""
        exposure = self._frames.next_exposure(self.sim.time)
        return SimPendingImage(self.sim, exposure, exposure + self._frames.delay())

    def torso_tilt(self) -> Tilt:
        """The inertial unit's torso angles now: the true lean, off by this robot's bias and a little noise."""
        roll, pitch = tilt_of(self.sim.true_torso_pose()[:3, :3])
        build = self.sim.body
        if build.body.inertial_error_deg == 0.0:  # the twin's inertial unit is exact
            return roll, pitch
        noise = self._imu_noise.normal(0.0, np.radians(INERTIAL_NOISE_DEG), 2)
        return roll + build.inertial_bias[0] + float(noise[0]), pitch + build.inertial_bias[1] + float(noise[1])

    # --- moving --------------------------------------------------------------------------------------
    def joint_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return self.sim.encoder_angles(names)

    def commanded_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return self.sim.commanded[self.sim.motors.indices(names)].copy()

    def move_joints(self, names: list[str] | tuple[str, ...], angles: np.ndarray, duration: float) -> None:
        self.follow_trajectory(names, np.array([duration]), np.atleast_2d(angles))

    def follow_trajectory(self, names: list[str] | tuple[str, ...], times: np.ndarray,
                          angles: np.ndarray) -> None:
        self.start_trajectory(names, times, angles)
        while self.sim.moving:
            self.sim.advance(MOVE_POLL)

    def start_trajectory(self, names: list[str] | tuple[str, ...], times: np.ndarray,
                         angles: np.ndarray) -> float:
        """Begin a move and return at once (NAOqi's post.angleInterpolation); returns its end time."""
        names = tuple(names)
        traj = plan(names, self.commanded_positions(names), times, angles)
        self.sim.start_trajectory(traj)
        return self.sim.time + self.command_latency + traj.duration

    def stop(self) -> None:
        """Freeze every joint where it is now."""
        self.sim.hold()

    @property
    def command_latency(self) -> float:
        """How long after a command is sent the robot starts moving, s: measured from the moves that ended,
        as on a NAO (robot/latency.py); 0 until one has (the twin's motors take a command at once)."""
        for due, finished_at in self.sim.ended_moves:
            self._latency.ended(due, finished_at)
        self.sim.ended_moves.clear()
        return self._latency.latency

    @property
    def fault(self) -> RobotError | None:
        """None: the simulated robot has no faults of its own."""
        return None

    def set_stiffness(self, chain: str, value: float) -> None:
        names = CHAINS.get(chain, (chain,))
        for n in names:
            if n not in nm.JOINTS:
                raise ValueError(f"unknown chain or joint {chain!r}; use one of {', '.join(CHAINS)} or a joint")
            self.stiffness[n] = value
        self.sim.set_stiffness(names, value)

    # --- time ------------------------------------------------------------------------------------------
    def time(self) -> float:
        return self.sim.time

    def wait_until(self, t: float) -> None:
        self.sim.advance_to(t)

    # --- people ----------------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self.spoken.append(text)
        self.sim.performance.speech.append((self.sim.time, text))

    def head_touched(self) -> bool:
        return self.sim.take_head_touch()

    def set_eyes(self, state: EyeState) -> None:
        self.eyes.append((self.sim.time, state))

    def open_hand(self, side: nm.Side) -> None:
        self.sim.set_hand(side, closed=False)

    def close_hand(self, side: nm.Side) -> None:
        self.sim.set_hand(side, closed=True)

    def rest(self) -> None:
        """Lift the beaters clear and hold the ready pose, then relax (gears keep the arms up)."""
        self.stop()
        pose = mirrored_pose(READY_POSE)
        names = list(pose)
        self.follow_trajectory(names, np.array([REST_MOVE_TIME]), np.array([list(pose.values())]))
        for chain in ("LArm", "RArm"):
            self.set_stiffness(chain, 0.0)

    def close(self) -> None:
        self.sim.close()
