"""QiRobot: a real NAO (or the virtual NAO) through libqi, as the Robot protocol.

It uses the NAOqi calls the thesis' code used (DESIGN.md section 4): ALMotion for stiffness, angles,
angleInterpolation and getTransform("CameraBottom", FRAME_TORSO, True); ALVideoDevice for the bottom camera
at VGA in RGB (always unsubscribed on close); ALTextToSpeech; ALMemory for the head touch keys and the motor
temperature status; ALMotion.openHand/closeHand for the hands.

Every joint command is clamped to the joint limits and timed so no joint exceeds its top speed
(core/trajectory.plan), then streamed as dense angleInterpolation keys so the robot follows the same curve
the simulation does.

Safety (safety.py): a watchdog thread reads the touch and temperature keys ten times a second. A hot motor, a
dropped connection, a robot that stops answering, or stop() make the robot stop moving and, where it can still
be reached, lift the beaters clear and relax its arms; every later call then raises the fault (MotorHot,
ConnectionLost) with a message that says what happened and how to go on. Nothing here prints: callers
decide what people see, and a password never appears in a message.

libqi itself runs in a child process, the NAOqi link (link.py): there a crash of libqi only ends the link;
QiRobot reports the lost connection like any other. Camera frames are decoded in images.py.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.kinematics.trajectory import Trajectory, plan
from nao_guide.core.stance import Tilt
from nao_guide.robot.base import (
    EYE_COLOURS,
    CameraImage,
    CameraTimeout,
    CannotConnect,
    ConnectionLost,
    EyeState,
    RobotError,
    SimControls,
)
from nao_guide.robot.latency import LatencyMeter
from nao_guide.robot.naoqi import names as api
from nao_guide.robot.naoqi.images import decode_image, optical_pose
from nao_guide.robot.naoqi.link import (
    CallFailed,
    LinkFuture,
    LinkService,
    connect_session,
    is_lost,
    qi_message,
    wait_for,
)
from nao_guide.robot.naoqi.names import Credentials, parse_robot_url
from nao_guide.robot.naoqi.safety import Safety, Watchdog, as_float

REQUIRED_SERVICES = ("ALMotion", "ALVideoDevice", "ALTextToSpeech", "ALMemory")
DEFAULT_LATENCY = 0.010
"""Command latency assumed until moves have measured it, s (loopback: about 10 ms; Wi-Fi: more)."""
TAKEOVER_MARGIN = 0.030
"""A move sent less than this before an earlier one on the same joints is due to end waits for that end, s."""
WAIT_POLL = 0.02
REST_ARRIVED = 0.02
"""Before the arms are relaxed they are let come this near the ready pose (rad): an arm lags its command, and
relaxed while still on its way the beaters would stay lower than the pose that lifts them clear..."""
REST_SETTLE_TIMEOUT = 0.5
"""... for at most this long after the move's end (s); then they are relaxed wherever they are."""
"""wait_until looks at the link (a fault, a failed move) at least this often while it waits on the wall clock, s."""
OPTIONAL_SERVICES = ("ALRobotPosture", "ALAudioDevice", "ALLeds")
EYE_LEDS = "FaceLeds"
"""ALLeds' group of both eyes' LEDs."""
EYE_FADE = 0.1
"""How long the eyes take to change colour, s (fadeRGB returns when it is done)."""
HAND_EXTRA_TIMEOUT = 2.0
"""Opening or closing a hand may take this much longer than a quick call, s."""
UNSUBSCRIBE_TIMEOUT_MS = 2000
SAY_TIMEOUT = 10.0
SAY_TIMEOUT_PER_WORD = 0.6
"""ALTextToSpeech.say returns when the words are spoken: it may take this long, plus this much a word, s."""


@dataclass(frozen=True)
class QiSettings:
    """Timeouts and rates of a QiRobot (seconds unless named otherwise)."""

    connect_timeout: float = 8.0
    call_timeout: float = 5.0
    """Longest wait for a quick call (getAngles, setStiffnesses, ...) before the robot counts as lost."""
    camera_timeout: float = 3.0
    """Longest wait for a camera frame (a frame is 0.9 MB: 0.4 s over a good Wi-Fi)."""
    camera_fps: int = 15
    camera_name: str = "nao_guide"
    watchdog_period: float = 0.1
    silence_limit: float = 2.0
    """A robot that does not answer the watchdog for this long counts as lost."""
    key_step: float = 0.01
    """Spacing of the angleInterpolation keys a trajectory is streamed as: NAO's 10 ms motion cycle. (At 20 ms a
    fast strike, interpolated again between the keys, deviates by up to 0.03 rad; at 10 ms by 0.006 rad.)"""
    rest_seconds: float = 0.6
    """The move that lifts the beaters clear before the arms relax."""
    reconnect_timeout: float = 3.0
    """After a dropped link: how long to try to reach the robot again to make it rest."""


