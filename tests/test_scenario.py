"""Scenario files: shipped ones load, mistakes are reported where they are, presets and profiles differ."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.frames import instrument_pose
from nao_guide.core.nao_model import HEAD_JOINTS, JOINTS, SIDES, THESIS_CALIBRATIONS, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.sim.scenario import (
    ARM_JOINT_NAMES,
    LIGHT_PRESETS,
    MAX_LIGHTS,
    PROFILE_BACKLASH_DEG,
    PROFILE_OFFSETS_DEG,
    RANDOM_OFFSET_LIMIT_DEG,
    FileProblem,
    Grip,
    Imprecision,
    Lighting,
    Placement,
    default_scenario,
    load_scenario,
    resolve_lighting,
    resolve_offsets,
    scenario_from_text,
    with_overrides,
)

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.toml"))
EXPECTED = {"default", "dark", "v5_robot", "v6_robot", "offset_grip", "corner_far_left"}


def test_the_expected_scenarios_ship() -> None:
    assert {p.stem for p in SHIPPED} >= EXPECTED


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads(path: Path) -> None:
    s = load_scenario(path)
    assert s.name == path.stem
    assert s.source == path
    assert s.description
    assert 1 <= len(s.light_setup.lights) <= MAX_LIGHTS
    assert set(ARM_JOINT_NAMES) <= set(s.joint_offsets)


def test_default_file_matches_the_built_in_default() -> None:
    from_file = load_scenario(SCENARIOS / "default.toml")
    assert with_overrides(from_file, description="", source=None) == default_scenario()


def test_empty_text_is_the_default() -> None:
    s = scenario_from_text("", name="default")
    assert s == default_scenario() and s.realism == "lab"
    assert s.clutter_seed == 0


def test_default_placement_is_inside_the_accepted_region() -> None:
    p = default_scenario("twin").instrument
    pose = instrument_pose(p.x, p.y, ACCEPTED.nominal_height + p.height, p.yaw)
    assert ACCEPTED.contains(pose)


def test_shipped_scenarios_say_what_the_brief_asked() -> None:
    corner = load_scenario(SCENARIOS / "corner_far_left.toml").instrument
    assert corner.x == pytest.approx(ACCEPTED.x_max)
    assert corner.y == pytest.approx(ACCEPTED.y_tolerance)
    assert corner.yaw == pytest.approx(ACCEPTED.yaw_tolerance)
    assert load_scenario(SCENARIOS / "dark.toml").lighting.preset == "dark"
    assert load_scenario(SCENARIOS / "v5_robot.toml").robot.profile == "v5"
    assert load_scenario(SCENARIOS / "v6_robot.toml").robot.profile == "v6"
    grip = load_scenario(SCENARIOS / "offset_grip.toml").beaters
    assert grip.left.along_mm != 0 and grip[Side.RIGHT].along_mm != 0


def test_a_full_file_is_read_into_every_field(tmp_path: Path) -> None:
    (tmp_path / "inst.toml").write_text((Path(__file__).resolve().parents[1]
                                         / "nao_guide/data/instruments/metallophone.toml").read_text())
    path = tmp_path / "full.toml"
    path.write_text("""
