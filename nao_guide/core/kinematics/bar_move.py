"""Moves between two bars' hover postures that clear the bars in between, and when the arm really arrives.

A fast joint-space move does not follow its command: each joint lags it by 20-30 ms (`ARM_SERVOS`), and
a lagging arm sags. Measured in the simulation, a move over two to five bars at 0.6 of the joints' top
speed with the head lifted 8 mm half-way dragged the head across the bars in between in 15 of 40 moves
(a stray note each), and after an inward move the head was still up to 10 mm high when the next strike
began. So each move is planned through the servo models: the head's path as the joints will follow it is
predicted (to within 1-4 mm of the simulated arm's), the lift is raised (and the move slowed) until that
path clears the bars it passes over, and the next strike waits until the head has come down near enough.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics.approach import approach_signs, approached
from nao_guide.core.kinematics.servo_model import ServoModel
from nao_guide.core.kinematics.trajectory import Trajectory

Head = Callable[[np.ndarray], np.ndarray]
"""Where the beater head is (torso frame) for an arm's five commanded angles."""

ARM_SERVOS: dict[str, ServoModel] = {
    "ShoulderPitch": ServoModel(frequency=95.0, damping=1.45),
    "ShoulderRoll": ServoModel(frequency=60.0, damping=0.87),
    "ElbowYaw": ServoModel(frequency=65.0, damping=0.72),
    "ElbowRoll": ServoModel(frequency=100.0, damping=1.4),
    "WristYaw": ServoModel(frequency=320.0, damping=1.3),
}
"""How each arm joint follows its command: identified with `identify_servo` from six moves between bars
per joint in the simulation. The joints are coupled, so a joint's figures vary from move to move (the
shoulder's frequency from 87 to 290 rad/s); these sit at the slower end, which predicts more lag, the
safe side for clearing the bars. A real NAO's are to be identified the same way."""

SPEED_ROUNDING = 1.001
"""A move stretched to the joints' top speed is stretched this much more (rounding must not exceed it)."""

REPEATED_ROOT = 1e-9
"""Roots of a servo model's recurrence closer than this are taken as one (critical damping)."""
CEILING_ROUNDING = 1e-9
"""A path's gap (m) within this of the gap where it starts is taken as equal (rounding of the vectorised sums)."""

SHOULDER_PITCH = 0
"""Index of ShoulderPitch in an arm's joint vector: the thesis' joint for height."""


@dataclass(frozen=True)
class BarSurface:
    """One bar's top as a move must clear it (torso frame)."""

    centre: np.ndarray
    normal: np.ndarray
    across: np.ndarray
    """Unit vector along the row of bars (across this bar)."""
    half_width: float


def bar_surfaces(T_torso_instrument: np.ndarray, instrument: Instrument) -> list[BarSurface]:
    """Every bar's top where the instrument stands (T_torso_instrument), as moves must clear them."""
    T = T_torso_instrument
    return [BarSurface(apply(T, instrument.sweet_spot(b.index)), T[:3, 2].copy(), T[:3, 0].copy(), 0.5 * b.width)
            for b in instrument.bars]


