"""The app itself: its screens (which one is shown as the session goes on), the bindings that work everywhere
(screens/keys.py) and the command palette. It builds on the connecting (connect.py) and the bridge to the
guide's thread (bridge.py)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, ClassVar

from textual.app import SystemCommand
from textual.binding import BindingType
from textual.screen import Screen

from nao_guide.app.config import AppConfig, Connector
from nao_guide.app.connect import ConnectFailed, Connecting, open_session
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.music.library import SongLibrary
from nao_guide.core.music.song import Song
from nao_guide.core.tomlfile import FileProblem
from nao_guide.screens import keys
from nao_guide.screens.base import FlowScreen
from nao_guide.screens.editor import EditorScreen
from nao_guide.screens.grip import GripScreen
from nao_guide.screens.help import HelpScreen
from nao_guide.screens.host import (
    BackToFlow,
    ConnectTo,
    FlowName,
    GuideHost,
    OpenEditor,
    OpenHelp,
    PlaySong,
    SongSaved,
    StartFlow,
    StopRobot,
)
from nao_guide.screens.placement import PlacementScreen
from nao_guide.screens.play import PlayScreen
from nao_guide.screens.song_draft import SongDraft, draft_path
from nao_guide.screens.welcome import WelcomeScreen


class NaoGuideApp(Connecting):
    """NAO plays the metallophone: the terminal guide."""

    TITLE = "nao-guide"
    SUB_TITLE = "a NAO that plays the metallophone"
    CSS_PATH = "app.tcss"
    BINDINGS: ClassVar[list[BindingType]] = keys.APP

    def __init__(self, config: AppConfig | None = None, connector: Connector | None = None,
                 library: SongLibrary | None = None, instrument: Instrument | None = None) -> None:
        super().__init__()
        self.config = config or AppConfig()
        self.connector = connector or open_session
        self.instrument = instrument or load_instrument(self.config.instrument)
        self.library = library or SongLibrary(user=self.config.songs_dir, instrument=self.instrument)
        self.next_song = ""
        self._flow_screen: FlowName = "welcome"

    # --- screens -----------------------------------------------------------------------------------------
    def get_default_screen(self) -> Screen[Any]:
        return WelcomeScreen()

    def on_mount(self) -> None:
        self.install_screen(PlacementScreen(), "placement")
        self.install_screen(GripScreen(), "grip")
        self.install_screen(PlayScreen(), "play")
        if self.config.connect_at_start:
            self.connect()
        self._tell_about_draft()

    def _tell_about_draft(self) -> None:
        """A song that was being written when the app last closed (or crashed) is waiting in the editor."""
        path = self.config.draft_path or draft_path(self.library)
        try:
            draft = SongDraft.load(path, self.instrument)
        except OSError:
            return
        if draft is not None and draft.state.notes and not draft.saved:
            title = draft.state.title.strip()
            what = f"'{title}'" if title else "A song"
            self.notify(f"{what} was not saved yet: it is waiting in the song editor (F2).", title="Your song",
                        timeout=10)

    def _shown_flow_screen(self) -> FlowName | None:
        """The name of the session's screen on top, or None when another is (the editor, help, a palette)."""
        return self.screen.FLOW_NAME if isinstance(self.screen, FlowScreen) else None

    def _close_editor_or_help(self) -> None:
        if not self._shown_flow_screen() and len(self.screen_stack) > 1:
            self.pop_screen()

    def show_flow_screen(self, name: FlowName) -> None:
        """Show a screen of the session's flow, unless the editor or help is open on top (then later)."""
        self._flow_screen = name
        shown = self._shown_flow_screen()
        if not shown or shown == name:
            return
        if name == "welcome":
            while len(self.screen_stack) > 1:
                self.pop_screen()
        elif shown == "welcome":
            self.push_screen(name)
        else:
            self.switch_screen(name)

    def back_to_flow(self) -> None:
        """Close the editor or help, and show the flow screen the session is on."""
        self._close_editor_or_help()
        self.show_flow_screen(self._flow_screen)

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def action_editor(self) -> None:
        if not isinstance(self.screen, EditorScreen):
            self.push_screen(EditorScreen())

    def action_play_screen(self) -> None:
        self._close_editor_or_help()
        self.show_flow_screen("play")

    def get_system_commands(self, screen: Screen[Any]) -> Iterable[SystemCommand]:
        yield SystemCommand("Stop the robot", "Arms to a safe pose at once (Esc)", self.action_stop_robot)
        yield SystemCommand("Song editor", "Write a song for the robot (F2)", self.action_editor)
        yield SystemCommand("Play a song", "The list of songs the robot knows", self.action_play_screen)
        yield SystemCommand("Start again", "Put the instrument in front of the robot again", self.restart_flow)
        yield SystemCommand("Help", "What the keys do, and what the robot does (F1)", self.action_help)
        yield from super().get_system_commands(screen)

    # --- songs -------------------------------------------------------------------------------------------
    def play_song(self, song: Song) -> None:
        """Play a song on the robot: at once if it is ready, else after placement, beaters and the aim check."""
        self._close_editor_or_help()
        self.queue_song(song)
        self.next_song = song.title
        for follower in self.followers():
            follower.song_queued(song)
        if self.session is None:
            self.notify("First connect to the robot: then it plays your song.", timeout=8)
            self.show_flow_screen("welcome")
            return
        if not self.flow_running:
            self.restart_flow()
        if self.ready:
            self.show_flow_screen("play")
        else:
            self.notify(f"'{song.title}' is next, once the instrument and the beaters are ready.", timeout=8)

    def songs_changed(self) -> None:
        for follower in self.followers():
            follower.songs_changed()

    # --- what the screens tell (screens/host.py) ---------------------------------------------------------
    def on_play_song(self, message: PlaySong) -> None:
        self.play_song(message.song)

    def on_song_saved(self, _: SongSaved) -> None:
        self.songs_changed()

    def on_connect_to(self, message: ConnectTo) -> None:
        if message.instrument is not None and message.instrument != self.config.instrument:
            try:
                self.use_instrument(message.instrument)
            except FileProblem as exc:
                self.post_message(ConnectFailed(str(exc)))
                return
        self.connect(message.url)

    def use_instrument(self, name: str) -> None:
        """Play another metallophone from now on (chosen on the welcome screen, before connecting): the songs
        are read against it, and the session is made for it."""
        instrument = load_instrument(name)
        self.config.instrument = name
        self.instrument = instrument
        self.library = SongLibrary(user=self.config.songs_dir, instrument=instrument)

    def on_start_flow(self, _: StartFlow) -> None:
        self.start_flow()
        self.show_flow_screen("placement")

    def on_open_editor(self, _: OpenEditor) -> None:
        self.action_editor()

    def on_open_help(self, _: OpenHelp) -> None:
        self.action_help()

    def on_back_to_flow(self, _: BackToFlow) -> None:
        self.back_to_flow()

    def on_stop_robot(self, _: StopRobot) -> None:
        self.action_stop_robot()

    # --- the session's keys ------------------------------------------------------------------------------
    def action_restart(self) -> None:
        self.restart_flow()

    async def action_quit(self) -> None:
        """Leave: the robot is told to stop at once; `shutdown` (after the app) lets it rest and closes it."""
        if self.session is not None and self.flow_running:
            self.stop_guide()
        self.exit(0)


if TYPE_CHECKING:  # mypy checks here that the app is what the screens take it for (screens/host.py)
    def _as_host(app: NaoGuideApp) -> GuideHost:
        return app
