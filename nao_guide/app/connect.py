"""Connecting to a robot or the embedded simulation: on a worker thread, with its progress on the welcome
screen and a failure said there instead of a crash; then the session (the robot and its guide) is the app's.

`open_session` is the default connector: the simulation (at the wall clock's pace, with the keyboard's or a
simulated visitor's hands) or a NAO, the reach table, the key-frames, the speaker and the Guide.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from textual import work
from textual.message import Message

from nao_guide.app.bridge import GuideBridge
from nao_guide.app.config import AppConfig, Connector, GuideLike, Session
from nao_guide.core.tomlfile import FileProblem
from nao_guide.robot.base import EyeState, RobotError

if TYPE_CHECKING:
    import numpy as np

    from nao_guide.core.nao_model import Side
    from nao_guide.core.stance import Tilt
    from nao_guide.guide import GuideEvent
    from nao_guide.robot.base import CameraImage, PendingImage, Robot, SimControls


class Connected(Message):
    def __init__(self, session: Session) -> None:
        super().__init__()
        self.session = session


class ConnectFailed(Message):
    def __init__(self, reason: str) -> None:
        super().__init__()
        self.reason = reason


class ConnectProgress(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class Connecting(GuideBridge):
    """The app's connecting: the connector runs on a worker, and the session it opens starts the guide.
    NaoGuideApp (guide_app.py) builds on it and sets `config` and `connector`."""

    config: AppConfig
    connector: Connector

    def connect(self, url: str | None = None) -> None:
        if url is not None:
            self.config.robot_url = url or None
        self._connect()

    @work(thread=True, exclusive=True, group="connect")
    def _connect(self) -> None:
        def progress(text: str) -> None:
            self.post_message(ConnectProgress(text))

        try:
            session = self.connector(self.config, self._listener, progress)
        except (RobotError, FileProblem, OSError) as exc:  # no robot at that address, a broken scenario or
            self.post_message(ConnectFailed(str(exc) or type(exc).__name__))  # file: say it, do not crash
            return
        # The last resort on the connect worker: the connector builds the whole session (MuJoCo's model and
        # renderer, Pinocchio, the key-frames, the speech engine), and whatever else stops it from opening one
        # is said on the welcome screen rather than crash the app.
        except Exception as exc:
            self.post_message(ConnectFailed(str(exc) or type(exc).__name__))
            return
        if not self.is_running:  # the app was closed while connecting: nobody will use this robot
            with contextlib.suppress(RuntimeError, OSError):  # one already gone (RobotError, libqi's errors)
                session.close()
            return
        self.post_message(Connected(session))

    def on_connected(self, message: Connected) -> None:
        self.session = message.session
        if message.session.notice:
            self.notify(message.session.notice, title="Speech", timeout=10)
        self.start_flow()

    def on_connect_failed(self, message: ConnectFailed) -> None:
        self.notify(message.reason, title="Could not connect", severity="error", timeout=15)
        for follower in self.followers():
            follower.connect_failed(message.reason)

    def on_connect_progress(self, message: ConnectProgress) -> None:
        for follower in self.followers():
            follower.connect_progress(message.text)


# --- the default session: the embedded simulation or a NAO -----------------------------------------------
MAX_LAG = 0.25
"""The simulation may fall this far behind the wall clock (rendering a camera frame takes time) before its
pace is reset; it is never let run ahead of it."""


class RealTime:
    """The simulated robot at the pace of the wall clock, for people watching it in the terminal: a
    simulation waits (and moves) as fast as it can compute, so a visitor would have no time to answer. The
    headless demo and the tests use the simulation without it."""

    def __init__(self, robot: Robot, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        """`clock` and `sleep` are the wall clock's (a test gives its own)."""
        self._robot = robot
        self._clock = clock
        self._sleep = sleep
        self._sim0 = robot.time()
        self._wall0 = self._clock()

    def _pace(self) -> None:
        sim = self._robot.time() - self._sim0
        wall = self._clock() - self._wall0
        if sim > wall:
            self._sleep(sim - wall)
        elif wall - sim > MAX_LAG:
            self._wall0 = self._clock() - sim - MAX_LAG

    def wait_until(self, t: float) -> None:
        self._robot.wait_until(t)
        self._pace()

    def move_joints(self, names: Any, angles: Any, duration: float) -> None:
        self._robot.move_joints(names, angles, duration)
        self._pace()

    def follow_trajectory(self, names: Any, times: Any, angles: Any) -> None:
        self._robot.follow_trajectory(names, times, angles)
        self._pace()

    # the rest of the Robot protocol passes straight through
    def start_trajectory(self, names: Any, times: Any, angles: Any) -> float:
        return self._robot.start_trajectory(names, times, angles)

    def camera_image(self) -> CameraImage:
        return self._robot.camera_image()

    def request_image(self) -> PendingImage:
        return self._robot.request_image()

    def torso_tilt(self) -> Tilt:
        return self._robot.torso_tilt()

    def joint_positions(self, names: Any) -> np.ndarray:
        return self._robot.joint_positions(names)

    def commanded_positions(self, names: Any) -> np.ndarray:
        return self._robot.commanded_positions(names)

    def stop(self) -> None:
        self._robot.stop()

    @property
    def command_latency(self) -> float:
        return self._robot.command_latency

    def set_stiffness(self, chain: str, value: float) -> None:
        self._robot.set_stiffness(chain, value)

    def time(self) -> float:
        return self._robot.time()

    def say(self, text: str) -> None:
        self._robot.say(text)

    def head_touched(self) -> bool:
        return self._robot.head_touched()

    def set_eyes(self, state: EyeState) -> None:
        self._robot.set_eyes(state)

    def open_hand(self, side: Side) -> None:
        self._robot.open_hand(side)

    def close_hand(self, side: Side) -> None:
        self._robot.close_hand(side)

    def rest(self) -> None:
        self._robot.rest()

    @property
    def fault(self) -> RobotError | None:
        return self._robot.fault

    @property
    def sim(self) -> SimControls | None:
        return self._robot.sim

    def close(self) -> None:
        self._robot.close()


