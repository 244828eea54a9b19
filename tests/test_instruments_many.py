"""Issue 14: more than one metallophone. Instrument files of other shapes, key-points named by bars, the
geometry id a key-frame set is bound to, the songs an instrument cannot play, the arms' span and the
camera's view of a new instrument."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from nao_guide.core.instrument import (
    MAX_BARS,
    FileProblem,
    instrument_file,
    load_instrument,
    shipped_instruments,
)
from nao_guide.core.music.library import SongLibrary
from nao_guide.core.vision.keyframes import (
    check_keyframe_set,
    default_set_name,
    instrument_problem,
    load_keyframe_set,
    shipped_root,
)
from nao_guide.core.vision.view import hidden_keypoints, keypoint_margins

WIDE = Path(__file__).parent / "data" / "wide-12.toml"


def _variant(tmp_path: Path, name: str, *changes: tuple[str, str]) -> Path:
    text = load_instrument().source.read_text()
    for old, new in changes:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_the_shipped_instruments_are_found_by_name_and_their_shapes_hold():
    shipped = shipped_instruments()
    assert next(iter(shipped)) == "metallophone" and {"pentatonic-8", "fifteen-bar"} <= set(shipped)
    kids, fifteen = load_instrument("pentatonic-8"), load_instrument("fifteen-bar")
    assert kids.notes == ("C5", "D5", "E5", "G5", "A5", "C6", "D6", "E6")
    assert len(fifteen.bars) == 15 and fifteen.notes[0] == "C5" and fifteen.notes[-1] == "C7"
    assert instrument_file("pentatonic-8") == shipped["pentatonic-8"] == kids.source
    assert kids.key == "pentatonic-8"
    with pytest.raises(FileProblem, match="pentatonic-8"):
        load_instrument("no-such-instrument")


def test_key_points_named_by_bars_are_those_bars_outer_corners(tmp_path: Path):
    wide = load_instrument(WIDE)
    f5, e6 = wide.bar("F5"), wide.bar("E6")
    np.testing.assert_allclose(wide.corners[:, :2], [
        [f5.x - f5.width / 2, f5.length / 2], [f5.x - f5.width / 2, -f5.length / 2],
        [e6.x + e6.width / 2, e6.length / 2], [e6.x + e6.width / 2, -e6.length / 2]])
    shipped = load_instrument()
    explicit = load_instrument(_variant(tmp_path, "explicit", ('bars = ["E5", "E6"]', "corners = [[-0.09, 0.045], "
                                        "[-0.09, -0.045], [0.09, 0.0325], [0.09, -0.0325]]")))
    np.testing.assert_allclose(explicit.corners, shipped.corners, atol=1e-6)
    assert explicit.geometry_id == shipped.geometry_id  # the same shape, however it is written


@pytest.mark.parametrize("keypoints, says", [
    ('bars = ["E5", "X9"]', "must name two of the bars"),
    ('bars = ["E6", "E5"]', "left of the second"),
    ('bars = ["E5"]', "must name two of the bars"),
    ('bars = ["E5", "E6"]\ncorners = [[0, 0], [0, 0], [0, 0], [0, 0]]', "either 'bars' or 'corners'"),
    ("", "either 'bars' or 'corners'"),
])
def test_wrong_key_points_name_the_line_and_the_fix(tmp_path: Path, keypoints: str, says: str):
    path = _variant(tmp_path, "bad", ('bars = ["E5", "E6"]', keypoints))
    with pytest.raises(FileProblem, match=says) as err:
        load_instrument(path)
    assert str(path) in str(err.value) and " -- " in str(err.value)


def test_more_bars_than_one_row_holds_are_refused(tmp_path: Path):
    text = load_instrument().source.read_text()
    extra = "".join(f'[[bar]]\nnote = "{n}"\nlength = 0.05\n' for n in ("A6", "B6", "C7", "D7", "E7"))
    path = tmp_path / "long.toml"
    path.write_text(text + extra)
    assert len(load_instrument().bars) + 5 > MAX_BARS
    with pytest.raises(FileProblem, match=f"from 2 to {MAX_BARS}"):
        load_instrument(path)


def test_the_geometry_id_follows_the_shape_not_the_name(tmp_path: Path):
    shipped = load_instrument()
    renamed = load_instrument(_variant(tmp_path, "renamed", ('name = "Twelve-bar', 'name = "Our museum\'s')))
    wider = load_instrument(_variant(tmp_path, "wider", ("bar_pitch = 0.0228571", "bar_pitch = 0.024")))
    darker = load_instrument(_variant(tmp_path, "darker", ('colour = "#a8743f"', 'colour = "#5a3a1f"')))
    assert renamed.geometry_id == shipped.geometry_id
    assert len({shipped.geometry_id, wider.geometry_id, darker.geometry_id}) == 3


def test_a_key_frame_set_of_one_instrument_is_refused_for_another(tmp_path: Path):
    wide = load_instrument(WIDE)
    with pytest.raises(FileProblem) as err:
        load_keyframe_set("default", wide)
    text = str(err.value)
    assert "Twelve-bar diatonic metallophone" in text and "Wide twelve-bar metallophone" in text
    assert "keyframes capture --instrument" in text and "keyframes.json" in text
    assert load_keyframe_set("default", load_instrument()).instrument_geometry == load_instrument().geometry_id
    problems = check_keyframe_set("default", instrument=wide)
    assert [p for p in problems if "not of 'Wide" in p.message]
    # a set made before the geometry was recorded is judged by the instrument's name
    old = tmp_path / "old"
    shutil.copytree(shipped_root() / "default", old)
    index = json.loads((old / "keyframes.json").read_text())
    index.pop("instrument_geometry")
    (old / "keyframes.json").write_text(json.dumps(index))
    kset = load_keyframe_set(old)
    assert instrument_problem(kset, load_instrument()) is None
    assert instrument_problem(kset, wide) is not None


def test_an_instrument_finds_the_set_named_after_it():
    assert default_set_name(load_instrument()) == "default"
    assert default_set_name(load_instrument(WIDE)) == "wide-12"
    assert default_set_name(load_instrument("pentatonic-8")) == "pentatonic-8"


def test_songs_with_a_note_the_instrument_lacks_are_marked_with_the_reason():
    entries = {e.name: e for e in SongLibrary(instrument=load_instrument("pentatonic-8")).entries()}
    assert entries["hot_cross_buns"].ok  # E D C
    bridge = entries["london_bridge"]
    assert not bridge.ok and bridge.problem is not None
    assert "F5" in bridge.problem.plain() and "C5 to E6" in bridge.problem.plain()
    assert bridge.problem.only_missing_bars  # a song for another instrument, not one written wrong
    assert all(e.ok for e in SongLibrary(instrument=load_instrument("fifteen-bar")).entries()
               if e.origin == "shipped" and SongLibrary().find(e.name).ok)


def test_every_shipped_instrument_shows_its_key_points_wherever_it_is_accepted():
    for name in shipped_instruments():
        assert hidden_keypoints(load_instrument(name)) == [], name
    assert hidden_keypoints(load_instrument(WIDE)) == []


def test_key_points_that_leave_the_picture_are_named(tmp_path: Path):
    far = load_instrument(_variant(tmp_path, "far", ('bars = ["E5", "E6"]', 'bars = ["C5", "G6"]')))
    assert "near-left" in hidden_keypoints(far)
    assert keypoint_margins(far)[1] < 0 < keypoint_margins(load_instrument())[1]


def test_the_instrument_is_chosen_once_for_every_command(monkeypatch: pytest.MonkeyPatch):
    from nao_guide.cli import build_parser
    from nao_guide.commands.common import INSTRUMENT_ENV, instrument_from_args, scenario_from_args

    parser = build_parser()
    for argv in (["play", "x"], ["demo"], ["bench", "play"], ["bench", "vision"], ["bench", "moved"],
                 ["keyframes", "capture"], ["keyframes", "check", "default"], ["sim", "snapshot", "-o", "x.png"],
                 ["songs", "list"], ["virtual-nao"], ["check-robot"], []):
        args = parser.parse_args([*argv, "--instrument", "pentatonic-8"])
        assert instrument_from_args(args, scenario_from_args(args)).key == "pentatonic-8", argv
        assert scenario_from_args(args).instrument.load_instrument().key == "pentatonic-8", argv
    monkeypatch.setenv(INSTRUMENT_ENV, str(WIDE))
    args = parser.parse_args(["play", "x"])
    assert scenario_from_args(args).instrument.file == WIDE  # the simulated table has it too
    assert instrument_from_args(args).name == "Wide twelve-bar metallophone"
    args = parser.parse_args(["play", "x", "--instrument", "fifteen-bar"])
    assert instrument_from_args(args).key == "fifteen-bar"  # the command line wins


def test_play_refuses_a_key_frame_set_of_another_instrument(capsys: pytest.CaptureFixture[str]):
    from nao_guide.cli import main

    assert main(["play", "hot_cross_buns", "--instrument", str(WIDE), "--keyframes", "default"]) == 2
    err = capsys.readouterr().err
    assert "not of 'Wide twelve-bar metallophone'" in err and "keyframes capture --instrument" in err


def test_instrument_list_and_check_say_what_the_robot_makes_of_a_file(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]):
    from nao_guide.cli import main

    assert main(["instrument", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in shipped_instruments())
    far = _variant(tmp_path, "far", ('bars = ["E5", "E6"]', 'bars = ["C5", "G6"]'))
    assert main(["instrument", "check", str(far)]) == 1
    out = capsys.readouterr().out
    assert "NOT the far-left, near-left" in out and "I reach every bar" in out and "13 of 13" in out


def test_the_simulation_retakes_its_own_key_frames_of_an_instrument_whose_file_changed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A set the simulation took of an instrument is replaced once the file describes another shape; a set
    someone marked by hand never is (it is refused with the fix instead)."""
    from nao_guide.assembly import needs_simulated_capture

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.chdir(tmp_path)
    wide = load_instrument(WIDE)
    assert needs_simulated_capture("wide-12", wide)  # none yet
    ours = tmp_path / "data" / "nao-guide" / "keyframes" / "wide-12"
    shutil.copytree(shipped_root() / "default", ours)  # taken in the simulation, but of the shipped instrument
    assert needs_simulated_capture("wide-12", wide) and ours.exists()  # Knowledge.load replaces it
    index = json.loads((ours / "keyframes.json").read_text())
    index["keyframes"][0]["source"] = "annotated"
    (ours / "keyframes.json").write_text(json.dumps(index))
    assert not needs_simulated_capture("wide-12", wide) and ours.exists()
    assert not needs_simulated_capture("default", load_instrument())  # the shipped set is never retaken


