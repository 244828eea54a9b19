"""`nao-guide play` end to end in the simulation: a song file, the summary, the JSON and the WAV."""

from __future__ import annotations

import json
import wave
from pathlib import Path
from typing import Any

import pytest

from nao_guide.cli import main


def test_play_a_song_file_in_the_simulation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    song = tmp_path / "four.abc"
    song.write_text("X:1\nT:Four notes\nM:4/4\nL:1/4\nQ:1/4=120\nK:C\nC E G c |]\n")
    out_json, out_wav = tmp_path / "played.json", tmp_path / "played.wav"
    twin = tmp_path / "twin.toml"  # the world the robot's models describe: this test is of the command itself
    twin.write_text('realism = "twin"\n')
    code = main(["play", str(song), "--tempo", "120", "--scenario", str(twin), "--json", str(out_json),
                 "--wav", str(out_wav)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "1/4  C5" in printed and "4/4  C6" in printed  # each note as it is played
    assert "TEST HELPER (simulation ground truth): 4 right, 0 wrong, 0 missed of 4 notes" in printed
    summary = json.loads(out_json.read_text())
    assert summary["completed"] and summary["played"] == 4 and summary["ground_truth"]["right"] == 4
    assert summary["heard"] == {"right": 4, "wrong": 0, "missed": 0}
    with wave.open(str(out_wav)) as w:
        assert w.getnframes() > w.getframerate()  # the notes and their ringing


def _four_notes_unservoed(tmp_path: Path, capsys: pytest.CaptureFixture[str], beaters: str) -> tuple[int, str, Any]:
    """`play` of four notes without servoing in the twin with the beaters as `beaters` (TOML tables) says:
    the exit code, what it printed, its JSON summary."""
    song = tmp_path / "four.abc"
    song.write_text("X:1\nT:Four notes\nM:4/4\nL:1/4\nQ:1/4=120\nK:C\nC E G c |]\n")
    held_out = tmp_path / "held_out.toml"
    held_out.write_text('realism = "twin"\n' + beaters)
    out_json = tmp_path / "played.json"
    code = main(["play", str(song), "--tempo", "120", "--scenario", str(held_out), "--no-servo",
                 "--json", str(out_json)])
    return code, capsys.readouterr().out, json.loads(out_json.read_text())


def test_play_exits_3_and_names_the_notes_it_did_not_hear_right(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Played to the end is not played right: the left beater held 25 mm out along the stick, without
    servoing, strikes beyond its bars, and the robot hears it (it learned its bars' sounds from the right
    arm's strikes); the exit code says so and the summary names the notes."""
    code, printed, summary = _four_notes_unservoed(tmp_path, capsys, "[beaters.left]\nalong_mm = 25.0\n")
    assert summary["completed"], printed
    assert code == 3, printed
    bad = summary["not_heard_right"]
    assert sum(len(v) for v in bad.values()) == 4 - summary["heard"]["right"] > 0
    named = [line for line in printed.splitlines() if line.startswith(("heard wrong: ", "heard missed: "))]
    assert named and all("(note " in line for line in named), printed


def test_play_exits_4_when_it_could_not_learn_how_its_bars_sound(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Both beaters held 25 mm in along the stick (toward the hand), no servoing: none of the learning strikes
    lands on its own bar, so nothing can be checked by ear; played to the end but not confirmed is not exit 0.
    (Held 25 mm out, some learning strikes, which aim 4.5 mm through the bar now, land on their own bars and
    the ear learns from them.)"""
    code, printed, summary = _four_notes_unservoed(
        tmp_path, capsys, "[beaters.left]\nalong_mm = -25.0\n[beaters.right]\nalong_mm = -25.0\n")
    assert summary["completed"] and code == 4, printed
    assert "cannot tell the bars apart" in summary["not_checked_by_ear"]
    assert any(line.startswith("not checked by ear: ") for line in printed.splitlines()), printed


def test_play_refuses_a_wav_from_a_real_robot(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["play", "hot_cross_buns", "--robot", "tcp://127.0.0.1:9", "--wav", "x.wav"])
    assert code == 2
    assert "--wav needs the simulation" in capsys.readouterr().err


def test_play_says_which_song_names_there_are(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["play", "no such tune at all"])
    assert code == 2
    assert "nao-guide songs list" in capsys.readouterr().err


@pytest.mark.parametrize("tempo", ["0", "1000", "nan"])
def test_a_tempo_the_robot_cannot_play_is_refused_before_anything_moves(tempo: str,
                                                                       capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["play", "hot_cross_buns", "--tempo", tempo])
    captured = capsys.readouterr()
    assert code == 2
    assert "--tempo" in captured.err and "20 to 400 beats a minute" in captured.err
    assert "servo" not in captured.out  # refused before the robot did anything


def test_a_song_with_mistakes_is_refused_naming_file_line_and_column(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    song = tmp_path / "bad.abc"
    song.write_text("X:1\nT:Bad\nL:1/4\nK:C\nC D E Fq |]\n")
    code = main(["play", str(song)])
    assert code == 2
    assert f"{song}:5:8: unknown symbol 'q'" in capsys.readouterr().err