@dataclass(frozen=True)
class MoveConfig:
    """How moves between bars are shaped. Metres and seconds."""

    speed_fraction: float = 0.6
    """Share of the joints' top speed the command moves at (before any slowing down)."""
    lift: float = 0.0
    """The least lift (ShoulderPitch, at `lift_at`): none, since between neighbours a joint-space move's
    sag of up to 5 mm mostly fits in the 7 mm a hovering head leaves; the prediction says when it does not."""
    lift_step: float = 0.004
    max_lift: float = 0.032
    durations: tuple[float, ...] = (0.75, 1.0, 1.3, 1.7, 2.2)
    """Durations tried, shortest first, as shares of the move at `speed_fraction` (each with the lifts from
    `lift` up to `max_lift`): the first that clears the bars is taken."""
    lift_at: float = 0.4
    """Where the lifted key sits in the move (share of its duration): early, because the arm lags."""
    clearance: float = 0.006
    """Least predicted gap between the head and any bar it passes over: measured against the simulated arm,
    the prediction is within 1.5 mm on a move to a neighbour and 4.4 mm on a leap of four bars; in the lab
    (sagging, warming arms, beaters creeping in the hand) 4 mm left the heads brushing the next bar after
    a strike (89 stray contacts in two bench play trials; 6 mm: 7). A hovering head leaves about 7 mm."""
    ready_above: float = 0.006
    """The strike may start once the predicted head stays no more than this above its place over the goal
    bar (it is still coming down from the lift, or the lagging arm holds it up): a strike started higher
    falls short. The arm need not have settled otherwise: that takes 80 ms more after an ordinary move, and
    a strike started a few millimetres beside or below its place still hits its bar (bench play)."""
    shortest: float = 0.05
    """No move is commanded faster than this (s)."""
    calm_speed_fraction: float = 0.2
    """Where the music leaves time, a move goes at this share of the joints' top speed instead (planned the
    same way), ..."""
    calm_lift: float = 0.008
    """... lifted at least this much (the lab arm's head hovers up to 6 mm lower than its estimate says: bench
    play trial 1, a calm move without a lift still brushed the bar it left or went to, 9 stray contacts in
    the tuning piece and the scale; with 8 mm, none; with 10 mm of predicted clearance instead, 1), taking
    at least `calm_shortest` (a move to the next bar is over in 50 ms at the fastest, and a jerk that short
    drops the lab arm's head onto the bars) ..."""
    calm_shortest: float = 0.15
    """(s) ..."""
    after_strike: float = 0.10
    """... and starts up to this long after the strike before it has ended (s): the arm is still springing
    back from the bar then, and the servo models' prediction starts from an arm at rest. Measured in the lab
    world (bench play trials 1 and 5, tuning piece and scale): a 50 ms move to the next bar begun as the
    strike's command ended dived onto the bar it left or the one it went to (5 stray contacts each); waiting
    0.1 s left 4 and 0, and the stray heads still fell at 0.25 m/s at the end of the fast move."""
    sample: float = 5e-4
    """Step of the servo prediction (s)..."""
    look_every: float = 0.004
    """... and of the head's predicted path checked against the bars (s)."""
    tail: float = 0.25
    """How long after the command ends the prediction runs, to see when the head has come down (s)."""


DEFAULT_MOVE = MoveConfig()


@dataclass(frozen=True)
class BarMove:
    times: np.ndarray
    """Key times after the start (the first key comes after 0: the arm starts where it is)."""
    angles: np.ndarray
    """Key poses; the last is the goal."""
    arrival: float
    """When the arm, lagging its command, is near enough over the goal bar to strike (s after the start):
    the command's end, or later when the head is still coming down from the lift then."""
    clearance: float
    """Least predicted gap between the head and the bars it passes over (m)."""
    lift: float


def lift_by_shoulder(head: Head, q: np.ndarray, height: float) -> np.ndarray:
    """The command `q` with ShoulderPitch turned so that the head is `height` metres higher: the whole arm
    turns rigidly about the shoulder."""
    out = np.asarray(q, float).copy()
    z0 = head(out)[2]
    for _ in range(4):
        eps = 1e-4
        z = head(out)[2]
        dz = (head(out + np.eye(len(out))[SHOULDER_PITCH] * eps)[2] - z) / eps
        if abs(dz) < 1e-6:
            break
        out[SHOULDER_PITCH] += (z0 + height - z) / dz
    return out


def follow(names: Sequence[str], trajectory: Trajectory, times: np.ndarray, dt: float) -> np.ndarray:
    """The joints' angles at `times` as they follow `trajectory` through their servo models, starting at rest
    on the trajectory's first pose. Each model, stepped by `dt` (semi-implicit Euler: speed, then angle), is
    the recurrence e[k+1] = a1 e[k] + a2 e[k-1] + g d[k] of the lag e behind the start for the command's d:
    a linear filter, applied to the whole move at once as a convolution with its impulse response."""
    models = [ARM_SERVOS[n[1:] if n[1:] in ARM_SERVOS else n] for n in names]
    grid = np.arange(times[0], times[-1] + dt, dt)
    commands, _ = trajectory.sample_many(grid)
    start = commands[0]
    n = len(grid)
    size = 1 << (2 * n - 1).bit_length()
    out = np.empty_like(commands)
    for j, m in enumerate(models):
        response = _step_response(m, dt, n)
        lag = np.fft.irfft(np.fft.rfft(commands[:, j] - start[j], size) * np.fft.rfft(response, size), size)[:n]
        out[:, j] = start[j] + lag
    return np.column_stack([np.interp(times, grid, out[:, j]) for j in range(len(names))])


