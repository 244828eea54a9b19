"""The performer on the simulated NAO: servo on a v5 robot with beaters held off, songs on the beat, a moved
instrument, a slipped beater, a stop request. Scored with the simulation's hit events (ground truth, a test
helper: the performer itself only sees and hears)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from nao_guide.bench.stopping import CLEAR_MM, LIMIT_S, STILL_RAD_S, bar_clearance
from nao_guide.core.frames import instrument_pose, planar_yaw
from nao_guide.core.kinematics import load_reach_table
from nao_guide.core.music.songs import parse_song
from nao_guide.core.nao_model import SIDES, Side, arm_joint_names
from nao_guide.core.player import TooFast
from nao_guide.core.servo import ArmStatus
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import load_keyframe_set
from nao_guide.performer import (
    DEFAULT_PLAY,
    NoteStruck,
    PerformanceReport,
    Performer,
    PlayEvent,
    ServoProgress,
    arm_of_bar,
)
from nao_guide.robot.sim.camera_lens import rendered_calibration
from nao_guide.robot.sim.ear import SimEar
from nao_guide.robot.sim.robot import SimRobot
from nao_guide.robot.sim.scenario import Grip, default_scenario, with_overrides
from nao_guide.robot.sim.scoring import score_report, stray_contacts
from nao_guide.robot.sim.world import Simulation

ONSET_MS = 20.0
"""Largest |hit time - onset| for any note (the issue's median bound; measured p95 is far lower)."""
STOP_WITHIN = LIMIT_S
"""The stop key's answer: the beaters clear and the arms still (bench/stopping.py)."""
"""A stop request halts the arms within this much robot time."""

TUNE = parse_song("X:1\nT:Test tune\nM:4/4\nL:1/8\nQ:1/4=120\nK:C\n"
                  "C2 E2 G2 [Ec]2 | d c B A G2 z2 | g f e d c2 |]\n", "<test tune>")
"""Quarter and eighth notes, a chord of two, a rest: about 7 s at 120 beats a minute."""
REPEATS = parse_song("X:1\nT:Repeats\nM:4/4\nL:1/4\nQ:1/4=120\nK:C\nE E E E | c c c c | E E E E | c c c c |]\n",
                     "<repeats>")


@pytest.fixture(scope="module")
def session():  # type: ignore[no-untyped-def]
    """A v5 robot (hidden joint offsets), the left beater held 18 mm out and turned, the right 14 mm in:
    found, servoed once; the tests play on it (the first to play learns how the bars sound: `_ready`)."""
    scenario = with_overrides(default_scenario("twin"), seed=5, robot__profile="v5",
                              beaters__left=Grip(along_mm=18.0, around_deg=3.0),
                              beaters__right=Grip(along_mm=-14.0, around_deg=-2.0, tilt_deg=2.0))
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    detector = InstrumentDetector.from_set(load_keyframe_set(), rendered_calibration(scenario.camera, scenario.seed))
    events: list[PlayEvent] = []
    performer = Performer(robot, detector, table=load_reach_table(), progress=events.append, ear=SimEar(sim))
    perception = performer.perceive()
    assert perception.found and perception.in_region, perception.message
    result = performer.servo()
    touched = stray_contacts([], sim.hits.events)  # the servo's looks over the bars, and the moves between
    assert not touched, f"the servo touched the instrument: {touched}"
    yield sim, robot, performer, result, events
    robot.close()


def _clear(events: list[PlayEvent]) -> None:
    events.clear()


def _ready(performer: Performer) -> None:
    """Before its first song the performer strikes every bar once to learn how they sound; done here, so
    that a test's song is the only thing it plays, whichever test comes first."""
    assert performer.prepare()
    assert performer.bar_sounds is not None and performer.tuning is not None and performer.tuning.completed


def test_servo_converges_on_v5_with_a_grip_offset(session) -> None:  # type: ignore[no-untyped-def]
    sim, robot, performer, result, _ = session
    assert result.ok, result.messages
    for side in SIDES:
        report = result.reports[side]
        assert report.status is ArmStatus.OK
        assert report.iterations <= 4, f"{side.value}: {report.iterations} looks"
    # Ground truth: the corrected hover commands put the real heads where they should be, to within what
    # the servo can see: a head's height comes mostly from its apparent size (the servo's tolerance there, 1
    # px, is about 6 mm along the camera's ray), and a v5 arm lands a millimetre apart by the way it comes
    # (moved here straight from bar to bar, without the approach from one side: 4.5 mm at bar 11 coming from
    # bar 10 at d60c1d4; 4.2 mm at bar 9 from bar 6 since the servo steps from the angles held, in two
    # looks). The learning strikes measure each bar's height before a song.
    targets = performer.targets()
    for bar in (0, 2, 5, 6, 9, 11):
        target = targets[bar]
        side = target.side
        robot.move_joints(tuple(target.strike(side).joint_names), target.q(side), 0.5)
        robot.wait_until(robot.time() + 0.2)
        wanted = target.hover - target.normal * performer.config.lower_by
        miss = np.linalg.norm(sim.true_beater_head(side) - wanted)
        assert miss < 0.0045, f"bar {bar} ({side.value}): {miss * 1000:.1f} mm off"
    performer.safe_pose()


def test_the_schedule_keeps_tempo_on_a_real_run(session) -> None:  # type: ignore[no-untyped-def]
    """Every note right (its bar, once), its hit within 20 ms of the onset, and the time between hits the
    written note lengths at 120 beats a minute: one clock for the song, not sleeps after moves."""
    sim, robot, performer, _, events = session
    _ready(performer)
    _clear(events)
    start = robot.time()
    report = performer.play(TUNE, 120)
    assert report.completed
    score = score_report(report, sim.hits.since(start))
    assert len(score.notes) == report.planned == 15
    assert score.right == len(score.notes), [(n.index, n.outcome) for n in score.notes if n.outcome != "right"]
    errors = np.abs(score.onset_errors()) * 1000
    assert errors.max() <= ONSET_MS, errors
    hits = {n.index: n.onset_error + report.notes[n.index].onset for n in score.notes}
    beat = 0.5
    for a, b in zip(report.notes, report.notes[1:], strict=False):
        written = float(b.planned.beat - a.planned.beat) * beat
        assert hits[b.index] - hits[a.index] == pytest.approx(written, abs=0.015)
    chord = [n for n in report.notes if n.planned.chord]
    assert len(chord) == 2 and abs(hits[chord[0].index] - hits[chord[1].index]) < 0.01
    kinds = [e.kind for e in events]
    assert kinds.count("note") == report.planned and "done" in kinds
    # It listened (a chord is one check): every note heard right, or all but one (the ear knows the bars by
    # one strike of each, and the synthesised bars' long ringing hides a repeat struck out of phase more
    # often than the lab's recorded glockenspiel does).
    assert sum(report.heard.values()) == 14 and report.heard["right"] >= 13, report.heard
    # Nothing else sounded: no beater brushed a bar moving into place or between bars.
    assert stray_contacts([report], sim.hits.since(start)) == []


def test_a_moved_instrument_pauses_the_song_and_it_recovers(session) -> None:  # type: ignore[no-untyped-def]
    """Someone nudges the instrument 9 mm and turns it 2 degrees at the fourth note: the robot sees it
    between notes, pauses, finds it again, and plays the rest right where it now stands."""
    sim, robot, performer, _, events = session
    _ready(performer)
    _clear(events)
    before = sim.true_instrument_pose()
    x, y, z = before[:3, 3]
    moved = instrument_pose(x + 0.004, y - 0.008, z, planar_yaw(before) + math.radians(2.0))

    nudged: list[float] = []

    def nudge(event: PlayEvent) -> None:
        events.append(event)
        if isinstance(event, NoteStruck) and event.index == 3:
            sim.place_instrument(moved)
            nudged.append(robot.time())

    performer.progress = nudge
    start = robot.time()
    try:
        report = performer.play(TUNE, 120)
    finally:
        performer.progress = events.append
    assert report.completed
    assert report.pauses == 1
    kinds = [e.kind for e in events]
    assert "paused" in kinds and "resumed" in kinds
    assert kinds.index("paused") < kinds.index("resumed")
    assert performer.T_torso_instrument is not None
    assert np.linalg.norm(performer.T_torso_instrument[:3, 3] - moved[:3, 3]) < 0.002
    paused_at = next(e.time for e in events if e.kind == "paused")
    assert paused_at - nudged[0] < 2.5  # seen within a couple of looks
    score = score_report(report, sim.hits.since(start))
    resumed_at = next(e.time for e in events if e.kind == "resumed")
    after = [n for n in score.notes if report.notes[n.index].started > resumed_at]
    assert len(after) >= 5
    assert all(n.outcome == "right" for n in after), [(n.index, n.outcome) for n in after]
    early = [(n.index, n.outcome, [(e.kind, e.bars) for e in n.events]) for n in score.notes if n.index < 3]
    assert all(o == "right" for _, o, _ in early), early  # 3 was in flight when moved
    assert {n.index for n in score.notes} == set(range(report.planned))  # every note played once


def test_a_stop_request_leaves_the_beaters_clear_and_the_arms_still_within_300_ms(session) -> None:  # type: ignore[no-untyped-def]
    sim, robot, performer, _, events = session
    _ready(performer)
    _clear(events)
    start = robot.time()
    stop_at = start + 2.2  # mid-song (perceiving and servoing are done; the song starts within 1 s)
    performer.should_stop = lambda: robot.time() >= stop_at
    try:
        report = performer.play(TUNE, 120)
    finally:
        performer.should_stop = None
    assert report.stopped and not report.completed
    assert 0 < report.played < report.planned
    assert report.stopped_at - stop_at <= STOP_WITHIN
    late = [e for e in sim.hits.since(stop_at) if e.time > stop_at]
    assert not late, late
    assert "stopped" in [e.kind for e in events]
    # The arms were held where they were and lifted clear: both heads 10 mm or more from every bar, still.
    for side in SIDES:
        assert bar_clearance(sim, performer.instrument, sim.true_beater_head(side)) >= CLEAR_MM / 1000
    names = [n for side in SIDES for n in arm_joint_names(side)]
    assert np.max(np.abs(sim.true_joint_velocities(names))) < STILL_RAD_S
    # And a stop request from another thread uses the same path.
    performer.request_stop()
    stopped = performer.play(TUNE, 120)
    assert stopped.stopped and stopped.played == 0
    performer.clear_stop()


def test_two_misses_by_an_arm_make_the_robot_reservo_that_arm(session) -> None:  # type: ignore[no-untyped-def]
    """The left beater slips 14 mm in the hand after the first note: its next notes sound wrong or not at
    all; after two by the left arm the robot stops, servos the left arm again, and plays on right."""
    sim, robot, performer, _, events = session
    _ready(performer)
    _clear(events)
    slipped = {"done": False}

    def slip(event: PlayEvent) -> None:
        events.append(event)
        if isinstance(event, NoteStruck) and event.index == 0 and not slipped["done"]:
            slipped["done"] = True
            sim.hand_over_beater(Side.LEFT, Grip(along_mm=18.0 + 14.0, around_deg=3.0))

    performer.progress = slip
    start = robot.time()
    try:
        report: PerformanceReport = performer.play(REPEATS, 120)
    finally:
        performer.progress = events.append
    assert report.completed
    assert report.reservos >= 1
    assert report.heard["wrong"] + report.heard["missed"] >= 2
    servo_events = [e for e in events if isinstance(e, ServoProgress) and "left" in e.message]
    assert servo_events, "the left arm was servoed again"
    resumed_at = next(e.time for e in events if e.kind == "resumed")
    score = score_report(report, sim.hits.since(start))
    after = [n for n in score.notes if report.notes[n.index].started > resumed_at]
    assert after and all(n.outcome == "right" for n in after), [(n.index, n.outcome) for n in after]


def test_a_bar_its_own_arm_cannot_reach_is_given_to_the_other_arm() -> None:
    """Each arm plays its own half; a bar the arm of its half cannot reach (a beater held short, the
    instrument far out) goes to the other arm if it reaches it, rather than the song being refused."""
    from types import SimpleNamespace

    both = (Side.LEFT, Side.RIGHT)
    targets = [SimpleNamespace(index=i, sides=both) for i in range(12)]
    targets[5] = SimpleNamespace(index=5, sides=(Side.RIGHT,))  # A5: only the right arm reaches it
    targets[6] = SimpleNamespace(index=6, sides=())  # B5: no arm at all
    arms = arm_of_bar(targets, DEFAULT_PLAY.servo.beyond_middle)  # type: ignore[arg-type]
    assert arms[0] == (Side.LEFT,) and arms[11] == (Side.RIGHT,) and arms[4] == (Side.LEFT,)
    assert arms[5] == (Side.RIGHT,)
    assert arms[6] == ()


def test_after_a_pause_a_strike_whose_arm_no_longer_reaches_its_bar_is_named_not_crashed_on() -> None:
    """The plan gave each bar an arm before the pause; the instrument perceived anew may leave a bar out of that
    arm's reach (found in the lab world: the song crashed on a missing contact delay). Those strikes are found."""
    from types import SimpleNamespace

    from nao_guide.core.player import plan_song
    from nao_guide.performer.schedule import out_of_reach

    song = parse_song("X:1\nT:t\nL:1/4\nK:C\nC D E F | G A B c |]\n")
    plan = plan_song(song)
    reached = {(p.side, p.bar) for p in plan} - {(plan[5].side, plan[5].bar)}
    timing = SimpleNamespace(covers=lambda side, bar: (side, bar) in reached)
    lost = out_of_reach(plan, timing)  # type: ignore[arg-type]
    assert [p.note for p in lost] == [plan[5].note] == ["A5"]
    assert out_of_reach(plan[:5], timing) == []  # type: ignore[arg-type]


def test_actions_are_sent_in_the_order_the_robot_needs_them() -> None:
    """A strike is sent its command latency early, a listen at its time: a listen for one note must not hold
    back the strike of the next (found in the lab: notes a quarter-second apart came 8-13 ms late)."""
    from nao_guide.performer.schedule import Action, in_sending_order

    listen = Action(10.17, "listen", (Side.LEFT,), (0,))
    strike = Action(10.18, "strike", (Side.LEFT,), (1,))
    move = Action(10.30, "move", (Side.LEFT,), ())
    assert in_sending_order([listen, strike, move], 0.025) == [strike, listen, move]
    assert in_sending_order([listen, strike, move], 0.0) == [listen, strike, move]


def test_the_rest_of_a_song_is_planned_alone_at_its_times_in_the_song() -> None:
    """After a pause the arms start the rest from where they are: the notes already played must not bind
    them (a whole-song plan can be too fast in its first bars for an arm that now covers more bars)."""
    from nao_guide.core.player import plan_song

    song = parse_song("X:1\nT:t\nL:1/4\nK:C\nC D E F | G A B c | G E G E |]\n")
    whole = plan_song(song)
    rest = plan_song(song, from_event=whole[6].event)
    assert [(p.time, p.event, p.note) for p in rest] == [(p.time, p.event, p.note) for p in whole[6:]]


def test_after_a_pause_a_bar_its_arm_no_longer_reaches_goes_to_the_other_arm() -> None:
    """Found in the lab with grips turned by up to 10 degrees: after a re-servo the left arm no longer reached
    G5 and the song stopped with 22 notes to go. The rest is planned again for the arms as they are; the notes
    and their times stay, the arm changes; when the new plan is other notes, or no arm reaches, it says so."""
    from types import SimpleNamespace

    from nao_guide.core.player import Unplayable, plan_song
    from nao_guide.performer.schedule import rest_for

    song = parse_song("X:1\nT:t\nL:1/4\nK:C\nC D E F | G A B c | G E G E |]\n")
    plan = plan_song(song)
    g5 = [p for p in plan if p.note == "G5"]
    assert {p.side for p in g5} == {Side.LEFT}
    reached = {(p.side, p.bar) for p in plan if p.note != "G5"} | {(Side.RIGHT, g5[0].bar)}
    timing = SimpleNamespace(covers=lambda side, bar: (side, bar) in reached)
    fresh = [replace(p, side=Side.RIGHT) if p.note == "G5" else p for p in plan]
    asked = []

    def rest_of(songs_plan: list[object]):  # type: ignore[no-untyped-def]
        def replan(_t: object, _m: object, from_event: int) -> list[object]:
            asked.append(from_event)
            return [p for p in songs_plan if p.event >= from_event]  # type: ignore[attr-defined]
        return replan

    rest, lost = rest_for(plan, 6, timing, rest_of(fresh), [])  # type: ignore[arg-type]
    assert lost == [] and rest[:6] == plan[:6] and rest[6:] == fresh[6:] and asked == [plan[6].event]
    assert [p.side for p in rest[6:] if p.note == "G5"] == [Side.RIGHT] * 2

    other = [replace(p, time=p.time + 0.1) for p in fresh]  # not the same notes at the same times
    rest, lost = rest_for(plan, 6, timing, rest_of(other), [])  # type: ignore[arg-type]
    assert rest == plan and [p.note for p in lost] == ["G5", "G5"]

    def unplayable(_t: object, _m: object, _e: int) -> list[object]:
        raise Unplayable(song, 4, "no arm reaches G5", "place the instrument nearer")

    rest, lost = rest_for(plan, 6, timing, unplayable, [])  # type: ignore[arg-type]
    assert rest == plan and len(lost) == 2


FAST = parse_song("X:1\nT:Fast\nM:4/4\nL:1/16\nQ:1/4=120\nK:C\nC D C D C D C D C4 C4 |]\n", "<fast>")
"""Sixteenths between C5 and D5 with one arm: too fast for it at 120 beats a minute."""


def test_a_song_too_fast_for_the_arms_is_refused_or_played_as_fast_as_they_can(session) -> None:  # type: ignore[no-untyped-def]
    """Asked for, the tempo is kept or the song refused (the user chose it); `slower` plays it at the fastest
    tempo the arms can, planned with the very targets it is played with (two plans from two sets of
    targets, one before getting ready and one after, disagreed by half a beat a minute: bench play lab
    trial 2 then played nothing of Frère Jacques)."""
    sim, robot, performer, _, _ = session
    _ready(performer)
    with pytest.raises(TooFast) as caught:
        performer.play(FAST, 120)
    start = robot.time()
    report = performer.play(FAST, 120, slower=True)
    assert report.completed
    assert caught.value.max_bpm is not None and report.tempo == pytest.approx(caught.value.max_bpm, abs=1.0)
    assert report.tempo < 120
    score = score_report(report, sim.hits.since(start))
    assert score.right == len(score.notes) == 10
