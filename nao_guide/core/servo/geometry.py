"""Command geometry of the servo: where to send an arm so that its estimated head lands where it is wanted,
every bar's target with the correction, and which bars each arm servos over, plays and is looked at over.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from nao_guide.core.frames import apply, inverse
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import (
    DEFAULT_IK,
    DEFAULT_STRIKE,
    WRIST_YAW,
    BarTarget,
    Correction,
    ReachTable,
    StrikeConfig,
    StrikeError,
    Unreachable,
    arm_model,
    default_side,
    plan_strike,
    solve_ik,
)
from nao_guide.core.kinematics.bar_move import lift_by_shoulder
from nao_guide.core.kinematics.ik import IkSolution
from nao_guide.core.kinematics.strike import Strike
from nao_guide.core.nao_model import NECK_POSITION, SIDES, Side
from nao_guide.core.servo.estimate import JACOBIAN_STEP, ArmEstimate
from nao_guide.core.servo.stick import contact_posture, stick_clearance, strike_clearance
from nao_guide.core.vision.beater import sphere_features
from nao_guide.core.vision.calibration import Calibration

REACHED = 1e-4
"""A corrected command puts the estimated head within this (m) of where it is wanted..."""
NEAR_ENOUGH = 0.003
"""... or, where no command within the joints' limits does, this close (a bar at the edge of the reach: a
strike forgives a few millimetres, and the estimate itself is good to a few)."""
CORRECTION_STEPS = 8
"""Least-squares steps from the usual posture to the corrected command (reported as its IK iterations)."""
IK_RETRIES = 3
"""IK passes with the correction at the posture reached, where the steps alone stop at a joint's limit."""
STEP_ITERATIONS = 4
"""Least-squares steps of `step_toward` by default (from a command close to the answer already)."""
STEP_REACHED = 1e-6
"""`step_toward` stops once the estimated head is this close (m) to its target."""
DAMPING = 1e-8
"""Damping of the least-squares steps (m^2): keeps a step finite near a singular posture."""
FLICK_ROOM = math.radians(8.0)
"""WristYaw kept this far from its limit on the side the strike flicks to: a blow turns it about 5 degrees
(more with a beater held far out), and the strike is refused if it would pass the limit (measured: a
corrected posture with the wrist at the IK's 5.7 degree margin could not strike the middle bar)."""
HOVER_RAISES = (0.0, 0.004, 0.008, 0.012)
"""Where an arm cannot wait at a bar's hover (near the edge of its reach, lowered for playing), it waits
this much higher (m), the first that it reaches: the strike's follow-through still brings the head onto
the bar (measured: a worn arm's lowered hover over the middle bar of a far placement was 6 mm out of
reach of either arm, and the song was refused)."""
STICK_CLEARANCE = 0.004
"""Least gap (m) the stick must leave over the bars beside the one struck, as the arm waits and as its head
meets its bar; measured over six bench play trials' corrected targets (seed 0), a beater held right leaves
4.6 to 11 mm at contact, and one turned 8 and tilted 9 degrees left -11 mm (it rested on the lowest bar)."""
CLEARING_STEPS = 6
"""Steps of `clear_the_stick` at most..."""
CLEARING_OVERSHOOT = 0.001
"""... each aiming this much (m) past the clearance wanted (the gradient is only locally right) ..."""
CLEARING_MAX_STEP = math.radians(6.0)
"""... and moving no joint more than this."""
GRADIENT_STEP = 1e-4
"""Finite-difference step of the clearance's gradient (rad)."""
CROSSING_BARS = 3
"""Heads within this many bars of each other (or arms crossed) are too close to be sent there together."""


