"""The Robot protocol: everything perception and control may ask of a robot.

Shaped after NAOqi so that QiRobot is a thin adapter; the simulation (SimRobot) implements it too. Anything
only a simulation can do (move the instrument, hand over beaters, ground truth, hit events, audio) lives on
the simulation's own object, `robot.sim` (SimControls), which is None on a real robot: code that needs the
simulation tests `robot.sim is not None`, it never probes a robot for what it can do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol, TypeAlias, runtime_checkable

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.stance import Tilt

if TYPE_CHECKING:
    from nao_guide.robot.sim.world import Simulation

EyeState = Literal["searching", "seen", "good", "problem", "neutral"]
"""What NAO's eyes show while it guides a visitor: looking for the instrument, seen it (not yet in place),
in a good position, something a person must see to, nothing in particular."""
EYE_COLOURS: dict[EyeState, int] = {"searching": 0x0040FF, "seen": 0xFFA000, "good": 0x00E040,
                                    "problem": 0xFF0000, "neutral": 0xFFFFFF}
"""Each state's colour, 0xRRGGBB (ALLeds.fadeRGB's form): blue, amber, green, red, white."""

SimControls: TypeAlias = "Simulation"
"""What only the simulation can do: its world (robot/sim/world.py) -- move the instrument, hand over beaters,
touch the head, ground truth, hit events, audio. Robot.sim gives it, or None on a real robot."""


@dataclass(frozen=True)
class CameraImage:
    """One bottom-camera frame."""

    bgr: np.ndarray
    """H x W x 3, uint8, OpenCV's BGR order."""
    time: float
    """Capture time in the robot's clock, seconds."""
    T_torso_camera: np.ndarray
    """Pose of the camera's optical frame (x right, y down, z forward) in the torso frame at capture
    time, as the robot's own kinematics reports it (on a real NAO: ALMotion.getTransform)."""

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return (self.bgr.shape[1], self.bgr.shape[0])


class RobotError(RuntimeError):
    """The robot cannot do what was asked (lost connection, hot motor, ...); the message says why."""


class CannotConnect(RobotError):
    """The robot cannot be reached, or refused the login; nothing has moved. The message says what to check."""


class ConnectionLost(RobotError):
    """The robot stopped answering during a session (dropped link or timeout). It was told to stop and rest
    if it could still be reached; the message says what happened. Connect again to resume."""


class MotorHot(RobotError):
    """A motor reported overheating: the robot stopped and relaxed its arms. Let it cool, then resume."""

    def __init__(self, message: str, joint: str = "") -> None:
        super().__init__(message)
        self.joint = joint


class CameraTimeout(RobotError):
    """No camera image came in time (slow network or busy robot); nothing moved, the next frame may come."""


class PendingImage(Protocol):
    """A camera frame asked for and not yet taken: over Wi-Fi a frame takes a few hundred milliseconds to
    come, so a robot that is playing asks for one and goes on striking until it is there."""

    def ready(self) -> bool:
        """The frame has arrived: `take()` returns at once."""
        ...

    def take(self) -> CameraImage:
        """The frame, waiting for it if it has not arrived (CameraTimeout if it never does)."""
        ...


@runtime_checkable
class Robot(Protocol):
    """A NAO, real or simulated. Every joint command is clamped to its limits and top speed."""

    def camera_image(self) -> CameraImage:
        """The next frame, waited for: `request_image().take()`."""
        ...

    def request_image(self) -> PendingImage:
        """Ask for the next frame without waiting for it."""
        ...

    def torso_tilt(self) -> Tilt:
        """The inertial unit's torso angles now, (roll, pitch) radians from upright (core/stance.py): how the
        standing robot leans, which its joints cannot tell."""
        ...

    def joint_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """Encoder readings (radians). On a real NAO they do not reveal calibration error."""
        ...

    def commanded_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """Where the joints were last told to be (radians): where a new move starts from."""
        ...

    def move_joints(self, names: list[str] | tuple[str, ...], angles: np.ndarray, duration: float) -> None:
        """Interpolated move that returns when it is done."""
        ...

    def follow_trajectory(
        self, names: list[str] | tuple[str, ...], times: np.ndarray, angles: np.ndarray
    ) -> None:
        """Pass through `angles[k]` (one row per key) at `times[k]` seconds from now, returning at the
        end (NAOqi's angleInterpolation with time lists). Keys too fast for a joint are slowed down."""
        ...

    def start_trajectory(
        self, names: list[str] | tuple[str, ...], times: np.ndarray, angles: np.ndarray
    ) -> float:
        """follow_trajectory without waiting (NAOqi's post.angleInterpolation): returns when the motion will
        end, in the robot's clock (time()). A later move on the same joints takes over from it."""
        ...

    def stop(self) -> None:
        """The stop key: every joint stops where it is (call rest() after it to relax)."""
        ...

    @property
    def command_latency(self) -> float:
        """How long after a command is sent the robot starts moving, s: 0.0 in the in-process simulation;
        measured from recent moves on a NAO. A player starts its strikes this much earlier."""
        ...

    def set_stiffness(self, chain: str, value: float) -> None: ...

    def time(self) -> float:
        """The robot's clock, seconds: the simulation's time, or the wall clock on a real NAO."""
        ...

    def wait_until(self, t: float) -> None:
        """Return at robot time `t` (at once if it has passed); a player schedules onsets with it."""
        ...

    def say(self, text: str) -> None: ...

    def head_touched(self) -> bool: ...

    def set_eyes(self, state: EyeState) -> None:
        """Show `state` on the eye LEDs (ALLeds.fadeRGB on FaceLeds, EYE_COLOURS)."""
        ...

    def open_hand(self, side: Side) -> None: ...

    def close_hand(self, side: Side) -> None: ...

    def rest(self) -> None:
        """Go to a safe pose and relax; used on stop, errors and at the end."""
        ...

    @property
    def fault(self) -> RobotError | None:
        """The first fault of the session (a hot motor, a lost connection), after which the robot's own safety
        code has stopped and rested it and every call raises; None while all is well (always, in the
        simulation)."""
        ...

    @property
    def sim(self) -> SimControls | None:
        """The simulation's own controls (SimControls), or None on a real robot (QiRobot, the virtual NAO
        included: its simulation lives in another process)."""
        ...

    def close(self) -> None: ...
