"""NAOqi's names and numbers, shared by QiRobot (robot/naoqi/robot.py) and the virtual NAO (robot/virtual_nao/).

Nothing here imports qi: these are the constants of Aldebaran's API documentation (ALVideoDevice, ALMotion,
ALMemory), plus the robot address and login that both sides of the connection understand.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

from nao_guide.core import nao_model as nm
from nao_guide.core.tomlfile import FileProblem, TomlDoc

# --- ports ----------------------------------------------------------------------------------------------
NAOQI_PORT = 9559
"""NAOqi's plain tcp:// port (NAOqi 2.1 to 2.8, and the virtual NAO)."""
NAOQI_TLS_PORT = 9503
"""NAOqi 2.9's tcps:// port, where the robot asks for a user name and password."""

# --- ALVideoDevice ------------------------------------------------------------------------------------
TOP_CAMERA = 0
BOTTOM_CAMERA = 1
K_VGA = 2
RESOLUTIONS: dict[int, tuple[int, int]] = {
    8: (40, 30),  # kQQQQVGA
    7: (80, 60),  # kQQQVGA
    0: (160, 120),  # kQQVGA
    1: (320, 240),  # kQVGA
    2: (640, 480),  # kVGA
    3: (1280, 960),  # k4VGA
}
K_YUV = 0
K_YUV422 = 9
K_YUV3 = 10
K_RGB = 11
K_BGR = 13
COLOUR_SPACE_LAYERS: dict[int, int] = {K_YUV: 1, K_YUV422: 2, K_YUV3: 3, K_RGB: 3, K_BGR: 3}
"""The colour spaces both sides handle, with their number of bytes per pixel."""
IMAGE_SIGNATURE = "(iiiiiiriffff)"
"""getImageRemote's twelve fields: width, height, layers, colour space, timestamp s, timestamp us, data,
camera index, left, top, right, bottom angle (rad)."""

# --- ALMotion -------------------------------------------------------------------------------------------
FRAME_TORSO = 0
FRAME_WORLD = 1
FRAME_ROBOT = 2
HANDS = {"LHand": nm.Side.LEFT, "RHand": nm.Side.RIGHT}
CHAINS: dict[str, tuple[str, ...]] = {
    "Head": nm.HEAD_JOINTS,
    "LArm": (*nm.arm_joint_names(nm.Side.LEFT), "LHand"),
    "RArm": (*nm.arm_joint_names(nm.Side.RIGHT), "RHand"),
}
CHAINS["Body"] = CHAINS["Head"] + CHAINS["LArm"] + CHAINS["RArm"]
CHAINS["JointActuators"] = CHAINS["Body"]
CHAINS["Joints"] = CHAINS["Body"]
"""NAOqi's chain names for the joints nao-guide uses (a NAO's legs are not part of playing)."""

# --- ALMemory -------------------------------------------------------------------------------------------
TOUCH_PARTS = ("Front", "Middle", "Rear")


def touch_key(part: str) -> str:
    return f"Device/SubDeviceList/Head/Touch/{part}/Sensor/Value"


def touch_event(part: str) -> str:
    return f"{part}TactilTouched"


TOUCH_KEYS = tuple(touch_key(p) for p in TOUCH_PARTS)
WATCHED_JOINTS: tuple[str, ...] = tuple(nm.JOINTS)
"""Joints whose motor temperature QiRobot watches: both arms and the head."""


def temperature_status_key(joint: str) -> str:
    """0 normal; 1 warm, 2 hot, 3 too hot (NAOqi lowers the motor's stiffness from 2 on)."""
    return f"Device/SubDeviceList/{joint}/Temperature/Sensor/Status"


def temperature_key(joint: str) -> str:
    """Degrees Celsius."""
    return f"Device/SubDeviceList/{joint}/Temperature/Sensor/Value"


def position_key(joint: str, sensor: bool = True) -> str:
    return f"Device/SubDeviceList/{joint}/Position/{'Sensor' if sensor else 'Actuator'}/Value"


def stiffness_key(joint: str) -> str:
    return f"Device/SubDeviceList/{joint}/Hardness/Actuator/Value"


INERTIAL_KEYS = ("Device/SubDeviceList/InertialSensor/AngleX/Sensor/Value",
                 "Device/SubDeviceList/InertialSensor/AngleY/Sensor/Value")
"""The inertial unit's torso angles, radians: roll (AngleX) and pitch (AngleY, + leaning forward)."""


# --- addresses ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotAddress:
    """Where a NAO listens: tcp://HOST:9559, or tcps://HOST:9503 on NAOqi 2.9 (with a login)."""

    scheme: str
    host: str
    port: int

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.scheme}://{host}:{self.port}"

    @property
    def tls(self) -> bool:
        return self.scheme == "tcps"

    def __str__(self) -> str:
        return self.url