# --- commands with the correction -------------------------------------------------------------------------
def corrected_solution(estimate: ArmEstimate, target: np.ndarray, table: ReachTable | None = None,
                       lower_by: float = 0.0, seed: np.ndarray | None = None) -> tuple[IkSolution, Correction]:
    """The command that puts the real head (as `estimate` has it) `lower_by` metres below `target`, and the
    `Correction` for planning the strike from there (it believes the head on `target`).

    It starts from `seed` (a command), else from the reach table's posture for the target (the arm's usual
    posture there, level stick), and moves from it only as much as the correction needs (least-squares steps
    through the estimated head's Jacobian), rather than solving the posture anew: another posture would
    take the arm where the estimate has not seen it, and the survey saw the arm in exactly these postures.
    Raises `Unreachable` when the corrected head cannot get there within the joints' limits."""
    side = estimate.side
    goal = np.asarray(target, float) - np.array([0.0, 0.0, lower_by])
    q0 = (np.asarray(seed, float) if seed is not None
          else reference_posture(side, target, table) - estimate.joint_offsets)
    q = step_toward(estimate, q0, goal, iterations=CORRECTION_STEPS)
    error = float(np.linalg.norm(estimate.head(q) - goal))
    if error > REACHED:  # a joint at its limit: let IK find another posture (as the uncorrected one would)
        correction = estimate.correction(q, lower_by)
        for _ in range(IK_RETRIES):
            q = solve_ik(side, target, seed=q, correction=correction).q
            correction = estimate.correction(q, lower_by)
        q = step_toward(estimate, q, goal, iterations=CORRECTION_STEPS)
        error = float(np.linalg.norm(estimate.head(q) - goal))
        if error > NEAR_ENOUGH:
            raise Unreachable(side, target, estimate.head(q) + (np.asarray(target, float) - goal), q)
    solution = IkSolution(side, q, np.asarray(target, float).copy(), error, math.nan, CORRECTION_STEPS)
    return solution, estimate.correction(q, lower_by)


def raised(estimate: ArmEstimate, q: np.ndarray, height: float) -> np.ndarray:
    """The command `q` with ShoulderPitch turned so that the head is `height` metres higher: the whole arm
    turns rigidly about the shoulder, so what is seen there tells how the head sits at `q`, whatever the
    offsets are (unlike another IK posture)."""
    return lift_by_shoulder(estimate.head, q, height)


def _head_jacobian(estimate: ArmEstimate, q: np.ndarray, head: np.ndarray) -> np.ndarray:
    """d head / d q at `q` (finite differences; `head` is the estimated head there)."""
    return np.column_stack([(estimate.head(q + e * JACOBIAN_STEP) - head) / JACOBIAN_STEP
                            for e in np.eye(len(q))])


def _damped_step(J: np.ndarray, error: np.ndarray) -> np.ndarray:
    """The least joint motion (damped least squares) that moves the head by `error`."""
    return J.T @ np.linalg.solve(J @ J.T + DAMPING * np.eye(len(error)), error)


def step_toward(estimate: ArmEstimate, q: np.ndarray, target: np.ndarray,
                iterations: int = STEP_ITERATIONS) -> np.ndarray:
    """From command `q`, the least joint motion (damped least squares on the estimated head's Jacobian)
    that puts the estimated head on `target`, within the joint limits."""
    lower, upper = command_limits(estimate)
    out = np.clip(np.asarray(q, float).copy(), lower, upper)
    for _ in range(iterations):
        head = estimate.head(out)
        error = target - head
        if float(np.linalg.norm(error)) < STEP_REACHED:
            break
        step = _damped_step(_head_jacobian(estimate, out, head), error)
        out = np.clip(out + step, lower, upper)
    return out


def command_limits(estimate: ArmEstimate) -> tuple[np.ndarray, np.ndarray]:
    """Commands allowed for an arm: inside the joint limits, with the joint (command + offset) inside its
    stops, and WristYaw kept clear of its limits for the strike's flick (as the IK does)."""
    arm = arm_model(estimate.side)
    d = estimate.joint_offsets
    lower = np.maximum(arm.lower, arm.lower - d)
    upper = np.minimum(arm.upper, arm.upper - d)
    # The flick turns the wrist toward its limit (the left arm's up, the right arm's down): keep room for it.
    flick_up = estimate.side is Side.LEFT
    lower[WRIST_YAW] += DEFAULT_IK.wrist_margin if flick_up else FLICK_ROOM
    upper[WRIST_YAW] -= FLICK_ROOM if flick_up else DEFAULT_IK.wrist_margin
    return lower, upper


