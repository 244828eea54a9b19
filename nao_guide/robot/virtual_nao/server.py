"""The virtual NAO on the network: its services on a libqi session, the room service, and `serve`."""

from __future__ import annotations

import shutil
import ssl
import subprocess
import tempfile
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import qi

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import instrument_pose
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.naoqi.link import qi_message, quiet_libqi
from nao_guide.robot.naoqi.names import Credentials
from nao_guide.robot.sim.scenario import Scenario, default_scenario
from nao_guide.robot.sim.world import Simulation
from nao_guide.robot.virtual_nao.front_door import FrontDoor
from nao_guide.robot.virtual_nao.motion import ALMotion, ALRobotPosture
from nao_guide.robot.virtual_nao.services import (
    NORMAL_TEMPERATURE,
    ALAudioDevice,
    ALLeds,
    ALMemory,
    ALTextToSpeech,
)
from nao_guide.robot.virtual_nao.video import ALVideoDevice, Faults
from nao_guide.robot.virtual_nao.world import NaoqiError, World, expand_names


@qi.multiThreaded()
class NaoGuideSimulation:
    """The room around the virtual NAO (not a NAOqi service): people's actions, faults and what happened.
    Tests, benchmarks and the simulated visitor use it; code that drives the robot must not."""

    def __init__(self, nao: VirtualNao) -> None:
        self._nao = nao

    def time(self) -> float:
        return self._nao.world.time

    def touchHead(self, part: str) -> None:
        self._nao.touch_head(part)

    def setCameraDelay(self, seconds: float) -> None:
        self._nao.faults.camera_delay = max(0.0, float(seconds))

    def setMotorTemperature(self, joint: str, celsius: float, status: int) -> None:
        self._nao.set_motor_temperature(joint, celsius, status)

    def spoken(self) -> list[list[Any]]:
        return [[t, text] for t, text in self._nao.spoken]

    def hits(self, since: float) -> list[dict[str, Any]]:
        return [_hit_dict(e, self._nao.world.sim) for e in self._nao.hits(since)]

    def handOverBeater(self, side: str) -> None:
        with self._nao.world.lock:
            self._nao.world.sim.hand_over_beater(nm.Side(side))

    def takeBeater(self, side: str) -> None:
        with self._nao.world.lock:
            self._nao.world.sim.take_beater(nm.Side(side))

    def setInstrumentPose(self, x: float, y: float, yaw: float) -> None:
        """Put the instrument on the table at (x, y) m in front of the torso, turned by yaw rad."""
        with self._nao.world.lock:
            self._nao.world.sim.place_instrument(instrument_pose(x, y, ACCEPTED.nominal_height, yaw))

    @qi.bind(qi.List(qi.Double), [])
    def trueInstrumentPose(self) -> list[float]:
        """T_torso_instrument, 16 numbers row by row (ground truth: for tests and benchmarks only)."""
        with self._nao.world.lock:
            return [float(v) for v in self._nao.world.sim.true_instrument_pose().reshape(-1)]

    def trueJointAngles(self, names: list[str]) -> list[float]:
        with self._nao.world.lock:
            return [float(v) for v in self._nao.world.sim.true_joint_angles(expand_names(names))]

    def report(self) -> dict[str, float]:
        """Frames served, render time and how far the simulated clock lagged (`stats` is libqi's)."""
        return self._nao.stats()


def _hit_dict(e: Any, sim: Simulation) -> dict[str, Any]:
    return {"time": float(e.time), "side": e.side.value, "kind": e.kind,
            "bar": -1 if e.bar is None else int(e.bar),
            "note": "" if e.bar is None else sim.instrument.bars[e.bar].note,
            "bars": [int(b) for b in e.bars], "speed": float(e.speed)}


# --- the robot on the network ---------------------------------------------------------------------------
@dataclass(frozen=True)
class TlsFiles:
    """A certificate and its private key (PEM) for tcps://."""

    certificate: Path
    key: Path


