"""The Performer (see the package's docstring): perceive, servo, plan and play. Its moves are in motion.py,
its looks in watching.py, its note checks in listening.py and what it does after a pause in recovery.py."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from nao_guide.core.frames import planar_yaw
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import BarTarget, ReachTable, bar_targets, load_reach_table
from nao_guide.core.kinematics.bar_move import BarSurface, Head, bar_surfaces
from nao_guide.core.music.bar_sounds import BarSounds
from nao_guide.core.music.listening import learn_bar_sounds
from nao_guide.core.music.song import Song
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED, AcceptedRegion
from nao_guide.core.player import PlannedStrike, TooFast, Unplayable, first_bars, lead_in, plan_song
from nao_guide.core.servo import ArmEstimate, ServoResult, VisualServo, corrected_targets
from nao_guide.core.servo.thesis import ThesisServo
from nao_guide.core.vision.detector import Detection, InstrumentDetector
from nao_guide.performer.creep import Creep, crept_too_far, turns
from nao_guide.performer.events import (
    Done,
    NoteStruck,
    Paused,
    PlayEvent,
    Progress,
    Resumed,
    ServoProgress,
    Spoken,
    Status,
    Stopped,
)
from nao_guide.performer.listening import Listening, Strike, tuning_piece
from nao_guide.performer.motion import Motion
from nao_guide.performer.moved import INSTRUMENT_MOVED, Glance, Lookout, MoveWatch, same_place
from nao_guide.performer.records import (
    DEFAULT_PLAY,
    Ear,
    NotePlayed,
    Perception,
    PerformanceReport,
    PerformanceStopped,
    PlayConfig,
)
from nao_guide.performer.recovery import Recovery, moved_since
from nao_guide.performer.schedule import (
    Pause,
    PlayTiming,
    Replan,
    arm_of_bar,
    expected_contact,
    in_sending_order,
    rest_for,
    schedule,
    sent_at,
    shift,
)
from nao_guide.performer.servoing import adopt, drive, tell_result
from nao_guide.performer.watching import Eyes, HeadsSeen
from nao_guide.performer.wrist import WristWatch
from nao_guide.prompts import LANGUAGES, render, servo_words
from nao_guide.robot.base import Robot

SERVO_MOVE_MINIMUM = 0.4
"""The shortest servo move (s) to a look."""
PLACE_MOVE_MINIMUM = 0.3
"""The shortest move (s) into place before a song (or what is left of it after a pause) starts."""
LAST_NOTE_RING = 0.3
"""After the last strike, this long (s) before the song counts as done."""


class Performer:
    """Perceive, servo, plan and play on one robot. Not thread-safe except `request_stop`."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, *, table: ReachTable | None = None,
                 config: PlayConfig = DEFAULT_PLAY, progress: Progress | None = None, ear: Ear | None = None,
                 servo_enabled: bool = True, should_stop: Callable[[], bool] | None = None,
                 region: AcceptedRegion = ACCEPTED, on_heads: HeadsSeen | None = None,
                 speak: Callable[[str], None] | None = None, lang: str = "en") -> None:
        if lang not in LANGUAGES:
            raise ValueError(f"unknown language {lang!r}: use one of {', '.join(LANGUAGES)}")
        self.robot = robot
        self.lang = lang
        """The language the robot speaks in (nao_guide/prompts.py)."""
        self.speak = speak
        """Where the robot's words go (the guide: its speaker, in its language); None: `robot.say`."""
        self.detector = detector
        self.instrument: Instrument = detector.instrument
        self.calibration = detector.calibration
        self.table = table if table is not None else load_reach_table(self.instrument)
        self.config = config
        self.progress = progress
        self.ear = ear
        self.servo_enabled = servo_enabled
        self.should_stop = should_stop
        self.region = region
        self.on_heads = on_heads
        """Called with every beater-head look (the frame and what was found): a live preview of the aim check."""
        self.motion = Motion(robot, config, self._check_stop)
        self.eyes = Eyes(robot, detector, config, self.motion.wait_until)
        self.lookout = Lookout(robot, detector, config.moved)
        self.move_watch: MoveWatch | None = None
        """What decides whether the instrument moved, from the looks since playing (re)started."""
        self.glances: list[Glance] = []
        """Every look at the instrument while playing, through the session."""
        self.recovery = Recovery(self.motion, self.eyes, config, self.perceive, self._say)
        self.T_torso_instrument: np.ndarray | None = None
        self.servo_result: ServoResult | None = None
        self.estimates: dict[Side, ArmEstimate] = {}
        self._stop, self._stop_requested_at = threading.Event(), math.nan
        self.servo_looks = 0
        self.bar_sounds: BarSounds | None = None
        """How the bars sound to this robot here, learned before the first song (`learn_to_hear`)."""
        self.tunings: list[PerformanceReport] = []
        """The learning strikes as played (they touch the bars like any song's notes)."""
        self.ear_problem: str | None = None
        """Why the notes could not be checked by ear, though there is an ear (None: they can be)."""
        self.wrists = WristWatch(robot)
        self.creep = Creep(config.creep)
        self.doubted: set[Side] = set()
        """Arms whose aim the ear doubts (a strike not heard right): servoed again before the next song."""

    # --- telling -------------------------------------------------------------------------------------
    def _tell(self, event: PlayEvent) -> None:
        if self.progress is not None:
            self.progress(event)

    def _say(self, key: str) -> None:
        """Say the prompt `key` in the robot's language."""
        text = render(self.lang, key)
        self._tell(Spoken(self.robot.time(), text))
        (self.speak or self.robot.say)(text)

    # --- stopping ------------------------------------------------------------------------------------
    def request_stop(self) -> None:
        """Stop as soon as possible (any thread): the arms held where they are and lifted clear, then still."""
        self._stop.set()

    def clear_stop(self) -> None:
        """Forget a stop request, so that the next song plays (a stop request holds until then: one made
        before `play` stops it at once)."""
        self._stop.clear()

    def _check_stop(self) -> None:
        if not self._stop.is_set() and self.should_stop is not None and self.should_stop():
            self._stop.set()
        if self._stop.is_set():
            if math.isnan(self._stop_requested_at):
                self._stop_requested_at = self.robot.time()
            raise PerformanceStopped()

    def safe_pose(self) -> None:
        """Both beaters lifted clear of the instrument (the ready pose); no stop checks."""
        self.motion.safe_pose()

    def _halt(self, report: PerformanceReport | None) -> None:
        self.motion.stop_clear()  # held where they are and lifted clear, then still
        if report is not None:
            report.stopped, report.stop_requested_at = True, self._stop_requested_at
            report.stopped_at = self.robot.time()
        self._tell(Stopped(self.robot.time(), "stopped"))

    # --- perceiving ------------------------------------------------------------------------------------
    def perceive(self) -> Perception:
        """Find the instrument (arms should be clear of the view). Sets the pose the bars are targeted from."""
        last: Detection | None = None
        self.motion.head_straight()  # from the side every later look comes from (approach.py)
        for _ in range(self.config.perceive_frames):
            self._check_stop()
            image = self.eyes.look()
            det = self.detector.detect(image)
            last = det
            if det.found and det.T_torso_instrument is not None:
                T = det.T_torso_instrument
                inside = self.region.contains(T) or (self.region.near(T) and self._reaches_every_bar(T))
                if not inside and self.T_torso_instrument is not None and same_place(T, self.T_torso_instrument,
                                                                                     self.config.moved):
                    T, inside = self.T_torso_instrument, True  # found again where it was playable
                x, y, _ = T[:3, 3]
                where = (f"{x * 1000:.0f} mm ahead, {y * 1000:+.0f} mm to the side, turned "
                         f"{math.degrees(planar_yaw(T)):+.1f} degrees")
                message = f"instrument {where}" + ("" if inside else ": not where I can reach every bar")
                if inside:
                    self.T_torso_instrument = T
                    self.lookout.seed(image, det)
                self._tell(Status(self.robot.time(), message))
                return Perception(True, T, inside, message, det)
        message = last.message if last is not None and last.message else "I cannot find the instrument"
        self._tell(Status(self.robot.time(), message))
        return Perception(False, None, False, message, last)

    # --- servoing ----------------------------------------------------------------------------------------
    def servo(self, sides: Sequence[Side] = SIDES, again: bool = False) -> ServoResult:
        """Visual servoing of `sides` above the E bars (and a survey over their bars), or the thesis' servo
        (`PlayConfig.servo_method`); the estimates are kept for targeting. Requires `perceive()` first.
        `again`: a check of arms that were playing; one whose head is not seen this time (a dark bar, a dim
        room) goes on with the aim it had (kept_aim)."""
        if self.T_torso_instrument is None:
            raise RuntimeError("perceive() must find the instrument before servoing")
        cfg = self.config
        servo = (ThesisServo(self.T_torso_instrument, self.instrument, self.calibration, self.table, cfg.thesis_servo,
                             sides=sides) if cfg.servo_method == "thesis" else
                 VisualServo(self.T_torso_instrument, self.instrument, self.calibration, self.table, cfg.servo,
                             sides=sides, estimates=self.estimates or None))
        self._tell(ServoProgress(self.robot.time(), f"checking my aim with the {' and '.join(s.value for s in sides)} "
                                 "beater" + ("s" if len(sides) > 1 else "")))
        for side in sides:  # the looks see the beater as it sits now
            self.motion.wrist_turn.pop(side, None)
        result, looks = drive(servo, self.motion, self.eyes, self._travel, cfg.servo_move_speed, SERVO_MOVE_MINIMUM,
                              self.on_heads)
        self.servo_looks += looks
        self.motion.head_straight()
        self.servo_result = result = adopt(result, sides, self.estimates, again, self.creep, self.robot.time())
        tell_result(result, self.estimates, self.robot.time(), self._tell, self._say)
        return result

    # --- planning --------------------------------------------------------------------------------------
    def targets(self) -> tuple[BarTarget, ...]:
        """Every bar's target where the instrument stands, with the servo's corrections (if servoing)."""
        return self._targets_at(self._pose())

    def _reaches_every_bar(self, T: np.ndarray) -> bool:
        """Whether an arm reaches every bar of the instrument at `T`: as corrected once the servo has measured
        the arms (near the region's edge the model's arm and the camera disagree with the real ones by
        degrees), else as modelled; before that, one near the region is reachable and `prepare` decides."""
        if not self.servo_enabled:
            return all(t.sides for t in bar_targets(T, self.instrument, table=self.table))
        return not self.estimates or all(t.sides for t in self._targets_at(T))

    def _targets_at(self, T: np.ndarray) -> tuple[BarTarget, ...]:
        """Every bar's target for the instrument at `T`, with the servo's corrections (if servoing)."""
        estimates: dict[Side, ArmEstimate | None] = (
            {s: self.estimates.get(s) for s in SIDES} if self.servo_enabled else dict.fromkeys(SIDES))
        return corrected_targets(T, self.instrument, estimates, self.table, hover_height=self.config.hover_height,
                                 lower_by=self.config.lower_by,
                                 lateness=self.wrists.late_now(self.robot.command_latency),
                                 height_errors=self.wrists.height_errors(estimates, T, self.instrument))

    def _timing(self, targets: Sequence[BarTarget]) -> PlayTiming:
        # Each arm as it plays: the servo's estimate, or the model as it is (without servoing).
        arms = {s: (self.estimates.get(s) if self.servo_enabled else None) or ArmEstimate(s) for s in SIDES}
        late = self.wrists.late_now(self.robot.command_latency)
        contact = {(side, target.index): expected_contact(target, side, arms[side]) + late.get(side, 0.0)
                   for target in targets for side in target.sides}
        return PlayTiming(targets, contact, {s: a.head for s, a in arms.items()}, self._bar_surfaces(),
                          self.config.moves)

    def _bar_surfaces(self) -> list[BarSurface]:
        return bar_surfaces(self._pose(), self.instrument)

    def _pose(self) -> np.ndarray:
        assert self.T_torso_instrument is not None, "perceive() must find the instrument first"
        return self.T_torso_instrument

    def _travel(self, goals: Mapping[Side, np.ndarray], heads: Mapping[Side, Head], speed: float,
                minimum: float, head_yaw: float | None = None) -> list[str]:
        """Arms to `goals` over the bars where the instrument was perceived (Motion.travel)."""
        return self.motion.travel(goals, heads, speed, minimum, self._bar_surfaces(), self._pose()[:3, 2], head_yaw)

    # --- playing ---------------------------------------------------------------------------------------
    def prepare(self, report: PerformanceReport | None = None) -> bool:
        """Perceive and (unless disabled) servo, if not done yet, learn how the bars sound (with an ear), and
        servo again the arms the ear doubts (counted as `report`'s re-servos). False (with a message said)
        if it cannot."""
        if self.T_torso_instrument is None:
            perception = self.perceive()
            if not perception.found or not perception.in_region:
                return False
        if self.servo_enabled and not all(s in self.estimates for s in SIDES):
            result = self.servo([s for s in SIDES if s not in self.estimates])
            if not result.ok:
                return False
            if not all(t.sides for t in self.targets()):
                self._tell(Status(self.robot.time(), "the instrument is not where I can reach every bar"))
                return False
        if self.ear is not None and self.config.listen and self.bar_sounds is None and not self.tunings:
            self.learn_to_hear()
        if self.servo_enabled and self.doubted:
            sides = [s for s in SIDES if s in self.doubted]
            self.doubted.clear()
            if report is not None:
                report.reservos += 1
            which = " and ".join(s.value for s in sides)
            self._tell(Status(self.robot.time(), f"I did not hear every note of my {which} beater right: I check my "
                              "aim again"))
            if not self.servo(sides, again=True).ok:
                return False
            unheard = [i for i, ok in enumerate(self.bar_sounds.learned) if not ok] if self.bar_sounds else []
            if unheard and len(self.tunings) == 1:
                self.learn_to_hear(unheard)
        return True

    @property
    def tuning(self) -> PerformanceReport | None:
        """The first learning strikes as played (every bar once), if they were."""
        return self.tunings[0] if self.tunings else None

    def learn_to_hear(self, bars: Sequence[int] | None = None) -> None:
        """Strike every bar (or each of `bars`, again) once, listening: each bar's sound as this robot hears
        it in this room, which the note checks tell the bars apart by. Without a bar heard on its own bar
        the notes go unchecked; the arms that struck a bar not heard on it are doubted (servoed again)."""
        if bars is None:
            self._say("learn_to_hear")
        reached = [t.index for t in self.targets() if t.sides]  # a bar no arm reaches is not struck
        chosen = [b for b in (reached if bars is None else bars) if b in reached]
        if not chosen:
            if self.bar_sounds is None:
                self.ear_problem = "no bar to learn from is within reach"
            return
        piece = tuning_piece(self.instrument, chosen)
        tuning = PerformanceReport(piece.title, float(piece.tempo.bpm))
        self.tunings.append(tuning)
        strikes: list[Strike] = []
        with self.wrists.reading(self.motion, self.servo_enabled):
            self._perform(piece, float(piece.tempo.bpm), tuning, strikes)
        heard = None
        try:
            if not strikes:
                raise ValueError("the learning strikes were not played")
            self.bar_sounds = learn_bar_sounds([(x, onset, bar) for x, _, onset, bar in strikes], self.instrument,
                                               strikes[0][1], self.config.listening, self.bar_sounds)
            heard = self.bar_sounds.struck or self.bar_sounds.learned
        except ValueError as exc:
            self.ear_problem = str(exc)
            self._tell(Status(self.robot.time(), f"I cannot check my notes by ear: {exc}"))
            return
        finally:  # what the wrists felt, and (if the ear could tell) which bars were struck
            self.wrists.learn(self.T_torso_instrument, self.instrument, heard)
        self.ear_problem = None
        self._tell(Status(self.robot.time(), f"I know how my bars sound: {self.bar_sounds.describe()}"))
        self.doubted |= {n.planned.side for n in tuning.notes if not self.bar_sounds.learned[n.planned.bar]}

    def play(self, song: Song, tempo: float | None = None, slower: bool = False) -> PerformanceReport:
        """Play `song` (perceiving and servoing first if needed). Raises player.Unplayable / TooFast when the
        song cannot be played at that tempo (`slower`: it is played at the fastest tempo the arms can, as
        they stand once ready, in report.tempo); a stop request ends it early (report.stopped)."""
        bpm = float(tempo if tempo is not None else song.tempo.bpm)
        report = PerformanceReport(song.title or "untitled", bpm)
        self._stop_requested_at = math.nan
        try:
            if not self.prepare(report):
                report.messages.append("could not get ready to play")
                if self.servo_result is not None and not self.servo_result.ok:
                    report.messages.extend(servo_words(self.lang, m) for m in self.servo_result.messages)
                self.safe_pose()
                return report
            with self.wrists.reading(self.motion, self.servo_enabled):  # each song's blows time the next's
                self._perform(song, tempo, report, slower=slower)  # (the learning strikes' lateness falls short)
            self.wrists.lateness()
        except PerformanceStopped:
            self._halt(report)
        return report

    def _perform(self, song: Song, tempo: float | None, report: PerformanceReport,
                 learning: list[Strike] | None = None, slower: bool = False) -> None:
        """Plan `song` where the instrument stands and play it into `report` (`learning`: the notes are
        learning strikes, kept as heard; `slower`: see `play`)."""
        targets = self.targets()
        timing = self._timing(targets)

        def replan(targets: Sequence[BarTarget], timing: PlayTiming, from_event: int = 0) -> list[PlannedStrike]:
            return plan_song(song, self.instrument, tempo=tempo, from_event=from_event,
                             arm_of_bar=arm_of_bar(targets, self.config.servo.beyond_middle), timing=timing)

        try:
            try:
                plan = replan(targets, timing)
            except TooFast as fast:  # planned with the very targets it is played with: the tempo holds
                if not slower or fast.max_bpm is None:
                    raise
                tempo = report.tempo = fast.max_bpm
                plan = replan(targets, timing)
        except Unplayable:
            self.safe_pose()
            raise
        report.planned = len(plan)
        report.notes = [NotePlayed(p, i, math.nan) for i, p in enumerate(plan)]
        self._tell(Status(self.robot.time(), f"playing {report.title} at {report.tempo:g} beats a minute: "
                          f"{len(plan)} strikes"))
        if self._play_all(plan, targets, timing, report, replan, learning):
            self.motion.wait_until(self.robot.time() + LAST_NOTE_RING)
            report.completed = True
            checked = self.ear is not None and self.config.listen and self.bar_sounds is not None
            self._tell(Done(self.robot.time(), report.summary(checked)))
        self.safe_pose()

    def _play_all(self, plan: Sequence[PlannedStrike], targets: tuple[BarTarget, ...], timing: PlayTiming,
                  report: PerformanceReport, replan: Replan, learning: list[Strike] | None = None) -> bool:
        """Play the plan, pausing and recovering as needed (`replan`: the song planned again for the arms as
        they are after a pause); False if it could not recover from a pause."""
        listening = Listening(self.robot, self.ear, self.instrument, self.config, self.servo_enabled, self._tell,
                              self.bar_sounds, learning)
        index = 0
        while index < len(plan):
            try:
                index = self._play_from(plan, index, targets, timing, report, listening)
            except Pause as pause:
                report.pauses += 1
                self._tell(Paused(self.robot.time(), pause.why))
                index = report.next_unplayed()
                recovered = self._recover(pause, report)
                if recovered is None:
                    report.messages.append(pause.why)
                    return False
                if index >= len(plan):  # the last note was missed: the aim is checked for the next song
                    break
                targets, timing = recovered
                plan, lost = rest_for(plan, index, timing, replan, targets)
                if lost:  # the song was planned for arms that reached these bars before the pause
                    report.messages.append(f"after the pause the {lost[0].side.value} arm cannot reach "
                                           f"{lost[0].note} any more: the song stops there")
                    return False
                for note in report.notes[index:]:
                    note.planned = plan[note.index]
                self._tell(Resumed(self.robot.time(), f"going on from note {index + 1} of {len(plan)}", index=index,
                                   total=len(plan)))
        self.doubted |= {side for side, misses in listening.misses.items() if misses}
        self.doubted |= crept_too_far(self.motion.wrist_turn, self.config.creep)  # the next song aims afresh
        return True

    def _play_from(self, plan: Sequence[PlannedStrike], start: int, targets: Sequence[BarTarget], timing: PlayTiming,
                   report: PerformanceReport, listening: Listening) -> int:
        """Play plan[start:]; returns len(plan) when done. Raises Pause to pause."""
        cfg = self.config
        part = plan[start:]
        goals = {side: targets[bar].q(side) for side, bar in first_bars(part).items()}
        self.motion.settle(self._travel(goals, timing.heads, cfg.move_speed, minimum=PLACE_MOVE_MINIMUM))
        t0 = self.robot.time() + cfg.start_gap + lead_in([shift(p, -part[0].time) for p in part], timing)
        lag = self.robot.command_latency
        actions = in_sending_order(schedule(plan, start, targets, timing, t0, cfg.listening.listen_after), lag)
        for note in report.notes[start:]:
            note.onset = t0 + note.planned.time - part[0].time
        self.move_watch = MoveWatch(self._pose(), cfg.moved, self.glances, self.lookout.tracker.rewind)
        self.lookout.reset()
        for action in actions:
            send = sent_at(action, lag)
            if self.servo_enabled and self.estimates:  # each arm's WristYaw turned by its beater's creep
                self.motion.wrist_turn.update(turns(self.creep, self.wrists.history, self.estimates, self._pose(),
                                                    self.instrument, self.robot.time()))
            self._glance(send)
            if action.kind == "strike":  # waiting at its bar: how far the arm hangs below its command
                self.motion.learn_sag(action.sides)
            self.motion.wait_until(send)  # a real robot starts moving the latency after the call
            if action.kind == "listen":
                listening.listen(action, plan, report)
                continue
            assert action.times is not None and action.angles is not None
            self.motion.start(action.names, action.times, action.angles)
            if action.kind == "strike":
                self.wrists.started(action, report, lag)
                for i in action.notes:
                    report.notes[i].started = self.robot.time()
                    p = plan[i]
                    self._tell(NoteStruck(self.robot.time(), p.bar, i, len(plan), p.note, p.side))
        return len(plan)

    def _glance(self, before: float) -> None:
        """Watch the instrument while playing (a frame asked for, followed where the gap allows); raises Pause
        when it has moved."""
        if not self.config.watch or self.move_watch is None:
            return
        det = self.lookout.poll(before - self.robot.time())
        if det is not None and self.move_watch.seen(det):
            raise Pause(f"{INSTRUMENT_MOVED}: I stop to look where it is now")

    def _recover(self, pause: Pause, report: PerformanceReport) -> tuple[tuple[BarTarget, ...], PlayTiming] | None:
        """After a pause: arms up, find the instrument again (waiting for it to be put back if needed),
        check or redo the servo, and re-target the bars."""
        old = self.T_torso_instrument
        if not self.recovery.find_again():
            return None
        assert self.T_torso_instrument is not None
        if self.servo_enabled:
            sides = list(pause.reservo)  # missed notes: servo again from what the session has seen
            if moved_since(old, self.T_torso_instrument) and not sides:  # has a beater slipped? one look
                servo = VisualServo(self._pose(), self.instrument, self.calibration, self.table, self.config.servo,
                                    estimates=self.estimates)
                sides = self.recovery.slipped(servo, self.estimates, self._bar_surfaces(), self._pose()[:3, 2],
                                              self.on_heads)
                for s in sides:  # a beater that slipped starts afresh
                    self.estimates.pop(s, None)
                    self.wrists.forget(s)
            if sides:
                report.reservos += 1
                result = self.servo(sides, again=True)
                if not result.ok:
                    report.messages.extend(servo_words(self.lang, m) for m in result.messages)
                    return None
        targets = self.targets()
        return targets, self._timing(targets)


__all__ = ["Performer"]
