"""The thesis' servo (core/servo/thesis.py) as a pure state machine in an ideal world (a synthetic arm whose
offsets are known, heads seen exactly), the performer's option for it, and bench play's report of it (one
trial of four notes in the simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nao_guide.bench.play import Conditions, run_trials, summarize
from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import apply, inverse
from nao_guide.core.music.songs import parse_song
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import N_JOINTS, N_PARAMS, ArmEstimate, ArmStatus, ServoResult, ServoStep, corrected_targets
from nao_guide.core.servo.thesis import DEFAULT_THESIS_SERVO, ThesisServo, thesis_estimate
from nao_guide.core.vision.beater import HeadSighting, NotSeen, sphere_features
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.performer import PlayConfig

CAMERA = T_torso_camera()
CALIBRATION = nominal_calibration()
LOOKS_AT_MOST = 60
"""A run that has not ended after this many looks is a servo that never stops."""
ALONG_THE_STICK = 1
"""Index of the stick's direction in a head offset (x along the forearm, y along the stick, z across)."""


def see(real: ArmEstimate, q: np.ndarray) -> HeadSighting:
    """The real head of command q, seen exactly."""
    head = real.head(q)
    features = sphere_features(apply(inverse(CAMERA), head), CALIBRATION)
    return HeadSighting(real.side, True, features[:2], features[:2], features[2], apply(inverse(CAMERA), head),
                        head, features)


def run(servo: ThesisServo, world: dict[Side, ArmEstimate], visible: bool = True
        ) -> tuple[ServoResult, list[ServoStep]]:
    steps: list[ServoStep] = []
    step = servo.first()
    while isinstance(step, ServoStep):
        steps.append(step)
        assert len(steps) < LOOKS_AT_MOST, "the servo must finish"
        sightings = {s: see(world[s], c.q) if visible else
                     HeadSighting(s, False, np.zeros(2), reason=NotSeen.NO_CIRCLE, message="no circle")
                     for s, c in step.commands.items()}
        step = servo.update(step, CAMERA, sightings)
    return step, steps


def image_error(real: ArmEstimate, q: np.ndarray, wanted: np.ndarray) -> float:
    seen = sphere_features(apply(inverse(CAMERA), real.head(q)), CALIBRATION)
    goal = sphere_features(apply(inverse(CAMERA), wanted), CALIBRATION)
    return float(np.hypot(*(seen[:2] - goal[:2])))


