"""What the screens may ask of the app that shows them, and what they tell it (as Harlequin's components do).

The screens never import the app (tests/test_layout.py holds it). They read what they need through
`GuideHost`, a Protocol the app satisfies (`GuideScreen.host` is the app seen through it), and they tell it
what the visitor asked for by posting the messages below; the app's handlers act on them. The other way, the
app tells the session's screens what happened through `FlowListener`, which every flow screen registers
itself as (`GuideHost.follow`) once it is mounted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
from textual.message import Message

from nao_guide.core.instrument import Instrument
from nao_guide.core.music.library import SongLibrary
from nao_guide.core.music.song import Song

FlowName = Literal["welcome", "placement", "grip", "play"]
"""The screens of the session's flow, in their order."""


class HostConfig(Protocol):
    """What the screens read of the app's configuration (app/config.py's AppConfig)."""

    @property
    def lang(self) -> str: ...
    @property
    def graphics(self) -> bool: ...
    @property
    def audio(self) -> bool: ...
    @property
    def draft_path(self) -> Path | None: ...
    @property
    def output_dir(self) -> Path: ...
    @property
    def robot_url(self) -> str | None: ...
    @property
    def instrument(self) -> str | None: ...
    @property
    def simulated(self) -> bool: ...
    @property
    def simulated_visitor(self) -> bool: ...


class FlowListener(Protocol):
    """What the app tells the session's screens (screens/base.py's FlowScreen; each picks what it shows)."""

    @property
    def is_mounted(self) -> bool: ...
    def guide_event(self, event: Any) -> None:
        """A guide event (any kind), called even when the screen is not on top."""
    def flow_ended(self, stopped: bool, reason: str) -> None:
        """The guide's session is over (stopped, or ended for `reason`)."""
    def ready_to_play(self) -> None:
        """Placement, the beaters and the aim check are done: songs can be played."""
    def song_queued(self, song: Song) -> None:
        """A song is next."""
    def songs_changed(self) -> None:
        """The song library changed (a song was saved)."""
    def connect_progress(self, text: str) -> None:
        """How connecting to the robot goes."""
    def connect_failed(self, reason: str) -> None:
        """Connecting to the robot failed."""


class GuideHost(Protocol):
    """What the screens may ask of the app (app/guide_app.py's NaoGuideApp)."""

    next_song: str
    """The title of the song that is next, "" when none is waiting (the play screen clears it on starting)."""

    @property
    def config(self) -> HostConfig: ...
    @property
    def library(self) -> SongLibrary: ...
    @property
    def instrument(self) -> Instrument: ...
    @property
    def stage(self) -> str:
        """The guide's stage (guide.Stage's value), "" before it starts."""
    @property
    def ready(self) -> bool:
        """Songs can be played."""
    @property
    def connected(self) -> bool:
        """A robot (or the simulation) is connected."""
    @property
    def keys_move_instrument(self) -> bool:
        """The arrow keys move the instrument (the simulation's keyboard visitor)."""
    @property
    def last_frame(self) -> np.ndarray | None:
        """The last camera frame the guide showed."""
    def events_of_this_stage(self) -> list[Any]:
        """The guide's events since the stage began (and its last preview), for a screen shown now."""
    def follow(self, listener: FlowListener) -> None:
        """Tell `listener` from now on what happens in the session."""
    def press_continue(self) -> None:
        """The continue key (the same as touching the robot's head)."""
    def move_instrument(self, dx: float, dy: float, dyaw: float) -> bool:
        """Move the instrument as a visitor would (the simulation); False where only hands can."""


# --- what the screens tell the app -----------------------------------------------------------------------
class PlaySong(Message):
    """Play this song on the robot: at once if it is ready, else once placement and the beaters are."""

    def __init__(self, song: Song) -> None:
        super().__init__()
        self.song = song


class SongSaved(Message):
    """A song was saved in the library: the song list changed."""


class ConnectTo(Message):
    """Connect to a robot: `url` a NAO's address, "" the simulation; `instrument` the metallophone chosen (a
    shipped one's name or a file; None: as configured)."""

    def __init__(self, url: str, instrument: str | None = None) -> None:
        super().__init__()
        self.url = url
        self.instrument = instrument


class StartFlow(Message):
    """Start the session on the robot already connected, from placing the instrument."""


class OpenEditor(Message):
    """Show the song editor."""


class OpenHelp(Message):
    """Show the help."""


class BackToFlow(Message):
    """Close the editor or help and show the session's screen."""


class StopRobot(Message):
    """The stop key, where a screen has it for its own (it also closes that screen)."""
