"""Long benchmarks that go on where they stopped: `--resume` with `--json FILE`.

`demo --random 50` in the lab or `bench play` at 1200 notes runs for hours on a small machine and may be
stopped (a session ends, a laptop sleeps). Their JSON files already keep every finished scenario or trial;
with --resume a new run reads them back and runs only the rest. It does so only when the file was made by
the same run: the same command, seed, world and conditions, and the same code (the git commit of the source
and any uncommitted change to it), since figures from two versions of the robot must not be mixed.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

SOURCE = Path(__file__).resolve().parents[2]
"""The checkout the package runs from (its git work tree, when it is one)."""
RESUME_KEY = "resume_key"


class CannotResume(ValueError):
    """The JSON file is not this run's: a message naming the file, what differs and what to do."""


def code_identity() -> str:
    """The git commit the code runs from, with a hash of any uncommitted change ("unknown" outside git)."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(SOURCE), *args], capture_output=True, text=True, check=True,
                              timeout=30).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        change = git("diff", "HEAD", "--", "nao_guide")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + (f"+{hashlib.sha1(change.encode()).hexdigest()[:12]}" if change else "")


def run_key(command: str, **settings: Any) -> dict[str, Any]:
    """What makes two runs the same run (JSON-comparable)."""
    return json.loads(json.dumps({"command": command, "code": code_identity(), **settings}, default=str))


def resumed(path: Path | str | None, key: dict[str, Any], items: str) -> dict[str, Any] | None:
    """The figures kept in `path` by an earlier run with the same `key` (None when there is no file to go on
    from). `items` names the list of finished scenarios or trials it must hold."""
    if path is None:
        raise CannotResume("--resume needs --json FILE: the file the earlier run kept its figures in")
    path = Path(path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CannotResume(f"{path}: cannot be read as JSON ({exc}); remove it or leave out --resume") from exc
    kept = data.get(RESUME_KEY)
    if not isinstance(kept, dict) or not isinstance(data.get(items), list):
        raise CannotResume(f"{path}: has no finished {items} to go on from (made before --resume existed?); "
                           "remove it or leave out --resume")
    differs = sorted(k for k in set(kept) | set(key) if kept.get(k) != key.get(k))
    if differs:
        was = ", ".join(f"{k} {kept.get(k)!r} (now {key.get(k)!r})" for k in differs)
        hint = (" -- run it from a checkout at that commit" if "code" in differs else "")
        raise CannotResume(f"{path}: was made by another run: {was}{hint}; or remove the file")
    return data


@contextmanager
def sole_writer(path: Path | str | None) -> Iterator[None]:
    """Hold the lock of `path` (a `FILE.lock` beside it) while a run keeps its figures there: a second run
    given the same file stops at once (CannotResume) instead of overwriting the first's figures with its
    own after every trial. No file, no lock."""
    if path is None:
        yield
        return
    lock = Path(f"{path}.lock")
    with open(lock, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise CannotResume(f"{path}: another run is keeping its figures there now; wait for it to end, "
                               "or give this run another --json file") from None
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)
            fcntl.flock(handle, fcntl.LOCK_UN)


__all__ = ["RESUME_KEY", "CannotResume", "code_identity", "resumed", "run_key", "sole_writer"]
