"""Visual servoing of the beaters: image error -> arm correction (pure: observations in, commands out).

The thesis (section 3.3) puts both beaters 2 cm above the two red E bars, finds the heads with HoughCircles
and moves shoulder pitch by 1 degree (height), then the hand by 1 mm (sideways), per loop, until the image
error is small. Here the error is closed in a few steps with the image Jacobian, and what is learnt is a
model of each arm that holds for every bar:

- **What is estimated.** Per arm, `ArmEstimate`: an offset for each of the five joints (calibration the
  encoders do not show) and where the beater head really sits in the hand (a 3-D offset in the hand frame:
  a beater gripped too far out, turned or tilted). The head of the real arm commanded with `q` is then at
  `pose(q + joint_offsets).head + R_hand(q + joint_offsets) @ head_offset`.
- **What is measured.** The head's image features (u, v, rho): the centre's pixel and its apparent radius
  (`vision.beater`), so the depth comes from the ball's size; and, because the arm is seen at several
  postures, from the parallax between them too (servoing at more than one point).
- **How.** Gauss-Newton on all observations so far, in image space: residuals `s_seen - s(theta)` whitened
  by their covariance (pixel noise plus the motors' unrepeatability seen through the camera), with
  Jacobian `L(X) R_camera^T dh/dtheta`, where `L` is the ball's image Jacobian (camera model) and `dh/dtheta`
  comes from our kinematics; a prior keeps the offsets plausible where the views do not pin them down.
- **The steps** (`VisualServo`): both arms to the hover points above the E bars, look, correct, move again,
  until the head is seen where it should be (usually the second look); then one look at a few more bars per
  arm (a survey) so the correction holds from the arm's outermost bar to the middle.
- **What comes out.** `ServoResult`: the estimate per arm, which turns into a `Correction` (what IK applies)
  at any posture (`ArmEstimate.correction`), and `corrected_targets` gives every bar's target with it.
  A head not seen, or a beater held so far off that no correction can be trusted, gives a status and a
  message asking for the beater to be placed again (the yellow line on the grip at the middle finger).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum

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
from nao_guide.core.vision.beater import HeadSighting, feature_jacobian, sphere_features
from nao_guide.core.vision.calibration import Calibration

N_PARAMS = 8
"""Five joint offsets (rad), then the head's offset in the hand frame (m)."""


@dataclass(frozen=True)
class ServoConfig:
    """How the servo looks, corrects and decides. Lengths in metres, angles in radians, image sizes in pixels."""

    tolerance_px: float = 6.0
    """Converged at the servo point when the head is seen within this (u and v) of its wanted place: about
    2.5 mm, two and a half times the scatter of the head from one move to the next (backlash and noise: a
    tighter threshold would only wait for a lucky move; what is learnt is kept either way)..."""
    tolerance_rho_px: float = 1.0
    """... and its apparent radius within this (about 6 mm in depth: the survey pins the depth down)."""
    max_iterations: int = 8
    """Looks at the servo point before giving up on an arm."""
    max_misses: int = 3
    """Looks at the servo point that do not find the head before it is reported not seen."""
    retry_height: float = 0.008
    """After a look that did not find a head it had seen, look again this much higher per miss (another
    background behind the ball)."""
    approach_height: float = 0.030
    """The first look is from this much above the servo point: an uncorrected head can be off by as much
    (a beater turned in the hand), and must not land on the bars."""
    survey: int = 3
    """Further bars each arm is looked at once, spread over the bars it plays (farthest from those already
    seen first), so the correction is measured across its reach rather than extrapolated from one point."""
    beyond_middle: int = 0
    """Bars of the other half each arm may play (and is surveyed over). None by default: an arm reaching
    past the middle swings its stick low over the other half's bars (measured: it touched a second bar),
    and with each arm on its own half every shipped song still plays at its written tempo."""
    survey_margin_px: float = 24.0
    """A survey bar is looked at with the head straight only if the head, hovering there, is this far
    inside the image all round (about 10 mm: an uncorrected head is off by as much, and a head cut by the
    image's border is seen biased); otherwise with the head turned toward its arm, if it is inside then."""
    pixel_sigma: float = 0.25
    """Noise of a head's centre in the image (px, one axis)."""
    rho_sigma: float = 0.45
    """Noise of its apparent radius (px)."""
    motor_sigma: float = 0.0008
    """How far the head lands from one move to the next for the same command (m, per axis): the joints'
    backlash and noise, which no correction removes."""
    joint_prior: float = math.radians(3.0)
    """Expected size of a joint's calibration offset (rad, one sigma)."""
    head_prior: float = 0.025
    """Expected size of the head's offset in the hand (m, one sigma): a beater held 2.5 cm off."""
    gauss_newton_steps: int = 6
    regrip_offset: float = 0.050
    """A head this far (m) from where the model puts it means the beater is held wrong: ask again. The
    robots' calibration moves it by up to about 15 mm; a beater slid 25 mm along the stick and turned 5
    degrees adds about 30 mm."""
    slip_distance: float = 0.008
    """A head seen this far from where the estimate puts it (while hovering) has slipped in the hand."""
    search_radius: float = 0.035
    """How far from the prediction the detector looks for a head on the first look (uncorrected)..."""
    search_yaw: float = 0.3
    """After a first look that missed a head, the head turns this much (rad) toward that arm: a beater held
    far out can put its head beyond the image's edge."""
    refined_search_radius: float = 0.015
    """... and once the arm has been seen (the prediction is then good to a few millimetres)."""
    gate: float = 5.0
    """A head seen farther than this many standard deviations from where the estimate expects it (image
    noise, the motors' scatter and the estimate's own uncertainty) is not trusted for the fit."""

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be at least 1")


