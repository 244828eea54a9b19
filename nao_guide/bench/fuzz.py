"""`nao-guide bench fuzz`: every parser people feed, given mutated real files (Hypothesis); never a traceback.

The seeds are real inputs: the shipped songs (ABC), MIDI files written from them, the shipped scenarios and
instruments, the shipped key-frame set's index, a calibration file, a `--script` file. Hypothesis mutates
them (bytes flipped, runs deleted, duplicated or inserted, lines dropped, swapped or replaced by tokens the
formats use) and each parser reads the result through the product's own loader. A parser may accept the
input or refuse it with the product's error (FileProblem and its kinds, ScriptProblem), whose message names
the file; any other exception is a crash, kept with its input for the report. The command runs thousands of
cases a parser; tests/test_fuzz.py a few hundred.
"""

from __future__ import annotations

import shutil
import tempfile
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

PARSERS = ("abc", "midi", "scenario", "instrument", "keyframes", "calibration", "script")
DEFAULT_CASES = 10_000
TOKENS = [b"\n", b"=", b"[", b"]", b"{", b"}", b'"', b"'", b",", b":", b"|", b"-", b"0", b"1e308", b"nan",
          b"-1", b"9" * 30, b"true", b"[[x]]", b"X:", b"K:", b"L:", b"M:", b"Q:", b"T:", b"%YAML:1.0", b"\x00",
          b"\xff", "é".encode(), b"\t", b"#", b"^", b"_", b"/", b"(", b")", b"z", b"0/0"]
"""Bits of the formats that mutations splice in."""
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
"""The scenarios in a source checkout (an installed package has none: SCENARIO_SEED stands in)."""
SCENARIO_SEED = (b'name = "fuzz"\nseed = 3\nrealism = "lab"\n[instrument]\nx = 0.2\nyaw_deg = 2.0\n'
                 b'[lighting]\npreset = "overhead"\n[robot]\nprofile = "v5"\n[beaters.left]\nalong_mm = 5\n')


def _seeds(work: Path) -> dict[str, list[bytes]]:
    """Real inputs for each parser."""
    from nao_guide.core.instrument import shipped_instruments
    from nao_guide.core.music.library import shipped_songs_dir
    from nao_guide.core.music.midi import export_midi
    from nao_guide.core.music.songs import parse_song
    from nao_guide.core.vision.calibration import nominal_calibration, save_calibration
    from nao_guide.core.vision.keyframes import DEFAULT_SET, INDEX_FILE, load_keyframe_set

    songs = sorted(shipped_songs_dir().glob("*.abc"))
    midis = []
    for k, path in enumerate(songs[:4]):
        export_midi(parse_song(path.read_text("utf-8"), path), work / f"seed{k}.mid")
        midis.append((work / f"seed{k}.mid").read_bytes())
    save_calibration(nominal_calibration(), work / "seed_calibration.yaml", views=12)
    script = b"# a run of the app\nwait-for placement\npress enter\ntype Hello\nwait 0.5\nexpect good\nquit\n"
    return {
        "abc": [p.read_bytes() for p in songs],
        "midi": midis,
        "scenario": [p.read_bytes() for p in sorted(SCENARIOS.glob("*.toml"))] or [SCENARIO_SEED],
        "instrument": [p.read_bytes() for p in shipped_instruments().values()],
        "keyframes": [(load_keyframe_set(DEFAULT_SET).folder / INDEX_FILE).read_bytes()],
        "calibration": [(work / "seed_calibration.yaml").read_bytes()],
        "script": [script],
    }


def _readers(work: Path) -> dict[str, Callable[[bytes], object]]:
    """Each parser, reading `data` the way the product reads a person's file."""
    from nao_guide.app.script import load_script
    from nao_guide.core.instrument import load_instrument
    from nao_guide.core.music.abc_notation import read_song
    from nao_guide.core.music.midi import import_midi
    from nao_guide.core.vision.calibration import load_calibration
    from nao_guide.core.vision.keyframes import DEFAULT_SET, INDEX_FILE, load_keyframe_set
    from nao_guide.robot.sim.scenario import load_scenario

    kf = work / "fuzz_set"
    if not kf.exists():
        shutil.copytree(load_keyframe_set(DEFAULT_SET).folder, kf)

    def at(name: str, data: bytes) -> Path:
        path = work / name
        path.write_bytes(data)
        return path

    return {
        "abc": lambda d: read_song(at("fuzz.abc", d)),
        "midi": lambda d: import_midi(at("fuzz.mid", d)),
        "scenario": lambda d: load_scenario(at("fuzz_scenario.toml", d)),
        "instrument": lambda d: load_instrument(at("fuzz_instrument.toml", d)),
        "keyframes": lambda d: load_keyframe_set(at(f"fuzz_set/{INDEX_FILE}", d).parent),
        "calibration": lambda d: load_calibration(at("fuzz_calibration.yaml", d)),
        "script": lambda d: load_script(at("fuzz.script", d)),
    }


