"""--resume: a long benchmark goes on from the scenarios or trials its JSON file keeps, and only then."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from nao_guide.bench import demo, play
from nao_guide.bench.resume import CannotResume, resumed, run_key
from nao_guide.cli import main


def test_a_file_from_another_run_or_other_code_is_refused_naming_what_differs(tmp_path: Path) -> None:
    path = tmp_path / "run.json"
    assert resumed(path, run_key("demo --random", seed=0), "sessions") is None  # nothing to go on from yet
    path.write_text(json.dumps({"resume_key": run_key("demo --random", seed=1), "sessions": []}))
    with pytest.raises(CannotResume, match=r"run\.json: was made by another run: seed 1 \(now 0\)"):
        resumed(path, run_key("demo --random", seed=0), "sessions")
    other_code = {**run_key("demo --random", seed=0), "code": "0" * 40}
    path.write_text(json.dumps({"resume_key": other_code, "sessions": []}))
    with pytest.raises(CannotResume, match="from a checkout at that commit"):
        resumed(path, run_key("demo --random", seed=0), "sessions")
    path.write_text(json.dumps({"scenarios": 3}))
    with pytest.raises(CannotResume, match="no finished sessions"):
        resumed(path, run_key("demo --random", seed=0), "sessions")
    with pytest.raises(CannotResume, match="needs --json"):
        resumed(None, run_key("demo --random", seed=0), "sessions")


def _fake_session(scenario: Any, *_args: Any) -> dict[str, Any]:
    return {"scenario": scenario.name, "placed": True, "placement_seconds": 30.0, "ground_truth": None,
            "song_right": True, "restarts": 0, "regrips": 0, "ok": True, "wall_seconds": 1.0,
            "transcript": [], "simulated_seconds": 60.0, "played": True, "stopped": False, "reason": ""}


def test_demo_random_goes_on_after_the_scenarios_it_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ran: list[str] = []

    def session(scenario: Any, *args: Any) -> dict[str, Any]:
        ran.append(scenario.name)
        return _fake_session(scenario, *args)

    monkeypatch.setattr(demo, "run_session", session)
    path = tmp_path / "demo.json"
    demo.run_random(2, 7, json_path=path, realism="ideal")
    assert ran == ["demo-random-7-0", "demo-random-7-1"]
    summary = demo.run_random(5, 7, json_path=path, realism="ideal", resume=True)
    assert ran[2:] == ["demo-random-7-2", "demo-random-7-3", "demo-random-7-4"]
    assert summary["scenarios"] == 5 and [s["scenario"] for s in summary["sessions"]] == [f"demo-random-7-{i}"
                                                                                         for i in range(5)]
    with pytest.raises(CannotResume, match="realism 'ideal' \\(now 'lab'\\)"):
        demo.run_random(6, 7, json_path=path, realism="lab", resume=True)
    assert main(["demo", "--random", "6", "--seed", "8", "--realism", "ideal", "--json", str(path),
                 "--resume"]) == 2  # another seed: refused, with the message on stderr


def test_bench_play_goes_on_after_the_trials_it_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    played: list[str] = []

    def session(scenario: Any, songs: Any, servo: bool, knowledge: Any, config: Any = None) -> Any:
        played.append(scenario.name)
        return None, [], None

    def summary(*_args: Any) -> dict[str, Any]:
        return {"notes": 10, "right": 9, "wrong": 1, "missed": 0, "onset_errors_ms": [1.0], "tempi": [120.0],
                "servo_iterations": {"left": 2, "right": 3}, "servo_looks": 5, "strays": 0,
                "heard": {"right": 9, "wrong": 1, "missed": 0}, "pauses": 0, "reservos": 0, "messages": [],
                "watch_looks": 4, "moved_alarms": 0}

    monkeypatch.setattr(play, "_session", session)
    monkeypatch.setattr(play, "_summary", summary)
    path = tmp_path / "play.json"
    conditions = play.Conditions(realism="ideal")
    play.run_play_benchmark(2, seed=3, detection_frames=0, conditions=conditions, json_path=path)
    assert len(played) == 2 * 4  # four sessions a trial
    result = play.run_play_benchmark(None, seed=3, detection_frames=0, conditions=conditions, notes=40,
                                     json_path=path, resume=True)
    assert [n for n in played[8:]] == ["bench-play-2"] * 4 + ["bench-play-3"] * 4
    assert result["trials"] == 4 and result["notes"] == 40 and result["correct_rate"] == 0.9
    assert [t["index"] for t in json.loads(path.read_text())["trial_records"]] == [0, 1, 2, 3]


@pytest.mark.parametrize("command", [["bench", "play", "--trials", "1"], ["demo", "--random", "1"]])
def test_a_second_run_on_the_same_json_file_is_stopped_before_it_overwrites(tmp_path: Path, command: list[str],
                                                                             capsys: pytest.CaptureFixture[str]
                                                                             ) -> None:
    """Two long runs given one --json file would overwrite each other's figures after every trial: while one
    holds the file, another stops at once, saying so; once it is done, the file is free again."""
    from nao_guide.bench.resume import sole_writer
    from nao_guide.cli import main

    path = tmp_path / "figures.json"
    with sole_writer(path):
        assert main([*command, "--json", str(path)]) == 2
        assert "another run is keeping its figures there" in capsys.readouterr().err
        assert not path.exists()
    with sole_writer(path):  # free again, and no lock file left behind after
        pass
    assert not Path(f"{path}.lock").exists()
