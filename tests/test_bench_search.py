"""bench search: a tiny run prints the issue's keys, its figures are what its searches say, and the head
(only the head) moved while it searched."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from nao_guide.bench.search import Search, search_one, summarize
from nao_guide.bench.vision import Conditions, drop_offs
from nao_guide.cli import main
from nao_guide.core.gaze import DEFAULT_GAZE
from nao_guide.core.nao_model import HEAD_JOINTS, Side, arm_joint_names
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import DEFAULT_SET, load_keyframe_set
from nao_guide.robot.sim.scenario import default_scenario


def test_bench_search_prints_the_issue_keys(tmp_path: Path) -> None:
    out = tmp_path / "search.json"
    assert main(["bench", "search", "--drop-offs", "2", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for key in ("drop_offs", "found_rate", "wrong_rate", "found_rate_without_dark", "position_error_mm",
                "torso_position_error_mm", "looks", "search_cpu_ms", "by_lighting", "postures"):
        assert key in data, key
    assert data["drop_offs"] == 2 and 0.0 <= data["found_rate"] <= 1.0


def test_the_figures_count_a_far_off_sighting_as_wrong_and_an_unseen_one_as_not_found() -> None:
    searches = [Search("north", "found", 1, 0.8, 6.0, 90.0), Search("north", "rough", 3, 4.0, 9.0, 900.0),
                Search("south", "rough", 2, 14.0, 16.0, 700.0), Search("dark", "", 4, math.nan, math.nan, 4.0)]
    data = summarize(searches, 0)
    assert data["found_rate"] == 0.5 and data["wrong_rate"] == 0.25
    assert data["by_key_frames"] == 1 and data["by_colours"] == 1
    assert data["found_rate_without_dark"] == round(2 / 3, 4)
    assert data["position_error_mm_max"] == 14.0


def test_only_the_head_moves_while_it_searches() -> None:
    base = default_scenario("lab")
    detector = InstrumentDetector.from_set(load_keyframe_set(DEFAULT_SET))
    arms = tuple(n for side in Side for n in arm_joint_names(side))
    for _, sim, robot, calibration, preset in drop_offs(1, 3, Conditions(), base):
        detector.calibration = calibration
        before = robot.commanded_positions(arms)
        search = search_one(detector, robot, sim, preset, DEFAULT_GAZE)
        assert np.array_equal(robot.commanded_positions(arms), before)
        assert tuple(robot.commanded_positions(HEAD_JOINTS)) in {tuple(p) for p in DEFAULT_GAZE.search}
        assert 1 <= search.looks <= len(DEFAULT_GAZE.search)