def _step_response(model: ServoModel, dt: float, n: int) -> np.ndarray:
    """h[k]: how the stepped model's angle answers a command of 1 held for one step at k = 0 (h[0] = 0,
    h[1] = g, h[k] = a1 h[k-1] + a2 h[k-2]), in closed form through the recurrence's two roots."""
    w2, c = model.frequency ** 2, 2.0 * model.damping * model.frequency
    g = dt * dt * w2
    a1, a2 = 2.0 - c * dt - g, -(1.0 - c * dt)
    p1, p2 = np.roots([1.0, -a1, -a2]).astype(complex)
    k = np.arange(n)
    if abs(p1 - p2) < REPEATED_ROOT:  # critically damped: the two roots are one
        return np.real(g * k * p1 ** np.maximum(k - 1, 0))
    return np.real(g * (p1 ** k - p2 ** k) / (p1 - p2))


def clearance(points: np.ndarray, bars: Sequence[BarSurface]) -> float:
    """Least gap (m) between a head at `points` (N x 3, its centre) and the bars' tops."""
    best = math.inf
    for bar in bars:
        rel = points - bar.centre
        height = rel @ bar.normal
        beside = np.maximum(np.abs(rel @ bar.across) - bar.half_width, 0.0)
        gap = np.hypot(beside, np.maximum(height, 0.0)) - nm.BEATER_HEAD_RADIUS
        best = min(best, float(gap.min()))
    return best


def plan_bar_move(side: nm.Side, head: Head, start: np.ndarray, goal: np.ndarray,
                  bars: Sequence[BarSurface], normal: np.ndarray, config: MoveConfig = DEFAULT_MOVE) -> BarMove:
    """The move from hover posture `start` to `goal` of `side`'s arm: the lowest lift (and the fastest
    duration) whose predicted path clears `bars` (those it passes over, the two it goes between included)
    by `config.clearance`, else the one that clears most. `normal`: the bars' up direction."""
    names = nm.arm_joint_names(side)
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    fastest = nm.min_duration(names, start, goal) / config.speed_fraction
    # each share of the fastest move, none shorter than `shortest` (so a short move may have fewer to try)
    durations = sorted({max(fastest * stretch, config.shortest) for stretch in config.durations})
    wanted = head(goal)
    lifts = np.arange(config.lift, config.max_lift + 1e-9, config.lift_step)
    # every predicted path starts where the head is now, so none clears the bars by more than it does there
    ceiling = clearance(head(start)[None, :], bars) - CEILING_ROUNDING
    best: BarMove | None = None
    signs = approach_signs(side, head, goal, normal)
    for planned in durations:
        for lift in lifts:
            lifted = lift_by_shoulder(head, start + config.lift_at * (goal - start), float(lift))
            # every joint arrives from its own side (approach.py), within its limits, as every command
            middle = nm.clamp_angles(names, approached(lifted, goal, signs))
            duration = planned
            keys = np.vstack([start, middle, goal])
            trajectory = Trajectory(names, np.array([0.0, config.lift_at * duration, duration]), keys)
            ratio = trajectory.max_speed_ratio()
            if ratio > 1.0:  # the lift made ShoulderPitch too fast: stretch to keep within its top speed
                duration *= ratio * SPEED_ROUNDING
                trajectory = Trajectory(names, np.array([0.0, config.lift_at * duration, duration]), keys)
            t = np.arange(0.0, duration + config.tail, config.sample)
            every = max(1, round(config.look_every / config.sample))
            t_seen = t[::every]
            path = np.array([head(p) for p in follow(names, trajectory, t, config.sample)[::every]])
            gap = clearance(path, bars)
            late = np.nonzero((path - wanted) @ normal > config.ready_above)[0]
            ready = float(t_seen[min(late[-1] + 1, len(t_seen) - 1)]) if len(late) else 0.0
            move = BarMove(trajectory.times[1:].copy(), trajectory.angles[1:].copy(), max(ready, duration), gap,
                           float(lift))
            if gap >= config.clearance:
                return move
            if best is None or gap > best.clearance:
                best = move
            if best.clearance >= ceiling:  # as clear as any can be (the head starts low: after a strike)
                return best
    assert best is not None
    return best


__all__ = ["ARM_SERVOS", "DEFAULT_MOVE", "BarMove", "BarSurface", "MoveConfig", "bar_surfaces", "clearance", "follow",
           "lift_by_shoulder", "plan_bar_move"]
