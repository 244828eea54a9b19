"""`nao-guide play SONG --robot tcp://127.0.0.1:PORT` against a virtual NAO in its own process: the camera
finds the instrument, the beaters are servoed, and every note lands on its bar with its arm, the same notes
as `nao-guide play SONG` in the embedded simulation. And the virtual NAO killed mid-song: the command stops,
says what happened and exits non-zero, without hanging or a traceback."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
import qi

from nao_guide.bench.naoqi import start_virtual_nao

SONG = "hot_cross_buns"
"""17 notes on three bars at 100 bpm, with a run of eighth notes: 0.6 s a quarter note."""
NOTE_LINE = re.compile(r"^\s+(\d+)/(\d+)\s+(\S+)\s+(left|right)\s*$")
RHYTHM_TOLERANCE = 0.15
"""Largest error of the time between two consecutive notes, s: half an eighth note at 100 bpm, so a note
early or late by a beat fails. (Measured: 7 to 25 ms on a quiet machine; up to 90 ms when other jobs load
both cores, as the performer's camera looks between notes then take longer than it planned.)"""


def nao_guide(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "nao_guide", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def notes_of(lines: list[str]) -> list[tuple[str, str]]:
    return [(m.group(3), m.group(4)) for line in lines if (m := NOTE_LINE.match(line))]


@pytest.fixture()
def twin(tmp_path):
    """The world the robot's models describe: these tests are of libqi's path, not of the lab's errors (a NAO
    client uses the key-frame set's calibration, as it has no other)."""
    path = tmp_path / "twin.toml"
    path.write_text('realism = "twin"\n')
    return str(path)


@pytest.fixture()
def virtual_nao(twin):
    proc, url = start_virtual_nao(twin, extra=["--speech-rate", "0"])
    room_session = qi.Session()
    room_session.connect(url)
    yield proc, url, room_session.service("NaoGuideSimulation")
    room_session.close()
    if proc.poll() is None:
        proc.terminate()
    proc.wait(timeout=10)


def test_play_through_libqi_gets_every_note_right_as_in_process(virtual_nao, twin):
    _, url, room = virtual_nao
    local_out, local_err = nao_guide("play", SONG, "--scenario", twin).communicate(timeout=120)  # embedded
    assert "played 17 of 17 strikes" in local_out, local_err
    client = nao_guide("play", SONG, "--robot", url)
    assert client.stdout is not None
    lines: list[str] = []
    song_from = None
    for line in client.stdout:
        lines.append(line.rstrip("\n"))
        if line.startswith("status: playing") and song_from is None:
            song_from = room.time()  # the first strike lands at least its contact delay later
    _, err = client.communicate(timeout=120)
    assert client.returncode == 0, err
    assert song_from is not None and "played 17 of 17 strikes" in lines
    played = notes_of(lines)
    hits = [h for h in room.hits(song_from) if h["kind"] != "resting"]
    assert [(h["note"], h["side"]) for h in hits] == played  # every note on its bar, with its arm, once
    assert all(h["kind"] == "bar" for h in hits)  # never two bars, the frame or the table
    # The same notes as in the in-process simulation, whose robot has an ear: it first strikes every bar once
    # to learn how they sound (a NAO client has no ear yet).
    local = local_out.splitlines()
    song_starts = [i for i, line in enumerate(local) if line.startswith("status: playing")
                   and "Every bar once" not in line]
    assert song_starts and notes_of(local[song_starts[0]:]) == played
    assert "TEST HELPER (simulation ground truth): 17 right, 0 wrong, 0 missed of 17 notes" in local_out
    beats = np.array([0, 1, 2, 4, 5, 6, 8, 8.5, 9, 9.5, 10, 10.5, 11, 11.5, 12, 13, 14]) * 0.6
    errors = np.abs(np.diff([h["time"] for h in hits]) - np.diff(beats))
    assert errors.max() < RHYTHM_TOLERANCE
    print(f"over libqi: {len(hits)} notes right; worst error of the time between two notes "
          f"{errors.max() * 1000:.0f} ms")


def test_the_virtual_nao_killed_mid_song_stops_the_command(virtual_nao):
    proc, url, _ = virtual_nao
    client = nao_guide("play", SONG, "--robot", url, "--no-servo")
    assert client.stdout is not None
    lines: list[str] = []
    for line in client.stdout:
        lines.append(line)
        if NOTE_LINE.match(line) and line.split("/")[0].strip() == "4":
            break
    assert notes_of(lines), "".join(lines)
    proc.kill()
    killed = time.monotonic()
    out, err = client.communicate(timeout=30)
    took = time.monotonic() - killed
    assert client.returncode == 3, err
    assert "Traceback" not in err and "Segmentation" not in err
    assert "dropped" in err and "connect again" in err
    assert len(notes_of(lines + out.splitlines())) < 8  # it stopped within a note or two
    assert took < 8.0
    print(f"exited {took:.1f} s after the kill: {err.strip()}")
