"""The terminal guide with a scripted guide: every screen through Pilot, the flow from welcome to play, the stop
key on each screen, and the command palette."""

from __future__ import annotations

import asyncio
import math
import time
from pathlib import Path

import pytest
from app_fakes import FakeConnector, make_app
from textual.widgets import ProgressBar

from nao_guide.app import screen_text
from nao_guide.screens.editor import EditorScreen
from nao_guide.screens.grip import GripScreen
from nao_guide.screens.help import HelpScreen
from nao_guide.screens.placement import PlacementScreen
from nao_guide.screens.play import PlayScreen
from nao_guide.screens.welcome import WelcomeScreen
from nao_guide.widgets.bars import LIGHT_SECONDS, BarKeys
from nao_guide.widgets.camera_view import CameraView

SIZE = (100, 30)


async def wait_for(pilot, condition, timeout: float = 10.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out; the screen shows:\n{screen_text(pilot.app)}")
        await asyncio.sleep(0.02)
    await pilot.pause()


async def to_play(pilot, connector: FakeConnector) -> None:  # type: ignore[no-untyped-def]
    """From the welcome screen through placement and the beaters to the song list."""
    app = pilot.app
    await pilot.press("enter")  # Start (focused)
    await wait_for(pilot, lambda: isinstance(app.screen, PlacementScreen) and app.stage == "placement")
    await wait_for(pilot, lambda: "closer" in str(app.screen.query_one("#instruction").render()))
    await pilot.press("enter")  # touch the head
    await wait_for(pilot, lambda: isinstance(app.screen, GripScreen))
    await pilot.press("enter")  # left beater
    await wait_for(pilot, lambda: "right" in app.said[-1])
    await pilot.press("enter")  # right beater
    await wait_for(pilot, lambda: app.ready and isinstance(app.screen, PlayScreen))


def test_welcome_shows_the_choice_of_robot(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            assert isinstance(app.screen, WelcomeScreen)
            text = screen_text(app)
            assert "I play the metallophone" in text and "simulation" in text and "real NAO" in text
            await pilot.press("escape")  # the stop key works before anything moves
            assert app.stopped_count == 1

    asyncio.run(run())


def test_a_robot_that_cannot_be_reached_is_said_plainly(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path, FakeConnector(fail="no NAO answers at tcp://10.0.0.9:9559: is it switched on?"))
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("enter")
            await wait_for(pilot, lambda: "Could not connect" in screen_text(app))
            assert "is it switched on" in screen_text(app)
            assert isinstance(app.screen, WelcomeScreen) and app.session is None

    asyncio.run(run())


def test_the_welcome_screen_chooses_the_instrument_before_connecting(tmp_path: Path) -> None:
    """A museum with the children's metallophone picks it on the welcome screen: the session is opened for it
    and the songs are read against it (London Bridge needs an F5 it lacks; the song list says how many)."""
    from textual.widgets import Select

    seen: list[str | None] = []

    class Recording(FakeConnector):
        def __call__(self, config, listener, progress):  # type: ignore[no-untyped-def]
            seen.append(config.instrument)
            return super().__call__(config, listener, progress)

    async def run() -> None:
        connector = Recording()
        app = make_app(tmp_path, connector)
        async with app.run_test(size=SIZE) as pilot:
            app.screen.query_one("#instrument", Select).value = "pentatonic-8"
            await pilot.pause()
            app.screen.query_one("#start").focus()
            await to_play(pilot, connector)
            assert seen == ["pentatonic-8"]
            assert app.instrument.key == "pentatonic-8"
            assert not app.library.find("london_bridge").ok and app.library.find("hot_cross_buns").ok
            assert app.screen.query_one("#songs").row_count == 3  # the three it has every note of
            assert "10 more songs need bars the Eight-bar pentatonic" in screen_text(app)

    asyncio.run(run())


def test_the_whole_flow_placement_grip_play(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    lit: list[int] = []
    light = BarKeys.light

    def spy(self: BarKeys, index: int, seconds: float = LIGHT_SECONDS) -> None:
        lit.append(index)
        light(self, index, seconds)

    monkeypatch.setattr(BarKeys, "light", spy)

    async def run() -> None:
        connector = FakeConnector()
        app = make_app(tmp_path, connector)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("enter")
            await wait_for(pilot, lambda: isinstance(app.screen, PlacementScreen) and app.stage == "placement")
            await wait_for(pilot, lambda: app.screen.query_one(CameraView).frame is not None)
            assert "closer" in screen_text(app)
            # in the simulation the arrow keys move the instrument through the visitor's hands
            await pilot.press("down", "left", "right_square_bracket")
            moves = connector.hands.moves
            assert len(moves) == 3 and moves[0][0] < 0 and moves[1][1] > 0 and moves[2][2] < 0
            await pilot.press("enter")
            await wait_for(pilot, lambda: isinstance(app.screen, GripScreen))
            assert "left hand" in screen_text(app)
            await pilot.press("enter")
            await wait_for(pilot, lambda: "right hand" in screen_text(app))
            await pilot.press("enter")
            await wait_for(pilot, lambda: app.ready and isinstance(app.screen, PlayScreen))
            assert "Twinkle, Twinkle, Little Star" in screen_text(app)  # titles ...
            assert "Ludwig van Beethoven" in screen_text(app) or "Beethov" in screen_text(app)  # ... and composers
            await pilot.press("enter")  # the first song in the list
            guide = connector.guides[0]
            await wait_for(pilot, lambda: guide.played)
            await wait_for(pilot, lambda: app.screen.query_one(ProgressBar).percentage == 1.0)
            assert "That was Alle meine Entchen" in screen_text(app)
            song = app.library.load(guide.played[0])
            assert lit == [e.bars[0] for e in song.events if e.pitches][:6]  # each strike lit its bar, in turn
            # (whether the last one is still lit depends on how fast this machine is: its light lasts 0.35 s)
            assert connector.hands.continues == 3

    asyncio.run(run())


@pytest.mark.parametrize("where", ["placement", "grip", "play", "editor", "help"])
def test_the_stop_key_stops_the_robot_on_every_screen(tmp_path: Path, where: str) -> None:
    async def run() -> None:
        connector = FakeConnector()
        app = make_app(tmp_path, connector)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("enter")
            await wait_for(pilot, lambda: app.stage == "placement" and isinstance(app.screen, PlacementScreen))
            if where in ("grip", "play"):
                await pilot.press("enter")
                await wait_for(pilot, lambda: isinstance(app.screen, GripScreen))
            if where == "play":
                await pilot.press("enter")
                await wait_for(pilot, lambda: "right" in app.said[-1])
                await pilot.press("enter")
                await wait_for(pilot, lambda: isinstance(app.screen, PlayScreen))
            if where == "editor":
                await pilot.press("f2")
                await wait_for(pilot, lambda: isinstance(app.screen, EditorScreen))
            if where == "help":
                await pilot.press("f1")
                await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen))
            guide = connector.guides[0]
            pressed = time.monotonic()
            await pilot.press("escape")
            assert guide.stopping
            # the guide is told at once, from the key's handler (not after some robot call); the 100 ms to a
            # safe pose are the guide's own, in robot time (tests/test_guide*.py); loaded CI machines are slow
            assert guide.stop_requested_at - pressed < 1.0
            await wait_for(pilot, lambda: not app.flow_running)
            assert not math.isnan(guide.halted_at)  # the arms were sent to the safe pose (halt ran)
            assert "I stopped." in app.said

    asyncio.run(run())


def test_stop_while_playing_and_start_again(tmp_path: Path) -> None:
    async def run() -> None:
        connector = FakeConnector()
        app = make_app(tmp_path, connector)
        async with app.run_test(size=SIZE) as pilot:
            await to_play(pilot, connector)
            guide = connector.guides[0]
            guide.note_delay = 2.0  # a song long enough to be stopped in, however slow the machine
            await pilot.press("enter")
            await wait_for(pilot, lambda: "note 1 of" in screen_text(app))
            await pilot.press("escape")
            await wait_for(pilot, lambda: not app.flow_running)
            assert not guide.played and not math.isnan(guide.halted_at)
            await pilot.press("ctrl+r")  # start again: a fresh guide, from placement
            await wait_for(pilot, lambda: len(connector.guides) == 2 and isinstance(app.screen, PlacementScreen))

    asyncio.run(run())


def test_help_opens_and_closes(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f1")
            assert isinstance(app.screen, HelpScreen)
            assert "stop the robot" in screen_text(app)
            await pilot.press("f1")
            assert isinstance(app.screen, WelcomeScreen)

    asyncio.run(run())


def test_the_help_is_in_the_session_s_language(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path, lang="nl")
        async with app.run_test(size=SIZE) as pilot:
            await pilot.press("f1")
            assert isinstance(app.screen, HelpScreen)
            text = screen_text(app)
            assert "stop de robot" in text and "stop the robot" not in text

    asyncio.run(run())


def test_the_command_palette_has_the_guides_commands(tmp_path: Path) -> None:
    async def run() -> None:
        app = make_app(tmp_path)
        async with app.run_test(size=SIZE) as pilot:
            titles = [c.title for c in app.get_system_commands(app.screen)]
            assert {"Stop the robot", "Song editor", "Play a song", "Help", "Start again"} <= set(titles)
            await pilot.press("ctrl+p")
            await pilot.pause()
            for ch in "song editor":
                await pilot.press("space" if ch == " " else ch)
            await pilot.pause(0.3)
            await pilot.press("enter")
            await wait_for(pilot, lambda: isinstance(app.screen, EditorScreen))

    asyncio.run(run())


def test_the_editor_sends_a_song_to_the_robot(tmp_path: Path) -> None:
    async def run() -> None:
        connector = FakeConnector()
        app = make_app(tmp_path, connector)
        async with app.run_test(size=SIZE) as pilot:
            await to_play(pilot, connector)
            await pilot.press("e")
            await wait_for(pilot, lambda: isinstance(app.screen, EditorScreen))
            await pilot.press("1", "3", "5", "r")
            await wait_for(pilot, lambda: connector.guides[0].played == ["My song"])
            assert isinstance(app.screen, PlayScreen)

    asyncio.run(run())


def test_the_screens_speak_dutch_with_lang_nl(tmp_path: Path) -> None:
    from nao_guide.screens.words import WORDS

    assert set(WORDS["nl"]) == set(WORDS["en"])  # every screen text in both languages

    async def run() -> None:
        app = make_app(tmp_path)
        app.config.lang = "nl"
        async with app.run_test(size=SIZE) as pilot:
            assert "Ik ben NAO" in screen_text(app) and "De simulatie" in screen_text(app)
            await pilot.press("enter")
            await wait_for(pilot, lambda: isinstance(app.screen, PlacementScreen) and app.stage == "placement")
            await wait_for(pilot, lambda: "Ik zie hem." in screen_text(app))
            assert "Wat ik zei" in screen_text(app)

    asyncio.run(run())