class VirtualNao:
    """The simulated NAO served over libqi. Use as a context manager, or start() / close()."""

    def __init__(self, scenario: Scenario | None = None, *, host: str = "127.0.0.1", port: int = 0,
                 login: Credentials | None = None, tls: TlsFiles | bool = False,
                 words_per_second: float = 3.0) -> None:
        self.scenario = scenario or default_scenario()
        self.host, self.port = host, port
        self.login, self.tls = login, tls
        self.words_per_second = words_per_second
        self.faults = Faults()
        self.world = World(self.scenario)
        self.session: Any = None
        self._door: FrontDoor | None = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.url = ""
        self.services: dict[str, Any] = {}

    # -- life cycle -----------------------------------------------------------------------------------
    def start(self) -> str:
        """Start the world and serve it; returns the URL clients connect to."""
        front = self.login is not None or bool(self.tls)
        quiet_libqi()
        self.session = qi.Session()
        listen_host, listen_port = ("127.0.0.1", 0) if front else (self.host, self.port)
        try:
            self.session.listenStandalone(f"tcp://{_url_host(listen_host)}:{listen_port}")
        except RuntimeError as exc:
            raise OSError(f"cannot listen on {listen_host}:{listen_port}: {qi_message(exc)} -- is another "
                          "virtual NAO (or NAOqi) using that port? Use --port 0 for a free one") from exc
        motion = ALMotion(self.world)
        memory = ALMemory(self.world)
        video = ALVideoDevice(self.world, self.faults)
        self.services = {
            "ALMotion": motion,
            "ALRobotPosture": ALRobotPosture(self.world, motion),
            "ALVideoDevice": video,
            "ALTextToSpeech": ALTextToSpeech(self.world, self.words_per_second),
            "ALLeds": ALLeds(self.world),
            "ALMemory": memory,
            "ALAudioDevice": ALAudioDevice(self.world),
            "NaoGuideSimulation": NaoGuideSimulation(self),
        }
        for name, service in self.services.items():
            self.session.registerService(name, service)
        video.render_now()  # the first frame builds the renderer (~0.5 s): not on a client's time
        self.world.start()
        backend = self.session.endpoints()[0]
        if front:
            context = self._tls_context() if self.tls else None
            self._door = FrontDoor(self.host, self.port, int(backend.rsplit(":", 1)[1]), context, self.login)
            self.url = f"{'tcps' if context else 'tcp'}://{_url_host(self._public_host())}:{self._door.port}"
        else:
            self.url = f"tcp://{_url_host(self._public_host())}:{int(backend.rsplit(':', 1)[1])}"
        return self.url

    def _public_host(self) -> str:
        return "127.0.0.1" if self.host in ("", "0.0.0.0") else self.host

    def _tls_context(self) -> ssl.SSLContext:
        files = self.tls if isinstance(self.tls, TlsFiles) else self._self_signed()
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        try:
            context.load_cert_chain(str(files.certificate), str(files.key))
        except (OSError, ssl.SSLError) as exc:
            raise OSError(f"cannot use the TLS certificate {files.certificate} with key {files.key}: {exc}") from exc
        return context

    def _self_signed(self) -> TlsFiles:
        """A throw-away certificate for tcps:// (NAOs use self-signed ones too; libqi does not verify)."""
        openssl = shutil.which("openssl")
        if openssl is None:
            raise OSError("tcps:// needs a certificate: give --tls-cert and --tls-key, or install openssl")
        self._tmp = tempfile.TemporaryDirectory(prefix="virtual-nao-tls-")
        folder = Path(self._tmp.name)
        files = TlsFiles(folder / "cert.pem", folder / "key.pem")
        subprocess.run([openssl, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj",
                        "/CN=virtual-nao", "-keyout", str(files.key), "-out", str(files.certificate)],
                       check=True, capture_output=True)
        return files

    def kill(self) -> None:
        """Drop every connection at once, as a robot that loses power (for tests of the client's safety)."""
        if self._door is not None:
            self._door.close()
        if self.session is not None:
            self.session.close()
            self.session = None

    def close(self) -> None:
        self.kill()
        video = self.services.get("ALVideoDevice")
        if video is not None:
            video.close()
        self.world.stop()
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> VirtualNao:
        if not self.url:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the room (tests, benchmarks, the simulated visitor) --------------------------------------------
    def touch_head(self, part: str = "Middle") -> None:
        self.services["ALMemory"].touch(part)

    def set_motor_temperature(self, joint: str, celsius: float, status: int) -> None:
        """Make a motor hot (status 1 warm, 2 hot, 3 too hot) or cool again (status 0)."""
        if joint not in nm.JOINTS:
            raise NaoqiError(f"unknown joint '{joint}'")
        memory: ALMemory = self.services["ALMemory"]
        if status == 0 and celsius <= NORMAL_TEMPERATURE:
            memory.temperatures.pop(joint, None)
        else:
            memory.temperatures[joint] = (float(celsius), int(status))

    @property
    def spoken(self) -> list[tuple[float, str]]:
        with self.world.lock:
            return list(self.world.sim.performance.speech)

    def hits(self, since: float = 0.0) -> list[Any]:
        with self.world.lock:
            return list(self.world.sim.hits.since(since))

    def stats(self) -> dict[str, float]:
        video: ALVideoDevice = self.services["ALVideoDevice"]
        ms = sorted(video.render_ms)
        return {"frames": float(video.frames), "render_ms_median": float(np.median(ms)) if ms else 0.0,
                "render_ms_p95": float(np.percentile(ms, 95)) if ms else 0.0,
                "max_lag_ms": self.world.max_lag * 1000, "time": self.world.time}


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


# --- serving from the command line ------------------------------------------------------------------------
def serve(nao: VirtualNao, say: Callable[[str], None] = print, until: threading.Event | None = None) -> int:
    """Serve until Ctrl-C (or `until` is set), then tell what was said and played."""
    url = nao.start()
    say(f"virtual NAO listening on {url}")
    say(f"  try: nao-guide ... --robot {url}   (Ctrl-C stops it)")
    stop = until or threading.Event()
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        hits = [e for e in nao.hits() if e.kind != "resting"]
        spoken = nao.spoken
        nao.close()
    clean = sum(1 for e in hits if e.clean)
    say(f"virtual NAO stopped after {nao.world.sim.time:.1f} s: {_count(len(spoken), 'sentence')} said, "
        f"{_count(clean, 'clean hit')} ({_notes(hits, nao.world.sim)})")
    return 0


def _count(n: int, thing: str) -> str:
    return f"{n} {thing}" + ("" if n == 1 else "s")


def _notes(hits: Iterable[Any], sim: Simulation) -> str:
    notes = [sim.instrument.bars[e.bar].note for e in hits if e.clean and e.bar is not None]
    return " ".join(notes[:40]) + (" ..." if len(notes) > 40 else "") if notes else "none"
