"""How long after a command is sent the robot starts moving, learnt from the moves that ended.

A NAO follows a joint command some milliseconds after it was sent: the network, ALMotion's planning and the
DCM's cycle (10 ms on a V5, 12 ms on a V6) in between. Nobody can look that up for a given robot and link,
but every move says it: one sent at `sent` that lasts `duration` ends at sent + latency + duration. The
meter keeps the lags of recent moves (moves cut short by a newer one say nothing) and gives their median.
"""

from __future__ import annotations

from collections import deque

import numpy as np

LATENCY_SAMPLES = 20
"""Moves the median runs over: a change of link shows within a few seconds of playing."""
MAX_LATENCY = 0.5
"""A move that ends later than this after its due time was held up by something else (not counted), s."""


class LatencyMeter:
    """The median lag of the last LATENCY_SAMPLES moves' ends behind sent + duration, s."""

    def __init__(self, default: float) -> None:
        self.default = default
        """Assumed until a move has ended, s."""
        self._lags: deque[float] = deque(maxlen=LATENCY_SAMPLES)

    def ended(self, due: float, finished_at: float) -> None:
        """A move due to end at `due` (sent + duration) ended at `finished_at` (the same clock)."""
        lag = finished_at - due
        if 0.0 <= lag < MAX_LATENCY:
            self._lags.append(lag)

    @property
    def latency(self) -> float:
        return float(np.median(self._lags)) if self._lags else self.default


__all__ = ["LATENCY_SAMPLES", "MAX_LATENCY", "LatencyMeter"]
