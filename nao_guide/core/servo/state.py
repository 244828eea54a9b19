"""One arm's state in the servo loop (VisualServo keeps one per arm, instead of a dict per counter)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nao_guide.core.nao_model import Side
from nao_guide.core.servo.estimate import ArmEstimate
from nao_guide.core.servo.report import ArmStatus, ServoMessage


@dataclass
class ArmState:
    """Where one arm is in the servo: its estimate so far, its looks and misses, and its verdict."""

    side: Side
    estimate: ArmEstimate
    status: ArmStatus | None = None
    """None while the arm is still being servoed."""
    message: ServoMessage | None = None
    iterations: int = 0
    """Looks at the servo point."""
    error_px: float = math.nan
    misses: int = 0
    lost: int = 0
    """Misses in a row of an arm that had been seen."""
    rejects: int = 0
    restarts: int = 0
    reason: str = ""
    """What the detector last said about the arm's head it did not find (for logs)."""
    widen: bool = False
    """The last look did not take in a head: search wide again."""
    at: int | None = None
    """The bar the arm was last sent over."""
    measured: tuple[np.ndarray, np.ndarray] | None = None
    """The last look at the arm over its servo point: (the angles it held, head position seen)."""
    last_q: dict[int, np.ndarray] = field(default_factory=dict)
    """The last command for each bar."""
    survey: list[int] = field(default_factory=list)
    """Survey bars still to look at."""
    survey_turned: set[int] = field(default_factory=set)
    """Survey bars seen only with the head turned toward the arm (looked at alone)."""
    survey_raised: set[int] = field(default_factory=set)
    """Survey bars looked at again from higher up, after a look that did not find the head there."""
    carried: int = 0
    """Looks the estimate brought from earlier servos (the first of its observations)."""

    @property
    def seen(self) -> bool:
        """Seen in this servo (looks carried over from earlier ones do not count: the beater may have moved)."""
        return len(self.estimate.observations) > self.carried