name = "full"
realism = "twin"
seed = 9
description = "everything set"
[instrument]
mode = "visitor"
x = 0.2
y = -0.05
height = 0.01
yaw_deg = -10
file = "inst.toml"
[lighting]
preset = "custom"
direction = [1, 0, -1]
intensity = 2
colour = [1, 0.5, 0.25]
ambient = 0.4
daylight = 0.5
[robot]
profile = "v6"
backlash_deg = 1
noise_deg = 0.5
[robot.offsets_deg]
LShoulderPitch = 2.5
HeadPitch = -1
[beaters.left]
along_mm = 12
around_deg = 3
tilt_deg = -4
[beaters.right]
along_mm = -8
[camera]
noise = 10
blur = 1.5
exposure = 0.5
distortion = "v5"
[scene]
count = 3
seed = 77
""")
    s = load_scenario(path)
    assert (s.name, s.seed, s.description) == ("full", 9, "everything set")
    assert s.instrument == Placement("visitor", 0.2, -0.05, 0.01, -10.0, tmp_path / "inst.toml")
    assert s.instrument.load_instrument().name == "Twelve-bar diatonic metallophone"
    assert s.lighting == Lighting("custom", (1.0, 0.0, -1.0), 2.0, (1.0, 0.5, 0.25), 0.4, 0.5)
    assert s.robot.backlash == pytest.approx(math.radians(1.0))
    assert s.robot.noise == pytest.approx(math.radians(0.5))
    offsets = s.joint_offsets
    assert offsets["LShoulderPitch"] == pytest.approx(math.radians(2.5))
    assert offsets["HeadPitch"] == pytest.approx(math.radians(-1.0))
    assert offsets["RWristYaw"] == pytest.approx(math.radians(PROFILE_OFFSETS_DEG["v6"]["RWristYaw"]))
    assert s.beaters.left == Grip(12.0, 3.0, -4.0)
    assert s.beaters.left.along == pytest.approx(0.012)
    assert s.beaters[Side.RIGHT] == Grip(-8.0, 0.0, 0.0)
    assert (s.camera.noise, s.camera.blur, s.camera.exposure) == (10.0, 1.5, 0.5)
    assert s.camera.calibration == THESIS_CALIBRATIONS["v5"]
    assert (s.scene.count, s.clutter_seed) == (3, 77)


# --- mistakes: file, line, key and the allowed range or choices ------------------------------------------
BAD_FILES = [
    # (text, line of the mistake, key named, words of the fix)
    ('seed = 1\n[lighting]\npreset = "north"\nbrightness = 2\n', 4, "lighting.brightness", "preset"),
    ("[instrument]\nx = 0.16\ny = 0.5\n", 3, "instrument.y", "-0.15 to 0.15"),
    ('[instrument]\nx = "near"\n', 2, "instrument.x", "0.08 to 0.3"),
    ('\n[lighting]\npreset = "disco"\n', 3, "lighting.preset", "north_daylight"),
    ("[robot]\nprofile = \"v5\"\n[robot.offsets_deg]\nLKnee = 1\n", 4, "robot.offsets_deg.LKnee",
     "LShoulderPitch"),
    ("[robot]\noffsets_deg = { LElbowRoll = 45 }\n", 2, "robot.offsets_deg.LElbowRoll", "-10 to 10"),
    ("seed = 3\nmood = \"happy\"\n", 2, "mood", "lighting"),
    ("seed = 1.5\n", 1, "seed", "0 to 4294967295"),
    ("[beaters.right]\ntilt_deg = -31\n", 2, "beaters.right.tilt_deg", "-30 to 30"),
    ("[beaters.middle]\nalong_mm = 1\n", 1, "beaters.middle", "left, right"),
    ("[camera]\nblur = 0.5\nexposure = 0\n", 3, "camera.exposure", "0.2 to 3"),
    ('[camera]\ndistortion = "fisheye"\n', 2, "camera.distortion", "v6"),
    ("[scene]\ncount = 21\n", 2, "scene.count", "0 to 20"),
    ("[lighting]\ndirection = [0, 0, 1]\n", 2, "lighting.direction", "downward"),
    ("[lighting]\ncolour = [1, 1]\n", 2, "lighting.colour", "3 numbers"),
    ('[instrument]\nmode = "thrown"\n', 2, "instrument.mode", "visitor"),
    ('[instrument]\nfile = "nowhere.toml"\n', 2, "instrument.file", "relative to this scenario"),
    ("name = 5\n", 1, "name", "quotes"),
    ("[robot]\nbacklash_deg = 4\n", 2, "robot.backlash_deg", "0 to 3"),
]


@pytest.mark.parametrize(("text", "line", "key", "fix"), BAD_FILES, ids=[b[2] for b in BAD_FILES])
def test_a_bad_file_names_file_line_key_and_fix(tmp_path: Path, text: str, line: int, key: str,
                                                fix: str) -> None:
    path = tmp_path / "museum.toml"
    path.write_text(text)
    with pytest.raises(FileProblem) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:{line}:"), message
    assert f"'{key}'" in message
    assert fix in message
    assert caught.value.line == line


def test_unknown_joint_lists_every_allowed_joint() -> None:
    with pytest.raises(FileProblem) as caught:
        scenario_from_text("[robot.offsets_deg]\nLeftElbow = 1\n", "s.toml")
    assert all(name in str(caught.value) for name in JOINTS)


def test_a_table_that_is_not_a_table() -> None:
    with pytest.raises(FileProblem, match=r"s\.toml:1: 'camera': must be a table"):
        scenario_from_text("camera = 3\n", "s.toml")


def test_broken_toml_names_the_line() -> None:
    with pytest.raises(FileProblem, match=r"s\.toml:2: .*not valid TOML"):
        scenario_from_text("seed = 1\n[lighting\n", "s.toml")


def test_a_missing_file_says_so(tmp_path: Path) -> None:
    with pytest.raises(FileProblem, match="cannot read"):
        load_scenario(tmp_path / "absent.toml")


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.0, 1.0, allow_nan=False))
def test_any_x_is_accepted_exactly_in_its_range(x: float) -> None:
    text = f"[instrument]\nx = {x!r}\n"
    if 0.08 <= x <= 0.30:
        assert scenario_from_text(text).instrument.x == x
    else:
        with pytest.raises(FileProblem, match=re.escape("allowed range: 0.08 to 0.3 m")):
            scenario_from_text(text)


def test_sections_built_in_code_are_checked_too() -> None:
    with pytest.raises(ValueError):
        Placement(x=0.5)
    with pytest.raises(ValueError):
        Lighting(preset="disco")
    with pytest.raises(ValueError):
        Imprecision(offsets_deg={"LKnee": 1.0})
    with pytest.raises(ValueError):
        Grip(along_mm=50)


# --- robot imprecision ---------------------------------------------------------------------------------
def test_v5_and_v6_offsets_differ_and_look_like_real_calibration_errors() -> None:
    v5 = resolve_offsets(Imprecision(profile="v5"), seed=0)
    v6 = resolve_offsets(Imprecision(profile="v6"), seed=0)
    assert set(v5) == set(v6) == set(ARM_JOINT_NAMES)
    assert all(abs(v5[n] - v6[n]) > math.radians(0.5) for n in ARM_JOINT_NAMES)
    for table in (v5, v6):
        magnitudes = [abs(math.degrees(v)) for v in table.values()]
        assert all(0.8 <= m <= 3.0 for m in magnitudes)
        assert any(v > 0 for v in table.values()) and any(v < 0 for v in table.values())


def test_profile_offsets_do_not_depend_on_the_seed() -> None:
    assert resolve_offsets(Imprecision(profile="v5"), 1) == resolve_offsets(Imprecision(profile="v5"), 2)


def test_no_profile_means_a_perfect_robot() -> None:
    imp = Imprecision()
    assert all(v == 0.0 for v in resolve_offsets(imp, 123).values())
    assert imp.backlash == 0.0 and imp.noise == 0.0


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_worn_robot_is_off_by_up_to_4_degrees_with_play_and_scatter_and_its_head_off_too(seed: int) -> None:
    worn = Imprecision(profile="worn")
    offsets = resolve_offsets(worn, seed)
    arm = [abs(math.degrees(offsets[n])) for n in ARM_JOINT_NAMES]
    head = [abs(math.degrees(offsets[n])) for n in HEAD_JOINTS]
    assert max(arm) <= 4.0 and max(head) <= 1.5 and len(head) == 2
    assert worn.backlash == pytest.approx(math.radians(1.2)) and worn.noise == pytest.approx(math.radians(0.4))
    assert Imprecision(profile="worn", backlash_deg=0.3).backlash == pytest.approx(math.radians(0.3))


def test_worn_offsets_reach_past_the_random_profile_s() -> None:
    """Over many robots the worn offsets spread to ±4° where the random profile's stop at ±3°."""
    worn = [abs(math.degrees(v)) for s in range(40) for n, v in resolve_offsets(Imprecision(profile="worn"), s).items()
            if n in ARM_JOINT_NAMES]
    assert 3.5 < max(worn) <= 4.0