def naoqi_keys(traj: Trajectory, step: float) -> tuple[list[float], list[list[float]]]:
    """A trajectory as angleInterpolation key times (from now, > 0, increasing) and one angle list per joint:
    its own keys, with samples of its curve between any two that are more than `step` apart."""
    times: list[float] = []
    for a, b in itertools.pairwise(float(t) for t in traj.times):
        n = max(1, math.ceil((b - a) / step - 1e-9))
        times.extend(a + (b - a) * (k + 1) / n for k in range(n))
    samples = np.array([traj.sample(t) for t in times])
    return times, [[float(v) for v in samples[:, j]] for j in range(len(traj.names))]


# --- the robot ----------------------------------------------------------------------------------------------
class QiPendingImage:
    """A getImageRemote call on its way (the camera pose is read when the frame is taken: while playing the
    head is still)."""

    def __init__(self, robot: QiRobot, handle: str, future: LinkFuture) -> None:
        self._robot, self._handle, self._future = robot, handle, future

    def ready(self) -> bool:
        return self._future.isFinished()

    def take(self) -> CameraImage:
        return self._robot._image(self._handle, self._future)


class QiRobot:
    """A NAO over NAOqi. Connects on construction; use as a context manager so it always rests and closes."""

    def __init__(self, url: str, credentials: Credentials | None = None, settings: QiSettings | None = None) -> None:
        try:
            self.address = parse_robot_url(url)
        except ValueError as exc:
            raise CannotConnect(str(exc)) from None
        self.settings = s = settings or QiSettings()
        self._safety = Safety(self.address, credentials, lambda: self._services["ALMotion"], self._rest,
                              s.call_timeout, s.reconnect_timeout)
        self._camera: str | None = None
        self._clock_offset: float | None = None
        self._moves: list[tuple[LinkFuture, float, frozenset[str], float]] = []
        """Moves sent and not yet harvested: (future, when they would end with no command latency, their
        joints, when they are expected to end)."""
        self._latency = LatencyMeter(DEFAULT_LATENCY)
        self._session = connect_session(self.address, credentials, s.connect_timeout)
        try:
            self._services = {name: self._service(name) for name in REQUIRED_SERVICES}
            for name in OPTIONAL_SERVICES:
                with contextlib.suppress(RuntimeError):
                    self._services[name] = self._session.service(name)
            self._unsubscribe_stale()
            self.watched_joints = self._temperature_joints()
        except BaseException:
            self._session.close()
            raise
        self._link = self._session.disconnected.connect(self._on_disconnected)
        self._watchdog = Watchdog(self._safety, self._services["ALMemory"], self.watched_joints, s.watchdog_period,
                                  s.silence_limit)
        self._watchdog.start()

    def _service(self, name: str) -> LinkService:
        try:
            return self._session.service(name)
        except RuntimeError as exc:
            raise CannotConnect(f"the robot at {self.address} has no {name} service ({qi_message(exc)}): NAOqi may "
                                "still be starting; wait until the robot says 'ognak gnuk', then try again.") from None

    def __repr__(self) -> str:
        return f"QiRobot({self.address.url!r})"

    def service(self, name: str) -> LinkService:
        """A NAOqi service, for what nao-guide does not wrap: `svc.method(*args)` or `svc.method(*args,
        _async=True)` for a future (no clamping, no timeouts). It runs in the NAOqi link process, so calls that
        return objects or connect signals (ALMemory.subscriber) are not available through it."""
        if name not in self._services:
            self._services[name] = self._service(name)
        return self._services[name]

    @property
    def service_names(self) -> tuple[str, ...]:
        """The NAOqi services this robot offers among those nao-guide uses."""
        return tuple(self._services)

    def motor_temperatures(self) -> dict[str, tuple[float, int]]:
        """Per watched joint: (degrees Celsius, status 0 normal / 1 warm / 2 hot / 3 too hot)."""
        joints = self.watched_joints
        keys = [api.temperature_key(j) for j in joints] + [api.temperature_status_key(j) for j in joints]
        values = self._call("ALMemory", "getListData", keys)
        n = len(joints)
        return {j: (as_float(values[k]), int(as_float(values[n + k]))) for k, j in enumerate(joints)}

    # --- calls with timeouts and faults -----------------------------------------------------------------
    def _check(self) -> None:
        """Raise the session's fault, once the safety code has done what it could, saying what it did."""
        self._safety.check()

    def _call(self, service: str, method: str, *args: Any, timeout: float | None = None) -> Any:
        self._check()
        try:
            future = getattr(self._services[service], method)(*args, _async=True)
        except RuntimeError as exc:
            self._failed(service, method, qi_message(exc))
        return self._wait(future, service, method, timeout)

    def _wait(self, future: LinkFuture, service: str, method: str, timeout: float | None) -> Any:
        limit = self.settings.call_timeout if timeout is None else timeout
        try:
            value = wait_for(future, limit)
        except CallFailed as exc:
            if exc.timed_out:
                self._safety.declare(ConnectionLost(
                    f"the robot did not answer {service}.{method} within {limit:.1f} s: the network is too slow or "
                    f"the robot is stuck."))
                self._check()
            self._failed(service, method, exc.text)
        self._check()
        return value

    def _failed(self, service: str, method: str, text: str) -> NoReturn:
        if is_lost(text):
            self._safety.declare(ConnectionLost(f"the connection to the robot at {self.address} dropped."))
            self._check()
        raise RobotError(f"{service}.{method} failed on the robot: {text}")

    # --- seeing -----------------------------------------------------------------------------------------
    def camera_image(self) -> CameraImage:
        """The bottom camera's newest frame, its capture time on this computer's clock and the camera pose."""
        return self.request_image().take()

    def request_image(self) -> QiPendingImage:
        """Ask ALVideoDevice for a frame and return at once; `take()` waits for it."""
        self._check()
        handle = self._camera or self._subscribe()
        return QiPendingImage(self, handle, self._services["ALVideoDevice"].getImageRemote(handle, _async=True))

    def _image(self, handle: str, future: LinkFuture) -> CameraImage:
        """The frame `future` brings, asking again while it brings none, until the camera timeout."""
        s = self.settings
        deadline = time.monotonic() + s.camera_timeout
        while True:
            self._check()
            try:
                img = wait_for(future, max(deadline - time.monotonic(), 0.0))
            except CallFailed as exc:
                if not exc.timed_out:
                    self._failed("ALVideoDevice", "getImageRemote", exc.text)
                img = None
            received = time.monotonic()
            if img is not None and len(img) >= 7:
                break
            if received >= deadline:  # no new request then: it would only queue behind the late one
                raise CameraTimeout(f"the camera sent no image within {s.camera_timeout:.1f} s: the network is slow "
                                    "or the robot is busy. Move the Wi-Fi router closer, or use a cable.")
            future = self._services["ALVideoDevice"].getImageRemote(handle, _async=True)
        width, height, layers, colour_space, sec, usec, data = img[:7]
        bgr = decode_image(int(width), int(height), int(layers), int(colour_space), data)
        T = optical_pose(np.array(self._call("ALMotion", "getTransform", "CameraBottom", api.FRAME_TORSO, True),
                                  float).reshape(4, 4))
        return CameraImage(bgr, self._local_time(sec + usec * 1e-6, received), T)

    def torso_tilt(self) -> Tilt:
        """The inertial unit's torso angles (ALMemory's InertialSensor AngleX and AngleY)."""
        roll, pitch = self._call("ALMemory", "getListData", list(api.INERTIAL_KEYS))
        return float(roll), float(pitch)

    def _subscribe(self) -> str:
        s = self.settings
        self._camera = str(self._call("ALVideoDevice", "subscribeCamera", s.camera_name, api.BOTTOM_CAMERA,
                                      api.K_VGA, api.K_RGB, s.camera_fps))
        return self._camera

    def _temperature_joints(self) -> tuple[str, ...]:
        """The watched joints whose temperature status this robot publishes (all of them on a NAO V5/V6)."""
        published = set(self._call("ALMemory", "getDataList", "Temperature/Sensor/Status"))
        return tuple(j for j in api.WATCHED_JOINTS if api.temperature_status_key(j) in published)

    def _unsubscribe_stale(self) -> None:
        """Subscribers left by an earlier run that did not end cleanly (NAOqi allows only a few per name)."""
        name = self.settings.camera_name
        for handle in self._call("ALVideoDevice", "getSubscribers"):
            if handle == name or handle.startswith(name + "_"):
                self._call("ALVideoDevice", "unsubscribe", handle)

    def _local_time(self, robot_stamp: float, received: float) -> float:
        """A robot timestamp on this computer's clock: the offset is the smallest (received - stamped) seen,
        which is the clock difference plus the quickest transfer."""
        offset = received - robot_stamp
        if self._clock_offset is None or offset < self._clock_offset or offset > self._clock_offset + 1.0:
            self._clock_offset = offset
        return robot_stamp + self._clock_offset

    # --- moving -----------------------------------------------------------------------------------------
    def joint_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return np.array(self._call("ALMotion", "getAngles", list(names), True), float)

    def commanded_positions(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return np.array(self._call("ALMotion", "getAngles", list(names), False), float)

    def move_joints(self, names: list[str] | tuple[str, ...], angles: np.ndarray, duration: float) -> None:
        self.follow_trajectory(names, np.array([duration]), np.atleast_2d(angles))

    def follow_trajectory(self, names: list[str] | tuple[str, ...], times: np.ndarray, angles: np.ndarray) -> None:
        end = self.start_trajectory(names, times, angles)
        future = self._moves[-1][0]
        self._wait(future, "ALMotion", "angleInterpolation", max(0.0, end - self.time()) + self.settings.call_timeout)
        self._harvest()

    def start_trajectory(self, names: list[str] | tuple[str, ...], times: np.ndarray, angles: np.ndarray) -> float:
        """Begin a move and return at once (NAOqi's angleInterpolation with _async). Returns when it will end
        on the robot: now, plus the command latency, plus its duration."""
        names = tuple(names)
        for n in names:
            if n not in nm.JOINTS:
                raise ValueError(f"unknown joint {n!r}; known joints: {', '.join(nm.JOINTS)}")
        self._let_finish(set(names))
        traj = plan(names, self.commanded_positions(names), times, angles)
        key_times, keys = naoqi_keys(traj, self.settings.key_step)
        self._check()
        try:
            future = self._services["ALMotion"].angleInterpolation(list(names), keys, [key_times] * len(names), True,
                                                                   _async=True)
        except RuntimeError as exc:
            self._failed("ALMotion", "angleInterpolation", qi_message(exc))
        sent = self.time()
        self._harvest()
        self._moves.append((future, sent + traj.duration, frozenset(names), sent + self.command_latency
                            + traj.duration))
        return self._moves[-1][3]

    def _let_finish(self, joints: set[str]) -> None:
        """A move started when an earlier one on the same joints is due to end waits for the robot to say it
        has ended: over a network, "due" comes a few milliseconds before the robot gets there, and NAOqi
        would cut the end of the earlier move (the lift after a strike). A move started well before that
        takes over at once, as on NAOqi."""
        for future, _, moved, end in list(self._moves):
            if moved & joints and not future.isFinished() and self.time() >= end - TAKEOVER_MARGIN:
                self._wait(future, "ALMotion", "angleInterpolation", self.settings.call_timeout)

    @property
    def command_latency(self) -> float:
        """How long after a command is sent the robot starts moving, s: the median, over recent moves, of how
        much later they ended than sent + duration (the planning on the robot included). A player that wants
        contacts on the beat starts its strikes this much earlier."""
        return self._latency.latency

    def _harvest(self) -> None:
        """Learn the latency from the moves that ended; drop them. (Moves cut short by a newer one say nothing.)"""
        keep = []
        for move in self._moves:
            future, predicted = move[0], move[1]
            if not future.isFinished():
                keep.append(move)
            elif not future.hasError():
                self._latency.ended(predicted, future.finished_at)
        self._moves = keep

    def stop(self) -> None:
        """The stop key: every joint stops where it is (then call rest() to relax)."""
        self._call("ALMotion", "killTasksUsingResources", list(nm.JOINTS))

    def set_stiffness(self, chain: str, value: float) -> None:
        if chain not in api.CHAINS and chain not in nm.JOINTS:
            raise ValueError(f"unknown chain or joint {chain!r}; use one of {', '.join(api.CHAINS)} or a joint")
        self._call("ALMotion", "setStiffnesses", chain, float(min(max(value, 0.0), 1.0)))

    # --- time -------------------------------------------------------------------------------------------
    def time(self) -> float:
        """This computer's monotonic clock; camera timestamps are converted to it."""
        return time.monotonic()

    def wait_until(self, t: float) -> None:
        while (remaining := t - time.monotonic()) > 0:
            self._check()
            time.sleep(min(remaining, WAIT_POLL))
        self._check()
        for future, *_ in self._moves:
            if future.isFinished() and future.hasError():
                self._moves = [m for m in self._moves if m[0] is not future]
                self._failed("ALMotion", "angleInterpolation", qi_message(RuntimeError(future.error())))
        self._harvest()

    # --- people -----------------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self._call("ALTextToSpeech", "say", str(text), timeout=SAY_TIMEOUT + SAY_TIMEOUT_PER_WORD * len(text.split()))

    def set_eyes(self, state: EyeState) -> None:
        """ALLeds.fadeRGB on both eyes (a robot serving no ALLeds keeps its eyes as they are)."""
        if "ALLeds" in self._services:
            self._call("ALLeds", "fadeRGB", EYE_LEDS, EYE_COLOURS[state], EYE_FADE)

    def head_touched(self) -> bool:
        """True once per touch of any head sensor since the last call (the watchdog reads them at 10 Hz)."""
        self._check()
        return self._watchdog.take_touch()

    def open_hand(self, side: nm.Side) -> None:
        self._call("ALMotion", "openHand", nm.hand_name(side), timeout=self.settings.call_timeout + HAND_EXTRA_TIMEOUT)

    def close_hand(self, side: nm.Side) -> None:
        self._call("ALMotion", "closeHand", nm.hand_name(side), timeout=self.settings.call_timeout + HAND_EXTRA_TIMEOUT)

    def rest(self) -> None:
        """Stop, lift the beaters clear of the instrument and relax the arms. (Not ALMotion.rest(): its crouch
        would swing the arms into the table.)"""
        self._check()
        self._rest(self._services["ALMotion"], self.settings.call_timeout)

    def _rest(self, motion: LinkService, timeout: float) -> None:
        ms = max(1, int(timeout * 1000))
        joints = list(nm.JOINTS)
        motion.killTasksUsingResources(joints, _async=True).value(ms)
        pose = nm.mirrored_pose(nm.READY_POSE)
        names = tuple(pose)
        start = np.array(motion.getAngles(list(names), False, _async=True).value(ms), float)
        traj = plan(names, start, [self.settings.rest_seconds], [list(pose.values())])
        key_times, keys = naoqi_keys(traj, self.settings.key_step)
        motion.angleInterpolation(list(names), keys, [key_times] * len(names), True,
                                  _async=True).value(ms + int(traj.duration * 1000))
        goal = np.array(list(pose.values()))
        deadline = time.monotonic() + REST_SETTLE_TIMEOUT
        while time.monotonic() < deadline:  # a real NAO's wall clock: the arms' own lag, not a simulated one
            encoders = np.array(motion.getAngles(list(names), True, _async=True).value(ms), float)
            if float(np.max(np.abs(encoders - goal))) < REST_ARRIVED:
                break
            time.sleep(WAIT_POLL)
        for chain in ("LArm", "RArm"):
            motion.setStiffnesses(chain, 0.0, _async=True).value(ms)

    def close(self) -> None:
        """Unsubscribe the camera (always), stop the watchdog and close the session."""
        self._safety.closing = True
        self._watchdog.stop()
        if self._camera is not None:
            with contextlib.suppress(RuntimeError):
                self._services["ALVideoDevice"].unsubscribe(self._camera, _async=True).value(UNSUBSCRIBE_TIMEOUT_MS)
            self._camera = None
        with contextlib.suppress(RuntimeError):
            self._session.disconnected.disconnect(self._link)
        self._session.close()
        self._watchdog.join()

    def __enter__(self) -> QiRobot:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        try:
            if exc_type is not None and self._safety.fault is None:
                self._safety.declare(RobotError(f"stopped ({exc or exc_type.__name__})."), wait=True)
        finally:
            self.close()

    # --- safety -----------------------------------------------------------------------------------------
    @property
    def fault(self) -> RobotError | None:
        """The first fault of this session (None while all is well)."""
        return self._safety.fault

    @property
    def safety_log(self) -> list[str]:
        """What the safety code did after a fault, in order (for messages and tests)."""
        return self._safety.log

    @property
    def sim(self) -> SimControls | None:
        """None: a NAO over NAOqi (the virtual NAO's simulation included) has no simulation controls here."""
        return None

    def _on_disconnected(self, reason: str = "") -> None:
        if not self._safety.closing:
            why = f" ({reason})" if reason and reason.lower() != "disconnected" else ""
            self._safety.declare(ConnectionLost(f"the connection to the robot at {self.address} dropped{why}."))