def test_small_offsets_converge_height_first_then_sideways(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A robot whose shoulders sit 3 degrees off and whose beaters are 4-5 mm off sideways: the height is
    fixed first in 1 degree steps, then the side in 1 mm steps, and the head ends within the threshold of
    the projected target; the correction found is the truth, to within one threshold."""
    world = {Side.LEFT: thesis_estimate(Side.LEFT, math.radians(3.0), 0.005),
             Side.RIGHT: thesis_estimate(Side.RIGHT, math.radians(-3.0), -0.004)}
    servo = ThesisServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, world)
    assert result.ok, result.messages
    for side in SIDES:
        report = result.reports[side]
        assert report.status is ArmStatus.OK
        assert report.iterations <= 10
        arm = servo.arms[side]
        axes = [axis.value for axis, _ in arm.moves]
        assert axes == sorted(axes), "height (pitch) steps all come before the sideways ones"
        assert arm.pitch == pytest.approx(world[side].pitch, abs=1e-9)  # 3 whole steps, each exactly 1 degree
        assert abs(arm.sideways - world[side].sideways) < 0.0025  # within the threshold (about 2.3 mm)
        last = [step.commands[side] for step in steps if side in step.commands][-1]
        assert image_error(world[side], last.q, last.wanted_head) <= DEFAULT_THESIS_SERVO.tolerance_px


def test_the_correction_holds_for_the_other_bars_when_the_error_is_what_it_fixes(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """The estimate targets every bar: where the robot's only errors are a shoulder-pitch offset and a
    sideways shift (what the thesis' servo corrects), its bars' real heads land within a few millimetres."""
    T = ACCEPTED.nominal_pose()
    world = {s: thesis_estimate(s, math.radians(2.0), 0.003 * s.sign) for s in SIDES}
    servo = ThesisServo(T, instrument, CALIBRATION, table)
    result, _ = run(servo, world)
    assert result.ok
    for target in corrected_targets(T, instrument, result.estimates, table):
        for side in target.sides:
            miss = float(np.linalg.norm(world[side].head(target.q(side)) - target.hover))
            assert miss < 0.004, f"bar {target.index} ({side.value}): {miss * 1000:.1f} mm"


def test_a_large_sideways_offset_runs_into_the_look_limit(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A head 45 mm off sideways needs 45 looks of 1 mm: the servo gives up at its limit (not settled,
    the estimate still used), having moved 1 mm per look in the right direction and none in height."""
    world = {s: thesis_estimate(s, 0.0, 0.045 * s.sign) for s in SIDES}
    servo = ThesisServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, _ = run(servo, world)
    limit = DEFAULT_THESIS_SERVO.max_looks
    for side in SIDES:
        report = result.reports[side]
        assert report.status is ArmStatus.NOT_CONVERGED
        assert report.iterations == limit
        assert report.message is not None and report.message.kind == "not_settled"
        assert report.error_px > DEFAULT_THESIS_SERVO.tolerance_px
        assert servo.arms[side].pitch == 0.0
        assert servo.arms[side].sideways * side.sign == pytest.approx(limit * DEFAULT_THESIS_SERVO.sideways_step)


def test_a_grip_offset_along_the_stick_is_closed_in_the_image_but_not_in_depth(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """The thesis assumes the depth right: a head 12 mm out along the stick is brought within the threshold
    in the image, but the real head stays more than 5 mm off the hover point in 3-D (along the line of
    sight, which the 1 degree and 1 mm steps do not measure)."""
    theta = np.zeros(N_PARAMS)
    theta[N_JOINTS + ALONG_THE_STICK] = 0.012
    world = {s: ArmEstimate(s, theta.copy()) for s in SIDES}
    servo = ThesisServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, world)
    assert result.ok, result.messages
    for side in SIDES:
        last = [step.commands[side] for step in steps if side in step.commands][-1]
        assert image_error(world[side], last.q, last.wanted_head) <= DEFAULT_THESIS_SERVO.tolerance_px
        miss = float(np.linalg.norm(world[side].head(last.q) - last.wanted_head))
        assert miss > 0.005, f"{side.value}: {miss * 1000:.1f} mm"


def test_a_head_never_found_is_reported_not_seen(table, instrument) -> None:  # type: ignore[no-untyped-def]
    servo = ThesisServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, {s: thesis_estimate(s) for s in SIDES}, visible=False)
    assert len(steps) == DEFAULT_THESIS_SERVO.max_misses
    assert all(r.status is ArmStatus.NOT_SEEN for r in result.reports.values())
    assert not result.ok


def test_the_performer_option_defaults_to_ours_and_refuses_others() -> None:
    assert PlayConfig().servo_method == "ours"
    assert PlayConfig(servo_method="thesis").servo_method == "thesis"
    with pytest.raises(ValueError, match="servo method"):
        PlayConfig(servo_method="bogus")  # type: ignore[arg-type]


FOUR_NOTES = parse_song("X:1\nT:Four notes\nM:4/4\nL:1/4\nQ:1/4=120\nK:C\nE G c e |]\n", "<four notes>")


def test_bench_play_reports_the_thesis_servo_beside_ours() -> None:
    """One trial of four notes: the JSON keeps its keys and adds the thesis' servo's correct rate, by
    profile, and its looks per arm."""
    conditions = Conditions(profiles=("v6",), max_grip_mm=5.0, realism="twin")
    kept: list[int] = []
    trials = run_trials(1, 0, conditions, lambda _m: None, pieces=[FOUR_NOTES],
                        after_trial=lambda done: kept.append(len(done)))
    assert kept == [1]  # a long run's figures are kept after every trial
    summary = summarize(trials, None, conditions, 0, 0.0)
    for key in ("correct_rate", "servo_iterations", "without_servo", "without_servo_grip_right", "by_profile"):
        assert key in summary
    thesis = summary["thesis_servo"]
    assert thesis is not None and thesis["notes"] == 4
    assert 0.0 <= thesis["correct_rate"] <= 1.0
    assert set(thesis["by_profile"]) == {"v6"}
    assert 1 <= thesis["servo_iterations"]["median"] <= thesis["servo_iterations"]["max"]
    assert thesis["servo_iterations"]["max"] <= DEFAULT_THESIS_SERVO.max_looks
    for trial in trials:  # as with --no-thesis-servo
        trial.thesis_servo = {}
    assert summarize(trials, None, conditions, 0, 0.0)["thesis_servo"] is None
