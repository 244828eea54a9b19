"""assembly.py, the one place a session is built: which calibration the detector gets, the simulation's ear,
and the robot closed again when building fails."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nao_guide.assembly import Knowledge, SessionSpec, assemble
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.self_calibration import robot_calibration


@pytest.fixture(scope="module")
def knowledge() -> Knowledge:
    return Knowledge.load()


def test_the_simulation_sees_through_a_calibration_made_in_its_world_and_hears_with_its_ear(
        knowledge: Knowledge, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    scenario = with_overrides(default_scenario("twin"), seed=31)  # a lab robot whose camera is off the datasheet
    truth = rendered_calibration(scenario.camera, scenario.seed)
    with assemble(SessionSpec(scenario=scenario), knowledge) as parts:
        assert parts.sim is not None and parts.sim.scenario is scenario
        assert parts.ear is not None
        used = parts.detector.calibration
        assert used.name.startswith("calibrated")  # measured from checkerboard views, not handed the truth
        assert not np.array_equal(used.K, truth.K)
        assert used.fx == pytest.approx(truth.fx, rel=0.005) and used.cx == pytest.approx(truth.cx, abs=2.0)
        assert used.mismatch(truth) is None
        assert parts.performer().table is knowledge.table
    kept = list((tmp_path / "nao-guide" / "calibration").glob("sim-*.yaml"))
    assert len(kept) == 1  # the owner's file: the next session with this robot reads it
    assert np.allclose(robot_calibration(scenario).K, used.K)


def test_a_calibration_given_wins(knowledge: Knowledge) -> None:
    given = nominal_calibration()
    with assemble(SessionSpec(calibration=given), knowledge) as parts:
        assert parts.detector.calibration is given


class _Closable:
    closed = False

    def close(self) -> None:
        self.closed = True


def test_a_failure_after_connecting_closes_the_robot(monkeypatch: pytest.MonkeyPatch) -> None:
    import nao_guide.assembly as assembly

    robot = _Closable()
    monkeypatch.setattr(assembly, "open_robot", lambda url, scenario: robot)

    def broken() -> Knowledge:  # loaded only once the robot answers
        raise OSError("no key-frames here")

    with pytest.raises(OSError, match="no key-frames"):
        assemble(SessionSpec(), broken)
    assert robot.closed
