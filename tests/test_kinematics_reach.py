"""Reach table (cache behaviour, lookups), bar targets over the accepted region, the strike, the servo model."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from nao_guide.bench.ik import run_ik_benchmark
from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply, instrument_pose
from nao_guide.core.instrument import load_instrument
from nao_guide.core.kinematics import (
    DEFAULT_STRIKE,
    NO_CORRECTION,
    WRIST_YAW,
    ArmModel,
    BarTarget,
    BarUnreachable,
    Correction,
    ReachSpec,
    ReachTable,
    Strike,
    StrikeConfig,
    StrikeError,
    arm_model,
    bar_targets,
    default_cache_dir,
    default_side,
    head_position,
    load_reach_table,
    merge_strikes,
    plan_strike,
    solve_ik,
    table_key,
    unplayable,
)
from nao_guide.core.kinematics.servo_model import ServoModel, identify_servo
from nao_guide.core.kinematics.strike import MAX_FOLLOW_THROUGH
from nao_guide.core.kinematics.trajectory import plan
from nao_guide.core.nao_model import Side
from nao_guide.core.placement import ACCEPTED

COARSE = ReachSpec(spacing=0.02)
"""A table fast enough to build in a test (the shipped one uses 5 mm)."""
IK_TOLERANCE = 1e-4


@pytest.fixture(scope="module")
def table_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def table(table_dir: Path) -> ReachTable:
    return load_reach_table(spec=COARSE, cache_dir=table_dir)


def accepted_poses() -> list[np.ndarray]:
    """The region's eight corners at its lowest, nominal and highest height, plus its centre."""
    poses = [ACCEPTED.nominal_pose()]
    for dz in (-ACCEPTED.height_tolerance, 0.0, ACCEPTED.height_tolerance):
        for T in ACCEPTED.corners():
            T = T.copy()
            T[2, 3] += dz
            poses.append(T)
    return poses


# --- the reach table -------------------------------------------------------------------------------------
def test_table_is_cached_and_read_back(table: ReachTable, table_dir: Path) -> None:
    assert table.built and table.path is not None and table.path.parent == table_dir
    again = load_reach_table(spec=COARSE, cache_dir=table_dir)
    assert not again.built and again.key == table.key
    for side in Side:
        assert np.array_equal(again.arms[side].q, table.arms[side].q)
        assert np.array_equal(again.arms[side].reachable, table.arms[side].reachable)


def test_table_is_rebuilt_when_the_instrument_changes(tmp_path: Path, table: ReachTable) -> None:
    source = load_instrument().source.read_text(encoding="utf-8")
    changed = tmp_path / "higher_hover.toml"
    changed.write_text(source.replace("hover_height = 0.020", "hover_height = 0.025"), encoding="utf-8")
    other = load_instrument(changed)
    assert other.hover_height == pytest.approx(0.025)
    key = table_key(other, ACCEPTED, COARSE)
    assert key != table.key
    seen: list[tuple[int, int]] = []
    rebuilt = load_reach_table(other, spec=COARSE, cache_dir=tmp_path / "cache",
                               progress=lambda done, total: seen.append((done, total)))
    assert rebuilt.built and rebuilt.key == key
    assert seen and seen[-1][0] == seen[-1][1]
    assert all(a[0] <= b[0] for a, b in itertools.pairwise(seen))


def test_table_is_rebuilt_when_the_model_or_the_settings_change(
    monkeypatch: pytest.MonkeyPatch, table: ReachTable
) -> None:
    instrument = load_instrument()
    assert table_key(instrument, ACCEPTED, COARSE) == table.key
    assert table_key(instrument, ACCEPTED, dataclasses.replace(COARSE, margin=0.02)) != table.key
    assert table_key(instrument, dataclasses.replace(ACCEPTED, x_max=0.22), COARSE) != table.key
    monkeypatch.setattr(nm, "BEATER_LENGTH", nm.BEATER_LENGTH + 0.01)
    assert table_key(instrument, ACCEPTED, COARSE) != table.key


def test_a_damaged_cache_file_is_rebuilt(tmp_path: Path, table: ReachTable) -> None:
    assert table.path is not None
    broken = tmp_path / table.path.name
    broken.write_bytes(b"not a table")
    fresh = load_reach_table(spec=COARSE, cache_dir=tmp_path)
    assert fresh.built and fresh.key == table.key


