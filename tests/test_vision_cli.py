"""The vision commands: keyframes capture/annotate/check/list, calibrate, bench vision; the annotation screen."""

import asyncio
import json

import cv2
import numpy as np
import pytest

from nao_guide.cli import main
from nao_guide.commands.keyframes import capture_images, parse_corners, wait_for_touch
from nao_guide.commands.keyframes_annotate import AnnotateApp, Overview
from nao_guide.core.vision import load_calibration, load_keyframe_set
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario
from nao_guide.robot.sim.world import Simulation


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    """Descriptor caches of these tests go to a temporary folder, not the user's."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sets")
    assert main(["keyframes", "capture", "--set", "room", "--dir", str(folder), "--lighting", "overhead,dark"]) == 0
    return folder / "room"


def test_capture_writes_an_annotated_set_that_passes_its_check(captured, capsys):
    kset = load_keyframe_set(captured)
    assert [f.lighting for f in kset.frames] == ["overhead", "dark"]
    assert all((captured / f.image).is_file() for f in kset.frames)
    assert main(["keyframes", "check", str(captured)]) == 0
    assert "OK" in capsys.readouterr().out


def test_capture_refuses_the_shipped_set_and_unknown_lights(capsys):
    from nao_guide.core.vision.keyframes import shipped_root

    assert main(["keyframes", "capture", "--set", "default", "--dir", str(shipped_root())]) == 2
    assert "never changed" in capsys.readouterr().err
    assert main(["keyframes", "capture", "--set", "x", "--lighting", "candle"]) == 2
    assert "unknown lighting candle" in capsys.readouterr().err


def test_check_fails_a_broken_set_with_the_reason(captured, tmp_path, capsys):
    broken = tmp_path / "broken"
    broken.mkdir()
    data = json.loads((captured / "keyframes.json").read_text())
    data["keyframes"][0]["corners"][1] = [700.0, 300.0]
    (broken / "keyframes.json").write_text(json.dumps(data))
    for f in data["keyframes"]:
        (broken / f["image"]).write_bytes((captured / f["image"]).read_bytes())
    assert main(["keyframes", "check", str(broken)]) == 1
    err = capsys.readouterr().err
    assert "near-left is outside the 640x480 image" in err and "1 problem to fix" in err


def test_annotate_adds_an_image_with_given_corners(captured, tmp_path, capsys):
    kset = load_keyframe_set(captured)
    picture = tmp_path / "evening.png"
    picture.write_bytes((captured / kset.frames[0].image).read_bytes())
    corners = " ".join(f"{u:.2f},{v:.2f}" for u, v in kset.frames[0].corners)
    target = tmp_path / "mine"
    assert main(["keyframes", "annotate", str(picture), "--set", str(target), "--lighting", "evening lamp",
                 "--corners", corners, "--robot-version", "v5"]) == 0
    assert "now a key-frame" in capsys.readouterr().out
    mine = load_keyframe_set(target)
    assert mine.frames[0].lighting == "evening lamp" and mine.calibration.name == "thesis V5"
    assert (target / "evening.png").is_file()
    assert main(["keyframes", "annotate", str(picture), "--set", str(target), "--corners", "1,2 3,4"]) == 2
    assert "exactly four" in capsys.readouterr().err


def test_the_annotation_screen_marks_four_corners_with_mouse_and_keys():
    img = np.full((480, 640, 3), 90, np.uint8)

    async def run() -> tuple[np.ndarray | None, float]:
        app = AnnotateApp(img, "test.png")
        async with app.run_test(size=(140, 40)) as pilot:
            overview = app.query_one(Overview)
            scale = overview.scale()
            for u, v in ((200, 200), (200, 330), (420, 330), (420, 210)):
                await pilot.click(Overview, offset=(int(u / scale), int(v / scale / 2)))
                await pilot.press("right", "shift+down", "enter")  # one pixel right, ten down
            await pilot.press("backspace", "up", "enter")  # redo the last one a pixel higher
            assert "all four marked" in str(app.query_one("#status").render())
            await pilot.press("s")
        return app.return_value, scale

    corners, scale = asyncio.run(run())
    assert corners is not None and corners.shape == (4, 2)
    expected = np.array([[201.0, 210.0], [201, 340], [421, 340], [421, 220]])
    expected[3, 1] -= 1
    np.testing.assert_allclose(corners, expected, atol=2 * scale)  # a click lands within a character cell
    assert corners[3, 1] - corners[2, 1] < -100


def test_the_annotator_names_the_instruments_reference_bars():
    """The corners to mark are the outer ones of the instrument's [keypoints] bars, not always the red E bars;
    for an instrument being measured, any two bars far apart."""
    from nao_guide.commands.keyframes_annotate import corner_hints
    from nao_guide.core.instrument import load_instrument

    assert "E5 bar" in corner_hints(load_instrument())["far-left"]
    hints = corner_hints(load_instrument("pentatonic-8"))
    assert "D5 bar" in hints["near-left"] and "D6 bar" in hints["far-right"]
    assert "tell apart" in corner_hints(None)["far-left"]

    async def run() -> str:
        app = AnnotateApp(np.full((480, 640, 3), 90, np.uint8), "x.png", load_instrument("fifteen-bar"))
        async with app.run_test(size=(140, 40)):
            return str(app.query_one("#status").render())

    assert "F5 bar" in asyncio.run(run())


def test_parse_corners():
    np.testing.assert_allclose(parse_corners("1,2 3,4;5,6 7.5,8"), [[1, 2], [3, 4], [5, 6], [7.5, 8]])
    with pytest.raises(ValueError, match="u,v"):
        parse_corners("a,b c,d e,f g,h")


def test_list_shows_the_shipped_set(capsys):
    assert main(["keyframes", "list"]) == 0
    out = capsys.readouterr().out
    assert "default" in out and "shipped" in out and "10 key-frames" in out


def test_capture_images_takes_one_picture_per_light_from_any_robot(tmp_path):
    robot = SimRobot(Simulation(default_scenario("twin")))
    asked = []
    paths = capture_images(robot, tmp_path / "raw", ["window", "lamp"], asked.append)
    robot.close()
    assert asked == ["window", "lamp"] and [p.name for p in paths] == ["window.png", "lamp.png"]
    assert cv2.imread(str(paths[0])).shape == (480, 640, 3)


def test_calibrate_writes_filestorage_yaml(tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "-o", str(out), "--views", "8", "--distortion", "v5"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text and "check against the simulated camera" in text
    cal = load_calibration(out)
    assert abs(cal.fx - 544.3) / 544.3 < 0.02 and cal.size == (640, 480)
    assert main(["keyframes", "check", "default", "--calibration", str(out)]) == 1  # v5 lens, undistorted set


def test_bench_vision_prints_the_issue_keys(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "vision", "--trials", "2", "--track-frames", "1", "--drop-off", "0", "--json",
                 str(out)]) == 0
    data = json.loads(out.read_text())
    for block in (data, data["baseline"], data["single_keyframe"]):
        for key in ("trials", "success_rate", "within_5mm_rate", "position_error_mm", "yaw_error_deg", "detect_ms",
                    "track_ms", "by_lighting", "camera_frame"):
            assert key in block, key
        assert set(block["position_error_mm"]) == {"median", "p95"}
        assert set(block["camera_frame"]) == {"success_rate", "within_5mm_rate", "position_error_mm", "yaw_error_deg",
                                              "by_lighting"}
    assert data["pipeline"] == "ours" and data["baseline"]["pipeline"] == "thesis"
    assert data["keyframe_count"] == 10 and data["single_keyframe"]["keyframe_count"] == 1
    assert data["detect_ms"]["median"] > 0 and data["tracking"]["frames"] >= 0
    assert data["baseline_our_matcher"]["pipeline"] == "thesis"
    speed = data["faster_than_thesis"]  # the thesis' own matcher is the slower: the same matches, more time
    assert speed["baseline"] > speed["baseline_our_matcher"] > 1
    assert "drop_off" not in data


def test_a_real_robot_is_asked_for_each_picture_and_waits_for_a_touch(tmp_path):
    sim = Simulation(default_scenario("twin"))
    robot = SimRobot(sim)

    def person_ready(prompt_for: str) -> None:  # the person sets the light up, then touches the head
        sim.touch_head()
        wait_for_touch(robot, f"set up {prompt_for} and touch my head")

    capture_images(robot, tmp_path, ["lamp"], person_ready)
    assert robot.spoken == ["set up lamp and touch my head"] and (tmp_path / "lamp.png").is_file()
    start = robot.time()
    with pytest.raises(RuntimeError, match="nobody touched"):
        wait_for_touch(robot, "anyone?", timeout_s=0.5)
    assert robot.time() - start >= 0.5
    robot.close()