def test_annotating_for_a_new_description_rebinds_a_set_and_its_check_finds_corners_that_do_not_fit(
        tmp_path: Path):
    """A museum measures its instrument, writes its file, and marks its key-frames again for it: the set is
    then of that instrument; a corner marked for the old description no longer fits the new one's shape."""
    from nao_guide.cli import main

    mine = tmp_path / "mine"
    shutil.copytree(shipped_root() / "default", mine)
    first = load_keyframe_set(mine).frames[0]
    corners = " ".join(f"{u:.1f},{v:.1f}" for u, v in first.corners)
    assert main(["keyframes", "annotate", str(mine / first.image), "--set", str(mine), "--corners", corners,
                 "--instrument", str(WIDE)]) == 0
    kset = load_keyframe_set(mine, load_instrument(WIDE))  # of the wide one now
    assert kset.instrument_name == "Wide twelve-bar metallophone"
    problems = check_keyframe_set(mine, instrument=load_instrument(WIDE))
    assert any("do not fit the instrument's shape" in p.message for p in problems)


def test_an_instrument_whose_key_points_reach_the_picture_edge_gets_a_smaller_region(tmp_path: Path, table):  # type: ignore[no-untyped-def]
    """The wide twelve-bar with its key-points on the E bars: at the accepted region's near-left corner E5's
    near corner leaves the picture, so it is accepted only nearer the middle, and the robot says so."""
    from nao_guide.core.placement import ACCEPTED
    from nao_guide.core.region_fit import fit_region, load_region_fit, shrunk

    on_e = load_instrument(_variant(tmp_path, "wide-e", ("bar_pitch = 0.0228571", "bar_pitch = 0.024"),
                                    ("bar_width = 0.020", "bar_width = 0.021")))
    assert hidden_keypoints(on_e) == ["near-left"]
    fit = fit_region(on_e, table)  # the shipped table: only where the solves start
    assert fit.fits and fit.region == shrunk(ACCEPTED, 0.7)
    assert "more exactly" in fit.message() and "7 mm to a side" in fit.message()
    shipped = fit_region(load_instrument("fifteen-bar"), table)
    assert shipped.fits and shipped.region == ACCEPTED and shipped.message() == ""
    kept = load_region_fit(load_instrument(), table, cache_dir=tmp_path)
    assert kept == load_region_fit(load_instrument(), table, cache_dir=tmp_path)  # read back the same
    assert kept.region == ACCEPTED


def test_an_instrument_too_wide_for_the_arms_is_refused_with_the_bars_named(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    """Sixteen bars 50 mm apart: the outermost are out of reach wherever the instrument stands. The robot says
    which before it takes a single picture of it."""
    from nao_guide.cli import main

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.chdir(tmp_path)
    extra = "".join(f'[[bar]]\nnote = "{n}"\nlength = 0.055\n' for n in ("A6", "B6", "C7", "D7"))
    wide = _variant(tmp_path, "too-wide", ("bar_pitch = 0.0228571", "bar_pitch = 0.050"),
                    ("bar_width = 0.020", "bar_width = 0.040"), ('name = "Twelve-bar diatonic', 'name = "Big'))
    wide.write_text(wide.read_text() + extra)
    assert main(["play", "hot_cross_buns", "--instrument", str(wide)]) == 2
    err = capsys.readouterr().err
    assert "my arms cannot reach C5, D5, E5, B6, C7 and D7 of the Big" in err and "fewer or narrower" in err
    assert not (tmp_path / "data" / "nao-guide" / "keyframes").exists()