def test_cache_folder_is_the_users_not_the_package(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / "nao-guide"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "nao-guide"
    package = Path(nm.__file__).resolve().parents[1]
    assert package not in default_cache_dir().resolve().parents


def test_the_two_arms_tables_mirror_each_other(table: ReachTable) -> None:
    left, right = table.arms[Side.LEFT], table.arms[Side.RIGHT]
    assert np.array_equal(left.reachable[:, ::-1], right.reachable)
    both = right.reachable
    mirrored = left.q[:, ::-1] * np.array([1, -1, -1, -1, -1])
    assert np.allclose(mirrored[both], right.q[both], atol=1e-9)


def test_table_lookups_are_close_and_solves_exact(table: ReachTable) -> None:
    instrument = load_instrument()
    for T in accepted_poses():
        for bar in instrument.bars:
            side = default_side(bar.index, len(instrument.bars))
            target = apply(T, instrument.hover_point(bar.index))
            seed = table.lookup(side, target)
            assert seed is not None
            assert np.linalg.norm(head_position(side, seed) - target) < 0.02
            solution = table.solve(side, target)
            arm = arm_model(side)
            assert np.all(solution.q >= arm.lower) and np.all(solution.q <= arm.upper)
            assert np.linalg.norm(head_position(side, solution.q) - target) <= IK_TOLERANCE


def test_table_applies_the_correction(table: ReachTable) -> None:
    target = apply(ACCEPTED.nominal_pose(), load_instrument().hover_point(2))
    correction = Correction(np.array([0.03, -0.02, 0.05, 0.02, -0.04]), np.array([0.004, -0.006, 0.003]))
    solution = table.solve(Side.LEFT, target, correction=correction)
    assert np.linalg.norm(head_position(Side.LEFT, solution.q, correction) - target) <= IK_TOLERANCE
    plain = table.solve(Side.LEFT, target)
    assert np.linalg.norm(head_position(Side.LEFT, plain.q, correction) - target) > 0.003


# --- bar targets ---------------------------------------------------------------------------------------
def test_every_bar_is_playable_over_the_accepted_region(table: ReachTable) -> None:
    instrument = load_instrument()
    n = len(instrument.bars)
    for T in accepted_poses():
        targets = bar_targets(T, instrument, table=table)
        assert not unplayable(targets)
        for t in targets:
            assert t.side is default_side(t.index, n)
            assert (t.side is Side.LEFT) == (t.index < 6)
            assert np.allclose(t.hover, apply(T, instrument.hover_point(t.index)))
            assert np.linalg.norm(head_position(t.side, t.q()) - t.hover) <= IK_TOLERANCE
            for side in t.sides:
                assert np.linalg.norm(head_position(side, t.q(side)) - t.hover) <= IK_TOLERANCE


def test_neighbouring_bars_get_neighbouring_postures(table: ReachTable) -> None:
    """Moving from one bar to the next is a small motion, not a swing through another posture branch."""
    targets = bar_targets(ACCEPTED.nominal_pose(), table=table)
    for a, b in itertools.pairwise(targets):
        if a.side is b.side:
            assert np.max(np.abs(a.q() - b.q())) < 0.6


def test_bars_out_of_reach_say_why() -> None:
    far = instrument_pose(0.6, 0.0, ACCEPTED.nominal_height, 0.0)
    targets = bar_targets(far)
    assert len(unplayable(targets)) == len(targets)
    with pytest.raises(BarUnreachable, match=r"bar 1 \(C5\).*left arm.*cannot reach.*right arm"):
        _ = targets[0].side


def test_either_arm_where_both_reach(table: ReachTable) -> None:
    """Bars near the middle can be played by either arm; the default arm comes first."""
    targets = bar_targets(ACCEPTED.nominal_pose(), table=table)
    both = [t for t in targets if len(t.sides) == 2]
    assert both, "no bar that both arms reach at the nominal placement"
    for t in both:
        assert t.sides[0] is t.default_side
        assert 3 <= t.index <= 8


# --- the strike ---------------------------------------------------------------------------------------
def _head_heights(side: Side, angles: np.ndarray, surface: np.ndarray, normal: np.ndarray,
                  correction: Correction = NO_CORRECTION) -> np.ndarray:
    """Height of the lowest point of the head above the bar's top for each row of joint angles."""
    return np.array([normal @ (head_position(side, q, correction) - surface) for q in angles]) \
        - nm.BEATER_HEAD_RADIUS


def _check_strike(strike: Strike, target: BarTarget, correction: Correction = NO_CORRECTION) -> None:
    side = strike.side
    arm = arm_model(side)
    assert np.all(np.diff(strike.times) > 0) and strike.times[0] > 0
    assert np.all(strike.angles >= arm.lower) and np.all(strike.angles <= arm.upper)
    moved = np.abs(strike.angles - strike.hover).max(axis=0)
    assert np.all(moved[np.arange(5) != WRIST_YAW] == 0.0), "only WristYaw may move"
    assert np.array_equal(strike.angles[-1], strike.hover)
    # The robot's own interpolation of the keys (core.trajectory) keeps every joint under its top speed
    # without stretching any segment, so the predicted contact time holds.
    trajectory = plan(strike.joint_names, strike.hover, strike.times, strike.angles)
    assert trajectory.duration == pytest.approx(strike.duration, abs=1e-9)
    assert trajectory.max_speed_ratio() <= 1.0
    fine = np.array([trajectory.sample(t) for t in np.linspace(0, trajectory.duration, 400)])
    assert np.all(fine >= arm.lower - 1e-12) and np.all(fine <= arm.upper + 1e-12)
    heights = _head_heights(side, fine, target.surface, target.normal, correction)
    assert heights.min() >= -DEFAULT_STRIKE.follow_through - 1e-9, "the command aims deeper than it may"
    assert heights.min() <= -target.give + 1e-9, "the command does not press the bar in by its give"
    assert strike.depth <= DEFAULT_STRIKE.follow_through + 1e-9
    assert 0.0 < strike.contact_time < strike.duration
    assert strike.contact_speed > 0.0


def test_strikes_respect_limits_speeds_and_give(table: ReachTable) -> None:
    for T in accepted_poses()[::3]:
        for target in bar_targets(T, table=table):
            for side in target.sides:
                _check_strike(target.strike(side), target)


def test_strike_with_a_correction_is_planned_for_the_real_arm(table: ReachTable) -> None:
    correction = Correction(np.array([0.02, 0.03, -0.04, 0.01, 0.06]), np.array([0.003, 0.002, -0.004]))
    targets = bar_targets(ACCEPTED.nominal_pose(), table=table, corrections={Side.RIGHT: correction})
    for target in targets[6:]:
        assert np.linalg.norm(head_position(Side.RIGHT, target.q(), correction) - target.hover) <= IK_TOLERANCE
        _check_strike(target.strike(), target, correction)


def test_strike_with_a_wind_up_lifts_first() -> None:
    instrument = load_instrument()
    T = ACCEPTED.nominal_pose()
    target = bar_targets(T, instrument)[3]
    lifted = plan_strike(target.side, target.q(), target.surface, target.normal, target.give,
                         config=StrikeConfig(lift=0.02))
    _check_strike(lifted, target)
    heights = _head_heights(target.side, lifted.angles, target.surface, target.normal)
    assert heights.max() == pytest.approx(instrument.hover_height - nm.BEATER_HEAD_RADIUS + 0.02, abs=1e-3)
    assert lifted.contact_time > target.strike().contact_time


def test_a_posture_that_cannot_flick_down_is_refused() -> None:
    """Forearm pointing straight down: WristYaw only swings the head sideways."""
    side = Side.LEFT
    q = np.array([math.pi / 2, 0.0, 0.0, -0.035, 0.0])
    pose = arm_model(side).pose(q)
    surface = pose.head - np.array([0.0, 0.0, 0.02])
    with pytest.raises(StrikeError, match="off vertical"):
        plan_strike(side, q, surface, np.array([0.0, 0.0, 1.0]), 0.0015)


def test_strike_config_refuses_aiming_deeper_than_the_strike_allows() -> None:
    with pytest.raises(ValueError, match="at most"):
        StrikeConfig(follow_through=MAX_FOLLOW_THROUGH + 0.001)


def test_a_strike_aims_through_the_bar_and_meets_it_on_the_way() -> None:
    """The command aims `follow_through` below the bar's top, so the head meets the bar before the flick's
    end, fast: a head waiting 2 mm higher than the plan believes still reaches the bar."""
    target = bar_targets(ACCEPTED.nominal_pose())[5]
    strike = target.strike()
    assert strike.depth == pytest.approx(DEFAULT_STRIKE.follow_through, abs=1e-6)
    shallow = plan_strike(target.side, target.q(), target.surface, target.normal, target.give,
                          config=StrikeConfig(follow_through=target.give))
    assert strike.contact_speed > shallow.contact_speed
    high = target.surface + 0.002 * target.normal
    heights = _head_heights(target.side, strike.angles, high, target.normal)
    assert heights.min() < -target.give


def test_a_flick_that_cannot_go_as_deep_goes_as_deep_as_it_can() -> None:
    """Where WristYaw's range stops the flick short of `follow_through`, the strike aims as deep as the range
    allows, as long as that presses the bar by its give; shallower than the give it is refused."""
    target = bar_targets(ACCEPTED.nominal_pose())[5]
    q = target.q()
    strike = target.strike()
    yaw = strike.angles[:, WRIST_YAW]
    heights = _head_heights(target.side, strike.angles, target.surface, target.normal)
    deepest = int(np.argmin(heights))
    down = np.sign(yaw[deepest] - q[WRIST_YAW])
    path = np.arange(deepest + 1)  # the downstroke: heights fall as the wrist turns

    def limited_at(depth: float) -> ArmModel:
        """The arm with WristYaw's limit where the downstroke's head is `depth` below the bar's top."""
        stop = float(np.interp(-depth, heights[path][::-1], yaw[path][::-1]))
        arm = ArmModel(target.side)
        if down < 0:
            arm.lower[WRIST_YAW] = stop - DEFAULT_STRIKE.limit_margin
        else:
            arm.upper[WRIST_YAW] = stop + DEFAULT_STRIKE.limit_margin
        return arm

    part = 0.5 * (target.give + DEFAULT_STRIKE.follow_through)
    short = plan_strike(target.side, q, target.surface, target.normal, target.give, arm=limited_at(part))
    assert short.depth == pytest.approx(part, abs=2e-4)
    with pytest.raises(StrikeError, match="range"):
        plan_strike(target.side, q, target.surface, target.normal, target.give,
                    arm=limited_at(0.5 * target.give))


# --- the servo model -------------------------------------------------------------------------------
def test_identify_servo_recovers_a_known_servo() -> None:
    true = ServoModel(frequency=90.0, damping=1.1, delay=0.004)
    t = np.linspace(0.0, 0.2, 401)
    command = np.clip((t - 0.01) / 0.01, 0.0, 1.0) * 0.15
    measured = true.respond(t, command)
    found = identify_servo(t, command, measured)
    assert found.frequency == pytest.approx(true.frequency, rel=0.03)
    assert found.damping == pytest.approx(true.damping, rel=0.03)
    assert found.delay == pytest.approx(true.delay, abs=0.001)


def test_a_slower_servo_means_a_later_contact() -> None:
    target = bar_targets(ACCEPTED.nominal_pose())[8]
    timings = []
    for frequency in (300.0, 100.0, 50.0):
        config = StrikeConfig(servo=ServoModel(frequency, 1.0))
        strike = plan_strike(target.side, target.q(), target.surface, target.normal, target.give, config=config)
        _check_strike(strike, target)
        timings.append(strike.contact_time)
    assert timings[0] < timings[1] < timings[2]


# --- the benchmark ------------------------------------------------------------------------------------
def test_bench_reports_the_keys_the_issue_names(table_dir: Path) -> None:
    result = run_ik_benchmark(placements=2, seed=7, cache_dir=table_dir, spec=COARSE)
    assert result["targets"] == 24
    assert result["reached_rate"] == 1.0
    error = result["position_error_mm"]
    assert isinstance(error, dict) and error["max"] is not None and error["max"] <= 0.1
    for key in ("solve_ms", "lookup_ms"):
        figures = result[key]
        assert isinstance(figures, dict) and figures["median"] is not None and figures["median"] > 0


def test_solve_ik_from_the_table_matches_a_cold_solve(table: ReachTable) -> None:
    target = apply(ACCEPTED.nominal_pose(), load_instrument().hover_point(9))
    warm = table.solve(Side.RIGHT, target)
    cold = solve_ik(Side.RIGHT, target)
    assert np.allclose(warm.q, cold.q, atol=1e-3)


def test_merge_strikes_puts_each_arm_in_its_own_columns() -> None:
    targets = bar_targets(ACCEPTED.nominal_pose())
    a, b = targets[1].strike(), targets[10].strike()
    names, times, angles = merge_strikes([(a, 0.0), (b, 0.03)])
    assert names == a.joint_names + b.joint_names
    assert np.all(np.diff(times) > 0) and times[0] > 0
    assert times[-1] == pytest.approx(max(a.duration, 0.03 + b.duration))
    assert np.allclose(angles[:, :5], a.at(times))
    assert np.allclose(angles[:, 5:], b.at(times - 0.03))
    assert np.allclose(angles[times < 0.03, 5:], b.hover)
    with pytest.raises(ValueError, match="one strike per arm"):
        merge_strikes([(a, 0.0), (targets[2].strike(), 0.2)])
