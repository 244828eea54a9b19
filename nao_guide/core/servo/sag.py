"""How far an arm's joints sit from their commands, learnt from the encoders at every look.

A position servo of finite stiffness holds a loaded joint a little short of its command: NAO's shoulder
sits most of a degree below it with the arm stretched out over the instrument, and by less as the arm
folds. The encoders see it (they read the joint, not the command), the model does not. A servo that
rebased its next command on the angles it read would add that sag again at every step (and never converge:
measured, 3 to 5 mm off after 8 looks); a target commanded as the posture it should hold would sit one
sag short. So every look records the command and the angles held, and `JointSag.at` tells, for any
command, how far the joints will sit from it there: a kernel average over the postures seen, which follows
how the sag changes across the instrument without a model of the arm's masses and motors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

N_JOINTS = 5
"""Joints of an arm."""
KERNEL = math.radians(4.0)
"""Width of the kernel over postures (rad, distance in the arm's joint space): neighbouring bars' postures
are some 4 to 8 degrees apart, and the sag changes by up to 0.2 degrees from one to the next."""
MAX_SAG = math.radians(3.0)
"""A joint this far from its command is not sagging but held back (at a stop, or resting on something):
its look says nothing of the sag elsewhere. (Measured in the lab world: up to 1 degree.)"""
FOLLOWS = 0.25
"""A joint held at one angle in two looks though its command moved by more than four times as much is at
a stop (a sagging joint follows its command), ..."""
MOVED = math.radians(0.3)
"""... when the command moved by at least this (some encoder steps on a NAO)."""


def _empty() -> np.ndarray:
    return np.zeros((0, N_JOINTS))


@dataclass(frozen=True)
class JointSag:
    """The looks' commands and the angles the joints held (rad, one row a look)."""

    commands: np.ndarray = field(default_factory=_empty)
    held: np.ndarray = field(default_factory=_empty)

    def __len__(self) -> int:
        return len(self.commands)

    def with_look(self, command: np.ndarray, held: np.ndarray) -> JointSag:
        """This knowledge with one more look: the arm commanded `command` held `held`."""
        return JointSag(np.vstack([self.commands, np.asarray(command, float).reshape(1, N_JOINTS)]),
                        np.vstack([self.held, np.asarray(held, float).reshape(1, N_JOINTS)]))

    @cached_property
    def sags(self) -> np.ndarray:
        """Each look's held-minus-commanded angles, NaN where the joint was held back rather than sagging:
        too far from its command, or at the angle another look near its command held it at though
        commanded elsewhere."""
        sag = self.held - self.commands
        near = np.abs(sag) <= MAX_SAG
        moved = np.abs(self.commands[:, None, :] - self.commands[None, :, :])
        still = np.abs(self.held[:, None, :] - self.held[None, :, :])
        # (Pairs of looks near their commands only: one far from its command is left out anyway, and the
        # other may be free, just sagging to where the first was stopped.)
        stopped = np.any((moved >= MOVED) & (still < FOLLOWS * moved) & near[None, :, :], axis=1)
        return np.where(near & ~stopped, sag, np.nan)

    def at(self, command: np.ndarray) -> np.ndarray:
        """How far the joints will sit from `command` (rad): each joint's sag in the looks, weighted by how
        close their commands are (the nearest's where the command is far from them all); zero before any
        look, and for a joint only ever seen held back."""
        if not len(self):
            return np.zeros(N_JOINTS)
        sags = self.sags
        d2 = np.sum((self.commands - np.asarray(command, float)) ** 2, axis=1) / (2.0 * KERNEL ** 2)
        w = np.exp(d2.min() - d2)[:, None] * ~np.isnan(sags)
        total = w.sum(axis=0)
        return np.where(total > 0, (w * np.nan_to_num(sags)).sum(axis=0) / np.maximum(total, 1e-300), 0.0)
