"""What the app is given: its configuration, and the session a connector opens (a robot, the guide that leads
it, and in the simulation the visitor's hands)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from nao_guide.core.music.song import Song
from nao_guide.robot.connect import is_simulation

if TYPE_CHECKING:
    from nao_guide.guide import GuideEvent, GuideResult


class GuideLike(Protocol):
    """What the app uses of guide.Guide (a test gives a scripted one)."""

    result: GuideResult

    def place(self) -> bool: ...
    def grip(self) -> bool: ...
    def calibrate(self) -> bool | None: ...
    def play(self, song: Song, tempo: float | None = None) -> Any: ...
    def rest(self) -> None: ...
    def press_continue(self) -> None: ...
    def request_stop(self) -> None: ...
    @property
    def stopping(self) -> bool: ...
    def halt(self) -> None:
        """After a stop request was caught: freeze the arms, then lift the beaters clear."""
        ...


class VisitorHands(Protocol):
    """The simulation's stand-in for a visitor's hands (robot/sim/keyboard_visitor.py): the arrow keys move
    the instrument, the continue key hands over a beater when one is asked for or touches the head. Calls
    are queued and carried out on the guide's thread (the simulation is not shared between threads)."""

    def move(self, dx: float, dy: float, dyaw: float) -> None: ...
    def press_continue(self) -> bool:
        """True if the hands did it (touched the head, handed a beater); False: press the guide's key."""
        ...


@dataclass
class Session:
    """A connected robot and the guide that leads its session."""

    robot: Any
    guide: GuideLike
    hands: VisitorHands | None = None
    """Only in the simulation."""
    description: str = ""
    new_guide: Callable[[], GuideLike] | None = None
    """A fresh guide for the same robot (after a stop, the old one is finished)."""
    close: Callable[[], None] = lambda: None
    notice: str = ""
    """Said once on connecting, e.g. that there is no speech engine (the words are on screen anyway)."""


Connector = Callable[["AppConfig", Callable[["GuideEvent"], None], Callable[[str], None]], Session]
"""Opens a session: (config, listener for guide events, progress(text)) -> Session. Runs on a worker thread."""


@dataclass
class AppConfig:
    robot_url: str | None = None
    """None, "" or "sim": the embedded simulation (robot.connect.is_simulation); else a NAO's address
    (tcp://HOST:9559)."""
    scenario: str | None = None
    instrument: str | None = None
    """The metallophone (an instrument file or a shipped one's name; None: the scenario's in the simulation,
    else the shipped one): the robot plays it and, in the simulation, it stands on the table."""
    lang: str = "en"
    graphics: bool = False
    """Camera previews with sixel/kitty graphics (chosen by the command line for a real terminal)."""
    audio: bool = True
    """Play the editor's songs on the speaker (tests: only render them)."""
    songs_dir: Path | None = None
    """The user's song folder (default: the song library's, ~/.local/share/nao-guide/songs)."""
    draft_path: Path | None = None
    output_dir: Path = field(default_factory=lambda: Path("nao-guide-output"))
    visitor: bool = False
    """Simulation only: a simulated visitor (robot/sim/visitor.py) places the instrument and hands over the
    beaters, following the robot's words; the keys then only watch, stop and choose songs."""
    connect_at_start: bool = False
    """Skip the welcome screen's question (the command line gave --robot or there is one choice)."""

    @property
    def simulated(self) -> bool:
        return is_simulation(self.robot_url)

    @property
    def simulated_visitor(self) -> bool:
        """The simulated visitor places the instrument and hands over the beaters (the keys only watch)."""
        return self.visitor and self.simulated
