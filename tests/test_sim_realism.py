"""`realism`: one key that turns every lab effect on ("lab", the default), every effect off ("ideal") or gives the
controller's twin ("twin"); the file's own keys win."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pytest

from nao_guide.core.tomlfile import FileProblem
from nao_guide.robot.sim.body import LAB_BODY
from nao_guide.robot.sim.camera_settings import LAB_CAMERA
from nao_guide.robot.sim.contacts import LAB_CONTACTS
from nao_guide.robot.sim.lighting import LAB_LIGHTING
from nao_guide.robot.sim.realism import LAB_PROFILE
from nao_guide.robot.sim.scenario import Scenario, default_scenario, load_scenario, scenario_from_text
from nao_guide.robot.sim.sound.settings import LAB_SOUND

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _section_has(section: object, lab: Mapping[str, object]) -> None:
    for key, value in lab.items():
        got = getattr(section, key)
        want = tuple(value) if isinstance(value, list) else value
        assert got == want, f"{type(section).__name__}.{key} = {got!r}, the lab's is {want!r}"


def test_lab_turns_on_every_sections_lab_values() -> None:
    lab = default_scenario("lab")
    assert lab.realism == "lab"
    assert lab.robot.profile == LAB_PROFILE
    _section_has(lab.robot.body, LAB_BODY)
    _section_has(lab.camera, LAB_CAMERA)
    _section_has(lab.lighting, LAB_LIGHTING)
    _section_has(lab.contacts, LAB_CONTACTS)
    _section_has(lab.sound, LAB_SOUND)


def test_ideal_switches_every_effect_off() -> None:
    ideal = default_scenario("ideal")
    assert (ideal.camera.noise, ideal.camera.blur, ideal.camera.exposure) == (0.0, 0.0, 1.0)
    assert ideal.camera.distortion == "none" and not ideal.camera.yuv422
    assert ideal.scene.count == 0 and ideal.sound.room_noise == 0.0
    assert ideal.robot.backlash == 0.0 and ideal.robot.noise == 0.0
    assert all(v == 0.0 for v in ideal.joint_offsets.values())
    assert ideal.robot.body == Scenario().robot.body and ideal.lighting.lamp == "directional"


def test_left_out_it_is_the_lab_and_twin_is_the_world_the_models_describe() -> None:
    assert scenario_from_text("").realism == "lab" and default_scenario() == default_scenario("lab")
    assert load_scenario(SCENARIOS / "default.toml").camera == default_scenario("lab").camera
    twin = default_scenario("twin")
    assert twin == Scenario(name="default", realism="twin")  # the dataclasses' defaults: nothing added
    assert twin.robot.profile == "none" and not twin.robot.body.gravity and twin.sound.model == "synth"


def test_a_key_in_the_file_wins_over_the_realism() -> None:
    s = scenario_from_text('realism = "lab"\n[camera]\nfps = 30\n[robot]\nprofile = "v6"\n')
    assert s.camera.fps == 30 and s.camera.yuv422  # the rest of the lab camera stays
    assert s.robot.profile == "v6" and s.robot.body.gravity


def test_the_shipped_lab_and_ideal_files_read() -> None:
    assert load_scenario(SCENARIOS / "lab.toml").realism == "lab"
    assert load_scenario(SCENARIOS / "ideal.toml").realism == "ideal"


def test_a_wrong_realism_names_the_line_and_the_choices() -> None:
    with pytest.raises(FileProblem, match=r"bad.toml:2: 'realism': 'museum' is not one of the choices -- use one "
                       r"of: lab, ideal"):
        scenario_from_text('name = "x"\nrealism = "museum"\n', name="bad.toml")


def test_the_benches_build_their_trials_in_the_world_asked_for() -> None:
    from nao_guide.bench.demo import random_scenario
    from nao_guide.bench.play import Conditions, trial_scenario

    lab_trial, _ = trial_scenario(0, 0, Conditions(realism="lab"))
    plain_trial, _ = trial_scenario(0, 0, Conditions(realism="twin"))
    assert lab_trial.realism == "lab" and lab_trial.camera.yuv422 and lab_trial.robot.body.gravity
    assert Conditions().realism == "lab"
    assert plain_trial.realism == "twin" and not plain_trial.camera.yuv422
    assert lab_trial.beaters == plain_trial.beaters  # the same draws: only the world differs
    assert random_scenario(0, 0, "ideal").camera.noise == 0 and random_scenario(0, 0, "lab").sound.model == "soundfont"


def test_sim_bench_measures_a_world_against_the_twin_turn_about() -> None:
    """The lab's render budget (at most 1.5x today's) is measured beside the twin, frame for frame, so the
    ratio does not depend on what else the machine is doing; `nao-guide sim bench` prints it."""
    from nao_guide.bench.sim import run_sim_benchmark

    lab = run_sim_benchmark(default_scenario("lab"), frames=2, seconds=0.1)
    against = lab["against_twin"]
    assert isinstance(against, dict) and against["twin_render_ms"] > 0
    assert 0.5 < against["camera_frame_vs_twin_render"] < 10
    assert run_sim_benchmark(default_scenario("twin"), frames=1, seconds=0.1)["against_twin"] is None


def test_the_commands_default_to_the_lab_and_take_every_realism() -> None:
    from nao_guide.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["bench", "play"]).realism == "lab"
    assert parser.parse_args(["demo", "--random", "2"]).realism == "lab"
    assert parser.parse_args(["bench", "play", "--realism", "twin"]).realism == "twin"
