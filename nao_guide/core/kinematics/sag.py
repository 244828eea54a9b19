"""Where a loaded arm really stops: the sag its encoders show, learnt through the session, taken off commands.

A NAO's joint servos are proportional: an arm held out against gravity stops short of its command by the
torque it needs over the servo's stiffness, most of a degree at the shoulder with a beater in the hand,
more as the motors warm through the day. The servo's estimate (core/servo/estimate.py) models the head for
the angles the encoders read, so a command that ignores the sag leaves the head millimetres low and near
(lab trial 0: 4.8 mm off where the estimate put it, 0.2 mm at the angles read).

`SagMap` learns `read - commanded` of a still arm at every posture it has held (every settle before a look,
every wait at a bar before a strike), and predicts it at a new posture by kernel regression over the
postures it has seen, the recent ones weighted more (the motors warm). A command for a wanted posture is
the posture minus its sag; the posture a command will really take is the command plus its sag. Postures are
the angles the encoders read; commands are what is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.nao_model import Side


@dataclass(frozen=True)
class SagConfig:
    """How sag is learnt and taken off. Radians and seconds."""

    enabled: bool = True
    """False: commands are sent as planned (what the robot did before; for measuring what this is worth)."""
    width: float = math.radians(8.0)
    """Postures this far apart (joint-space distance) share half... (a Gaussian kernel's width)."""
    half_life: float = 90.0
    """... and a sample this old counts half as much as a new one (warming motors sag more)."""
    max_samples: int = 48
    """Samples kept per arm (the oldest go first)."""
    max_sag: float = math.radians(3.0)
    """A joint this far from its command is not sagging but held (pressed on something, or still moving):
    such a reading is not learnt."""
    still_after: float = 0.2
    """An arm counts as still this long after its last move ended (it creeps for a while after)."""
    fixed_point_steps: int = 2
    """Iterations of `posture` (the sag changes slowly with the posture: two are plenty)."""


DEFAULT_SAG = SagConfig()


@dataclass
class _Sample:
    time: float
    posture: np.ndarray
    sag: np.ndarray


@dataclass
class SagMap:
    """Each arm's sag, learnt from its encoders: `observe` a still arm, `command` for a wanted posture."""

    config: SagConfig = DEFAULT_SAG
    _samples: dict[Side, list[_Sample]] = field(default_factory=dict)

    def observe(self, side: Side, now: float, commanded: np.ndarray, read: np.ndarray) -> bool:
        """Learn from a still arm: its command and the angles its encoders read. False if not learnt."""
        read = np.asarray(read, float)
        sag = read - np.asarray(commanded, float)
        if not self.config.enabled or not np.all(np.isfinite(sag)) or float(np.max(np.abs(sag))) > self.config.max_sag:
            return False
        samples = self._samples.setdefault(side, [])
        samples.append(_Sample(now, read.copy(), sag))
        del samples[:-self.config.max_samples]
        return True

    def samples(self, side: Side) -> int:
        return len(self._samples.get(side, ()))

    def sag(self, side: Side, posture: np.ndarray, now: float) -> np.ndarray:
        """Expected `read - commanded` (rad) of the arm holding `posture` (one, or one a row); zeros before
        anything is learnt. Beyond the postures seen, the nearest one's."""
        posture = np.asarray(posture, float)
        samples = self._samples.get(side)
        if not self.config.enabled or not samples:
            return np.zeros_like(posture)
        cfg = self.config
        P = np.array([s.posture for s in samples])
        S = np.array([s.sag for s in samples])
        age = now - np.array([s.time for s in samples])
        d2 = np.sum((posture[..., None, :] - P) ** 2, axis=-1)
        log_w = -0.5 * d2 / cfg.width ** 2 - math.log(2.0) * np.maximum(age, 0.0) / cfg.half_life
        w = np.exp(log_w - np.max(log_w, axis=-1, keepdims=True))  # the nearest sample always counts
        return np.asarray(w @ S / np.sum(w, axis=-1, keepdims=True))

    def command(self, side: Side, posture: np.ndarray, now: float) -> np.ndarray:
        """What to command for the arm to hold `posture`."""
        posture = np.asarray(posture, float)
        return posture - self.sag(side, posture, now)

    def posture(self, side: Side, commanded: np.ndarray, now: float) -> np.ndarray:
        """Where the arm commanded with `commanded` will hold still."""
        commanded = np.asarray(commanded, float)
        out = commanded.copy()
        for _ in range(self.config.fixed_point_steps):
            out = commanded + self.sag(side, out, now)
        return out


__all__ = ["DEFAULT_SAG", "SagConfig", "SagMap"]