def _refused_well(exc: BaseException) -> bool:
    """The product's own refusal: a FileProblem (naming the file) or a script's problem."""
    from nao_guide.app.script import ScriptProblem
    from nao_guide.core.tomlfile import FileProblem

    return isinstance(exc, FileProblem | ScriptProblem) and "fuzz" in str(exc)


@st.composite
def mutated(draw: st.DrawFn, seeds: list[bytes]) -> bytes:
    """A seed with a few mutations."""
    data = bytearray(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.integers(0, 6))
        n = len(data)
        at = draw(st.integers(0, max(n - 1, 0)))
        if kind == 0 and n:  # flip a byte
            data[at] = draw(st.integers(0, 255))
        elif kind == 1:  # delete a run
            del data[at:at + draw(st.integers(1, 64))]
        elif kind == 2:  # insert a token
            data[at:at] = draw(st.sampled_from(TOKENS))
        elif kind == 3:  # duplicate a run
            run = data[at:at + draw(st.integers(1, 200))]
            data[at:at] = run
        elif kind == 4:  # cut the file short
            del data[at:]
        elif kind == 5:  # drop or repeat a line
            lines = bytes(data).split(b"\n")
            k = draw(st.integers(0, len(lines) - 1))
            lines[k:k + 1] = [] if draw(st.booleans()) else [lines[k], lines[k]]
            data = bytearray(b"\n".join(lines))
        else:  # random bytes in
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
    return bytes(data)


@dataclass
class Tally:
    cases: int = 0
    accepted: int = 0
    refused: int = 0
    crashes: list[dict[str, str]] = field(default_factory=list)
    kinds: set[str] = field(default_factory=set)


def fuzz_parser(name: str, cases: int, seed: int, work: Path) -> Tally:
    """Feed one parser `cases` mutated inputs."""
    seeds = _seeds(work)[name]
    read = _readers(work)[name]
    tally = Tally()

    @hypothesis_seed(seed)
    @settings(max_examples=cases, database=None, deadline=None, derandomize=False,
              suppress_health_check=list(HealthCheck), print_blob=False)
    @given(mutated(seeds))
    def one(data: bytes) -> None:
        tally.cases += 1
        try:
            read(data)
            tally.accepted += 1
        except Exception as exc:  # the harness sorts every exception into refused well or crashed
            if _refused_well(exc):
                tally.refused += 1
                return
            where = traceback.extract_tb(exc.__traceback__)[-1]
            kind = f"{type(exc).__name__} at {Path(where.filename).name}:{where.lineno}"
            if kind not in tally.kinds:
                tally.kinds.add(kind)
                tally.crashes.append({"kind": kind, "message": str(exc)[:300], "input": repr(data[:400])})

    one()
    return tally


def run_fuzz(cases: int = DEFAULT_CASES, seed: int = 0, parsers: tuple[str, ...] = PARSERS,
             progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every parser in `parsers`, `cases` inputs each; the JSON-ready figures."""
    say = progress or (lambda _m: None)
    out: dict[str, Any] = {"seed": seed, "cases_per_parser": cases, "parsers": {}}
    work = Path(tempfile.mkdtemp(prefix="nao-guide-fuzz-"))
    try:
        for name in parsers:
            t = fuzz_parser(name, cases, seed, work)
            out["parsers"][name] = {"cases": t.cases, "accepted": t.accepted, "refused": t.refused,
                                    "crash_kinds": len(t.crashes), "crashes": t.crashes}
            say(f"{name}: {t.cases} cases, {t.accepted} accepted, {t.refused} refused, {len(t.crashes)} kinds of "
                "crash")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out["crash_kinds"] = sum(p["crash_kinds"] for p in out["parsers"].values())
    return out


__all__ = ["DEFAULT_CASES", "PARSERS", "Tally", "fuzz_parser", "mutated", "run_fuzz"]
