"""The terminal guide's parts without a screen: previews as cells, --script files, the keyboard visitor's hands
in the simulation, and the simulation's wall-clock pace."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nao_guide.app import RealTime, ScriptProblem, parse_script
from nao_guide.widgets.preview_image import BLUE, GREEN, Overlay, box_resize, fit_size, preview_pixels, sample_card


def test_previews_keep_the_aspect_and_fit_the_cells() -> None:
    assert fit_size(640, 480, 80, 20) == (53, 40)
    assert fit_size(640, 480, 40, 40) == (40, 30)
    assert fit_size(640, 480, 0, 10) == (0, 0)


def test_box_resize_averages_and_is_exact() -> None:
    img = np.zeros((4, 4, 3), np.uint8)
    img[:2, :2] = 200
    small = box_resize(img, 2, 2)
    assert small[0, 0].tolist() == [200, 200, 200] and small[1, 1].tolist() == [0, 0, 0]
    card = sample_card()
    assert np.array_equal(box_resize(card, 53, 40), box_resize(card.copy(), 53, 40))  # deterministic


def test_the_crosses_are_drawn_where_they_belong() -> None:
    card = sample_card()
    px = preview_pixels(card, 64, 24, Overlay(instrument_px=(160.0, 120.0), arrow=(0.0, 1.0)))
    h, w = px.shape[:2]
    assert (w, h) == (64, 48)
    assert px[h // 2, w // 2].tolist() == list(GREEN)  # the fixed cross at the image centre
    assert px[12, 14].tolist() == list(BLUE)  # where the instrument is seen, scaled (its left arm)
    assert px[20, 16].tolist() == [255, 255, 255]  # the arrow: closer to the robot is down the image


def test_the_target_outline_is_drawn_closed_in_green() -> None:
    card = sample_card()
    square = ((40.0, 40.0), (40.0, 200.0), (280.0, 200.0), (280.0, 40.0))
    px = preview_pixels(card, 64, 24, Overlay(centre_cross=False, target_outline=square))
    # scaled by a tenth: its sides at x = 4 and 28, y = 4 and 20
    assert all(px[y, x].tolist() == list(GREEN) for x, y in ((4, 10), (28, 10), (15, 4), (15, 20)))
    assert px[12, 16].tolist() != list(GREEN)  # inside it, the picture


def test_scripts_are_read_with_clear_messages(tmp_path: Path) -> None:
    steps = parse_script("# a comment\nf2\npress 1 2 3\ntype Lotte\nwait 0.5\nexpect Lotte  # checked\n")
    assert [s[1] for s in steps] == ["press", "press", "type", "wait", "expect"]
    assert steps[0] == (2, "press", "f2") and steps[4][2] == "Lotte"
    with pytest.raises(ScriptProblem, match=r"x\.txt:1: 'wait' needs a number"):
        parse_script("wait soon", "x.txt")
    with pytest.raises(ScriptProblem, match=r"x\.txt:2: 'jump' is not a step"):
        parse_script("enter\njump over it", "x.txt")


def test_a_script_drives_the_app_headless_and_checks_the_screen(tmp_path: Path) -> None:
    script = tmp_path / "check.txt"
    script.write_text("f2\n1\n3\n5\nexpect 3 notes\nscreenshot " + str(tmp_path / "editor.svg") + "\n"
                      "expect something that is not there\n")
    env = {"XDG_DATA_HOME": str(tmp_path / "data"), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    run = subprocess.run([sys.executable, "-m", "nao_guide", "--script", str(script), "--size", "80x24"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "line 7: the screen does not show 'something that is not there'" in run.stdout
    assert "line 5" not in run.stdout.replace("line 7", "")
    assert (tmp_path / "editor.svg").read_text().startswith("<svg")
    assert "Traceback" not in run.stdout + run.stderr


def test_a_bad_script_is_refused_before_the_app_starts(tmp_path: Path) -> None:
    script = tmp_path / "bad.txt"
    script.write_text("wait for ever\n")
    run = subprocess.run([sys.executable, "-m", "nao_guide", "--script", str(script)], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 2 and "bad.txt:1: 'wait' needs a number" in run.stdout


class _Clockwork:
    """A robot whose clock jumps ahead (a simulation computing faster than real time)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.sim = object()

    def time(self) -> float:
        return self.t

    def wait_until(self, t: float) -> None:
        self.t = max(self.t, t)