DEFAULT_SERVO = ServoConfig()


class ArmStatus(StrEnum):
    OK = "ok"
    NOT_SEEN = "not_seen"
    """The head was not found near where it should be: no beater, or far off."""
    REGRIP = "regrip"
    """The beater sits too far off in the hand (or slipped) to be corrected: it must be placed again."""
    NOT_CONVERGED = "not_converged"
    """Seen, but the error did not close within the iterations (the estimate is still used)."""


def regrip_message(side: Side, why: str) -> str:
    """What the robot says when a beater must be placed again (DESIGN.md: the yellow line)."""
    return (f"My {side.value} beater is {why}. Please put it back in my {side.value} hand so that the "
            "yellow line on the grip lines up with my middle finger.")


def not_seen_message(side: Side) -> str:
    return (f"I cannot see the head of my {side.value} beater. Please put the beater in my {side.value} hand so "
            "that the yellow line on the grip lines up with my middle finger.")


# --- the model of one arm -------------------------------------------------------------------------------
def hand_rotation(forearm: np.ndarray, stick: np.ndarray) -> np.ndarray:
    """Rotation of the hand frame in the torso frame: x along the forearm, y along the stick (as held),
    z completing them."""
    x = forearm / np.linalg.norm(forearm)
    y = stick - (stick @ x) * x
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


@dataclass(frozen=True)
class Observation:
    """One look at one head: the angles the arm held (as its encoders read them), the camera pose and the
    features seen."""

    q: np.ndarray
    T_torso_camera: np.ndarray
    features: np.ndarray
    bar: int
    phase: str
    noise_scale: float = 1.0
    """The sighting's own precision relative to a head seen whole (HeadSighting.noise_scale)."""


