"""Play: the songs the robot knows (titles and composers from the song library), the twelve bars lighting
up as they are struck, progress, and stop."""

from __future__ import annotations

from typing import Any, ClassVar

from textual import on
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, Footer, Label, ProgressBar

from nao_guide.core.music.library import SongEntry
from nao_guide.core.music.song import Song
from nao_guide.screens import keys
from nao_guide.screens.base import FlowScreen, Instruction
from nao_guide.screens.host import PlaySong
from nao_guide.widgets.bars import BarKeys


def song_rows(entries: list[SongEntry]) -> list[tuple[str, str, str, str]]:
    """(ref, title, composer, length) of every song that can be played (broken files are left out)."""
    rows = []
    for e in entries:
        if e.song is None:
            continue
        mine = "★ " if e.origin == "yours" else ""
        rows.append((e.ref, mine + e.title, e.composer, f"{e.song.duration_seconds():.0f} s"))
    return rows


class PlayScreen(FlowScreen):
    FLOW_NAME = "play"
    BINDINGS: ClassVar[list[BindingType]] = keys.PLAY

    def __init__(self) -> None:
        super().__init__()
        self.playing = False

    def compose(self) -> ComposeResult:
        yield Instruction(self.w("which_song"), id="instruction")
        with Horizontal(id="play-body"):
            with Vertical(id="song-list"):
                yield DataTable(id="songs", cursor_type="row", zebra_stripes=True)
                yield Label("", id="songs-not-for")
            with Vertical(id="now"):
                yield Label("", id="now-title")
                yield ProgressBar(total=1, show_eta=False, id="song-progress")
                yield Label("", id="play-status")
        yield BarKeys(self.host.instrument, tall=4, show_keys=False, id="bars")
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        table.add_columns(self.w("col_song"), self.w("col_by"), self.w("col_length"))
        self.songs_changed()
        table.focus()
        if self.host.ready:
            self.ready_to_play()
        if self.host.next_song:
            self.query_one("#now-title", Label).update(self.w("next", title=self.host.next_song))

    def songs_changed(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        entries = self.host.library.entries()
        for ref, title, composer, length in song_rows(entries):
            table.add_row(title, composer, length, key=ref)
        other = sum(1 for e in entries if e.problem is not None and e.problem.only_missing_bars)
        note = self.w("not_for", n=other, instrument=self.host.instrument.name) if other else ""
        label = self.query_one("#songs-not-for", Label)
        label.update(note)
        label.display = bool(note)

    def ready_to_play(self) -> None:
        self.query_one("#play-status", Label).update(self.w("ready"))

    def song_queued(self, song: Song) -> None:
        self.query_one("#now-title", Label).update(self.w("next", title=song.title))

    @on(DataTable.RowSelected)
    def row_chosen(self, event: DataTable.RowSelected) -> None:
        self._play_ref(str(event.row_key.value))

    def action_play(self) -> None:
        table = self.query_one(DataTable)
        if table.row_count == 0:
            return
        key = table.coordinate_to_cell_key(table.cursor_coordinate).row_key
        self._play_ref(str(key.value))

    def _play_ref(self, ref: str) -> None:
        try:
            song = self.host.library.load(ref)
        except ValueError as exc:
            self.query_one("#play-status", Label).update(f"[b]{exc}[/b]")
            return
        if self.playing:
            self.query_one("#play-status", Label).update(self.w("still_playing"))
            return
        self.tell_app(PlaySong(song))

    def guide_event(self, event: Any) -> None:
        from nao_guide.guide import NoteStruck, Problem, Said, StageChanged

        if isinstance(event, StageChanged):
            if event.stage.value != "play":
                self.playing = False
            return
        if isinstance(event, NoteStruck):
            self.query_one(BarKeys).light(event.bar)
            progress = self.query_one(ProgressBar)
            progress.update(total=max(1, event.total), progress=event.index + 1)
            self.query_one("#play-status", Label).update(
                self.w("note", n=event.index + 1, total=event.total, name=event.note))
        elif isinstance(event, Said) and self.host.stage == "play":
            self.instruct(event.text)
            if event.key == "play_start":
                self.playing = True
                self.host.next_song = ""
                self.query_one("#now-title", Label).update(f"♪ [b]{event.text}[/b]")
                self.query_one(ProgressBar).update(progress=0)
            elif event.key in ("play_done", "play_failed"):
                self.playing = False
                self.query_one("#play-status", Label).update(self.w("another", text=event.text))
        elif isinstance(event, Problem) and self.host.stage == "play":
            self.query_one("#play-status", Label).update(f"[b]{event.message}[/b]")

    def flow_ended(self, stopped: bool, reason: str) -> None:
        self.playing = False
        self.query_one("#play-status", Label).update(
            self.ended(stopped, reason))