def test_the_simulation_is_kept_at_the_wall_clocks_pace() -> None:
    robot = _Clockwork()
    slept: list[float] = []
    wall = [0.0]

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        wall[0] += seconds

    paced = RealTime(robot, clock=lambda: wall[0], sleep=sleep)
    paced.wait_until(2.0)
    assert slept == [pytest.approx(2.0)]
    wall[0] += 5.0  # rendering took long: the simulation is behind, never made to rush to catch up
    paced.wait_until(2.5)
    assert len(slept) == 1
    paced.wait_until(3.0)
    assert slept[-1] == pytest.approx(0.25)  # at most MAX_LAG behind, then in step again
    assert paced.sim is robot.sim  # everything else passes through


@pytest.mark.render
def test_the_keyboard_visitor_moves_the_instrument_and_hands_over_a_beater() -> None:
    from nao_guide.core.frames import planar_yaw
    from nao_guide.core.nao_model import Side
    from nao_guide.guide import Said
    from nao_guide.robot.sim.keyboard_visitor import KeyboardVisitor
    from nao_guide.robot.sim.scenario import default_scenario, with_overrides
    from nao_guide.robot.sim.world import Simulation

    sim = Simulation(with_overrides(default_scenario("twin"), beaters__in_hands=False))
    hands = KeyboardVisitor(sim)
    before = sim.true_instrument_pose()
    hands.move(0.01, 0.0, 0.0)
    hands.move(0.0, -0.02, np.radians(3.0))
    assert np.allclose(sim.true_instrument_pose(), before)  # nothing happens until the guide's thread acts
    hands.update(0.0)
    after = sim.true_instrument_pose()
    assert np.allclose(after[:3, 3] - before[:3, 3], [0.01, -0.02, 0.0], atol=1e-9)
    assert planar_yaw(after) - planar_yaw(before) == pytest.approx(np.radians(3.0))
    assert not sim.beater_held(Side.LEFT)
    hands.heard(Said(0.0, "beater_request.left", "Please put a beater in my left hand."))
    assert hands.press_continue()
    hands.update(0.1)
    assert sim.beater_held(Side.LEFT) and not sim.beater_held(Side.RIGHT)
    assert sim.take_head_touch()  # the continue key also touches the head
    sim.close()


def test_a_graphics_preview_mounts_and_shows_a_frame() -> None:
    """Where the terminal speaks sixel or kitty graphics the preview is a textual-image widget (here, without a
    terminal, textual-image's own fallback): it must take frames like the half-block one."""
    import asyncio

    from textual.app import App, ComposeResult

    from nao_guide.widgets.camera_view import CameraView

    class One(App[None]):
        def compose(self) -> ComposeResult:
            yield CameraView(graphics=True)

    async def run() -> None:
        app = One()
        async with app.run_test(size=(60, 20)) as pilot:
            view = app.query_one(CameraView)
            view.show(sample_card(), Overlay(instrument_px=(300.0, 200.0)))
            await pilot.pause()
            assert view.graphics and view.graphics_image is not None

    asyncio.run(run())


@pytest.mark.render
def test_the_real_app_in_the_simulation_by_script(tmp_path: Path) -> None:
    """`nao-guide --script`: the app with the real guide in the embedded simulation, at the wall clock's pace,
    from Start through placement, both beaters and the aim check to the song list; then the stop key."""
    script = tmp_path / "session.txt"
    script.write_text("enter\nwait-for placement 120\nwait-for-text Good position\nenter\nwait-for grip 60\n"
                      "wait-for-text left hand\nenter\nwait-for-text right hand\nenter\nwait-for play 180\n"
                      "expect Which song shall I play?\nexpect Twinkle, Twinkle, Little Star\nescape\nwait 1\n")
    import os

    env = {**os.environ, "XDG_DATA_HOME": str(tmp_path / "data")}
    twin = tmp_path / "twin.toml"  # the app's flow is under test here, not the lab's errors (issue 13 earns those)
    twin.write_text('realism = "twin"\n')
    run = subprocess.run([sys.executable, "-m", "nao_guide", "--script", str(script), "--scenario", str(twin)],
                         capture_output=True, text=True, timeout=400, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    said = [line for line in run.stdout.splitlines() if line.startswith("robot: ")]
    assert any("good position" in s for s in said) and any("aim is good" in s for s in said), said
    assert "Traceback" not in run.stdout + run.stderr