def test_profiles_bring_backlash_and_noise_unless_given() -> None:
    assert Imprecision(profile="v5").backlash == pytest.approx(math.radians(PROFILE_BACKLASH_DEG))
    assert Imprecision(profile="v5", noise_deg=0.0).noise == 0.0


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1))
def test_random_offsets_follow_the_seed(a: int, b: int) -> None:
    imp = Imprecision(profile="random")
    first = resolve_offsets(imp, a)
    assert first == resolve_offsets(imp, a)
    assert set(first) == set(ARM_JOINT_NAMES)
    assert all(abs(v) <= math.radians(RANDOM_OFFSET_LIMIT_DEG) for v in first.values())
    if a != b:
        assert first != resolve_offsets(imp, b)


def test_random_offsets_spread_over_their_range() -> None:
    values = [math.degrees(v) for seed in range(50)
              for v in resolve_offsets(Imprecision(profile="random"), seed).values()]
    assert min(values) < -2.5 and max(values) > 2.5


def test_per_joint_offsets_override_the_profile() -> None:
    imp = Imprecision(profile="v5", offsets_deg={"LElbowRoll": 0.0, "HeadYaw": 2.0})
    offsets = resolve_offsets(imp, 0)
    assert offsets["LElbowRoll"] == 0.0
    assert offsets["HeadYaw"] == pytest.approx(math.radians(2.0))
    assert offsets["RElbowRoll"] == pytest.approx(math.radians(PROFILE_OFFSETS_DEG["v5"]["RElbowRoll"]))