def parse_robot_url(text: str) -> RobotAddress:
    """'nao.local', '192.168.1.12:9559', 'tcp://nao.local' or 'tcps://nao.local:9503' -> RobotAddress."""
    raw = text.strip()
    if not raw:
        raise ValueError("the robot address is empty: give it as tcp://HOST:9559 (or tcps://HOST:9503)")
    if "://" not in raw:
        raw = "tcp://" + raw
    parts = urlsplit(raw)
    scheme = parts.scheme.lower()
    if scheme not in ("tcp", "tcps"):
        raise ValueError(f"'{text}': the address must start with tcp:// or tcps:// (NAOqi's own schemes), "
                         f"e.g. tcp://nao.local:{NAOQI_PORT} or tcps://nao.local:{NAOQI_TLS_PORT}")
    if parts.username or parts.password:
        raise ValueError(f"'{parts.hostname}': do not put a user name or password in the address; set "
                         "NAO_GUIDE_NAOQI_USER and NAO_GUIDE_NAOQI_PASSWORD or use the login file instead")
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise ValueError(f"'{text}': a robot address is only scheme://host:port, e.g. tcp://nao.local:{NAOQI_PORT}")
    host = parts.hostname
    if not host:
        raise ValueError(f"'{text}': no host name; write it as tcp://HOST:{NAOQI_PORT}")
    try:
        port = parts.port
    except ValueError as exc:
        raise ValueError(f"'{text}': the port must be a number from 1 to 65535") from exc
    if port is None:
        port = NAOQI_TLS_PORT if scheme == "tcps" else NAOQI_PORT
    if port == 0:
        raise ValueError(f"'{text}': the port must be a number from 1 to 65535")
    return RobotAddress(scheme, host, port)


# --- login ----------------------------------------------------------------------------------------------
USER_ENV = "NAO_GUIDE_NAOQI_USER"
PASSWORD_ENV = "NAO_GUIDE_NAOQI_PASSWORD"
LOGIN_FILE_ENV = "NAO_GUIDE_NAOQI_LOGIN_FILE"


@dataclass(frozen=True)
class Credentials:
    """A NAOqi 2.9 login. The password never appears in repr(), messages or logs."""

    user: str
    password: str = field(repr=False)
    source: str = ""
    """Where they came from, for messages: an environment variable or a file name."""

    def __str__(self) -> str:
        return f"user '{self.user}' from {self.source}" if self.source else f"user '{self.user}'"


def login_file_path(environ: Mapping[str, str] | None = None) -> Path:
    """$NAO_GUIDE_NAOQI_LOGIN_FILE, else $XDG_CONFIG_HOME/nao-guide/naoqi-login.toml (~/.config/...)."""
    env = os.environ if environ is None else environ
    if env.get(LOGIN_FILE_ENV):
        return Path(env[LOGIN_FILE_ENV]).expanduser()
    base = Path(env["XDG_CONFIG_HOME"]).expanduser() if env.get("XDG_CONFIG_HOME") else Path.home() / ".config"
    return base / "nao-guide" / "naoqi-login.toml"


LOGIN_FILE_EXAMPLE = """\
# nao-guide: the login of robots that ask for one (NAOqi 2.9 on tcps://, port 9503).
# Keep this file private: chmod 600 <this file>.
[default]
user = "nao"
password = "the robot's password"

# A robot with its own login, named as in its address:
["nao-museum.local"]
user = "nao"
password = "another password"
"""


def load_credentials(host: str, environ: Mapping[str, str] | None = None) -> Credentials | None:
    """The login for `host`: from NAO_GUIDE_NAOQI_USER + NAO_GUIDE_NAOQI_PASSWORD if set, else from the
    login file (a table named after the host, else [default]); None if neither has one.

    The file must be readable by its owner only (chmod 600), or it is refused: a password other people on
    the computer can read is not a secret."""
    env = os.environ if environ is None else environ
    user, password = env.get(USER_ENV), env.get(PASSWORD_ENV)
    if user or password:
        if not (user and password):
            missing = PASSWORD_ENV if user else USER_ENV
            raise ValueError(f"{USER_ENV} and {PASSWORD_ENV} go together: {missing} is not set")
        return Credentials(user, password, f"${USER_ENV}/${PASSWORD_ENV}")
    path = login_file_path(env)
    if not path.exists():
        return None
    _check_private(path)
    doc = TomlDoc(path)
    for name, node in doc.data.items():
        if not isinstance(node, dict):
            raise doc.problem(name, "", "must be a table", f'write it as ["{name}"] with user and password')
    node = doc.data.get(host, doc.data.get("default"))
    if node is None:
        return None
    table = host if host in doc.data else "default"
    for key in node:
        if key not in ("user", "password"):
            raise doc.problem(table, key, "unknown key", "allowed keys here: user, password")
    for key in ("user", "password"):
        if not isinstance(node.get(key), str) or not node[key]:
            raise doc.problem(table, key, "must be a non-empty text in quotes", f'write {key} = "..."')
    return Credentials(node["user"], node["password"], str(path))


def _check_private(path: Path) -> None:
    info = path.stat()
    if not stat.S_ISREG(info.st_mode):
        raise FileProblem(path, "the login file is not a regular file", fix="point it at a file")
    if info.st_mode & 0o077:
        raise FileProblem(path, "other people on this computer can read this login file",
                          fix=f"run: chmod 600 '{path}'")
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise FileProblem(path, "the login file belongs to another user", fix="use a file you own (chmod 600)")