@dataclass(frozen=True)
class ArmEstimate:
    """Joint offsets and the head's offset in the hand, with their covariance and the looks behind them."""

    side: Side
    theta: np.ndarray = field(default_factory=lambda: np.zeros(N_PARAMS))
    covariance: np.ndarray | None = None
    observations: tuple[Observation, ...] = ()

    @property
    def joint_offsets(self) -> np.ndarray:
        return self.theta[:5]

    @property
    def head_offset(self) -> np.ndarray:
        """Where the head is in the hand frame relative to a beater held right (m: x along the forearm,
        y along the stick, outward from the hand)."""
        return self.theta[5:]

    def head(self, q: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Where the real head is (torso frame) for the command `q`."""
        t = self.theta if theta is None else theta
        pose = arm_model(self.side).pose(np.asarray(q, float) + t[:5])
        return pose.head + hand_rotation(pose.forearm, pose.stick) @ t[5:]

    def correction(self, q: np.ndarray, lower_by: float = 0.0) -> Correction:
        """The `Correction` IK and the strike apply near the posture `q`: the joint offsets, and the head's
        offset turned into the torso frame there (minus `lower_by` metres of height: see PlayConfig)."""
        model_q = np.asarray(q, float) + self.joint_offsets
        pose = arm_model(self.side).pose(model_q)
        offset = hand_rotation(pose.forearm, pose.stick) @ self.head_offset
        return Correction(self.joint_offsets.copy(), offset + np.array([0.0, 0.0, lower_by]))

    def describe(self) -> str:
        d = self.head_offset * 1000
        j = np.degrees(self.joint_offsets)
        return (f"{self.side.value}: head {d[1]:+.1f} mm along the stick, {d[0]:+.1f} mm along the forearm, "
                f"{d[2]:+.1f} mm across; joints {', '.join(f'{v:+.1f}' for v in j)} degrees")


def _feature_model(estimate: ArmEstimate, obs: Observation, theta: np.ndarray, calibration: Calibration
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Predicted features and their Jacobian (3 x N_PARAMS) for one observation."""
    T_cam_torso = inverse(obs.T_torso_camera)
    head = estimate.head(obs.q, theta)
    p = apply(T_cam_torso, head)
    s = sphere_features(p, calibration)
    L = feature_jacobian(p, calibration) @ T_cam_torso[:3, :3]
    J = np.empty((3, N_PARAMS))
    eps = 1e-6
    for i in range(N_PARAMS):
        t = theta.copy()
        t[i] += eps
        J[:, i] = (estimate.head(obs.q, t) - head) / eps
    return s, L @ J


def _whitener(obs: Observation, estimate: ArmEstimate, theta: np.ndarray, calibration: Calibration,
              config: ServoConfig) -> np.ndarray:
    """Inverse Cholesky factor of a look's feature covariance: image noise plus the motors' scatter."""
    T_cam_torso = inverse(obs.T_torso_camera)
    p = apply(T_cam_torso, estimate.head(obs.q, theta))
    L = feature_jacobian(p, calibration) @ T_cam_torso[:3, :3]
    k = obs.noise_scale ** 2
    cov = config.motor_sigma ** 2 * (L @ L.T) + k * np.diag([config.pixel_sigma ** 2, config.pixel_sigma ** 2,
                                                             config.rho_sigma ** 2])
    return np.linalg.inv(np.linalg.cholesky(cov))


def fit(estimate: ArmEstimate, calibration: Calibration, config: ServoConfig = DEFAULT_SERVO) -> ArmEstimate:
    """The most probable offsets given every look (Gauss-Newton on whitened image residuals, with the prior)."""
    prior = np.concatenate([np.full(5, config.joint_prior), np.full(3, config.head_prior)])
    theta = estimate.theta.copy()
    H = np.diag(1.0 / prior ** 2)
    for _ in range(config.gauss_newton_steps):
        rows = [np.diag(1.0 / prior)]
        residuals = [-theta / prior]
        for obs in estimate.observations:
            s, J = _feature_model(estimate, obs, theta, calibration)
            W = _whitener(obs, estimate, theta, calibration, config)
            rows.append(W @ J)
            residuals.append(W @ (obs.features - s))
        A = np.vstack(rows)
        b = np.concatenate(residuals)
        step = np.linalg.lstsq(A, b, rcond=None)[0]
        theta = theta + step
        H = A.T @ A
        if float(np.max(np.abs(step))) < 1e-7:
            break
    return replace(estimate, theta=theta, covariance=np.linalg.inv(H))


# --- targets with the correction -------------------------------------------------------------------------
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
          else _reference_posture(side, target, table) - estimate.joint_offsets)
    q = step_toward(estimate, q0, goal, iterations=8)
    error = float(np.linalg.norm(estimate.head(q) - goal))
    if error > REACHED:  # a joint at its limit: let IK find another posture (as the uncorrected one would)
        correction = estimate.correction(q, lower_by)
        for _ in range(3):
            q = solve_ik(side, target, seed=q, correction=correction).q
            correction = estimate.correction(q, lower_by)
        q = step_toward(estimate, q, goal, iterations=8)
        error = float(np.linalg.norm(estimate.head(q) - goal))
        if error > NEAR_ENOUGH:
            raise Unreachable(side, target, estimate.head(q) + (np.asarray(target, float) - goal), q)
    solution = IkSolution(side, q, np.asarray(target, float).copy(), error, math.nan, 8)
    return solution, estimate.correction(q, lower_by)


REACHED = 1e-4
"""A corrected command puts the estimated head within this (m) of where it is wanted..."""
NEAR_ENOUGH = 0.003
"""... or, where no command within the joints' limits does, this close (a bar at the edge of the reach: a
strike forgives a few millimetres, and the estimate itself is good to a few)."""


def raised(estimate: ArmEstimate, q: np.ndarray, height: float) -> np.ndarray:
    """The command `q` with ShoulderPitch turned so that the head is `height` metres higher: the whole arm
    turns rigidly about the shoulder, so what is seen there tells how the head sits at `q`, whatever the
    offsets are (unlike another IK posture)."""
    return lift_by_shoulder(estimate.head, q, height)