def local_step(estimate: ArmEstimate, q: np.ndarray, seen: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The command that moves a head seen at `seen` (the arm holding `q`) onto `target`: the estimate's head
    moved from `q` by `target - seen`. It relies only on how the head moves, not on where the estimate puts
    it, so a poorly known offset cannot send the arm astray; and it follows the motion through the model
    (least-squares steps, not one linear step): from the first look, 30 mm above and up to 30 mm off, one
    linear step left the head 8 to 15 mm off (bench play lab trials 4-7, seed 0), these 2 to 4 mm."""
    moved = np.asarray(target, float) - np.asarray(seen, float)
    return step_toward(estimate, q, estimate.head(np.asarray(q, float)) + moved, iterations=CORRECTION_STEPS)


def reference_posture(side: Side, target: np.ndarray, table: ReachTable | None) -> np.ndarray:
    """Model angles of the arm's usual posture for `target`: the reach table's, else plain IK."""
    if table is not None:
        q = table.lookup(side, target)
        if q is not None:
            return q
    return solve_ik(side, target).q


# --- every bar's target -----------------------------------------------------------------------------------
def _arm_target(side: Side, estimate: ArmEstimate | None, hover: np.ndarray, surface: np.ndarray,
                normal: np.ndarray, instrument: Instrument, lower: float, table: ReachTable | None,
                strike_config: StrikeConfig, T: np.ndarray | None = None, bar: int = -1
                ) -> tuple[IkSolution, Strike]:
    """One arm's hover posture for `bar`, its head `lower` below `hover` (by `estimate`, or the model as it
    is), and its strike from there; raises Unreachable or StrikeError. With an estimate (and the
    instrument's pose `T`), a posture whose stick would lie on another bar is turned to lift it clear."""
    if estimate is None:
        correction = Correction(cartesian_offset=np.array([0.0, 0.0, lower]))
        solution = (table.solve(side, hover, correction=correction) if table is not None
                    else solve_ik(side, hover, correction=correction))
        return solution, plan_strike(side, solution.q, surface, normal, instrument.give, correction=correction,
                                     config=strike_config)
    solution, correction = corrected_solution(estimate, hover, table, lower)
    strike = plan_strike(side, solution.q, surface, normal, instrument.give, correction=correction,
                         config=strike_config)
    if T is None:
        return solution, strike
    gap = strike_clearance(estimate, strike, T, instrument, bar)
    if gap >= STICK_CLEARANCE:
        return solution, strike
    goal = hover - np.array([0.0, 0.0, lower])
    q = clear_the_stick(estimate, solution.q, goal, contact_posture(estimate, strike, T) - solution.q, T,
                        instrument, bar)
    moved = plan_strike(side, q, surface, normal, instrument.give, correction=estimate.correction(q, lower),
                        config=strike_config)
    if strike_clearance(estimate, moved, T, instrument, bar) <= gap:
        return solution, strike
    return replace(solution, q=q, error=float(np.linalg.norm(estimate.head(q) - goal))), moved


def clear_the_stick(estimate: ArmEstimate, q: np.ndarray, goal: np.ndarray, flick: np.ndarray,
                    T_torso_instrument: np.ndarray, instrument: Instrument, bar: int) -> np.ndarray:
    """The command near `q` that keeps the estimated head on `goal` and lifts the stick clear of the other
    bars (`STICK_CLEARANCE`) while it waits there and at the strike's contact (`q + flick`): steps along
    the clearance's gradient within the two joint motions that leave the head where it is (the arm has five
    joints for the head's three coordinates); as far as the joints' limits allow."""
    lower, upper = command_limits(estimate)

    def clearance(c: np.ndarray) -> float:
        return min(stick_clearance(estimate, c, T_torso_instrument, instrument, bar),
                   stick_clearance(estimate, c + flick, T_torso_instrument, instrument, bar))

    out = np.asarray(q, float).copy()
    for _ in range(CLEARING_STEPS):
        now = clearance(out)
        if now >= STICK_CLEARANCE:
            break
        gradient = np.array([(clearance(out + e * GRADIENT_STEP) - now) / GRADIENT_STEP for e in np.eye(len(out))])
        J = _head_jacobian(estimate, out, estimate.head(out))
        free = gradient - _damped_step(J, J @ gradient)  # the part that leaves the head where it is
        rise = float(gradient @ free)
        if rise <= 0.0:
            break
        step = free * (STICK_CLEARANCE + CLEARING_OVERSHOOT - now) / rise
        step *= min(1.0, CLEARING_MAX_STEP / float(np.max(np.abs(step))))
        out = step_toward(estimate, np.clip(out + step, lower, upper), goal, iterations=CORRECTION_STEPS)
    return out


def corrected_targets(T_torso_instrument: np.ndarray, instrument: Instrument,
                      estimates: Mapping[Side, ArmEstimate | None], table: ReachTable | None = None, *,
                      hover_height: float | None = None, lower_by: float = 0.0,
                      height_errors: Mapping[tuple[Side, int], float] | None = None,
                      lateness: Mapping[Side, float] | None = None,
                      strike_config: StrikeConfig = DEFAULT_STRIKE) -> tuple[BarTarget, ...]:
    """Every bar's target (as `kinematics.bar_targets`) with each arm's estimate applied at that bar's
    posture. An arm with estimate None is used as the model says (no servoing). `hover_height` overrides
    the instrument's; `lower_by` puts the head that much lower than the hover point (see PlayConfig), less
    what `height_errors` says the real head waits lower than its estimate there (`bar_height_errors`).
    `lateness`: how much later (s) than the strike's servo model each arm's blows come; its strikes hold
    their bottom that much longer (the wrist must get there before the command turns back)."""
    height = instrument.hover_height if hover_height is None else hover_height
    normal = T_torso_instrument[:3, 2].copy()
    n = len(instrument.bars)
    lowered = {side: lower_by - bar_height_errors(height_errors or {}, side, n) for side in SIDES}
    strike_configs = {side: replace(strike_config, contact_hold=strike_config.contact_hold
                                    + max(0.0, (lateness or {}).get(side, 0.0))) for side in SIDES}
    out = []
    for bar in instrument.bars:
        surface = apply(T_torso_instrument, instrument.sweet_spot(bar.index))
        hover = surface + normal * height
        solutions: dict[Side, IkSolution] = {}
        strikes: dict[Side, Strike] = {}
        problems: dict[Side, str] = {}
        for side in SIDES:
            first: Exception | None = None
            for raise_by in HOVER_RAISES:
                try:
                    solution, strike = _arm_target(side, estimates.get(side), hover, surface, normal, instrument,
                                                   float(lowered[side][bar.index]) - raise_by, table,
                                                   strike_configs[side], T_torso_instrument, bar.index)
                except (Unreachable, StrikeError) as exc:
                    first = first or exc
                    continue
                solutions[side], strikes[side] = solution, strike
                break
            else:
                problems[side] = str(first)
        out.append(BarTarget(index=bar.index, note=bar.note, hover=hover, surface=surface, normal=normal,
                             give=instrument.give, default_side=default_side(bar.index, n), solutions=solutions,
                             strikes=strikes, problems=problems))
    return tuple(out)


def bar_height_errors(errors: Mapping[tuple[Side, int], float], side: Side, n_bars: int) -> np.ndarray:
    """How much lower than its estimate `side`'s head waits at each bar (m): where measured, as measured;
    between measured bars, interpolated; beyond them, the nearest one's; with none, zero."""
    known = sorted((bar, e) for (s, bar), e in errors.items() if s is side and 0 <= bar < n_bars)
    if not known:
        return np.zeros(n_bars)
    return np.interp(np.arange(n_bars), [b for b, _ in known], [e for _, e in known])


# --- which bars, and the views ----------------------------------------------------------------------------
def servo_bars(instrument: Instrument) -> dict[Side, int]:
    """The bars the thesis servos over: the two red reference bars (the E bars, whose outer corners are the
    key-points), the left one for the left arm."""
    xs = instrument.corners[:, 0]
    left = min(instrument.bars, key=lambda b: abs(b.x - (float(xs.min()) + b.width / 2)))
    right = min(instrument.bars, key=lambda b: abs(b.x - (float(xs.max()) - b.width / 2)))
    return {Side.LEFT: left.index, Side.RIGHT: right.index}


def playable_bars(side: Side, n_bars: int, beyond_middle: int = 0) -> list[int]:
    """The bars an arm plays: its own half, and `beyond_middle` bars of the other half (for fast passages)."""
    own = [b for b in range(n_bars) if default_side(b, n_bars) is side]
    extra = ([max(own) + k for k in range(1, beyond_middle + 1)] if side is Side.LEFT
             else [min(own) - k for k in range(1, beyond_middle + 1)])
    return sorted(own + [b for b in extra if 0 <= b < n_bars])


def crossing(left_bar: int, right_bar: int) -> bool:
    """Would the heads come within three bars of each other (or the arms cross)?"""
    return left_bar > right_bar - CROSSING_BARS


def turned_camera(T_torso_camera: np.ndarray, yaw: float) -> np.ndarray:
    """The camera pose of a straight-head frame with the head turned by `yaw` (rad, + to the left)
    (HeadYaw turns about the torso's z axis through the neck)."""
    c, s = math.cos(yaw), math.sin(yaw)
    turn = np.eye(4)
    turn[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    neck = np.array(NECK_POSITION)
    turn[:3, 3] = neck - turn[:3, :3] @ neck
    return turn @ T_torso_camera


def inside_view(calibration: Calibration, T_torso_camera: np.ndarray, point: np.ndarray, margin_px: float) -> bool:
    """Is a head at `point` (torso frame) seen whole, `margin_px` inside the image all round?"""
    model = calibration.camera_model()
    uv = model.project(T_torso_camera, point[None])[0]
    p = apply(inverse(T_torso_camera), point)
    if not np.all(np.isfinite(uv)) or p[2] <= 0:
        return False
    r = sphere_features(p, calibration)[2]
    return bool(model.inside(uv[None], r + margin_px)[0])
