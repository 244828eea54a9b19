"""The performer's plan in robot time: actions (moves, strikes, listens), the timing the player plans with
(strike contact from the servo estimate, moves planned through the arm's servo models), chords merged."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.kinematics import DEFAULT_STRIKE, BarTarget, merge_strikes
from nao_guide.core.kinematics.bar_move import BarMove, BarSurface, Head, MoveConfig, plan_bar_move
from nao_guide.core.nao_model import SIDES, Side, arm_joint_names
from nao_guide.core.player import PlannedStrike, TargetTiming, TooFast, Unplayable, arm_steps
from nao_guide.core.servo import ArmEstimate, playable_bars

ActionKind = Literal["move", "strike", "listen"]
ACTION_ORDER: dict[ActionKind, int] = {"move": 0, "strike": 1, "listen": 2}
"""Actions at the same time start in this order."""


class Pause(Exception):
    """Raised while playing to pause the song: why (said and logged), and the arms to re-servo."""

    def __init__(self, why: str, reservo: Sequence[Side] = ()) -> None:
        super().__init__(why)
        self.why = why
        self.reservo = tuple(reservo)


@dataclass(frozen=True)
class Action:
    """Something to start at a robot time: a move between bars, a strike (or a chord), a listen."""

    time: float
    kind: ActionKind
    sides: tuple[Side, ...]
    notes: tuple[int, ...] = ()
    """Indices into the plan."""
    names: tuple[str, ...] = ()
    times: np.ndarray | None = None
    angles: np.ndarray | None = None


class PlayTiming:
    """The player's ArmTiming from the corrected targets, with each strike's contact delay as the real arm
    will have it (the head waits `lower_by` below the hover point, so it meets the bar a little early)."""

    def __init__(self, targets: Sequence[BarTarget], contact: Mapping[tuple[Side, int], float],
                 heads: Mapping[Side, Head], bars: Sequence[BarSurface], config: MoveConfig) -> None:
        self._base = TargetTiming(tuple(targets), speed_fraction=config.speed_fraction)
        self._targets = tuple(targets)
        self._contact = contact
        self.heads = heads
        self._bars = tuple(bars)
        self._config = config
        self._calm = replace(config, speed_fraction=config.calm_speed_fraction, lift=config.calm_lift,
                             shortest=config.calm_shortest)
        self._moves: dict[tuple[Side, int, int, bool], BarMove] = {}
        self.settle = self._base.settle

    def contact_delay(self, side: Side, bar: int) -> float:
        return self._contact[(side, bar)]

    def covers(self, side: Side, bar: int) -> bool:
        """Whether `side` can play `bar` with these targets (a plan made with other targets may not fit)."""
        return (side, bar) in self._contact

    def strike_duration(self, side: Side, bar: int) -> float:
        return self._base.strike_duration(side, bar)

    def move(self, side: Side, start: int, goal: int, calm: bool = False) -> BarMove:
        """The move between two bars' hover postures, shaped to clear the bars in between (bar_move): the
        fastest, or (`calm`) one at `MoveConfig.calm_speed_fraction` of the joints' top speed."""
        key = (side, start, goal, calm)
        if key not in self._moves:
            over = self._bars[min(start, goal):max(start, goal) + 1]
            self._moves[key] = plan_bar_move(side, self.heads[side], self._targets[start].q(side),
                                             self._targets[goal].q(side), over, self._targets[goal].normal,
                                             self._calm if calm else self._config)
        return self._moves[key]

    def move_in(self, side: Side, start: int, goal: int, room: float) -> tuple[float, BarMove]:
        """The move to make in `room` seconds (from the end of the strike before to the latest the arm may
        arrive): (how long after the strike's end it starts, the move). The calm move after the arm has
        come up from the strike where there is room for both, else as much of that as fits; the fastest
        move otherwise, started as late as its slack and `after_strike` allow."""
        wake = self._config.after_strike
        calm = self.move(side, start, goal, calm=True)
        if calm.arrival <= room:
            return min(wake, room - calm.arrival), calm
        fast = self.move(side, start, goal)
        return min(wake, max(room - fast.arrival, 0.0)), fast

    def move_time(self, side: Side, start: int, goal: int) -> float:
        """Until the lagging arm is near enough over the goal bar to strike (0 for the same bar)."""
        return 0.0 if start == goal else self.move(side, start, goal).arrival


