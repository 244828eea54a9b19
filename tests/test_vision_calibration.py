"""Camera calibration: FileStorage YAML, the thesis' defaults, and recovering the simulated camera."""

import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision import Calibration, find_board, load_calibration, save_calibration, thesis_calibration
from nao_guide.core.vision.calibration import calibrate, nominal_calibration
from nao_guide.robot.sim import scene
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import default_scenario, with_overrides
from nao_guide.robot.sim.self_calibration import calibrate_in_simulation
from nao_guide.robot.sim.world import Simulation


def test_yaml_round_trip(tmp_path):
    cal = Calibration(np.array([[600.5, 0, 321.2], [0, 601.5, 238.9], [0, 0, 1]]),
                      np.array([0.1, -0.2, 0.001, -0.002, 0.3]), name="robot 7", rms_px=0.2)
    path = save_calibration(cal, tmp_path / "cal.yaml", views=20)
    text = path.read_text()
    assert text.startswith("%YAML") and "camera_matrix" in text and "distortion_coefficients" in text
    back = load_calibration(path)
    np.testing.assert_allclose(back.K, cal.K)
    np.testing.assert_allclose(back.distortion, cal.distortion)
    assert back.size == (640, 480) and back.rms_px == pytest.approx(0.2) and back.name == "robot 7"
    assert back.mismatch(cal) is None


@pytest.mark.parametrize(("content", "message"), [
    (None, "no such calibration file"),
    ("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n", "camera_matrix"),
    ("just text, not a calibration", "FileStorage"),
])
def test_a_bad_calibration_file_names_the_file_and_the_fix(tmp_path, content, message):
    path = tmp_path / "cal.yaml"
    if content is not None:
        path.write_text(content)
    with pytest.raises(FileProblem, match=message) as err:
        load_calibration(path)
    assert str(path) in str(err.value) and " -- " in str(err.value)


def test_thesis_defaults_and_mismatch():
    v5, v6 = thesis_calibration("v5"), thesis_calibration("V6")
    assert v5.fx == pytest.approx(598.908) and v6.fy == pytest.approx(602.708)
    assert v5.cx == nm.IMAGE_WIDTH / 2 and v6.distortion[0] == pytest.approx(0.16252)
    assert "fx" in (v5.mismatch(v6) or "")
    assert "distortion" in (Calibration(v5.K, v6.distortion).mismatch(v5) or "")
    assert "image size" in (v5.scaled(320, 240).mismatch(v5) or "")
    with pytest.raises(ValueError, match="v5, v6"):
        thesis_calibration("v4")


def test_distort_and_undistort_are_inverse():
    cal = thesis_calibration("v6")
    pts = np.array([[10.0, 15.0], [320.0, 240.0], [600.0, 450.0], [100.0, 400.0]])
    np.testing.assert_allclose(cal.distort(cal.undistort(pts)), pts, atol=1e-3)


def test_calibrate_needs_enough_views():
    with pytest.raises(ValueError, match="5 are needed"):
        calibrate([np.zeros((54, 2))] * 3, (9, 6), 0.015, (640, 480))


@pytest.mark.parametrize("distortion", ["v5", "v6"])
def test_calibration_in_the_simulation_recovers_the_camera_within_one_percent(distortion):
    scenario = with_overrides(default_scenario("twin"), camera__distortion=distortion)
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    truth = rendered_calibration(scenario.camera, scenario.seed)
    result = calibrate_in_simulation(sim, robot, 20, 1)
    robot.close()
    cal = result.calibration
    for got, want in ((cal.fx, truth.fx), (cal.fy, truth.fy), (cal.cx, truth.cx), (cal.cy, truth.cy)):
        assert abs(got - want) / want < 0.01, (got, want)
    assert result.rms_px < 0.5
    # The lens: over the image but its outer tenth, pixels are undistorted to within 1.5 px of the truth ...
    u, v = np.meshgrid(np.linspace(64, 576, 9), np.linspace(48, 432, 7))
    grid = np.column_stack([u.ravel(), v.ravel()])
    assert np.max(np.linalg.norm(cal.undistort(grid) - truth.undistort(grid), axis=1)) < 1.5
    # ... where assuming no distortion would be off by more.
    assert np.max(np.linalg.norm(grid - truth.undistort(grid), axis=1)) > 3.0


def test_no_board_in_view_is_none():
    sim = Simulation(default_scenario("twin"))
    assert find_board(sim.render_camera(), scene.BOARD_INNER_CORNERS) is None
    sim.close()
    assert nominal_calibration().fx == pytest.approx(nm.nominal_intrinsics()[0, 0])