def step_toward(estimate: ArmEstimate, q: np.ndarray, target: np.ndarray, iterations: int = 4) -> np.ndarray:
    """From command `q`, the least joint motion (damped least squares on the estimated head's Jacobian)
    that puts the estimated head on `target`, within the joint limits."""
    lower, upper = command_limits(estimate)
    out = np.clip(np.asarray(q, float).copy(), lower, upper)
    eps = 1e-6
    for _ in range(iterations):
        head = estimate.head(out)
        error = target - head
        if float(np.linalg.norm(error)) < 1e-6:
            break
        J = np.column_stack([(estimate.head(out + e * eps) - head) / eps for e in np.eye(len(out))])
        step = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(3), error)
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


FLICK_ROOM = math.radians(8.0)
"""WristYaw kept this far from its limit on the side the strike flicks to: a blow turns it about 5 degrees
(more with a beater held far out), and the strike is refused if it would pass the limit (measured: a
corrected posture with the wrist at the IK's 5.7 degree margin could not strike the middle bar)."""


def local_step(estimate: ArmEstimate, q: np.ndarray, seen: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The command that moves a head seen at `seen` (with command `q`) onto `target`: one damped least-squares
    step through the arm's Jacobian at `q`. It relies only on how the head moves, not on where the estimate
    puts it, so a poorly known offset cannot send the arm astray."""
    lower, upper = command_limits(estimate)
    eps = 1e-6
    head = estimate.head(q)
    J = np.column_stack([(estimate.head(q + e * eps) - head) / eps for e in np.eye(len(q))])
    error = np.asarray(target, float) - np.asarray(seen, float)
    step = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(3), error)
    return np.clip(np.asarray(q, float) + step, lower, upper)


def _reference_posture(side: Side, target: np.ndarray, table: ReachTable | None) -> np.ndarray:
    """Model angles of the arm's usual posture for `target`: the reach table's, else plain IK."""
    if table is not None:
        q = table.lookup(side, target)
        if q is not None:
            return q
    return solve_ik(side, target).q


def corrected_targets(T_torso_instrument: np.ndarray, instrument: Instrument,
                      estimates: Mapping[Side, ArmEstimate | None], table: ReachTable | None = None, *,
                      hover_height: float | None = None, lower_by: float = 0.0,
                      strike_config: StrikeConfig = DEFAULT_STRIKE) -> tuple[BarTarget, ...]:
    """Every bar's target (as `kinematics.bar_targets`) with each arm's estimate applied at that bar's
    posture. An arm with estimate None is used as the model says (no servoing). `hover_height` overrides
    the instrument's; `lower_by` puts the head that much lower than the hover point (see PlayConfig)."""
    height = instrument.hover_height if hover_height is None else hover_height
    normal = T_torso_instrument[:3, 2].copy()
    n = len(instrument.bars)
    out = []
    for bar in instrument.bars:
        surface = apply(T_torso_instrument, instrument.sweet_spot(bar.index))
        hover = surface + normal * height
        solutions: dict[Side, IkSolution] = {}
        strikes: dict[Side, Strike] = {}
        problems: dict[Side, str] = {}
        for side in SIDES:
            estimate = estimates.get(side)
            try:
                if estimate is None:
                    correction = Correction(cartesian_offset=np.array([0.0, 0.0, lower_by]))
                    solution = (table.solve(side, hover, correction=correction) if table is not None
                                else solve_ik(side, hover, correction=correction))
                else:
                    solution, correction = corrected_solution(estimate, hover, table, lower_by)
                strike = plan_strike(side, solution.q, surface, normal, instrument.give, correction=correction,
                                     config=strike_config)
            except (Unreachable, StrikeError) as exc:
                problems[side] = str(exc)
                continue
            solutions[side] = solution
            strikes[side] = strike
        out.append(BarTarget(index=bar.index, note=bar.note, hover=hover, surface=surface, normal=normal,
                             give=instrument.give, default_side=default_side(bar.index, n), solutions=solutions,
                             strikes=strikes, problems=problems))
    return tuple(out)


# --- the servo loop, as pure steps ------------------------------------------------------------------------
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


@dataclass(frozen=True)
class ArmCommand:
    """Where one arm goes for the next look, and where its head should then appear."""

    side: Side
    bar: int
    q: np.ndarray
    expected_head: np.ndarray
    """Torso frame: the detector's search centre."""
    wanted_head: np.ndarray
    """Torso frame: where the head should be (the hover point)."""


@dataclass(frozen=True)
class ServoStep:
    """One look: move these arms, let them settle, take a frame, detect the heads, call `update`."""

    phase: str
    """"servo" (closing the error above the E bars) or "survey" (one look at another bar)."""
    commands: Mapping[Side, ArmCommand]
    search_radius: float
    head_yaw: float = 0.0
    """Where to turn the head (HeadYaw, rad) before the look: toward an arm whose head was not in view."""


@dataclass(frozen=True)
class ArmReport:
    status: ArmStatus
    iterations: int
    """Looks at the servo point."""
    error_px: float
    """Last image error at the servo point (distance of the centre, px)."""
    message: str = ""
    reason: str = ""
    """The detector's last word on a head not seen (technical, for logs)."""


@dataclass(frozen=True)
class ServoResult:
    estimates: Mapping[Side, ArmEstimate]
    reports: Mapping[Side, ArmReport]

    @property
    def ok(self) -> bool:
        return all(r.status in (ArmStatus.OK, ArmStatus.NOT_CONVERGED) for r in self.reports.values())

    @property
    def messages(self) -> list[str]:
        return [r.message for r in self.reports.values() if r.message]

    def usable(self) -> dict[Side, ArmEstimate]:
        return {s: e for s, e in self.estimates.items() if self.reports[s].status in (ArmStatus.OK,
                                                                                       ArmStatus.NOT_CONVERGED)}


class VisualServo:
    """The servo as a state machine without I/O: `first()` gives a step, `update(step, ...)` the next step
    or a `ServoResult`. The executor moves the arms, takes a frame and detects the heads in between.

    `sides`: the arms to servo (e.g. only one to re-servo it after missed notes); `estimates`: where to
    start from (a previous result), else no offsets."""

    def __init__(self, T_torso_instrument: np.ndarray, instrument: Instrument, calibration: Calibration,
                 table: ReachTable | None = None, config: ServoConfig = DEFAULT_SERVO,
                 sides: Sequence[Side] = SIDES, estimates: Mapping[Side, ArmEstimate] | None = None) -> None:
        self.T = T_torso_instrument
        self.instrument = instrument
        self.calibration = calibration
        self.table = table
        self.config = config
        self.sides = tuple(sides)
        self.estimates: dict[Side, ArmEstimate] = {
            s: (replace(estimates[s], observations=()) if estimates and s in estimates else ArmEstimate(s))
            for s in self.sides}
        self.prior_estimates = dict(self.estimates)
        self.points = servo_bars(instrument)
        self.iterations = dict.fromkeys(self.sides, 0)
        self.status: dict[Side, ArmStatus | None] = dict.fromkeys(self.sides)
        self.messages: dict[Side, str] = dict.fromkeys(self.sides, "")
        self.errors = dict.fromkeys(self.sides, math.nan)
        self.misses = dict.fromkeys(self.sides, 0)
        self.rejects = dict.fromkeys(self.sides, 0)
        self.lost = dict.fromkeys(self.sides, 0)
        """Misses in a row of an arm that had been seen."""
        self.restarts = dict.fromkeys(self.sides, 0)
        self.reasons: dict[Side, str] = dict.fromkeys(self.sides, "")
        """What the detector last said about an arm's head it did not find (for logs)."""
        self.widen = dict.fromkeys(self.sides, False)
        self.head_yaw = 0.0
        self._turned_for: Side | None = None
        self._camera0: np.ndarray | None = None
        """The camera pose of the last frame taken with the head straight (for the survey's view)."""
        self._survey: dict[Side, list[int]] | None = None
        self._survey_turned: dict[Side, set[int]] = {s: set() for s in self.sides}
        """Survey bars seen only with the head turned toward their arm (looked at alone)."""
        self._last_q: dict[tuple[Side, int], np.ndarray] = {}
        self._measured: dict[Side, tuple[np.ndarray, np.ndarray]] = {}
        """The last look at each arm over its servo point: (command, head position seen)."""
        self.at: dict[Side, int] = {}
        """The bar each arm was last sent over."""

    # --- geometry ------------------------------------------------------------------------------------
    def hover(self, bar: int) -> np.ndarray:
        return apply(self.T, self.instrument.hover_point(bar))

    def _command(self, side: Side, bar: int, above: float = 0.0) -> ArmCommand | None:
        """Where to send the arm so its head hovers over `bar` (`above` metres higher than the hover point);
        None if the corrected arm cannot get there."""
        hover = self.hover(bar)
        wanted = hover + self.T[:3, 2] * above
        estimate = self.estimates[side]
        last = self._last_q.get((side, bar))
        seen = self._measured.get(side)
        if seen is not None and bar == self.points[side]:
            # Servoing: from where the head was just seen, the smallest joint change that closes the error
            # (through the arm's Jacobian, as IBVS does), so the posture stays where the arm was seen.
            q_seen, head_seen = seen
            q = local_step(estimate, q_seen, head_seen, hover)
            self._last_q[(side, bar)] = q
            if above > 0:
                q = raised(estimate, q, above)
            return ArmCommand(side, bar, q, wanted, wanted)
        if last is not None:
            q = step_toward(estimate, last, hover)
        else:
            try:
                q = corrected_solution(estimate, hover, self.table)[0].q
            except Unreachable:
                return None
        self._last_q[(side, bar)] = q
        if above > 0:
            q = raised(estimate, q, above)
        return ArmCommand(side, bar, q, estimate.head(q), wanted)

    def _servo_commands(self, sides: Sequence[Side]) -> dict[Side, ArmCommand]:
        """Commands to the servo points (the first look from higher up, so that a head far lower than the
        model thinks does not land on the bars); an arm whose corrected head cannot get there must be
        re-gripped."""
        out: dict[Side, ArmCommand] = {}
        for side in sides:
            above = (self.config.approach_height if not self.estimates[side].observations
                     else self.config.retry_height * self.lost[side])  # a look from elsewhere after a miss
            command = self._command(side, self.points[side], above)
            if command is None:
                self.status[side] = ArmStatus.REGRIP
                self.messages[side] = regrip_message(side, "held so far off that I cannot reach the bars with it")
            else:
                out[side] = command
        return out

    def _survey_bars(self, side: Side, T_torso_camera: np.ndarray) -> list[int]:
        """Bars for the survey: farthest-point sampling over the bars the arm plays, starting from the servo
        point, among those whose hover point is well inside the image."""
        n = len(self.instrument.bars)
        seen = [self.points[side]]
        turned = self._turned_camera(T_torso_camera, side)
        candidates = []
        for b in playable_bars(side, n, self.config.beyond_middle):
            if b in seen:
                continue
            if self._inside(T_torso_camera, self.hover(b)):
                candidates.append(b)
            elif self._inside(turned, self.hover(b)):
                candidates.append(b)
                self._survey_turned[side].add(b)
        chosen: list[int] = []
        while candidates and len(chosen) < self.config.survey:
            best = max(candidates, key=lambda b: (min(abs(b - c) for c in seen + chosen), abs(b - n / 2 + 0.5)))
            chosen.append(best)
            candidates.remove(best)
        return chosen

    def _turned_camera(self, T_torso_camera: np.ndarray, side: Side) -> np.ndarray:
        """The camera pose of a straight-head frame with the head turned `search_yaw` toward `side`
        (HeadYaw turns about the torso's z axis through the neck)."""
        yaw = self.config.search_yaw * side.sign
        c, s = math.cos(yaw), math.sin(yaw)
        turn = np.eye(4)
        turn[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        neck = np.array(NECK_POSITION)
        turn[:3, 3] = neck - turn[:3, :3] @ neck
        return turn @ T_torso_camera

    def _inside(self, T_torso_camera: np.ndarray, point: np.ndarray) -> bool:
        model = self.calibration.camera_model()
        uv = model.project(T_torso_camera, point[None])[0]
        p = apply(inverse(T_torso_camera), point)
        if not np.all(np.isfinite(uv)) or p[2] <= 0:
            return False
        r = sphere_features(p, self.calibration)[2]
        return bool(model.inside(uv[None], r + self.config.survey_margin_px)[0])

    # --- steps ---------------------------------------------------------------------------------------
    def first(self) -> ServoStep | ServoResult:
        commands = self._servo_commands(self.sides)
        if not commands:
            return self.result()
        return self._step("servo", commands, self.config.search_radius)

    def update(self, step: ServoStep, T_torso_camera: np.ndarray, sightings: Mapping[Side, HeadSighting],
               joints: Mapping[Side, np.ndarray] | None = None) -> ServoStep | ServoResult:
        """Take in what one look saw; the next step, or the result when every arm is done.

        `joints`: each arm's angles as its encoders read them at the look. A joint can stop short of its
        command (at a stop the estimate does not know of yet: a calibration offset moves it), and what the
        look saw belongs to the angles the arm really holds; without them the commands are taken as held."""
        cfg = self.config
        for side, command in step.commands.items():
            sighting = sightings.get(side)
            servoing = step.phase == "servo"
            if servoing:
                self.iterations[side] += 1
            held = np.asarray(joints[side], float).copy() if joints and side in joints else command.q.copy()
            obs = None
            if sighting is not None and sighting.found and sighting.features is not None:
                obs = Observation(held, T_torso_camera.copy(), sighting.features.copy(), command.bar,
                                  step.phase, sighting.noise_scale)
                if not self._plausible(self.estimates[side], obs):
                    self.rejects[side] += 1
                    if self.rejects[side] < 2:
                        obs = None  # once may be a bad frame; twice means the estimate is wrong: start over
                    else:
                        self.rejects[side] = 0
                        self.restarts[side] += 1
                        self._measured.pop(side, None)
                        self.estimates[side] = ArmEstimate(side)
                        self._last_q = {k: v for k, v in self._last_q.items() if k[0] is not side}
                        if self.status[side] is not ArmStatus.NOT_SEEN:
                            self.status[side] = None  # servo again over the E bar from the new estimate
                        if self._survey is not None:
                            self._survey[side] = []
            self.widen[side] = obs is None
            if obs is None:
                if servoing and not (sighting is not None and sighting.found):
                    self.misses[side] += 1
                    if self.estimates[side].observations:
                        self.lost[side] += 1
                    self.reasons[side] = sighting.message if sighting is not None else "no frame"
                    if self.estimates[side].observations and self.lost[side] >= cfg.max_misses - 1:
                        # Seen before, but not over the bar (a dark bar in dim light): keep what was learnt
                        # and let the survey add to it.
                        self.status[side] = ArmStatus.NOT_CONVERGED
                        self.messages[side] = (f"I could not see my {side.value} beater over the red bar, so I "
                                               "check my aim on the other bars")
                    elif not self.estimates[side].observations and self.misses[side] >= cfg.max_misses:
                        # (An arm seen before is given up on only after misses in a row: a head seen in
                        # every other frame, just at the edge of what the detector accepts, is still seen.)
                        self.status[side] = ArmStatus.NOT_SEEN
                        self.messages[side] = not_seen_message(side)
                if servoing and self.status[side] is None and self.iterations[side] >= cfg.max_iterations:
                    self._give_up(side)
                continue
            self.rejects[side] = 0
            self.lost[side] = 0
            if servoing and sighting is not None and sighting.position_torso is not None:
                self._measured[side] = (held, sighting.position_torso.copy())
            estimate = replace(self.estimates[side], observations=(*self.estimates[side].observations, obs))
            self.estimates[side] = fit(estimate, self.calibration, cfg)
            if servoing and len(self.estimates[side].observations) > 1:
                wanted = sphere_features(apply(inverse(T_torso_camera), command.wanted_head), self.calibration)
                error = obs.features - wanted
                self.errors[side] = float(np.hypot(error[0], error[1]))
                if self.errors[side] <= cfg.tolerance_px and abs(error[2]) <= cfg.tolerance_rho_px:
                    self.status[side] = ArmStatus.OK
            if servoing and self.status[side] is None and self.iterations[side] >= cfg.max_iterations:
                self._give_up(side)
        if step.head_yaw == 0.0:
            self._camera0 = T_torso_camera.copy()
        self._check_grip()
        pending = [s for s in self.sides if self.status[s] is None]
        # An arm not seen yet after a miss is looked for with the head turned toward it, alone (the other
        # arm's head may leave the view); once seen, the head stays turned until that arm is done.
        turned = [s for s in pending if self.misses[s] and not self.estimates[s].observations]
        if self.head_yaw != 0.0:
            turned = [s for s in pending if s is self._turned_for] or turned
        if turned:
            side = turned[0]
            self._turned_for = side
            self.head_yaw = self.config.search_yaw * side.sign
            pending = [side]
        else:
            self.head_yaw = 0.0
        commands = self._servo_commands(pending)
        if commands:
            radius = max(self._search_radius(s) for s in commands)
            return self._step("servo", commands, radius)
        self.head_yaw = 0.0
        # Survey: one bar per arm per look (arms that are done and seen).
        if self._survey is None:
            camera = self._camera0 if self._camera0 is not None else T_torso_camera
            self._survey = {s: (self._survey_bars(s, camera) if self.status[s] in
                                (ArmStatus.OK, ArmStatus.NOT_CONVERGED) else []) for s in self.sides}
        commands = {}
        turn_for: Side | None = None
        for side in self.sides:
            while self._survey[side]:
                bar = self._survey[side][0]
                alone = bar in self._survey_turned[side]
                if alone and commands:
                    break  # a look with the head turned toward this arm comes on its own, next
                self._survey[side].pop(0)
                found = self._command(side, bar)
                if found is not None:
                    commands[side] = found
                    turn_for = side if alone else None
                    break
            if turn_for is not None:
                break
        survey_yaw = self.config.search_yaw * turn_for.sign if turn_for is not None else 0.0
        if len(commands) == 2 and _crossing(commands[Side.LEFT].bar, commands[Side.RIGHT].bar):
            self._survey[Side.RIGHT].insert(0, commands.pop(Side.RIGHT).bar)  # one at a time
        for side, command in list(commands.items()):
            other = self.at.get(side.other)
            if other is not None and side.other not in commands:
                left, right = (command.bar, other) if side is Side.LEFT else (other, command.bar)
                away = self._command(side.other, self.points[side.other]) if _crossing(left, right) else None
                if away is not None:
                    commands[side.other] = away  # out of the way
        if commands:
            return self._step("survey", commands, cfg.refined_search_radius, survey_yaw)
        return self.result()

    def _step(self, phase: str, commands: dict[Side, ArmCommand], search_radius: float,
              head_yaw: float | None = None) -> ServoStep:
        for side, command in commands.items():
            self.at[side] = command.bar
        return ServoStep(phase, commands, search_radius, self.head_yaw if head_yaw is None else head_yaw)

    def _search_radius(self, side: Side) -> float:
        """Narrow once the arm has been seen; wider again after a look that did not find it."""
        cfg = self.config
        if not self.estimates[side].observations:
            return cfg.search_radius * (1.0 + 0.5 * self.misses[side])
        return cfg.search_radius if self.widen[side] else cfg.refined_search_radius

    def _give_up(self, side: Side) -> None:
        if self.estimates[side].observations:
            self.status[side] = ArmStatus.NOT_CONVERGED
            self.messages[side] = (f"my {side.value} beater did not settle where I wanted it "
                                   f"({self.errors[side]:.1f} px off after {self.iterations[side]} looks)")
        else:
            self.status[side] = ArmStatus.NOT_SEEN
            self.messages[side] = not_seen_message(side)

    def _plausible(self, estimate: ArmEstimate, obs: Observation) -> bool:
        """Is a sighting consistent with the estimate so far (within `gate` standard deviations)? Always
        true for an arm not seen yet (the prior is broad)."""
        if not estimate.observations or estimate.covariance is None:
            return True
        s, J = _feature_model(estimate, obs, estimate.theta, self.calibration)
        W = _whitener(obs, estimate, estimate.theta, self.calibration, self.config)
        noise = np.linalg.inv(W.T @ W)
        cov = noise + J @ estimate.covariance @ J.T
        r = obs.features - s
        return float(r @ np.linalg.solve(cov, r)) <= self.config.gate ** 2

    def _check_grip(self) -> None:
        """A head that sits farther from where the model puts it than any calibration error explains is a
        beater held wrong: the combined offset at the servo point, which the looks pin down well (unlike
        how it splits into joint offsets and grip)."""
        for side in self.sides:
            estimate = self.estimates[side]
            if self.status[side] is ArmStatus.NOT_SEEN or not estimate.observations:
                continue
            q = estimate.observations[0].q
            offset = estimate.head(q) - arm_model(side).head(q)
            if float(np.linalg.norm(offset)) > self.config.regrip_offset:
                pose = arm_model(side).pose(q)
                along = float(offset @ pose.stick) * 1000
                why = (f"held {abs(along):.0f} mm too far {'out' if along > 0 else 'in'}"
                       if abs(along) > 0.7 * np.linalg.norm(offset) * 1000
                       else f"{np.linalg.norm(offset) * 1000:.0f} mm from where it belongs")
                self.status[side] = ArmStatus.REGRIP
                self.messages[side] = regrip_message(side, why)

    def result(self) -> ServoResult:
        reports = {s: ArmReport(self.status[s] or ArmStatus.NOT_CONVERGED, self.iterations[s], self.errors[s],
                                self.messages[s], self.reasons[s]) for s in self.sides}
        return ServoResult(dict(self.estimates), reports)


def _crossing(left_bar: int, right_bar: int) -> bool:
    """Would the heads come within three bars of each other (or the arms cross)?"""
    return left_bar > right_bar - 3


def slipped(estimate: ArmEstimate, q: np.ndarray, sighting: HeadSighting, config: ServoConfig = DEFAULT_SERVO
            ) -> float | None:
    """How far (m) a head seen while hovering at command `q` is from where the estimate puts it, if more
    than `slip_distance` (the beater moved in the hand); None if it is where expected."""
    if not sighting.found or sighting.position_torso is None:
        return None
    distance = float(np.linalg.norm(sighting.position_torso - estimate.head(q)))
    return distance if distance > config.slip_distance else None


__all__ = ["DEFAULT_SERVO", "ArmCommand", "ArmEstimate", "ArmReport", "ArmStatus", "Observation", "ServoConfig",
           "ServoResult", "ServoStep", "VisualServo", "corrected_solution", "corrected_targets", "fit",
           "hand_rotation", "not_seen_message", "playable_bars", "regrip_message", "servo_bars", "slipped"]