def out_of_reach(plan: Sequence[PlannedStrike], timing: PlayTiming) -> list[PlannedStrike]:
    """The strikes of `plan` whose arm cannot play their bar with `timing`'s targets: after a pause the
    instrument is perceived anew and an arm may no longer reach a bar the plan gave it."""
    return [p for p in plan if not timing.covers(p.side, p.bar)]


Replan = Callable[[Sequence[BarTarget], PlayTiming, int], list[PlannedStrike]]
"""The song from an event on (plan_song's `from_event`) planned again for other targets and timing (raises
Unplayable / TooFast as plan_song does)."""


def rest_for(plan: Sequence[PlannedStrike], index: int, timing: PlayTiming, replan: Replan,
             targets: Sequence[BarTarget]) -> tuple[list[PlannedStrike], list[PlannedStrike]]:
    """After a pause: the plan to go on with from `index`, and the strikes of it no arm can play. When an
    arm no longer reaches a bar the plan gave it, the rest of the song is planned again for the arms as they
    are now (the notes already played do not bind them: the arms start the rest from where they are), and
    taken if it is the same notes at the same times (the other arm may take a bar); otherwise the plan stays,
    with what it cannot play."""
    lost = out_of_reach(plan[index:], timing)
    if not lost:
        return list(plan), []
    try:
        fresh = replan(targets, timing, plan[index].event)
    except (Unplayable, TooFast):
        return list(plan), lost
    played = [p.side for p in plan[:index] if p.event == plan[index].event]  # a chord's first strike, played
    fresh = [p for p in fresh if not (p.event == plan[index].event and p.side in played)]
    same = len(fresh) == len(plan) - index and all((a.time, a.event, a.note) == (b.time, b.event, b.note)
                                                   for a, b in zip(plan[index:], fresh, strict=True))
    if not same:
        return list(plan), lost
    rest = [*plan[:index], *fresh]
    return rest, out_of_reach(rest[index:], timing)


def expected_contact(target: BarTarget, side: Side, estimate: ArmEstimate) -> float:
    """When (s after its start) the strike of `side` at `target` meets the bar, for the arm as `estimate`
    has it (no lowering margin): the wrist follows its command through the strike's servo model."""
    strike = target.strike(side)
    t = np.arange(0.0, strike.duration, 5e-4)
    command = strike.at(t)
    wrist = DEFAULT_STRIKE.servo.respond(t, command[:, 4])
    heights = np.empty(len(t))
    for k in range(len(t)):
        q = command[k].copy()
        q[4] = wrist[k]
        heights[k] = float(target.normal @ (estimate.head(q) - target.surface)) - nm.BEATER_HEAD_RADIUS
    below = np.nonzero(heights <= 0.0)[0]
    if len(below) == 0 or below[0] == 0:
        return strike.contact_time
    k = int(below[0])
    share = heights[k - 1] / (heights[k - 1] - heights[k])
    return float(t[k - 1] + share * (t[k] - t[k - 1]))


def shift(p: PlannedStrike, dt: float) -> PlannedStrike:

    return replace(p, time=p.time + dt)


def position(part: Sequence[PlannedStrike], strike: PlannedStrike) -> int:
    for i, p in enumerate(part):
        if p is strike or p == strike:
            return i
    raise ValueError("strike not in the plan")


