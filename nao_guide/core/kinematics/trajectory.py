"""Joint trajectories through key poses, timed so no joint exceeds its top speed.

The simulation follows these exactly, a real NAO is streamed the same samples, and the strike planner uses
the same interpolation to predict when a beater meets a bar.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core import nao_model as nm

_SPEED_SAMPLES = 24
"""Points per segment at which the speed limit is checked."""


def _tangents(times: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Monotone cubic tangents: zero at both ends and where the motion turns, so no key is overshot."""
    n = len(times)
    m = np.zeros_like(keys)
    if n < 3:
        return m
    slopes = np.diff(keys, axis=0) / np.diff(times)[:, None]
    for k in range(1, n - 1):
        a, b = slopes[k - 1], slopes[k]
        same = (a * b) > 0
        m[k] = np.where(same, 2 * a * b / np.where(same, a + b, 1.0), 0.0)
    return m


def _hermite(t0: float | np.ndarray, t1: float | np.ndarray, q0: np.ndarray, q1: np.ndarray, m0: np.ndarray,
             m1: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles and speeds at `t` within one segment: `t` a time, or a column of times (N x 1) with the
    keys and tangents broadcast against it (then N x joints)."""
    h = t1 - t0
    s = (t - t0) / h
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    q = h00 * q0 + h10 * h * m0 + h01 * q1 + h11 * h * m1
    v = (d00 * q0 + d10 * h * m0 + d01 * q1 + d11 * h * m1) / h
    return q, v


@dataclass(frozen=True)
class Trajectory:
    """Key poses `angles[k]` reached at `times[k]` (seconds from the start; times[0] == 0 is the start)."""

    names: tuple[str, ...]
    times: np.ndarray
    angles: np.ndarray
    tangents: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tangents", _tangents(self.times, self.angles))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        return self.sample_with_velocity(t)[0]

    def sample_with_velocity(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if t <= 0.0:
            return self.angles[0].copy(), np.zeros(len(self.names))
        if t >= self.duration:
            return self.angles[-1].copy(), np.zeros(len(self.names))
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        m = self.tangents
        return _hermite(self.times[k], self.times[k + 1], self.angles[k], self.angles[k + 1], m[k], m[k + 1], t)

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Angles and speeds at each of `times` (N x joints each): `sample_with_velocity` for many times at
        once, for predicting a whole move."""
        t = np.asarray(times, float).reshape(-1)
        n = len(self.times) - 1
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, n - 1)
        m = self.tangents
        q, v = _hermite(self.times[k][:, None], self.times[k + 1][:, None], self.angles[k], self.angles[k + 1],
                        m[k], m[k + 1], t[:, None])
        before, after = t <= 0.0, t >= self.duration
        q[before], q[after] = self.angles[0], self.angles[-1]
        v[before | after] = 0.0
        return q, v

    def max_speed_ratio(self) -> float:
        """Largest joint speed over its limit along the way (<= 1 means within the limits)."""
        limits = np.array([nm.JOINTS[n].max_speed for n in self.names])
        s = np.linspace(0, 1, _SPEED_SAMPLES)[:, None]
        worst = 0.0
        m = self.tangents
        for k in range(len(self.times) - 1):
            t = self.times[k] + s * (self.times[k + 1] - self.times[k])
            _, v = _hermite(self.times[k], self.times[k + 1], self.angles[k], self.angles[k + 1], m[k], m[k + 1], t)
            worst = max(worst, float(np.max(np.abs(v) / limits)))
        return worst


def plan(names: list[str] | tuple[str, ...], start: np.ndarray, times: np.ndarray | Sequence[float],
         keys: np.ndarray | Sequence[Sequence[float] | np.ndarray]) -> Trajectory:
    """A safe trajectory from `start` through `keys` at `times` (from now): every key clamped to the joint
    limits, and any segment that would be too fast for a joint stretched until it is not."""
    names = tuple(names)
    keys = np.atleast_2d(np.asarray(keys, float))
    times = np.asarray(times, float).reshape(-1)
    if len(times) != len(keys):
        raise ValueError(f"{len(times)} times for {len(keys)} key poses")
    if np.any(np.diff(np.concatenate([[0.0], times])) < 0):
        raise ValueError("key times must not decrease")
    clamped = np.array([nm.clamp_angles(names, k) for k in keys])
    all_keys = np.vstack([nm.clamp_angles(names, np.asarray(start, float)), clamped])
    durations = np.diff(np.concatenate([[0.0], times]))
    for k in range(len(durations)):
        durations[k] = max(durations[k], nm.min_duration(names, all_keys[k], all_keys[k + 1]), 1e-3)
    for _ in range(8):
        traj = Trajectory(names, np.concatenate([[0.0], np.cumsum(durations)]), all_keys)
        ratio = traj.max_speed_ratio()
        if ratio <= 1.0 + 1e-9:
            return traj
        durations *= ratio * 1.02
    return traj
