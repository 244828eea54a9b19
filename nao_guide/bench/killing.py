"""`nao-guide bench kill`: the process killed (SIGKILL) at random moments of saving a user's file; every time,
the file must be the earlier version or the new one, complete, as the real loader reads it.

Each kill starts a child process that saves one kind of file back to back, two versions in turn, through the
same function the product saves it with (a song into the library, the song editor's draft, a camera
calibration, a key-frame set's index, a JSON report); once it has saved a few, it is killed at a random
moment, so most kills land inside a write. The parent then loads the file with the product's loader and
compares it with both versions. Temporary files a killed write leaves beside its target (hidden, never read
by a loader) are counted.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

KINDS = ("song", "draft", "calibration", "keyframes", "json")
DEFAULT_KILLS = 50
TORN = "plain_json"
"""Not one of the product's saves: JSON written straight into the file (no temporary file), which the harness
must catch torn, or it proves nothing (tests/test_bench_kill.py)."""
READY = "ready"
KILL_WINDOW_S = (0.002, 0.25)
"""A kill comes this long after the child said it is saving (uniform)."""
START_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class Saver:
    """One kind of file: save version 0 or 1, and read what is there now as the product reads it (raises on
    a file it cannot read)."""

    save: Callable[[int], object]
    read: Callable[[], object]
    expected: Callable[[int], object]


def _song_text(version: int) -> str:
    """A long tune (about 10 KB: a write takes a while), different in each version."""
    notes = "CDEFGABc" if version == 0 else "cBAGFEDC"
    bars = " | ".join(notes[(i + version) % 8] * 4 for i in range(600))
    return f"X:1\nT:Kill test {version}\nM:4/4\nL:1/4\nQ:1/4=100\nK:C\n{bars} |]\n"


def saver(kind: str, folder: Path) -> Saver:
    """The saver of `kind` in `folder` (made the same way in the parent and the child)."""
    from nao_guide.core.instrument import load_instrument

    instrument = load_instrument()
    if kind == "song":
        from nao_guide.core.music.library import SongLibrary

        lib = SongLibrary(user=folder / "songs", instrument=instrument)
        return Saver(lambda v: lib.save(_song_text(v), "kill_test", overwrite=True),
                     lambda: SongLibrary(user=folder / "songs", instrument=instrument).load("kill_test").title,
                     lambda v: f"Kill test {v}")
    if kind == "draft":
        from nao_guide.core.music.songs import parse_song
        from nao_guide.screens.song_draft import SongDraft

        path = folder / "draft.json"
        drafts = [SongDraft.from_song(parse_song(_song_text(v), "<kill>", instrument), instrument)[0]
                  for v in (0, 1)]
        for d in drafts:
            d.path = path

        def read_draft() -> object:
            draft = SongDraft.load(path, instrument)
            if draft is None:
                raise ValueError("the draft could not be read (set aside as broken)")
            return draft.to_json()

        return Saver(lambda v: drafts[v].autosave(), read_draft, lambda v: drafts[v].to_json())
    if kind == "calibration":
        from nao_guide.core.vision.calibration import load_calibration, nominal_calibration, save_calibration

        base = nominal_calibration()
        cals = [replace(base, K=base.K * (1.0 + 0.1 * v), name=f"kill test {v}") for v in (0, 1)]
        path = folder / "calibration.yaml"
        return Saver(lambda v: save_calibration(cals[v], path, views=v + 1),
                     lambda: load_calibration(path).K.round(6).tolist(),
                     lambda v: cals[v].K.round(6).tolist())
    if kind == "keyframes":
        from nao_guide.core.vision.keyframes import dumps, load_keyframe_set, save_keyframe_set

        kset = load_keyframe_set(folder / "keyframes", instrument)
        sets = [replace(kset, calibration=replace(kset.calibration, K=kset.calibration.K * (1.0 + 0.1 * v)))
                for v in (0, 1)]
        return Saver(lambda v: save_keyframe_set(sets[v]),
                     lambda: dumps(load_keyframe_set(folder / "keyframes", instrument).to_json()),
                     lambda v: dumps(sets[v].to_json()))
    if kind == "json":
        from nao_guide.headless import write_json

        path = folder / "report.json"
        data = [{"version": v, "rows": [{"i": i, "x": i * (v + 1)} for i in range(3000)]} for v in (0, 1)]
        return Saver(lambda v: write_json(path, data[v]), lambda: json.loads(path.read_text("utf-8")),
                     lambda v: data[v])
    if kind == TORN:  # the harness's own check: a plain write, as a careless program would save
        path = folder / "report.json"
        data = [{"version": v, "rows": [{"i": i, "x": i * (v + 1)} for i in range(3000)]} for v in (0, 1)]

        def plain(v: int) -> None:
            with open(path, "w", encoding="utf-8") as f:
                json.dump(data[v], f)

        return Saver(plain, lambda: json.loads(path.read_text("utf-8")), lambda v: data[v])
    raise ValueError(f"unknown kind {kind!r}: use one of {', '.join(KINDS)}")


def prepare(kind: str, folder: Path) -> None:
    """What must be there before the first save: a key-frame set to save the index of."""
    if kind == "keyframes":
        from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set

        shutil.copytree(load_keyframe_set(DEFAULT_SET).folder, folder / "keyframes")


def child(kind: str, folder: str) -> None:
    """The child process: save version 0, 1, 0, ... back to back until killed."""
    s = saver(kind, Path(folder))
    s.save(1)
    print(READY, flush=True)
    v = 0
    while True:
        s.save(v)
        v ^= 1


def leftovers(folder: Path) -> int:
    """Temporary files of killed writes: hidden, beside their targets (core/atomic.py names them)."""
    return sum(1 for p in folder.rglob(".*") if p.is_file() and ".tmp" in p.name)


@dataclass(frozen=True)
class Kill:
    kind: str
    after_s: float
    outcome: str
    """"complete": one of the two versions, whole (which one depends only on when the kill came); "corrupt":
    neither, or unreadable."""
    detail: str = ""
    leftovers: int = 0


def kill_once(kind: str, folder: Path, delay: float) -> Kill:
    """One child saving `kind` in `folder`, killed `delay` s after it started saving."""
    folder.mkdir(parents=True, exist_ok=True)
    prepare(kind, folder)
    s = saver(kind, folder)
    s.save(0)
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from nao_guide.bench.killing import child; "
                             "child(sys.argv[1], sys.argv[2])", kind, str(folder)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()  # (blocks until the child has imported and saved once)
        if line != READY:
            raise RuntimeError(f"the {kind} saver did not start: {line} {proc.stderr.read() if proc.stderr else ''}")
        time.sleep(delay)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=START_TIMEOUT_S)
    try:
        seen = s.read()
    except Exception as exc:  # whatever a loader raises on a torn file is the failure being looked for
        return Kill(kind, delay, "corrupt", f"{type(exc).__name__}: {exc}", leftovers(folder))
    outcome = "complete" if seen in (s.expected(0), s.expected(1)) else "corrupt"
    return Kill(kind, delay, outcome, "" if outcome == "complete" else "neither version", leftovers(folder))


def run_kill_benchmark(kills: int = DEFAULT_KILLS, seed: int = 0, work: Path | None = None,
                       progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """`kills` kills, the kinds in turn; the JSON-ready figures. `work`: a folder to use (default: a new
    temporary one, removed after)."""
    import tempfile

    say = progress or (lambda _m: None)
    rng = np.random.default_rng([seed, 9])
    root = Path(tempfile.mkdtemp(prefix="nao-guide-kill-")) if work is None else work
    done: list[Kill] = []
    try:
        for k in range(kills):
            kind = KINDS[k % len(KINDS)]
            done.append(kill_once(kind, root / f"{k:03d}-{kind}", float(rng.uniform(*KILL_WINDOW_S))))
            d = done[-1]
            say(f"kill {k + 1}/{kills} ({kind}, {d.after_s * 1000:.0f} ms in): {d.outcome}"
                + (f" ({d.detail})" if d.detail else ""))
    finally:
        if work is None:
            shutil.rmtree(root, ignore_errors=True)
    return summarize(done, seed)


def summarize(done: list[Kill], seed: int) -> dict[str, Any]:
    by_kind = {kind: {o: sum(1 for d in done if d.kind == kind and d.outcome == o) for o in ("complete", "corrupt")}
               for kind in KINDS if any(d.kind == kind for d in done)}
    return {"seed": seed, "kills": len(done), "corrupt": sum(d.outcome == "corrupt" for d in done),
            "by_kind": by_kind, "leftover_temp_files": sum(d.leftovers for d in done),
            "corrupt_cases": [{"kind": d.kind, "after_ms": round(d.after_s * 1000, 1), "detail": d.detail}
                              for d in done if d.outcome == "corrupt"]}


__all__ = ["DEFAULT_KILLS", "KINDS", "Kill", "Saver", "child", "kill_once", "leftovers", "run_kill_benchmark",
           "saver", "summarize"]
