"""Reading people's TOML files with errors that name the file, the line, the key and the fix."""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any


class FileProblem(ValueError):
    """Something in a file a person edits is wrong; the message says where and what to do."""

    def __init__(self, path: Path | str, message: str, line: int | None = None, fix: str = "",
                 column: int | None = None) -> None:
        self.path = Path(path)
        self.message = message
        self.line = line
        self.column = column
        """Where on the line, when it is known."""
        self.fix = fix
        where = f"{self.path}:{line}" if line else f"{self.path}"
        super().__init__(f"{where}: {message}" + (f" -- {fix}" if fix else ""))


def read_text_file(path: Path | str) -> str:
    """A file a person wrote, as UTF-8 text; a FileProblem says why it cannot be read, or on which line a
    byte is not UTF-8 (a file saved in another encoding, or damaged)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FileProblem(path, f"cannot read the file ({exc.strerror})", fix="check the path") from exc
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, column = data[: exc.start].count(b"\n") + 1, exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FileProblem(path, "this is not UTF-8 text", line, "save it as UTF-8 plain text", column) from exc


def _line_of(text: str, table: str, key: str) -> int | None:
    """The line where `key` is set inside `[table]` (best effort; tomllib keeps no positions).

    A key that is itself a table (`[table.key]`) is found at its header; a table written inline
    (`name = { key = 1 }`) through its parent table's key."""
    current = ""
    key_re = re.compile(rf"""^\s*(["']?){re.escape(key)}\1\s*=""")
    table_re = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*$")
    subtable = f"{table}.{key}" if table else key
    first_table_line = subtable_line = None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0]
        m = table_re.match(line)
        if m:
            current = m.group(1)
            if current == table and first_table_line is None:
                first_table_line = number
            if key and subtable_line is None and (current == subtable or current.startswith(subtable + ".")):
                subtable_line = number
            continue
        if current == table and key and key_re.match(line):
            return number
    if subtable_line is not None:
        return subtable_line
    if first_table_line is None and "." in table:
        parent, _, name = table.rpartition(".")
        return _line_of(text, parent, name)
    if first_table_line is None and table and "." not in table:
        return _line_of(text, "", table)
    return first_table_line


class TomlDoc:
    """A parsed TOML file plus its text, so every complaint can point at a line."""

    def __init__(self, path: Path | str, text: str | None = None) -> None:
        self.path = Path(path)
        self.text = read_text_file(self.path) if text is None else text
        try:
            self.data = tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as exc:
            line = getattr(exc, "lineno", None)
            if line is None:
                m = re.search(r"line (\d+)", str(exc))
                line = int(m.group(1)) if m else None
            raise FileProblem(self.path, f"not valid TOML ({exc})", line,
                              "fix the syntax; see https://toml.io") from exc

    def problem(self, table: str, key: str, message: str, fix: str = "") -> FileProblem:
        label = f"{table}.{key}" if table and key else (table or key)
        return FileProblem(self.path, f"'{label}': {message}", _line_of(self.text, table, key), fix)

    def table(self, name: str, allowed: Sequence[str], required: bool = False) -> dict[str, Any]:
        """A table (dotted name, '' for the top level), refusing keys it does not know."""
        node: Any = self.data
        for part in [p for p in name.split(".") if p]:
            node = node.get(part, {}) if isinstance(node, dict) else node
            if node == {} and required:
                raise self.problem(name, "", "this table is missing", f"add a [{name}] table")
        if not isinstance(node, dict):
            raise self.problem(name, "", "must be a table", f"write it as [{name}]")
        check_keys(self, name, node, allowed)
        return node


def check_keys(doc: TomlDoc, table: str, node: dict[str, Any], allowed: Sequence[str]) -> None:
    for key in node:
        if key not in allowed:
            raise doc.problem(table, key, "unknown key",
                              f"allowed keys here: {', '.join(allowed)}")


def get_number(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: float | None,
               lo: float = float("-inf"), hi: float = float("inf"), unit: str = "") -> float:
    """A number within [lo, hi]; `default` None means the key is required."""
    if key not in node:
        if default is None:
            raise doc.problem(table, key, "is required", f"add '{key} = <number>'")
        return default
    value = node[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise doc.problem(table, key, f"must be a number, not {type(value).__name__} {value!r}",
                          _range_text(lo, hi, unit))
    if not lo <= value <= hi:
        raise doc.problem(table, key, f"{value} is out of range", _range_text(lo, hi, unit))
    return float(value)


def get_int(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: int,
            lo: int, hi: int) -> int:
    value = node.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise doc.problem(table, key, f"must be a whole number, not {value!r}", _range_text(lo, hi, ""))
    if not lo <= value <= hi:
        raise doc.problem(table, key, f"{value} is out of range", _range_text(lo, hi, ""))
    return value


def get_text(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: str) -> str:
    value = node.get(key, default)
    if not isinstance(value, str):
        raise doc.problem(table, key, f"must be text in quotes, not {value!r}", f'write {key} = "..."')
    return value


def get_bool(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: bool) -> bool:
    value = node.get(key, default)
    if not isinstance(value, bool):
        raise doc.problem(table, key, f"must be true or false, not {value!r}", f"write {key} = true or {key} = false")
    return value


def get_choice(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: str,
               choices: Sequence[str]) -> str:
    value = node.get(key, default)
    if not isinstance(value, str) or value not in choices:
        raise doc.problem(table, key, f"{value!r} is not one of the choices",
                          f"use one of: {', '.join(choices)}")
    return value


def get_vector(doc: TomlDoc, table: str, node: dict[str, Any], key: str, default: Sequence[float],
               size: int, lo: float = float("-inf"), hi: float = float("inf"),
               unit: str = "") -> tuple[float, ...]:
    value = node.get(key, list(default))
    if (not isinstance(value, list) or len(value) != size
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)):
        raise doc.problem(table, key, f"must be a list of {size} numbers, not {value!r}",
                          f"write e.g. {key} = {list(default)}")
    for v in value:
        if not lo <= v <= hi:
            raise doc.problem(table, key, f"{v} is out of range", _range_text(lo, hi, unit))
    return tuple(float(v) for v in value)


def _range_text(lo: float, hi: float, unit: str) -> str:
    u = f" {unit}" if unit else ""
    if lo == float("-inf") and hi == float("inf"):
        return "use a number"
    if lo == float("-inf"):
        return f"allowed: at most {_num(hi)}{u}"
    if hi == float("inf"):
        return f"allowed: at least {_num(lo)}{u}"
    return f"allowed range: {_num(lo)} to {_num(hi)}{u}"


def _num(value: float) -> str:
    """Whole numbers in full (a seed limit must not read 4.29497e+09), others short."""
    return str(value) if isinstance(value, int) else f"{value:g}"
