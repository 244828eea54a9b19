"""Placement pacing: the guide's timings and limits (GuideConfig), and when to say the next instruction while
the visitor moves the instrument (Pacing): one at a time, repeated at a sensible pace, not nagging."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nao_guide.core.frames import planar_yaw
from nao_guide.core.placement import Advice, Advisor


@dataclass(frozen=True)
class GuideConfig:
    """Pacing and limits. Seconds of robot time, metres, radians."""

    look_interval: float = 0.3
    """Placement: look at the instrument this often (people move it in seconds, a few centimetres a second;
    the thesis' Wi-Fi gave 2.5 frames a second; detection takes 40 ms)."""
    poll: float = 0.02
    """Longest wait between checks for a stop request."""
    still_distance: float = 0.004
    still_yaw: float = math.radians(1.5)
    rest_seconds: float = 0.5
    """Every look for this long this close to the first of them: the instrument is resting (the person has
    finished a move; two looks alone can fall on a move's slow start, and the next instruction then comes
    while the last is being followed)..."""
    rough_still: float = 3.0
    """A rough estimate (partly out of view) jitters: resting is judged this many times more loosely..."""
    settle_limit: float = 6.0
    """... and after this long seen moving it counts as resting anyway."""
    words_per_second: float = 2.5
    """How fast the robot speaks (the next instruction waits until the last one has been heard)."""
    repeat_after: float = 9.0
    """Say the same advice again only after this long without the instrument being moved."""
    min_gap: float = 1.5
    """At least this long from the end of one instruction to the next (not nagging; time to start moving)."""
    good_looks: int = 2
    """Looks in a row at a good position before it counts as placed."""
    rephrase_after: int = 2
    """Moves the wrong way on the same instruction before it is rephrased (sides spelt out)..."""
    restart_after: int = 4
    """... and before the visitor is asked to start over (put it right in front, then guided again)..."""
    max_restarts: int = 1
    placement_limit: float = 240.0
    """... and the robot gives up politely after this long (the thesis' study allowed 5 minutes)."""
    touch_limit: float = 120.0
    """How long to wait for a beater or a head touch before giving up."""
    touch_reminder: float = 25.0
    """Remind the visitor after this long without a touch."""
    regrip_attempts: int = 2
    """How often a beater held too far off is asked for again before giving up."""


DEFAULT_GUIDE = GuideConfig()


class Pacing:
    """When to say the next instruction: a new one once the instrument rests after a move; the same one only
    after `repeat_after` without any move; rephrased after moves the wrong way, then a fresh start."""

    def __init__(self) -> None:
        self.last: Advice | None = None
        self.last_time = -math.inf
        self.heard_at = -math.inf
        """When the last instruction has been spoken (estimated from its length)."""
        self.moving_since = math.nan
        self.pose_at_said: np.ndarray | None = None
        self.error_at_said = math.nan
        self.previous_pose: np.ndarray | None = None
        self.rest_pose: np.ndarray | None = None
        self.rest_since = math.nan
        """The first look of the current still spell, and when it was taken."""
        self.wrong = 0
        self.repeats = 0

    def said(self, advice: Advice, pose: np.ndarray | None, now: float, advisor: Advisor, seconds: float = 0.0,
             restart: bool = False) -> None:
        self.last = advice
        self.last_time = now
        self.heard_at = now + seconds
        self.moving_since = math.nan
        self.pose_at_said = pose
        self.error_at_said = abs(advisor.errors(pose)[advice.axis]) if pose is not None and advice.axis else math.nan
        if restart:
            self.wrong = 0

    def decide(self, advice: Advice, pose: np.ndarray | None, now: float, advisor: Advisor,
               cfg: GuideConfig) -> str | None:
        loose = cfg.rough_still if advice.rough else 1.0
        step_still = _close(pose, self.previous_pose, cfg, loose)
        self.previous_pose = pose
        if math.isnan(self.rest_since) or not step_still or not _close(pose, self.rest_pose, cfg, loose):
            self.rest_pose, self.rest_since = pose, now  # a new still spell (a step counts: a move's start)
        resting = now - self.rest_since >= cfg.rest_seconds - 1e-9
        moved = not _close(pose, self.pose_at_said, cfg, loose)
        if resting:
            self.moving_since = math.nan
        elif moved and math.isnan(self.moving_since):
            self.moving_since = now
        if now - self.heard_at < cfg.min_gap:
            return None
        last = self.last
        if last is None:
            return _key(advice)
        if not moved:  # nothing happened since the last instruction: repeat it only after a while
            if now - self.heard_at < cfg.repeat_after:
                return None
            self.repeats += 1
            return _key(advice, "again")
        if not resting and not (now - self.moving_since >= cfg.settle_limit):
            return None  # being moved: wait until it rests
        self.repeats = 0
        if advice.axis and advice.axis == last.axis and pose is not None and advice.kind is last.kind:
            error = abs(advisor.errors(pose)[advice.axis])
            if not math.isnan(self.error_at_said) and error > self.error_at_said + 1e-3:
                self.wrong += 1
                if self.wrong >= cfg.restart_after:
                    return "start_over"
                return _key(advice, "wrong_way_explicit" if self.wrong >= cfg.rephrase_after else "wrong_way")
            return _key(advice, "more")
        if advice.axis and last.axis == advice.axis and advice.kind is not last.kind:
            return _key(advice, "too_far")
        return _key(advice, "next" if last.axis and advice.axis else "")  # after a move: "Now ...", the short way


def _key(advice: Advice, variant: str = "") -> str:
    base = f"advice.{advice.kind.value}"
    return f"{base}.{variant}" if variant else base


def _close(a: np.ndarray | None, b: np.ndarray | None, cfg: GuideConfig, loose: float = 1.0) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.linalg.norm(a[:2, 3] - b[:2, 3]) <= cfg.still_distance * loose
                and abs(planar_yaw(a) - planar_yaw(b)) <= cfg.still_yaw * loose)