def test_scenarios_are_hashable_and_frozen() -> None:
    s = scenario_from_text("[robot.offsets_deg]\nLWristYaw = 1\n")
    hash(s)
    with pytest.raises(AttributeError):
        s.seed = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.robot.offsets_deg["LWristYaw"] = 2.0  # type: ignore[index]


# --- lighting ------------------------------------------------------------------------------------------
def test_every_preset_resolves_to_its_own_setup() -> None:
    setups = {p: resolve_lighting(Lighting(preset=p)) for p in LIGHT_PRESETS}
    assert len(set(setups.values())) == len(LIGHT_PRESETS)
    for setup in setups.values():
        assert 1 <= len(setup.lights) <= MAX_LIGHTS
        for light in setup.lights:
            assert math.hypot(*light.direction) == pytest.approx(1.0)
            assert light.direction[2] < 0


def test_presets_light_from_their_own_side() -> None:
    def key(preset: str) -> tuple[float, float, float]:
        return resolve_lighting(Lighting(preset=preset)).lights[0].direction

    assert key("overhead") == (0.0, 0.0, -1.0)
    assert key("north")[0] < 0 and key("south")[0] > 0  # a lamp in front shines back toward the robot
    assert key("west")[1] < 0 and key("east")[1] > 0     # a lamp on the left (west, +y) shines to the right


def test_daylight_adds_a_cool_window_light_and_more_ambient() -> None:
    for side in ("overhead", "north", "south", "east", "west"):
        lamp = resolve_lighting(Lighting(preset=side))
        day = resolve_lighting(Lighting(preset=f"{side}_daylight"))
        assert len(day.lights) == len(lamp.lights) + 1
        window = day.lights[-1]
        assert window.diffuse[2] > window.diffuse[0]  # bluish
        assert window.direction[1] < 0  # from the robot's left
        assert sum(day.ambient) > sum(lamp.ambient)


def test_dark_is_dark() -> None:
    dark = resolve_lighting(Lighting(preset="dark"))
    overhead = resolve_lighting(Lighting(preset="overhead"))
    assert len(dark.lights) == 1
    assert max(dark.ambient) < 0.1
    assert sum(dark.lights[0].diffuse) < 0.3 * sum(overhead.lights[0].diffuse)


def test_free_parameters_override_the_preset() -> None:
    base = resolve_lighting(Lighting(preset="north"))
    custom = resolve_lighting(Lighting(preset="north", direction=(0.0, 0.0, -2.0), intensity=2.0,
                                       colour=(1.0, 0.0, 0.0), ambient=0.5, daylight=1.0))
    assert custom.lights[0].direction == (0.0, 0.0, -1.0)
    assert custom.lights[0].diffuse == (2.0, 0.0, 0.0)
    assert custom.ambient[0] == pytest.approx(0.5 * (0.5 + 0.5 * 0.80))
    assert len(custom.lights) == len(base.lights) + 1
    assert resolve_lighting(Lighting(intensity=0.0)).lights == ()


# --- the rest ------------------------------------------------------------------------------------------
def test_with_overrides_replaces_fields_and_sections() -> None:
    s = with_overrides(default_scenario("twin"), seed=4, lighting__preset="dark", beaters__left=Grip(along_mm=10))
    assert s.seed == 4 and s.clutter_seed == 4
    assert s.lighting.preset == "dark"
    assert s.beaters.left.along_mm == 10 and s.beaters.right == Grip()
    assert default_scenario("twin").lighting.preset == "overhead"


def test_beaters_index_by_side() -> None:
    s = scenario_from_text("[beaters.left]\naround_deg = 7\n")
    assert [s.beaters[side].around_deg for side in SIDES] == [7.0, 0.0]
    assert s.beaters["left"].around == pytest.approx(math.radians(7.0))
