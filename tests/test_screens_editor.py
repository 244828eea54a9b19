"""The song editor: keys and mouse add notes, rests and lengths; undo; save and reopen; clear messages; and a
draft that survives the app being killed mid-edit."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import pytest
from app_fakes import make_app

from nao_guide.app import screen_text
from nao_guide.core.instrument import load_instrument
from nao_guide.core.music.library import SongLibrary
from nao_guide.screens.editor import EditorScreen, OpenSongScreen
from nao_guide.screens.song_draft import MAX_NOTES, EditorProblem, Note, SongDraft

SIZE = (100, 30)


def editor(app) -> EditorScreen:  # type: ignore[no-untyped-def]
    screen = app.screen
    assert isinstance(screen, EditorScreen)
    return screen


def test_keys_and_mouse_add_notes_rests_and_lengths_and_undo_takes_them_back(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2")
            await pilot.pause()
            await pilot.press("1", "3", "5", "up", "space", "equals_sign")
            await pilot.click("#bar-7")  # the high C, with the mouse
            await pilot.pause()
            notes = editor(app).draft.state.notes  # type: ignore[union-attr]
            assert [n.bars for n in notes] == [(0,), (2,), (4,), (), (11,), (7,)]
            assert notes[2].length == Fraction(2) and notes[3].length == Fraction(2)
            await pilot.press("ctrl+z", "ctrl+z")
            await pilot.pause()
            assert [n.bars for n in editor(app).draft.state.notes] == [(0,), (2,), (4,), ()]  # type: ignore[union-attr]
            await pilot.press("backspace", "left", "left", "backspace")
            await pilot.pause()
            assert [n.bars for n in editor(app).draft.state.notes] == [(2,), (4,)]  # type: ignore[union-attr]
            for _ in range(3):
                await pilot.press("down")
            await pilot.pause()
            assert "already the shortest" in screen_text(app)

    asyncio.run(run())


def test_save_and_reopen_a_song_with_title_and_first_name(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2")
            await pilot.pause()
            await pilot.press("ctrl+s")
            await pilot.pause()
            assert "no notes yet" in screen_text(app)
            await pilot.press("1", "2", "3", "ctrl+s")
            await pilot.pause()
            assert "title first" in screen_text(app)
            await pilot.click("#title")
            await pilot.press(*"Lottes liedje".replace(" ", "_"))
            await pilot.press("tab", *"Lotte", "enter")
            await pilot.press("ctrl+s")
            await pilot.pause()
            assert "Saved 'Lottes_liedje'" in screen_text(app)
            text = (tmp_path / "songs" / "lottes_liedje.abc").read_text()
            assert "T:Lottes_liedje" in text and "C:Lotte" in text and "C2 D2 E2" in text
            await pilot.press("ctrl+n", "5", "ctrl+o")
            await pilot.pause()
            assert isinstance(app.screen, OpenSongScreen)
            await pilot.press("enter")  # songs of yours come first
            await pilot.pause()
            draft = editor(app).draft
            assert draft is not None and draft.state.title == "Lottes_liedje" and draft.state.composer == "Lotte"
            assert [n.bars for n in draft.state.notes][:3] == [(0,), (1,), (2,)]
            await pilot.press("7", "ctrl+s")  # a song of yours is replaced when saved
            await pilot.pause()
            assert "B2" in (tmp_path / "songs" / "lottes_liedje.abc").read_text()

    asyncio.run(run())


def test_clear_messages_for_what_does_not_fit(tmp_path: Path) -> None:
    instrument = load_instrument()
    library = SongLibrary(user=tmp_path / "songs", instrument=instrument)
    draft = SongDraft(instrument, tmp_path / "draft.json")
    with pytest.raises(EditorProblem, match="no bar 13"):
        draft.add_note(12)
    with pytest.raises(EditorProblem, match="nothing to undo"):
        draft.undo()
    draft.add_note(0)
    draft.set_title("Twinkle Twinkle")  # slug twinkle_twinkle: a shipped song's name
    with pytest.raises(EditorProblem, match="shipped song"):
        draft.save(library)
    draft.set_title("Mine")
    draft.save(library)
    other = SongDraft(instrument, None)
    other.add_note(3)
    other.set_title("Mine")
    with pytest.raises(EditorProblem, match="save again to replace"):
        other.save(library)
    other.save(library, overwrite=True)
    with pytest.raises(EditorProblem, match="at most"):
        other.set_title("x" * 61)
    full = SongDraft(instrument, None)
    full.state = type(full.state)(notes=tuple(Note((0,), Fraction(1)) for _ in range(MAX_NOTES)), cursor=MAX_NOTES)
    with pytest.raises(EditorProblem, match="full"):
        full.add_note(1)


def test_listen_renders_the_song(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2")
            await pilot.pause()
            await pilot.press("1", "5", "8", "l")
            deadline = time.monotonic() + 10
            while "the song is in" not in screen_text(app) and time.monotonic() < deadline:
                await pilot.pause(0.05)
            assert "No speaker here" in screen_text(app)
            assert editor(app).last_wav is not None and editor(app).last_wav.stat().st_size > 44100

    asyncio.run(run())


def test_an_opened_song_says_what_the_editor_changes(tmp_path: Path) -> None:
    instrument = load_instrument()
    library = SongLibrary(user=tmp_path / "songs", instrument=instrument)
    from nao_guide.screens.song_draft import open_song_for_editing

    draft, told = open_song_for_editing(library, "jingle_bells", None)
    assert draft.state.editing == ""  # a shipped song is saved as a copy of your own
    assert any("other lengths" in t for t in told)
    assert draft.song().notes[0].pitches == library.load("jingle_bells").notes[0].pitches


def _wait_for_draft(path: Path, notes: int, timeout: float = 60.0) -> None:
    import json

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if len(json.loads(path.read_text())["notes"]) >= notes:
                return
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.1)
    raise AssertionError(f"the draft never had {notes} notes")


def test_the_draft_survives_the_app_being_killed_mid_edit(tmp_path: Path) -> None:
    """A child's song is kept even if the app is killed (kill -9) while they write it."""
    script = tmp_path / "edit.txt"
    script.write_text("f2\nwait 0.5\n1\n3\n5\nup\nspace\n8\nclick-free\nwait 120\n".replace("click-free\n", ""))
    env = {**os.environ, "XDG_DATA_HOME": str(tmp_path / "data")}
    draft = tmp_path / "data" / "nao-guide" / "editor-draft.json"
    proc = subprocess.Popen([sys.executable, "-m", "nao_guide", "--script", str(script)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_draft(draft, 5)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL

    async def reopen() -> None:
        app = make_app(tmp_path)
        app.config.draft_path = draft
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2")
            await pilot.pause()
            state = editor(app).draft.state  # type: ignore[union-attr]
            assert [n.bars for n in state.notes] == [(0,), (2,), (4,), (), (7,)]
            assert "Welcome back" in screen_text(app)

    asyncio.run(reopen())


def test_a_broken_draft_is_set_aside_not_lost(tmp_path: Path) -> None:
    path = tmp_path / "draft.json"
    path.write_text("{ not json")
    assert SongDraft.load(path, load_instrument()) is None
    assert (tmp_path / "draft.json.broken").read_text() == "{ not json"


def test_the_welcome_screen_says_an_unsaved_song_is_waiting(tmp_path: Path) -> None:
    draft = SongDraft(load_instrument(), tmp_path / "draft.json")
    draft.add_note(4)
    draft.set_title("Half done")

    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE, notifications=True) as pilot:  # the tests hide them otherwise
            await pilot.pause()
            assert "'Half done' was not saved yet" in screen_text(app)  # the notice, as a person sees it

    asyncio.run(run())


def test_esc_in_the_song_list_stops_the_robot_and_goes_back(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2", "ctrl+o")
            await pilot.pause()
            assert isinstance(app.screen, OpenSongScreen)
            await pilot.press("escape")
            await pilot.pause()
            assert isinstance(app.screen, EditorScreen) and app.stopped_count == 1

    asyncio.run(run())


def test_the_fifteen_bar_metallophone_has_a_key_for_every_bar(tmp_path: Path) -> None:
    """Bars 13 to 15 go on along the keyboard ([ ] \\); on the shipped twelve bars those keys add nothing."""
    from app_fakes import FakeConnector

    from nao_guide.app import AppConfig, NaoGuideApp

    async def run(instrument: str) -> list[tuple[int, ...]]:
        config = AppConfig(songs_dir=tmp_path / instrument / "songs", draft_path=tmp_path / instrument / "d.json",
                           audio=False, output_dir=tmp_path, instrument=instrument)
        app = NaoGuideApp(config, connector=FakeConnector())
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f2")
            await pilot.pause()
            await pilot.press("1", "left_square_bracket", "right_square_bracket", "backslash")
            await pilot.pause()
            return [n.bars for n in editor(app).draft.state.notes]  # type: ignore[union-attr]

    assert asyncio.run(run("fifteen-bar")) == [(0,), (12,), (13,), (14,)]
    assert asyncio.run(run("metallophone")) == [(0,)]
