"""Writing files so that nothing is lost: a temporary file beside the target, flushed to disk, then renamed
over it. A reader never sees half a file, a failed write leaves the old one in place and no temporary file
behind (a killed one leaves its temporary file, hidden, until the next write of that file an hour later or
more). This is the one way the project writes a file; each caller is one call:

- `write_text_atomic` / `write_bytes_atomic` for what is already in memory;
- `write_atomic` for a writer that fills a binary file object (MIDI, WAV, `numpy.savez`);
- `write_atomic_via_path` for a library that insists on opening a path itself (OpenCV's FileStorage).

The file gets the permissions an ordinary `open(path, "w")` would give it (not `mkstemp`'s owner-only ones).
"""

from __future__ import annotations

import glob
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

ORDINARY_MODE = 0o666
"""Permissions of a new file before the umask, as `open` creates them."""


def _umask() -> int:
    """The process's umask (reading it means setting it: done once, at import, before any thread runs)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = ORDINARY_MODE & ~_umask()


STALE_SECONDS = 3600.0
"""A temporary file of `path`'s this old is what a killed write left behind (a write takes milliseconds):
the next write of `path` removes it."""


def _sweep(path: Path) -> None:
    """Remove the temporary files earlier writes of `path` left when their process was killed mid-write."""
    now = time.time()
    for old in path.parent.glob(f".{glob.escape(path.name)}.*"):
        try:
            if ".tmp" in old.name and old.is_file() and now - old.stat().st_mtime > STALE_SECONDS:
                old.unlink()
        except OSError:
            pass  # gone already, or not ours to remove: the write itself goes on


def _temp_path(path: Path, suffix: str) -> Path:
    """A new, empty, hidden temporary file beside `path` (same folder, so the rename is atomic) with ordinary
    permissions; the caller removes it if anything fails. Stale ones of a killed write are swept first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    _sweep(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    os.chmod(tmp, _FILE_MODE)
    return Path(tmp)


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic_via_path(path: Path | str, write: Callable[[Path], object]) -> Path:
    """Create or replace `path` with what `write` writes to the temporary path it is given (it ends in
    ".tmp" plus the target's suffix, for libraries that choose a format by it)."""
    return _replace(Path(path), write, ".tmp" + Path(path).suffix)


def _replace(path: Path, write: Callable[[Path], object], suffix: str) -> Path:
    tmp = _temp_path(path, suffix)
    try:
        write(tmp)
        _sync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_atomic(path: Path | str, fill: Callable[[BinaryIO], object]) -> Path:
    """Create or replace `path` with what `fill` writes into the binary file it is given (the temporary
    file ends in ".tmp", so a folder listing "*.abc" never shows it)."""

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            fill(f)

    return _replace(Path(path), write, ".tmp")


def write_bytes_atomic(path: Path | str, data: bytes) -> Path:
    return write_atomic(path, lambda f: f.write(data))


def write_text_atomic(path: Path | str, text: str) -> Path:
    """UTF-8 text with the newlines as given (no platform translation)."""
    return write_bytes_atomic(path, text.encode("utf-8"))
