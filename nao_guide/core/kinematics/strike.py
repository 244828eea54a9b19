"""The strike: from hover, flick the head down onto the bar with WristYaw, and rebound to hover.

Only WristYaw moves, so the head travels on a circle about the forearm axis and every height on the way
has a closed form. The command aims the head a few millimetres through the bar's top (`follow_through`):
the bar stops the head on its way down, at speed, whether the real head waits where the estimate says or a
little higher. It waits there until the lagging joint has brought the head onto the bar, and returns.
When that happens is predicted with a servo model of the joint (`ServoModel`), so the strike carries its
expected contact time and a player can start it that long before a note's onset.
Timing respects the joint's top speed (nao_model); no key leaves the joint limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model
from nao_guide.core.kinematics.approach import APPROACH
from nao_guide.core.kinematics.model import NO_CORRECTION, WRIST_YAW, ArmModel, Correction, arm_model
from nao_guide.core.kinematics.servo_model import ServoModel
from nao_guide.core.nao_model import Side

WRIST_SERVO = ServoModel(frequency=314.0, damping=0.99)
"""NAO's WristYaw servo as the simulation has it (identified from the simulated wrist's step response
with `identify_servo`; tests/test_kinematics_sim.py checks it still holds)."""

MAX_FOLLOW_THROUGH = 0.006
"""Deepest a strike's command may aim the head below the bar's top (m): what stops it there is the bar,
pressed against its mounts by the wrist's servo for the strike's hold, so deeper only presses harder."""

Shape = Callable[[np.ndarray, float], np.ndarray]
"""A normalised motion profile: (time since the phase began, phase duration) -> share of the travel."""
Phase = tuple[float, float, float, Shape]
"""(duration, start angle, end angle, shape)."""


@dataclass(frozen=True)
class StrikeConfig:
    """Shape and timing of a strike. Lengths in metres, times in seconds."""

    lift: float = 0.0
    """How far the head first rises above hover (a wind-up). With a servo as slow as the simulated
    wrist it only costs time: the blow's speed comes from the servo's approach, not the command's."""
    follow_through: float = 0.0045
    """The command aims the head's surface this far (m) below the bar's top: a head that waits higher than
    its estimate by less than this, less the bar's give, still meets the bar at speed. A command ending at
    the bar's give met a head a millimetre high at the end of its flick, softly and late, and missed one two
    millimetres high (a worn arm's noise is 0.4 degrees a move, 1.4 mm at the head). Measured in the lab
    (bench play, four worn trials, seed 0, 244 notes): 68 % right and 94 strays at 0.9 of the give (1.35
    mm), 95 % and 30 strays at 4.5 mm (95 % and 35 with servo/geometry.py's HOVER_RAISES too)."""
    speed_fraction: float = 0.8
    """Share of WristYaw's top speed the command may use."""
    min_segment: float = 0.02
    """Shortest downstroke, lift and rebound."""
    contact_hold: float = 0.02
    """The command stays at the bottom this long after the expected contact, then rebounds: a lab arm lags
    its servo model (softer, warmer, recoiling from the flick), and a command that rebounds sooner lifts a
    head that was still on its way. Measured in the lab world (bench trial 0, hover raised 0 / 2 / 4 mm, 27
    notes each): 26 / 17 / 10 right with 10 ms, 27 / 24 / 11 with 25 ms, 27 / 24 / 15 with 40 ms, 27 / 25 /
    16 with 70 ms. Each 10 ms makes a strike that much longer (20 ms keeps every shipped song playable at
    1.1 times its tempo, with the rebound's return onto hover), and a head left too long on a bar damps it.
    An arm whose wrist was read to lag its servo model (performer/wrist.py) holds its lag longer still
    (`corrected_targets`' `lateness`)."""
    key_interval: float = 0.005
    """Time between trajectory keys: dense enough that the robot's interpolation does not matter."""
    max_flick_tilt: float = math.radians(40.0)
    """A posture whose flick direction leans more than this from vertical does not strike down."""
    limit_margin: float = 0.01
    """Keep WristYaw this far (rad) inside its limits."""
    servo: ServoModel = WRIST_SERVO
    """How WristYaw follows its command; identify it on a real robot with `identify_servo`."""
    horizon: float = 0.5
    """Longest wait for the head to reach the bar before the strike is called impossible."""
    approach: float = APPROACH
    """The rebound turns WristYaw this far (rad) past hover before coming back down onto it (approach.py) ..."""
    settle_back: float = 0.01
    """... in at least this long (s; as fast as the joint's top speed allows: each millisecond here is one a
    song's next note waits for)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.follow_through <= MAX_FOLLOW_THROUGH:
            raise ValueError(f"follow_through {self.follow_through * 1000:.1f} mm must be in (0, "
                             f"{MAX_FOLLOW_THROUGH * 1000:.0f}] mm: the command may aim at most that far "
                             "below the bar's top")
        if self.lift < 0.0:
            raise ValueError(f"lift {self.lift} must not be negative")


DEFAULT_STRIKE = StrikeConfig()
_PREDICTION_STEP = 5e-4
"""Sampling of the command when predicting the contact, s."""


class StrikeError(ValueError):
    """A strike from this posture is impossible (the flick cannot reach the bar within the limits)."""


@dataclass(frozen=True)
class Strike:
    """One blow, as joint keys relative to the moment `Robot.follow_trajectory` is called."""

    side: Side
    joint_names: tuple[str, ...]
    times: np.ndarray
    """Key times (s), strictly increasing, the first one after 0."""
    angles: np.ndarray
    """Commanded angles, one row of five per key; the last row is the hover posture again."""
    contact_time: float
    """When the head is expected to touch the bar (s after the call), the servo's lag included."""
    contact_speed: float
    """Expected speed of the head toward the bar at contact (m/s), by the servo model."""
    depth: float
    """Deepest commanded point of the head's surface below the bar's top (m, at most `follow_through`)."""
    hover: np.ndarray
    """The hover posture the strike starts from and returns to."""

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Commanded angles at `t` seconds after the start (linear between keys; hover before and after)."""
        ts = np.concatenate([[0.0], self.times])
        keys = np.vstack([self.hover, self.angles])
        t = np.asarray(t, float)
        return np.stack([np.interp(t, ts, keys[:, j]) for j in range(keys.shape[1])], axis=-1)


def merge_strikes(strikes: list[tuple[Strike, float]], interval: float = 0.005
                  ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """One trajectory (names, times, angles) for `Robot.follow_trajectory` in which both arms strike,
    each `(strike, start)` beginning `start` seconds after the call (a chord: starts chosen so that the
    contact times coincide). At most one strike per arm; each arm waits at its hover until its start."""
    sides = [strike.side for strike, _ in strikes]
    if len(set(sides)) != len(sides):
        raise ValueError("merge_strikes takes at most one strike per arm")
    if any(start < 0 for _, start in strikes):
        raise ValueError("strike starts must not be negative")
    names = tuple(n for strike, _ in strikes for n in strike.joint_names)
    end = max(start + strike.duration for strike, start in strikes)
    count = max(1, math.ceil(end / interval - 1e-9))
    times = np.linspace(end / count, end, count)
    angles = np.hstack([strike.at(times - start) for strike, start in strikes])
    return names, times, angles


@dataclass(frozen=True)
class _Circle:
    """Height of the head's lowest point above the bar's top as WristYaw turns by phi:
    h(phi) = c + a cos(phi) + b sin(phi)."""

    c: float
    a: float
    b: float
    radius: float
    """Distance of the head centre from the forearm axis (m)."""

    def height(self, phi: float | np.ndarray) -> float | np.ndarray:
        return self.c + self.a * np.cos(phi) + self.b * np.sin(phi)

    def rate(self, phi: float) -> float:
        """dh/dphi."""
        return -self.a * math.sin(phi) + self.b * math.cos(phi)

    def angle_at(self, height: float, direction: float) -> float:
        """The smallest turn in `direction` (+1 or -1) from phi = 0 that brings the head to `height`."""
        rho = math.hypot(self.a, self.b)
        k = (height - self.c) / rho
        if abs(k) > 1.0:
            raise StrikeError(f"the flick cannot bring the head to {height * 1000:.1f} mm from the bar "
                              f"(it spans {(self.c - rho) * 1000:.1f} to {(self.c + rho) * 1000:.1f} mm)")
        phi0 = math.atan2(self.b, self.a)
        candidates = []
        for root in (phi0 + math.acos(k), phi0 - math.acos(k)):
            phi = (root * direction) % (2 * math.pi)  # turn measured in `direction`, in [0, 2 pi)
            candidates.append(phi)
        return direction * min(candidates)


def _circle(arm: ArmModel, q_model: np.ndarray, offset: np.ndarray, surface: np.ndarray,
            normal: np.ndarray) -> _Circle:
    pose = arm.pose(q_model)
    grip, head = pose.grip + offset, pose.head + offset
    u = head - grip
    v = np.cross(pose.forearm, u)
    c = float(normal @ (grip - surface)) - nao_model.BEATER_HEAD_RADIUS
    return _Circle(c=c, a=float(normal @ u), b=float(normal @ v), radius=float(np.linalg.norm(u)))


def _cosine(t: np.ndarray, T: float) -> np.ndarray:
    """0 -> 1 with zero speed at both ends; peak speed pi/2 per T."""
    return 0.5 - 0.5 * np.cos(np.pi * t / T)


def _ease_in(t: np.ndarray, T: float) -> np.ndarray:
    """0 -> 1 from rest, fastest at the end (speed pi/2 per T there): the downstroke."""
    return 1.0 - np.cos(0.5 * np.pi * t / T)


def _segment_time(travel: float, top_speed: float, config: StrikeConfig) -> float:
    """Duration of a cosine-shaped segment whose peak speed (pi/2 travel / T) stays under `top_speed`."""
    return max(config.min_segment, 0.5 * math.pi * abs(travel) / top_speed)


def plan_strike(
    side: Side,
    q_hover: np.ndarray,
    surface: np.ndarray,
    normal: np.ndarray,
    give: float,
    *,
    correction: Correction = NO_CORRECTION,
    config: StrikeConfig = DEFAULT_STRIKE,
    arm: ArmModel | None = None,
) -> Strike:
    """Joint keys for one blow from the hover posture `q_hover` (commanded angles) onto the bar whose
    top passes through `surface` with upward unit normal `normal` (torso frame)."""
    arm = arm or arm_model(side)
    q_hover = np.asarray(q_hover, float)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    circle = _circle(arm, q_hover + correction.joint_offsets, correction.cartesian_offset,
                     np.asarray(surface, float), normal)
    rate = circle.rate(0.0)
    tilt = math.acos(min(1.0, abs(rate) / circle.radius))
    if tilt > config.max_flick_tilt:
        raise StrikeError(f"the {side.value} wrist flicks {math.degrees(tilt):.0f} degrees off vertical here"
                          f" (at most {math.degrees(config.max_flick_tilt):.0f}): this posture cannot strike down")
    down = -1.0 if rate > 0 else 1.0
    h_hover = float(circle.height(0.0))
    if h_hover <= 0.0:
        raise StrikeError(f"the {side.value} beater head is not above the bar at hover "
                          f"({h_hover * 1000:.1f} mm): hover higher")
    lo = arm.lower[WRIST_YAW] + config.limit_margin - q_hover[WRIST_YAW]
    hi = arm.upper[WRIST_YAW] - config.limit_margin - q_hover[WRIST_YAW]
    phi_bottom = _bottom_angle(circle, config.follow_through, min(give, config.follow_through), down, lo, hi,
                               f"the {side.value} WristYaw")
    phi_lift = _lift_angle(circle, h_hover + config.lift, -down, lo, hi) if config.lift > 0 else 0.0

    top_speed = config.speed_fraction * arm.max_speed[WRIST_YAW]
    phases: list[Phase] = []
    if phi_lift != 0.0:
        phases.append((_segment_time(phi_lift, top_speed, config), 0.0, phi_lift, _cosine))
    phases.append((_segment_time(phi_bottom - phi_lift, top_speed, config), phi_lift, phi_bottom, _ease_in))
    t_bottom = sum(p[0] for p in phases)

    # When does the lagging joint bring the head onto the bar? Hold the bottom and watch.
    t_watch, phi_cmd = _sample([*phases, (config.horizon, phi_bottom, phi_bottom, _cosine)],
                               _PREDICTION_STEP)
    t_watch, phi_cmd = np.concatenate([[0.0], t_watch]), np.concatenate([[0.0], phi_cmd])
    phi_real = config.servo.respond(t_watch, phi_cmd)
    heights = np.asarray(circle.height(phi_real))
    below = np.nonzero(heights <= 0.0)[0]
    if len(below) == 0:
        raise StrikeError(f"the {side.value} beater would not reach the bar within {config.horizon:.2f} s")
    k = int(below[0])
    share = heights[k - 1] / (heights[k - 1] - heights[k])
    contact_time = float(t_watch[k - 1] + share * (t_watch[k] - t_watch[k - 1]))
    contact_speed = float(abs(heights[k] - heights[k - 1]) / (t_watch[k] - t_watch[k - 1]))

    dwell = max(0.0, contact_time + config.contact_hold - t_bottom)
    if dwell > 0.0:
        phases.append((dwell, phi_bottom, phi_bottom, _cosine))
    # The rebound rises past hover by the approach and comes back down onto it: the wrist then waits in its
    # gears' play as after every move (approach.py), and the next downstroke has none to cross.
    over = max(lo, min(hi, -down * config.approach))
    phases.append((_segment_time(phi_bottom - over, top_speed, config), phi_bottom, over, _cosine))
    phases.append((max(config.settle_back, 0.5 * math.pi * abs(over) / top_speed), over, 0.0, _cosine))
    times, phis = _sample(phases, config.key_interval)

    angles = np.repeat(q_hover[None, :], len(times), axis=0)
    angles[:, WRIST_YAW] = q_hover[WRIST_YAW] + phis
    angles[-1] = q_hover
    return Strike(
        side=side, joint_names=arm.joint_names, times=times, angles=angles,
        contact_time=contact_time, contact_speed=contact_speed,
        depth=-float(np.min(circle.height(phis))), hover=q_hover.copy(),
    )


def _bottom_angle(circle: _Circle, wanted: float, least: float, down: float, lo: float, hi: float,
                  joint: str) -> float:
    """The flick's deepest turn: the head `wanted` below the bar's top, or as deep as the circle and the
    joint's range [lo, hi] allow where that is less, but at least `least` (the bar's give: a head that does
    not press the bar in barely sounds it)."""
    deepest = math.hypot(circle.a, circle.b) - circle.c  # the circle's lowest point below the bar's top
    phi = circle.angle_at(-max(least, min(wanted, deepest * (1 - 1e-9))), down)  # refused: not even `least`
    if lo <= phi <= hi:
        return phi
    limit = min(max(phi, lo), hi)
    if -float(circle.height(limit)) < least:
        raise StrikeError(f"{joint} would leave its range to reach the bar "
                          f"({math.degrees(phi):.0f} degrees from hover)")
    return limit


def _lift_angle(circle: _Circle, height: float, direction: float, lo: float, hi: float) -> float:
    """WristYaw turn that lifts the head to `height`, shortened to what the joint range allows."""
    rho = math.hypot(circle.a, circle.b)
    height = min(height, circle.c + rho * (1 - 1e-9))
    phi = circle.angle_at(height, direction)
    return min(max(phi, lo), hi)


def _sample(phases: list[Phase], interval: float) -> tuple[np.ndarray, np.ndarray]:
    """Keys every `interval` seconds through the phases, each phase's end exactly on a key."""
    times: list[np.ndarray] = []
    values: list[np.ndarray] = []
    t0 = 0.0
    for duration, start, end, shape in phases:
        n = max(1, math.ceil(duration / interval - 1e-9))
        t = np.linspace(duration / n, duration, n)
        times.append(t0 + t)
        values.append(start + (end - start) * shape(t, duration))
        t0 += duration
    return np.concatenate(times), np.concatenate(values)
