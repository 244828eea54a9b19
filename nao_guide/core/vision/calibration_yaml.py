"""Reading a calibration written as OpenCV FileStorage YAML, without OpenCV's parser.

OpenCV writes these files (`save_calibration`), but its YAML reader is not safe on a damaged file: fed
mutated calibrations one after another (`nao-guide bench fuzz --parser calibration`) it corrupted the heap
and the process died in free() a few files later, long after the bad file had been refused. A museum's app
must survive a damaged file, so the small part of the format that calibrations use is read here, strictly,
with errors that name the line:

    %YAML 1.2            (or %YAML:1.0)
    ---
    key: 640             a number or a string (quoted or not)
    key: !!opencv-matrix
       rows: 3
       cols: 3
       dt: d
       data: [ 1., 0., 2.,
           0., 1., 3. ]  (the list may run over lines)
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from nao_guide.core.tomlfile import FileProblem

Value = float | str | np.ndarray
MATRIX_TAG = "!!opencv-matrix"
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):(?:\s+(.*))?$")
_FIELD = re.compile(r"^\s+(rows|cols|dt|data):\s*(.*)$")
FIX = "write it again with `nao-guide calibrate -o FILE.yaml`"


def _number(text: str, path: Path, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FileProblem(path, f"'{text}' is not a number", line, FIX) from None
    if not math.isfinite(value):
        raise FileProblem(path, f"'{text}' is not a finite number", line, FIX)
    return value


def _scalar(text: str, path: Path, line: int) -> float | str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'":
        return text[1:-1]
    try:
        return _number(text, path, line)
    except FileProblem:
        return text


def _matrix(lines: list[str], start: int, path: Path) -> tuple[np.ndarray, int]:
    """The matrix whose fields begin at lines[start]; returns it and the index of the line after it."""
    fields: dict[str, str] = {}
    k = start
    while k < len(lines) and (m := _FIELD.match(lines[k])):
        name, rest = m.group(1), m.group(2)
        if name in fields:
            raise FileProblem(path, f"'{name}' twice in one matrix", k + 1, FIX)
        if name == "data":
            while "]" not in rest and k + 1 < len(lines) and lines[k + 1].startswith(" "):
                k += 1
                rest += " " + lines[k].strip()
        fields[name] = rest
        k += 1
    missing = [n for n in ("rows", "cols", "dt", "data") if n not in fields]
    if missing:
        raise FileProblem(path, f"a matrix without {', '.join(missing)}", start, FIX)
    rows, cols = _number(fields["rows"], path, start + 1), _number(fields["cols"], path, start + 2)
    if not (rows.is_integer() and cols.is_integer() and 0 < rows <= 16 and 0 < cols <= 16):
        raise FileProblem(path, "a matrix's rows and cols must be whole numbers from 1 to 16", start + 1, FIX)
    data = fields["data"].strip()
    if not (data.startswith("[") and data.endswith("]")):
        raise FileProblem(path, "a matrix's data must be a list in [ ]", k, FIX)
    items = [s for s in data[1:-1].replace("\n", " ").split(",") if s.strip()]
    values = [_number(s.strip(), path, k) for s in items]
    if len(values) != int(rows) * int(cols):
        raise FileProblem(path, f"a {int(rows)}x{int(cols)} matrix with {len(values)} numbers", k, FIX)
    return np.array(values, np.float64).reshape(int(rows), int(cols)), k


def read_calibration_yaml(text: str, path: Path) -> dict[str, Value]:
    """Every top-level key of the file, numbers as floats, matrices as arrays."""
    lines = text.splitlines()
    if not lines or not re.match(r"^%YAML[ :]1\.\d\s*$", lines[0]):
        raise FileProblem(path, "not an OpenCV FileStorage YAML file (no '%YAML' line first)", 1, FIX)
    out: dict[str, Value] = {}
    k = 1
    while k < len(lines):
        raw = lines[k]
        if not raw.strip() or raw.strip() in ("---", "...") or raw.lstrip().startswith("#"):
            k += 1
            continue
        m = _KEY.match(raw)
        if m is None:
            raise FileProblem(path, f"cannot read this line: {raw.strip()[:60]!r}", k + 1, FIX)
        key, rest = m.group(1), (m.group(2) or "").strip()
        if key in out:
            raise FileProblem(path, f"'{key}' twice", k + 1, FIX)
        if rest == MATRIX_TAG:
            out[key], k = _matrix(lines, k + 1, path)
            continue
        out[key] = _scalar(rest, path, k + 1)
        k += 1
    return out


__all__ = ["read_calibration_yaml"]