def merge_chords(actions: list[Action], targets: Sequence[BarTarget], plan: Sequence[PlannedStrike]
                  ) -> list[Action]:
    """Two strikes of a chord (both arms, one event) become one trajectory, each arm's blow offset so that
    both meet their bars at the planned onset."""
    out: list[Action] = []
    used: set[int] = set()
    for k, a in enumerate(actions):
        if k in used:
            continue
        if a.kind != "strike" or not plan[a.notes[0]].chord:
            out.append(a)
            continue
        partner = next((j for j, b in enumerate(actions) if j != k and j not in used and b.kind == "strike"
                        and b.sides != a.sides and plan[b.notes[0]].event == plan[a.notes[0]].event), None)
        if partner is None:
            out.append(a)
            continue
        b = actions[partner]
        used.add(partner)
        first = min(a.time, b.time)
        pa, pb = plan[a.notes[0]], plan[b.notes[0]]
        sa, sb = targets[pa.bar].strike(pa.side), targets[pb.bar].strike(pb.side)
        names, times, angles = merge_strikes([(sa, a.time - first), (sb, b.time - first)])
        out.append(Action(first, "strike", (pa.side, pb.side), (a.notes[0], b.notes[0]), names, times, angles))
    out.sort(key=lambda x: (x.time, ACTION_ORDER[x.kind]))
    return out


def schedule(plan: Sequence[PlannedStrike], start: int, targets: Sequence[BarTarget], timing: PlayTiming,
             t0: float, listen_after: float) -> list[Action]:
    """Robot-time actions for plan[start:], beat 0 of that part at robot time `t0`; each note listened to
    `listen_after` its onset."""
    part = list(plan[start:])
    base = part[0].time
    shifted = [shift(p, -base) for p in part]
    steps = arm_steps(shifted, timing)
    actions: list[Action] = []
    for side, arm in steps.items():
        for step in arm:
            index = start + position(shifted, step.strike)
            target = targets[step.strike.bar]
            if step.previous_bar is not None and step.previous_bar != step.strike.bar:
                room = step.strike_at - step.free_at - timing.settle
                wait, move = timing.move_in(side, step.previous_bar, step.strike.bar, room)
                actions.append(Action(t0 + step.free_at + wait, "move", (side,), (), arm_joint_names(side),
                                       move.times, move.angles))
            strike = target.strike(side)
            actions.append(Action(t0 + step.strike_at, "strike", (side,), (index,), strike.joint_names,
                                   strike.times, strike.angles))
            actions.append(Action(t0 + step.strike.time + listen_after, "listen", (side,), (index,)))
    actions.sort(key=lambda a: (a.time, ACTION_ORDER[a.kind]))
    return merge_chords(actions, targets, plan)


def sent_at(action: Action, latency: float) -> float:
    """When `action` is sent: a move or a strike `latency` before its time (a robot starts moving that long
    after the call), a listen at its time."""
    return action.time - (0.0 if action.kind == "listen" else latency)


def in_sending_order(actions: Sequence[Action], latency: float) -> list[Action]:
    """`actions` in the order they are sent (`sent_at`). Sent in time order instead, a listen for one note
    held back the strike of the next by up to 13 ms when the notes came a quarter-second apart."""
    return sorted(actions, key=lambda a: (sent_at(a, latency), ACTION_ORDER[a.kind]))


def arm_of_bar(targets: Sequence[BarTarget], beyond_middle: int) -> dict[int, tuple[Side, ...]]:
    """Each bar's arm: the one of its half (reaching `beyond_middle` bars past the middle); where that arm
    cannot reach it (a beater held short, the instrument at the far edge of the region), the other arm if it
    can, rather than no arm at all."""
    n = len(targets)
    allowed = {s: set(playable_bars(s, n, beyond_middle)) for s in SIDES}
    return {t.index: tuple(s for s in t.sides if t.index in allowed[s]) or tuple(t.sides) for t in targets}


__all__ = ["ACTION_ORDER", "Action", "ActionKind", "Pause", "PlayTiming", "Replan", "arm_of_bar", "expected_contact",
           "in_sending_order", "merge_chords", "out_of_reach", "position", "rest_for", "schedule", "sent_at",
           "shift"]
