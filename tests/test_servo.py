"""The visual servo as a pure state machine, driven by a synthetic arm whose offsets are known, and the
grip and visibility verdicts. (The servo against the simulated NAO is in test_performer.py.)"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from nao_guide.core.camera import T_torso_camera
from nao_guide.core.frames import apply, inverse
from nao_guide.core.kinematics import arm_model
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED
from nao_guide.core.servo import (
    ArmEstimate,
    ArmStatus,
    Observation,
    ServoMessage,
    ServoResult,
    ServoStep,
    VisualServo,
    corrected_targets,
    fit,
    plausible,
    playable_bars,
    raised,
    servo_bars,
    step_toward,
)
from nao_guide.core.vision.beater import HeadSighting, NotSeen, sphere_features
from nao_guide.core.vision.calibration import nominal_calibration
from nao_guide.prompts import servo_words

CAMERA = T_torso_camera()
CALIBRATION = nominal_calibration()


def truth(side: Side, joints_deg: tuple[float, ...], head_mm: tuple[float, float, float]) -> ArmEstimate:
    """A 'real arm': joint calibration offsets and a beater head off in the hand."""
    return ArmEstimate(side, np.concatenate([np.radians(joints_deg), np.array(head_mm) / 1000.0]))


TRUE_ARMS = {
    Side.LEFT: truth(Side.LEFT, (2.1, -1.2, 1.6, -2.4, 0.9), (3.0, 18.0, -6.0)),
    Side.RIGHT: truth(Side.RIGHT, (-1.8, 1.4, -0.8, 2.7, -1.1), (-2.0, -15.0, 9.0)),
}


def see(real: ArmEstimate, q: np.ndarray, rng: np.random.Generator | None = None,
        pixel_noise: float = 0.0, motor_noise: float = 0.0) -> HeadSighting:
    """What the camera reports of the real head for the command q (optionally noisy)."""
    head = real.head(q)
    if rng is not None and motor_noise:
        head = head + rng.normal(0.0, motor_noise, 3)
    features = sphere_features(apply(inverse(CAMERA), head), CALIBRATION)
    if rng is not None and pixel_noise:
        features = features + rng.normal(0.0, pixel_noise, 3)
    return HeadSighting(real.side, True, features[:2], features[:2], features[2],
                        apply(inverse(CAMERA), head), head, features, 0.9, 0.2)


def run(servo: VisualServo, world: dict[Side, ArmEstimate], rng: np.random.Generator | None = None,
        visible: set[Side] | None = None, in_view: Callable[[Side, ServoStep], bool] | None = None,
        **noise: float) -> tuple[ServoResult, list[ServoStep]]:
    steps: list[ServoStep] = []
    step = servo.first()
    while isinstance(step, ServoStep):
        steps.append(step)
        assert len(steps) < 40, "the servo must finish"
        sightings = {s: (see(world[s], c.q, rng, **noise)
                         if (visible is None or s in visible) and (in_view is None or in_view(s, step)) else
                         HeadSighting(s, False, np.zeros(2), reason=NotSeen.NO_CIRCLE, message="nothing there"))
                     for s, c in step.commands.items()}
        step = servo.update(step, CAMERA, sightings)
    return step, steps


def test_the_servo_points_are_the_e_bars_and_each_arm_plays_its_half(instrument) -> None:  # type: ignore[no-untyped-def]
    assert servo_bars(instrument) == {Side.LEFT: 2, Side.RIGHT: 9}
    assert [instrument.bars[b].note for b in servo_bars(instrument).values()] == ["E5", "E6"]
    assert playable_bars(Side.LEFT, 12) == [0, 1, 2, 3, 4, 5]
    assert playable_bars(Side.RIGHT, 12, beyond_middle=1) == [5, 6, 7, 8, 9, 10, 11]


def test_fit_predicts_the_real_head_at_postures_it_has_not_seen() -> None:
    """Looks at three postures pin the arm down well enough to predict a fourth (no noise)."""
    side = Side.LEFT
    real = TRUE_ARMS[side]
    arm = arm_model(side)
    rng = np.random.default_rng(4)
    base = np.array([1.245, 0.565, -1.843, -1.063, 1.257])
    postures = [base + rng.normal(0, 0.12, 5) for _ in range(4)]
    estimate = ArmEstimate(side)
    for q in postures[:3]:
        s = see(real, q)
        assert s.features is not None
        estimate = ArmEstimate(side, estimate.theta, None, (*estimate.observations,
                                                            Observation(q, CAMERA, s.features, 2, "servo")))
        estimate = fit(estimate, CALIBRATION)
    for q in postures:
        assert arm.within_limits(np.clip(q, arm.lower, arm.upper))
        assert np.linalg.norm(estimate.head(q) - real.head(q)) < 0.002


def test_raising_and_stepping_keep_the_posture_and_go_where_asked() -> None:
    real = TRUE_ARMS[Side.RIGHT]
    q = np.array([1.245, -0.565, 1.843, 1.063, -1.257])
    up = raised(real, q, 0.03)
    assert real.head(up)[2] - real.head(q)[2] == pytest.approx(0.03, abs=1e-5)
    assert np.allclose(up[1:], q[1:])  # only ShoulderPitch turned
    target = real.head(q) + np.array([0.004, -0.006, 0.003])
    moved = step_toward(real, q, target)
    assert np.linalg.norm(real.head(moved) - target) < 1e-5
    assert np.max(np.abs(moved - q)) < 0.1


def test_servo_converges_in_a_few_looks_and_its_correction_holds_for_every_bar(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """Joint offsets of a v5-like robot and beaters held 15-18 mm off: with realistic noise (pixels and
    the motors' scatter), both arms converge in at most three looks at the E bars, and the corrected
    targets put the real head within 3 mm of every bar's hover point."""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    result, steps = run(servo, TRUE_ARMS, np.random.default_rng(7), pixel_noise=0.2, motor_noise=0.0006)
    assert result.ok, result.messages
    for side in SIDES:
        assert result.reports[side].status is ArmStatus.OK
        assert result.reports[side].iterations <= 3
    assert any(s.phase == "survey" for s in steps)
    assert steps[0].commands[Side.LEFT].wanted_head[2] > T[2, 3] + instrument.hover_height + 0.02  # first from above
    targets = corrected_targets(T, instrument, result.estimates, table)
    for target in targets:
        for side in target.sides:
            if target.index not in playable_bars(side, len(targets)):
                continue
            miss = np.linalg.norm(TRUE_ARMS[side].head(target.q(side)) - target.hover)
            assert miss < 0.003, f"bar {target.index} ({side.value}): {miss * 1000:.1f} mm"


def test_servo_without_correction_is_far_off(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """The same arms without servoing miss the hover points by centimetres: what the servo corrects."""
    T = ACCEPTED.nominal_pose()
    targets = corrected_targets(T, instrument, dict.fromkeys(SIDES), table)
    misses = [np.linalg.norm(TRUE_ARMS[s].head(t.q(s)) - t.hover) for t in targets for s in t.sides]
    assert np.median(misses) > 0.01


def test_a_worn_robot_holding_its_beaters_within_the_limits_is_not_asked_to_regrip(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """Offsets of 4° a joint, a beater slid 25 mm and its head swung 27 mm each way by 10° of turn and tilt:
    within what the robot must play with (issue 13), so it servoes instead of asking for the beater again."""
    world = {Side.LEFT: truth(Side.LEFT, (4.0, -4.0, 4.0, -4.0, 4.0), (27.0, 25.0, -27.0)),
             Side.RIGHT: truth(Side.RIGHT, (-4.0, 4.0, -4.0, 4.0, -4.0), (-27.0, -25.0, 27.0))}
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, _ = run(servo, world)
    assert {s: r.status for s, r in result.reports.items()} == dict.fromkeys(SIDES, ArmStatus.OK)


def test_a_beater_held_far_off_is_to_be_placed_again(table, instrument) -> None:  # type: ignore[no-untyped-def]
    world = dict(TRUE_ARMS)
    world[Side.LEFT] = truth(Side.LEFT, (0, 0, 0, 0, 0), (0.0, 55.0, 0.0))  # slid 55 mm along the stick
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, _ = run(servo, world)
    assert result.reports[Side.LEFT].status is ArmStatus.REGRIP
    message = result.reports[Side.LEFT].message
    assert message is not None and message.kind == "regrip" and message.grip == "too_far_out"
    words = servo_words("en", message)
    assert "too far out" in words and "yellow line" in words and "middle finger" in words
    assert result.reports[Side.RIGHT].status is ArmStatus.OK
    assert not result.ok


def test_a_re_servo_that_does_not_see_a_head_seen_before_keeps_what_was_learnt(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A second servo (its first's looks carried over) that does not find the left head, in the dark, goes
    on with what the first learnt instead of stopping the song; a first servo that never saw it reports it
    not seen (above)."""
    T = ACCEPTED.nominal_pose()
    first, _ = run(VisualServo(T, instrument, CALIBRATION, table), TRUE_ARMS)
    assert first.ok
    again = VisualServo(T, instrument, CALIBRATION, table, sides=[Side.LEFT], estimates=first.estimates)
    assert again.arms[Side.LEFT].carried == len(first.estimates[Side.LEFT].observations)
    result, _ = run(again, TRUE_ARMS, visible=set())
    report = result.reports[Side.LEFT]
    assert report.status is ArmStatus.NOT_CONVERGED and report.message == ServoMessage("not_over_bar", Side.LEFT)
    kept = result.estimates[Side.LEFT]
    assert kept.theta == pytest.approx(first.estimates[Side.LEFT].theta, abs=1e-6)
    assert {o.carried for o in kept.observations} == {1}


def test_a_head_that_is_never_seen_is_reported_not_seen(table, instrument) -> None:  # type: ignore[no-untyped-def]
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, TRUE_ARMS, visible={Side.RIGHT})
    report = result.reports[Side.LEFT]
    assert report.status is ArmStatus.NOT_SEEN
    assert report.message == ServoMessage("not_seen", Side.LEFT)
    words = servo_words("en", report.message)
    assert "cannot see the head of my left beater" in words and "yellow line" in words
    assert result.reports[Side.RIGHT].status is ArmStatus.OK
    assert sum(1 for s in steps if Side.LEFT in s.commands and s.phase == "servo") == servo.config.unseen_looks
    # After a look that did not find it, the search widens again.
    assert steps[1].search_radius >= servo.config.search_radius


def test_a_head_hidden_on_its_own_shadow_is_looked_for_higher_up(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A head seen only well above the bars (low, it sits on its own shadow under a lamp) is found by
    looking again from higher up after each miss, and the arm is servoed from there."""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    bar = servo.points[Side.LEFT]
    up = T[:3, 2]

    def high_enough(side: Side, step: ServoStep) -> bool:
        if side is not Side.LEFT or servo.arms[side].seen:
            return True
        height = (TRUE_ARMS[side].head(step.commands[side].q) - apply(T, instrument.hover_point(bar))) @ up
        return bool(height > 0.045)

    result, steps = run(servo, TRUE_ARMS, in_view=high_enough)
    looks = [s.commands[Side.LEFT].wanted_head @ up for s in steps if Side.LEFT in s.commands and s.phase == "servo"]
    assert looks[1] == pytest.approx(looks[0]) and looks[2] > looks[1] + 0.02  # the third from higher up
    assert result.reports[Side.LEFT].status is ArmStatus.OK, result.messages


def test_a_survey_bar_not_seen_is_looked_at_once_more_from_higher_up(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """In dim light a head low over the bars sits on its own shadow: a survey look that does not find it is
    taken again from `survey_retry_height` higher, once; a bar not seen then either is left."""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    up = T[:3, 2]
    low = servo.config.survey_height + 0.5 * servo.config.survey_retry_height

    def seen(side: Side, step: ServoStep) -> bool:
        if step.phase != "survey" or side is not Side.LEFT:
            return True
        command = step.commands[side]
        height = (TRUE_ARMS[side].head(command.q) - apply(T, instrument.hover_point(command.bar))) @ up
        return bool(height > low) and command.bar != 0  # bar 0 is never seen

    result, steps = run(servo, TRUE_ARMS, in_view=seen)
    assert result.ok, result.messages
    looks: dict[int, list[float]] = {}
    for step in steps:
        command = step.commands.get(Side.LEFT)
        if step.phase == "survey" and command is not None:
            looks.setdefault(command.bar, []).append(float(command.wanted_head @ up))
    assert looks and all(len(heights) == 2 for heights in looks.values())  # each again, once
    for heights in looks.values():
        assert heights[1] - heights[0] == pytest.approx(servo.config.survey_retry_height)
    surveyed = {o.bar for o in servo.estimates[Side.LEFT].observations if o.phase == "survey"}
    assert surveyed == set(looks) - {0}


def test_a_head_beyond_the_image_edge_is_looked_for_with_the_head_turned(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A beater held far out puts its head beyond the image's left edge: after a miss the robot turns its
    head toward that arm, servos it there, and turns back for the other arm and the survey."""
    def in_view(side: Side, step: ServoStep) -> bool:
        return side is Side.RIGHT or (step.phase == "survey" or step.head_yaw > 0.1)

    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, TRUE_ARMS, in_view=in_view)
    assert result.ok, result.messages
    turned = [s for s in steps if s.head_yaw != 0.0 and s.phase == "servo"]
    assert turned and all(s.head_yaw == pytest.approx(servo.config.search_yaw) for s in turned)
    assert all(list(s.commands) == [Side.LEFT] for s in turned)  # alone while the head is turned
    # The survey looks with the head straight, or turned toward the one arm it looks at (its outer bars).
    for s in steps:
        if s.phase == "survey" and s.head_yaw != 0.0:
            side = Side.LEFT if s.head_yaw > 0 else Side.RIGHT
            assert side in s.commands and s.head_yaw == pytest.approx(servo.config.search_yaw * side.sign)
    assert any(s.phase == "survey" and s.head_yaw == 0.0 for s in steps)
    assert result.reports[Side.LEFT].status is ArmStatus.OK


def test_a_wrong_sighting_is_not_believed_and_two_restart_the_estimate(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A circle far from where an informed estimate expects the head is left out of the fit once; if it
    happens twice in a row, the estimate starts over from what is seen now."""
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    step = servo.first()
    assert isinstance(step, ServoStep)
    step = servo.update(step, CAMERA, {s: see(TRUE_ARMS[s], c.q) for s, c in step.commands.items()})  # a good look
    assert isinstance(step, ServoStep)
    command = step.commands[Side.LEFT]
    good = see(TRUE_ARMS[Side.LEFT], command.q)
    assert good.features is not None
    bogus = HeadSighting(Side.LEFT, True, good.expected_px, centre_px=good.centre_px, radius_px=good.radius_px,
                         features=good.features + np.array([40.0, -30.0, 2.0]))
    before = servo.estimates[Side.LEFT]
    as_seen = Observation(command.q, CAMERA, good.features, command.bar, step.phase)
    assert plausible(before, as_seen, CALIBRATION, servo.config)
    assert bogus.features is not None
    assert not plausible(before, Observation(command.q, CAMERA, bogus.features, command.bar, step.phase),
                         CALIBRATION, servo.config)
    step2 = servo.update(step, CAMERA, {s: (bogus if s is Side.LEFT else see(TRUE_ARMS[s], c.q))
                                        for s, c in step.commands.items()})
    assert servo.estimates[Side.LEFT].observations == before.observations  # not taken in
    assert servo.arms[Side.LEFT].restarts == 0
    assert isinstance(step2, ServoStep) and Side.LEFT in step2.commands
    command2 = step2.commands[Side.LEFT]
    again = see(TRUE_ARMS[Side.LEFT], command2.q)
    assert again.features is not None
    bogus2 = HeadSighting(Side.LEFT, True, again.expected_px, features=again.features + np.array([40.0, -30.0, 2.0]))
    servo.update(step2, CAMERA, {s: (bogus2 if s is Side.LEFT else see(TRUE_ARMS[s], c.q))
                                 for s, c in step2.commands.items()})
    assert servo.arms[Side.LEFT].restarts == 1
    kept = servo.estimates[Side.LEFT].observations
    assert len(kept) == 1 and np.allclose(kept[0].features, bogus2.features)  # only what is seen now


def test_a_head_seen_below_the_bars_is_not_the_head(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """Something round and dark at the table's height (in the dark, the head's shadow or clutter) is not
    taken for a head the arm holds over the bars, not even as the first look: it counts as not seen, the
    estimate is left as it was, and the arm is servoed from the looks that do see its head."""
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table)
    step = servo.first()
    assert isinstance(step, ServoStep)
    command = step.commands[Side.LEFT]
    low = TRUE_ARMS[Side.LEFT].head(command.q) - 0.054 * T[:3, 2]  # 54 mm below the head: on the table
    features = sphere_features(apply(inverse(CAMERA), low), CALIBRATION)
    decoy = HeadSighting(Side.LEFT, True, features[:2], features[:2], features[2], apply(inverse(CAMERA), low),
                         low, features, 0.9, 0.2)
    step2 = servo.update(step, CAMERA, {s: (decoy if s is Side.LEFT else see(TRUE_ARMS[s], c.q))
                                        for s, c in step.commands.items()})
    left = servo.arms[Side.LEFT]
    assert not left.estimate.observations and left.misses == 1 and not left.seen
    assert "below the bars' top" in left.reason
    assert isinstance(step2, ServoStep)
    result, _ = run(servo, TRUE_ARMS)
    assert result.reports[Side.LEFT].status is ArmStatus.OK, result.messages


def test_correction_never_asks_a_joint_beyond_its_limits(table, instrument) -> None:  # type: ignore[no-untyped-def]
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, TRUE_ARMS, np.random.default_rng(1), pixel_noise=0.2, motor_noise=0.0006)
    for step in steps:
        for side, command in step.commands.items():
            assert arm_model(side).within_limits(command.q)
    assert math.isfinite(result.reports[Side.LEFT].error_px)


def test_the_survey_reaches_each_arm_s_outermost_bar_turning_the_head_where_it_must(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """Found in bench play: F6 and G6 out of the straight view, the right arm's correction was extrapolated
    there from the middle and F6 was struck together with G6. The survey now looks at bars out of the
    straight view with the head turned toward their arm, one arm at a time."""
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    result, steps = run(servo, TRUE_ARMS)
    assert result.ok, result.messages
    surveyed = {(side, c.bar, s.head_yaw) for s in steps if s.phase == "survey" for side, c in s.commands.items()}
    assert any(side is Side.LEFT and bar == 0 for side, bar, _ in surveyed)
    assert any(side is Side.RIGHT and bar == len(instrument.bars) - 1 for side, bar, _ in surveyed)
    straight = [bar for side, bar, yaw in surveyed if yaw == 0.0]
    turned = [(side, yaw) for side, bar, yaw in surveyed if yaw != 0.0]
    assert straight and turned and all(yaw * side.sign > 0 for side, yaw in turned)


def test_a_joint_held_short_of_its_command_is_fitted_with_the_angle_it_holds(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A joint can stop short of its command (a stop the estimate does not know of: on a NAO a
    calibration offset moves it) and the encoders say so. Fitted with the angles held, not the commands,
    such looks agree with the others: no restart, the arm is servoed, and its correction holds at the bars
    where the joint is free. (Fitted with the commands, the looks contradict each other: the estimate is
    thrown away and the visitor asked to place the beater again.)"""
    stop = math.radians(-105.0)  # LElbowYaw: the E bar and the bars below it are commanded beyond

    def held(q: np.ndarray) -> np.ndarray:
        return np.concatenate([q[:2], [max(float(q[2]), stop)], q[3:]])

    real = TRUE_ARMS[Side.LEFT]
    T = ACCEPTED.nominal_pose()
    servo = VisualServo(T, instrument, CALIBRATION, table, sides=(Side.LEFT,))
    step = servo.first()
    stopped = 0
    while isinstance(step, ServoStep):
        command = step.commands[Side.LEFT].q
        q = held(command)
        stopped += int(float(np.max(np.abs(q - command))) > 1e-6)
        # (Past the stop, the outermost survey bars' heads would sink into the bars: no real arm gets there,
        # and a head seen below the bars' top is not believed.)
        possible = float(apply(inverse(T), real.head(q))[2]) >= 0.0
        step = servo.update(step, CAMERA, {Side.LEFT: see(real, q)}, {Side.LEFT: q})
        if possible:
            assert servo.estimates[Side.LEFT].observations[-1].q == pytest.approx(q)
    assert stopped >= 3
    assert step.reports[Side.LEFT].status is ArmStatus.OK
    assert servo.arms[Side.LEFT].restarts == 0
    targets = corrected_targets(T, instrument, {Side.LEFT: step.estimates[Side.LEFT], Side.RIGHT: None}, table)
    for bar in (3, 4, 5):
        q = targets[bar].q(Side.LEFT)
        assert held(q) == pytest.approx(q)
        assert np.linalg.norm(real.head(q) - targets[bar].hover) < 0.001


def test_a_head_seen_in_some_looks_only_is_still_seen(table, instrument) -> None:  # type: ignore[no-untyped-def]
    """A head at the edge of what the detector accepts (found in one frame, not in the next) is not
    reported "not seen" after three misses in all: only misses in a row give up on an arm once seen."""
    servo = VisualServo(ACCEPTED.nominal_pose(), instrument, CALIBRATION, table)
    looks = dict.fromkeys(SIDES, 0)

    def in_view(side: Side, step: ServoStep) -> bool:
        looks[side] += 1
        return side is Side.LEFT or looks[side] in (1, 2, 4, 6, 8, 10)

    result, _ = run(servo, TRUE_ARMS, np.random.default_rng(0), in_view=in_view, pixel_noise=0.3, motor_noise=0.003)
    assert result.reports[Side.RIGHT].status is not ArmStatus.NOT_SEEN
    assert Side.RIGHT in result.usable()