def open_session(config: AppConfig, listener: Callable[[GuideEvent], None],
                 progress: Callable[[str], None]) -> Session:
    """Connect (simulation or NAO), load the reach table and key-frames, and make the Guide."""
    from nao_guide.assembly import Knowledge, SessionSpec, assemble
    from nao_guide.core.instrument import instrument_file, load_instrument
    from nao_guide.robot.connect import safe_stop
    from nao_guide.speech import make_speaker

    scenario = None
    if config.simulated:
        from nao_guide.robot.sim.scenario import default_scenario, load_scenario, with_overrides

        progress("building the simulated room ...")
        scenario = load_scenario(config.scenario) if config.scenario else default_scenario()
        # the visitor hands the beaters over when asked: the robot starts with empty hands
        scenario = with_overrides(scenario, beaters__in_hands=False)
        if config.instrument:
            scenario = with_overrides(scenario, instrument__file=instrument_file(config.instrument))
        if config.visitor:
            scenario = with_overrides(scenario, instrument__mode="visitor")
    else:
        progress(f"connecting to {config.robot_url} ...")

    def knowledge() -> Knowledge:  # loaded once the robot answers, so a robot out of reach is said at once
        progress("loading what the robot knows about its arms and the instrument ...")
        instrument = (scenario.instrument.load_instrument() if scenario is not None
                      else load_instrument(config.instrument))
        return Knowledge.load(instrument=instrument, simulated=scenario is not None, progress=progress,
                              table_progress=lambda done, total: progress(
            f"working out where the arms can reach (once; it is kept) ... {100 * done // max(total, 1)} %"))

    parts = assemble(SessionSpec(config.robot_url, scenario), knowledge)
    sim = parts.sim
    if sim is not None:
        parts.robot = RealTime(parts.robot)  # at the wall clock's pace, for the people watching
    robot = parts.robot
    hands: Any = None
    sim_hooks: Any = None
    if sim is not None:
        from nao_guide.robot.sim.keyboard_visitor import KeyboardVisitor

        if config.visitor:
            from nao_guide.robot.sim.visitor import SimVisitor

            sim_hooks = SimVisitor(sim)
        else:
            hands = sim_hooks = KeyboardVisitor(sim)
    speaker = make_speaker(lang=config.lang, robot=robot, engine=_voice_engine(sim is not None))

    def new_guide() -> GuideLike:
        return parts.guide(listener=listener, speaker=speaker, lang=config.lang, sim_hooks=sim_hooks)

    def close() -> None:
        safe_stop(robot)
        speaker.close()
        robot.close()

    where = "the simulation" if sim is not None else str(config.robot_url)
    notice = "" if speaker.available else (speaker.notice or "")
    return Session(robot, new_guide(), hands, where, new_guide, close, notice)


def _voice_engine(simulated: bool) -> str:
    """pyttsx3's espeak driver plays its sound with `aplay` through the shell: without aplay the shell's
    "not found" would be written over the app's screen, so the words are then only shown."""
    import shutil
    import sys

    if simulated and sys.platform.startswith("linux") and shutil.which("aplay") is None:
        return "none"
    return "auto"
