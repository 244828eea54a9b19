"""A simulated museum visitor who sets up the instrument and the beaters as the robot asks.

It acts ONLY on what the guide says: the structured Advice in guide.Said events and the prompt keys (asked
for a beater, asked to touch the head). It never looks at where the instrument really is to decide what to
do; it uses the simulation only to carry out what it decided (to slide the instrument by the amount it
believes it was asked for, from wherever it is, to hand over a beater, to touch the head).

People are not exact: a move is roughly the amount asked (relative and absolute noise, a slight drift
sideways and a small turn), now and then too far or the wrong way, and takes a few seconds of simulated
time, during which the camera sees the instrument moving. The first time, it is put down at the scenario's
drop-off pose (world.initial_instrument_pose: 26-36 cm ahead, up to 12 cm aside, turned up to 25 degrees).
Beaters are handed over with the scenario's grip offsets (a second try, after the robot asked again, is
held better). A "stubborn" visitor always moves the wrong way: for testing that the guide copes.

    visitor = SimVisitor(sim, seed=3)              # hides the instrument until the robot asks for it
    guide = Guide(robot, detector, sim_hooks=visitor, ...)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.nao_model import Side
from nao_guide.core.placement import MOVES, TURNS, Advice
from nao_guide.robot.sim.scenario import Grip
from nao_guide.robot.sim.world import Simulation, initial_instrument_pose


class Utterance(Protocol):
    """What the visitor hears of the guide (guide.Said; robot/ sits below the guide, so it is not imported)."""

    time: float
    key: str
    text: str
    advice: Advice | None


HANDS_TICK = 0.02
"""While the visitor moves the instrument, where their hands hold it is put into the world this often (s), by
the world's own clock: the instrument moves on while the robot waits for a camera frame, as it does in a room."""

OFF_THE_TABLE = (0.25, 2.5)
"""Where the instrument is before the visitor brings it (x, y in the torso frame, m): out of every view."""


@dataclass(frozen=True)
class VisitorConfig:
    """How the simulated person behaves. Seconds, centimetres, degrees."""

    words_per_second: float = 2.5
    """They start acting once the robot has finished speaking (speech takes time)..."""
    reaction: tuple[float, float] = (0.5, 1.5)
    """... plus a moment to react."""
    move_seconds: tuple[float, float] = (1.5, 0.12)
    """A move takes base + per-centimetre (or per-degree / 3) seconds..."""
    move_jitter: float = 0.3
    """... times 1 +- this."""
    amount_noise: float = 0.2
    """Relative error of the amount moved (standard deviation)."""
    move_noise_cm: float = 0.25
    turn_noise_deg: float = 1.0
    drift_deg: float = 5.0
    """A move's direction is off by this much (standard deviation): some sideways drift."""
    turn_while_moving_deg: float = 1.0
    overshoot: float = 0.10
    """Chance a move goes too far (by 30-60 % of the amount, at most 4 cm or 10 degrees more)..."""
    wrong_way: float = 0.06
    """... or the wrong way."""
    bring_seconds: tuple[float, float] = (3.0, 6.0)
    """Bringing the instrument to the table the first time."""
    handover_seconds: tuple[float, float] = (3.0, 7.0)
    """Putting a beater into the open hand."""
    touch_seconds: tuple[float, float] = (0.8, 2.0)
    """From being asked (or from handing a beater over) to touching the head."""
    in_front_x: tuple[float, float] = (0.22, 0.30)
    in_front_y: float = 0.05
    in_front_yaw_deg: float = 12.0
    """Where "put it right in front of me, about twenty centimetres from my body" lands (the torso frame's
    origin is inside the body: people measure from its front)."""
    stubborn: bool = False
    """Always the wrong way, and never quite in front when asked to start over."""


DEFAULT_VISITOR = VisitorConfig()
STUBBORN = VisitorConfig(stubborn=True, overshoot=0.0, wrong_way=1.0)


@dataclass
class _Move:
    start_time: float
    end_time: float
    start: np.ndarray
    goal: np.ndarray


@dataclass
class _Action:
    time: float
    what: str
    act: Callable[[], None]
    moves: bool = False
    """It moves the instrument."""


@dataclass
class VisitorLog:
    """What the visitor did (simulated times), for transcripts and tests."""

    entries: list[tuple[float, str]] = field(default_factory=list)


