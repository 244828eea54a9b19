"""`nao-guide bench kill` (nao_guide/bench/killing.py): SIGKILL while a user's file is saved leaves one version or
the other, complete; the harness itself catches a plain write torn; stale temporary files are swept."""

from __future__ import annotations

import os
import time
from pathlib import Path

from nao_guide.bench.killing import KINDS, TORN, kill_once, run_kill_benchmark
from nao_guide.core.atomic import STALE_SECONDS, write_text_atomic


def test_a_kill_while_each_kind_of_file_is_saved_leaves_it_complete(tmp_path: Path) -> None:
    result = run_kill_benchmark(kills=len(KINDS), seed=1, work=tmp_path)
    assert result["kills"] == len(KINDS) and set(result["by_kind"]) == set(KINDS)
    assert result["corrupt"] == 0, result["corrupt_cases"]


def test_the_harness_catches_a_plain_write_torn(tmp_path: Path) -> None:
    outcomes = [kill_once(TORN, tmp_path / str(k), 0.05 + 0.013 * k).outcome for k in range(8)]
    assert "corrupt" in outcomes  # a harness that never sees a torn file would prove nothing


def test_a_killed_writes_temporary_file_is_swept_by_the_next_write_an_hour_on(tmp_path: Path) -> None:
    target = tmp_path / "song.abc"
    stale, fresh = tmp_path / ".song.abc.k1l2.tmp", tmp_path / ".song.abc.k3l4.tmp"
    other = tmp_path / ".other.abc.k5l6.tmp"
    for p in (stale, fresh, other):
        p.write_text("half a song")
    old = time.time() - STALE_SECONDS - 60
    os.utime(stale, (old, old))
    os.utime(other, (old, old))
    write_text_atomic(target, "X:1\n")
    assert target.read_text() == "X:1\n"
    assert not stale.exists()  # left by a write killed an hour ago
    assert fresh.exists()  # perhaps another process's write, going on now
    assert other.exists()  # another file's