class SimVisitor:
    """The guide's sim_hooks: hears the guide's events, acts on the simulated world as time passes."""

    def __init__(self, sim: Simulation, config: VisitorConfig = DEFAULT_VISITOR, seed: int | None = None,
                 log: Callable[[float, str], None] | None = None) -> None:
        self.sim = sim
        self.config = config
        seed = sim.scenario.seed if seed is None else seed
        self.rng = np.random.default_rng([seed, 0x715170])
        self.log = VisitorLog()
        self._log_cb = log
        self._actions: list[_Action] = []
        self._move: _Move | None = None
        self._placed_once = False
        self._handed: dict[Side, int] = {}
        self.moves = 0
        z = sim.instrument_on_table()[2, 3]
        self._z = float(z)
        sim.place_instrument(instrument_pose(OFF_THE_TABLE[0], OFF_THE_TABLE[1], self._z, 0.0))
        self._busy_until = 0.0
        self._ticking = False

    # --- the guide's hooks ---------------------------------------------------------------------------------
    def heard(self, event: object) -> None:
        """Any guide event; only what the robot said (guide.Said: its key and Advice) is acted on."""
        if type(event).__name__ != "Said":
            return
        self.hear(event)  # type: ignore[arg-type]

    def hear(self, event: Utterance) -> None:
        c = self.config
        key = event.key
        done_listening = event.time + len(event.text.split()) / c.words_per_second
        start = max(done_listening, self._busy_until) + self._uniform(c.reaction)
        moves_it = (key == "start_over" or key.startswith("advice.")) and key not in ("advice.good",)
        if moves_it:  # a new instruction: what they had not started yet is forgotten, the latest counts
            self._actions = [a for a in self._actions if not a.moves]
            start = max(done_listening, self._move.end_time if self._move is not None else 0.0) \
                + self._uniform(c.reaction)
        if key == "place_request" and not self._placed_once:
            self._schedule(start, "brings the instrument", self._bring, self._uniform(c.bring_seconds),
                           moves=True)
        elif key in ("good", "advice.good"):
            self._stop_moving(event.time, "stops moving it")
        elif key == "start_over" or key.startswith("advice.not_seen"):
            self._schedule(start, "puts it right in front", self._put_in_front,
                           self._uniform(c.bring_seconds), moves=True)
        elif key.startswith("advice.") and event.advice is not None and event.advice.kind in MOVES + TURNS:
            self._schedule(start, f"follows '{event.advice.describe()}'", lambda: self._follow(event.advice), 0.0,
                           moves=True)
        elif key in ("press_head", "press_head_again"):
            self._schedule(start + self._uniform(c.touch_seconds), "touches the head", self.sim.touch_head, 0.0)
        else:
            for prefix in ("beater_request.", "beater_reminder.", "regrip.", "beater_not_seen."):
                if key.startswith(prefix):
                    self._hand_over(Side(key[len(prefix):]), start, retry=prefix != "beater_request.")

    def update(self, now: float) -> None:
        """Do everything due by `now`; slide an instrument being moved to where it is at `now`."""
        while self._actions and self._actions[0].time <= now:
            action = self._actions.pop(0)
            self._note(action.time, action.what)
            action.act()
        mv = self._move
        if mv is not None:
            s = 1.0 if now >= mv.end_time else max(0.0, (now - mv.start_time) / (mv.end_time - mv.start_time))
            self.sim.place_instrument(_between(mv.start, mv.goal, s))
            if s >= 1.0:
                self._move = None

    def update_now(self) -> None:
        """`update` at the world's time: what is due gets done even while the robot waits for a frame."""
        self.update(self.sim.time)

    def _tick(self) -> None:
        """The world's alarm while the instrument is in the visitor's hands (and at each planned action)."""
        self._ticking = False
        self.update(self.sim.time)
        if self._move is not None:
            self._ticking = True
            self.sim.at(self.sim.time + HANDS_TICK, self._tick)

    # --- what the person does ------------------------------------------------------------------------------
    def _uniform(self, lo_hi: tuple[float, float]) -> float:
        return float(self.rng.uniform(*lo_hi))

    def _note(self, t: float, what: str) -> None:
        self.log.entries.append((t, what))
        if self._log_cb is not None:
            self._log_cb(t, what)

    def _schedule(self, t: float, what: str, act: Callable[[], None], busy: float, moves: bool = False) -> None:
        self._actions.append(_Action(t, what, act, moves))
        self._actions.sort(key=lambda a: a.time)
        if t > self.sim.time:
            self.sim.at(t, self.update_now)
        self._busy_until = max(self._busy_until, t + busy)

    def _start_move(self, goal: np.ndarray, seconds: float) -> None:
        now = self.sim.time
        start = self._current(now)
        self._move = _Move(now, now + max(0.2, seconds), start, goal)
        self._busy_until = max(self._busy_until, now + seconds)
        self.moves += 1
        if not self._ticking:
            self._ticking = True
            self.sim.at(now + HANDS_TICK, self._tick)

    def _current(self, now: float) -> np.ndarray:
        """Where the person holds the instrument now (what their hands feel; not used to decide anything)."""
        mv = self._move
        if mv is None:
            return self.sim.instrument_on_table()
        s = 1.0 if now >= mv.end_time else max(0.0, (now - mv.start_time) / (mv.end_time - mv.start_time))
        return _between(mv.start, mv.goal, s)

    def _stop_moving(self, t: float, what: str) -> None:
        self._actions = [a for a in self._actions if not a.moves]
        if self._move is not None:
            now = self.sim.time
            self._move = _Move(now, now, self._current(now), self._current(now))
        self._note(t, what)

    def _bring(self) -> None:
        self._placed_once = True
        goal = initial_instrument_pose(self.sim.scenario)
        start = goal.copy()
        start[:3, 3] += np.array([0.15, 0.0, 0.0])  # carried in from across the table
        self.sim.place_instrument(start)
        self._move = None
        self._start_move(goal, self._uniform(self.config.bring_seconds) / 2)

    def _put_in_front(self) -> None:
        c = self.config
        if c.stubborn:
            x, y, yaw = float(self.rng.uniform(0.30, 0.36)), float(self.rng.uniform(-0.1, 0.1)), 20.0
        else:
            x = float(self.rng.uniform(*c.in_front_x))
            y = float(self.rng.uniform(-1, 1) * c.in_front_y)
            yaw = float(self.rng.uniform(-1, 1) * c.in_front_yaw_deg)
        goal = instrument_pose(x, y, self._z, math.radians(yaw))
        self._start_move(goal, self._uniform(c.bring_seconds))

    def _follow(self, advice: Advice | None) -> None:
        """Move the instrument as `advice` says, each of its moves with the visitor's own errors, in one go."""
        if advice is None:
            return
        now = self.sim.time
        pose = self._current(now)
        x, y, yaw = float(pose[0, 3]), float(pose[1, 3]), planar_yaw(pose)
        size = 0.0
        part: Advice | None = advice
        while part is not None:
            x, y, yaw, part_size = self._followed(part, x, y, yaw)
            size += part_size
            part = part.also
        base, per = self.config.move_seconds
        seconds = (base + per * size) * (1.0 + self.config.move_jitter * float(self.rng.uniform(-1, 1)))
        self._start_move(instrument_pose(x, y, self._z, yaw), seconds)

    def _followed(self, advice: Advice, x: float, y: float, yaw: float) -> tuple[float, float, float, float]:
        """Where one move (not its `also`) takes the instrument from (x, y, yaw), as this visitor does it, and
        how big a move it is (centimetres, or a third of the degrees)."""
        c = self.config
        rng = self.rng
        factor = 1.0 + c.amount_noise * float(rng.standard_normal())
        roll = float(rng.uniform())
        if roll < c.wrong_way:
            factor = -abs(factor)
        elif roll < c.wrong_way + c.overshoot:
            limit = 4.0 if advice.kind in MOVES else 10.0
            factor = 1.0 + min(float(rng.uniform(0.3, 0.6)), limit / max(advice.amount, 1e-6))
        factor = max(-2.0, min(2.0, factor))
        dx, dy, dyaw = advice.own_motion()
        if advice.kind in MOVES:
            drift = math.radians(c.drift_deg) * float(rng.standard_normal())
            cos, sin = math.cos(drift), math.sin(drift)
            mx, my = factor * dx, factor * dy
            noise = c.move_noise_cm / 100.0
            x += cos * mx - sin * my + noise * float(rng.standard_normal())
            y += sin * mx + cos * my + noise * float(rng.standard_normal())
            yaw += math.radians(c.turn_while_moving_deg) * float(rng.standard_normal())
            return x, y, yaw, abs(advice.amount)
        yaw += factor * dyaw + math.radians(c.turn_noise_deg) * float(rng.standard_normal())
        return x, y, yaw, abs(advice.amount) / 3.0

    def _hand_over(self, side: Side, start: float, retry: bool) -> None:
        if any(a.what.startswith(f"hands over the {side.value}") for a in self._actions):
            return  # already on it
        c = self.config
        tries = self._handed.get(side, 0)
        grip = self.sim.scenario.beaters[side]
        if retry or tries > 0:  # asked again: this time they look at the yellow line
            grip = Grip(along_mm=grip.along_mm * 0.25, around_deg=grip.around_deg * 0.25,
                        tilt_deg=grip.tilt_deg * 0.25)
        self._handed[side] = tries + 1
        t = start + self._uniform(c.handover_seconds)

        def hand() -> None:
            self.sim.hand_over_beater(side, grip)

        self._schedule(t, f"hands over the {side.value} beater (grip {grip.along_mm:+.0f} mm along the stick)",
                       hand, 0.0)
        self._schedule(t + self._uniform(c.touch_seconds), "touches the head", self.sim.touch_head, 0.0)


def _between(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """The pose a share `s` of the way from a to b (position and yaw)."""
    ya, yb = planar_yaw(a), planar_yaw(b)
    p = (1 - s) * a[:3, 3] + s * b[:3, 3]
    return instrument_pose(float(p[0]), float(p[1]), float(p[2]), ya + s * (yb - ya))
