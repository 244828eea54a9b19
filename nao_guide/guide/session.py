"""The session itself (Guide): connect -> placement -> grip -> calibrate -> play -> rest, on one worker
thread; how a UI drives it is in the package docstring (nao_guide/guide/__init__.py)."""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from nao_guide.core.gaze import DEFAULT_GAZE, HOME, GazeConfig
from nao_guide.core.kinematics import ReachTable
from nao_guide.core.music.song import Song
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import ACCEPTED, AcceptedRegion, Advice, AdviceKind, Advisor
from nao_guide.core.player import Unplayable
from nao_guide.core.servo import ArmStatus
from nao_guide.core.vision.beater import HeadSighting
from nao_guide.core.vision.detector import Detection, InstrumentDetector, Reason
from nao_guide.guide.events import (
    Finished,
    GuideEvent,
    GuideResult,
    Listener,
    Placed,
    Preview,
    Problem,
    Said,
    ServoProgress,
    SimHooks,
    Stage,
    StageChanged,
)
from nao_guide.guide.looking import Looking
from nao_guide.guide.pacing import DEFAULT_GUIDE, GuideConfig, Pacing
from nao_guide.guide.pointing import Pointing
from nao_guide.guide.preview import head_marks, placement_preview, target_px
from nao_guide.performer import Ear, PerformanceReport, PerformanceStopped, Performer, wait_polling
from nao_guide.performer.motion import at_ready
from nao_guide.prompts import render
from nao_guide.robot.base import CameraImage, Robot
from nao_guide.speech import Speaker

GripAsk = Literal["beater_request", "regrip", "beater_not_seen"]
"""How a beater is asked for (the prompts `<ask>.<side>`): the first time, held wrong, not seen."""


class GuideStopped(Exception):
    """Raised inside the guide when a stop was requested; run() catches it."""


class Guide:
    """One visitor's session. Methods other than `press_continue`, `request_stop` and the properties run on
    one worker thread (see the package docstring, nao_guide/guide/__init__.py)."""

    def __init__(self, robot: Robot, detector: InstrumentDetector, *, listener: Listener | None = None,
                 speaker: Speaker | None = None, lang: str = "en", table: ReachTable | None = None,
                 ear: Ear | None = None, sim_hooks: SimHooks | None = None, config: GuideConfig = DEFAULT_GUIDE,
                 region: AcceptedRegion = ACCEPTED, servo_enabled: bool = True,
                 gaze: GazeConfig = DEFAULT_GAZE) -> None:
        self.robot = robot
        self.detector = detector
        self.listener = listener
        self.speaker = speaker
        self.lang = lang
        self.sim_hooks = sim_hooks
        self.config = config
        self.region = region
        self.advisor = Advisor(region)
        self.performer = Performer(robot, detector, table=table, progress=self._emit, ear=ear,
                                   servo_enabled=servo_enabled, region=region, on_heads=self._on_heads,
                                   speak=self._performer_said, lang=lang)
        self.looking = Looking(robot, self._emit, self._wait_until, self._check_stop, gaze)
        self.pointing = Pointing(robot, self._emit)
        self._restarts = 0
        self.stage = Stage.CONNECT
        self.result = GuideResult()
        self._continue = threading.Event()
        self._stop = threading.Event()
        self._stop_requested_at = math.nan
        self._finished = False

    # --- thread-safe controls ----------------------------------------------------------------------------
    def press_continue(self) -> None:
        """The "continue" key (any thread): counts as a touch on the robot's head where one is awaited."""
        self._continue.set()

    def request_stop(self) -> None:
        """Stop the session (any thread): the arms freeze and are lifted clear; run() returns."""
        if not self._stop.is_set():
            self._stop_requested_at = self.robot.time()
            self._stop.set()
        self.performer.request_stop()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    # --- telling -----------------------------------------------------------------------------------------
    def _emit(self, event: GuideEvent) -> None:
        if self.sim_hooks is not None:
            self.sim_hooks.heard(event)
        if self.listener is not None:
            self.listener(event)

    def _now(self) -> float:
        return self.robot.time()

    def _set_stage(self, stage: Stage) -> None:
        self.stage = stage
        self._emit(StageChanged(self._now(), stage))

    def say(self, key: str, advice: Advice | None = None, **fields: object) -> str:
        """Say the prompt `key` (nao_guide/prompts.py) in the guide's language; returns the words."""
        text = render(self.lang, key, advice=advice, **fields)
        self._speak(key, text, advice)
        return text

    def _speak(self, key: str, text: str, advice: Advice | None = None) -> None:
        self._emit(Said(self._now(), key, text, advice))
        if self.speaker is not None:
            self.speaker.say(text)
        else:  # no speaker: the robot's own say() on this thread (the simulation records it)
            self.robot.say(text)

    def _problem(self, message: str) -> None:
        self.looking.eyes("problem")
        self._emit(Problem(self._now(), message))

    def _performer_said(self, text: str) -> None:
        if self.stage is Stage.CALIBRATE:
            return  # the guide says what to do about a beater itself, from the servo's verdict
        self._speak("performer", text)

    def _on_heads(self, image: CameraImage, sightings: dict[Side, HeadSighting]) -> None:
        marks = head_marks(sightings)
        green = target_px(image.bgr, image.T_torso_camera, self.region, self.detector.calibration)
        self._emit(Preview(self._now(), image.bgr, green, None, heads=marks, found=True))
        self._emit(ServoProgress(self._now(), ", ".join(
            f"{m.side.value} head {'seen' if m.centre_px is not None else 'not seen'}" for m in marks), heads=marks))

    # --- waiting -----------------------------------------------------------------------------------------
    def _check_stop(self) -> None:
        if self._stop.is_set():
            raise GuideStopped()

    def _wait_until(self, t: float) -> None:
        """Let robot time pass until `t`, checking for a stop and letting the (simulated) visitor act."""
        wait_polling(self.robot, t, self.config.poll, self._check_stop,
                     self.sim_hooks.update if self.sim_hooks is not None else None)

    def _ask_and_wait(self, key: str, reminder_key: str) -> bool:
        """Say `key`, then wait for a head touch or the continue key (one pressed while it is being said
        counts; one from before does not); remind now and then; False after `touch_limit`."""
        cfg = self.config
        self._continue.clear()
        self.robot.head_touched()  # a touch from before the question does not count
        self.say(key)
        start = last = self._now()
        while True:
            if self._continue.is_set() or self.robot.head_touched():
                self._continue.clear()
                return True
            now = self._now()
            if now - start > cfg.touch_limit:
                return False
            if now - last > cfg.touch_reminder:
                self.say(reminder_key)
                last = now
            self._wait_until(now + cfg.poll)

    # --- the whole session -------------------------------------------------------------------------------
    def run(self, song: Song | None = None, tempo: float | None = None) -> GuideResult:
        """The whole session; returns when it is over (placed and played, given up, or stopped)."""
        try:
            self._set_stage(Stage.CONNECT)
            self.say("hello")
            if not self.place():
                return self._finish()
            if not self.grip():
                return self._finish()
            ready = self.calibrate()
            if ready is None:  # the instrument is not where it was: once more from placement
                if not self.place() or self.calibrate() is not True:
                    return self._finish()
            elif not ready:
                return self._finish()
            if song is not None:
                self.play(song, tempo)
            self.rest()
        except GuideStopped:
            self.halt()
        return self._finish()

    def _finish(self) -> GuideResult:
        if not self._finished:
            self._finished = True
            self.stage = Stage.DONE
            self._emit(StageChanged(self._now(), Stage.DONE))
            self._emit(Finished(self._now(), self.result))
        return self.result

    def halt(self) -> None:
        """After a stop request: the arms held where they are and lifted clear of the bars, then still (the
        next session's placement takes them to the ready pose).

        run() calls it when a stop request ends the session; a caller driving the stages itself (the app's
        play loop) calls it after catching GuideStopped."""
        self.result.stopped = True
        self.result.stop_requested_at = self._stop_requested_at
        if math.isnan(self.result.arms_safe_at):  # (the performer did it already if it was playing)
            self.performer.motion.stop_clear()
            self.result.arms_safe_at = self._now()
        self.result.reason = self.result.reason or "stopped"
        self._speak("stopped", render(self.lang, "stopped"))

    # --- placement ---------------------------------------------------------------------------------------
    def place(self) -> bool:
        """Ask for the instrument and guide it into the region, one instruction at a time. True once it is in
        a good position and the visitor has touched the head (or pressed continue)."""
        self._set_stage(Stage.PLACEMENT)
        if not all(at_ready(self.robot, side) for side in SIDES):  # where a stop left them
            self._wait_until(self.performer.motion.start_to_ready())
        cfg = self.config
        self.advisor.reset()
        self.looking.eyes("searching")
        start = self._now()
        pacing = Pacing()  # the request counts as "not seen" said: time to bring it before being reminded
        pacing.said(Advice(AdviceKind.NOT_SEEN), None, start, self.advisor,
                    self._speech_seconds(self.say("place_request")))
        good_at = math.nan
        self._restarts = 0
        good_looks = 0
        table_looks = 0
        unseen, seen_once = 0, False
        self.looking.head, self.looking.last_seen = None, None  # wherever the aim check or a song left it
        self.looking.toward(HOME)
        next_look = self._now()
        while True:
            self._wait_until(next_look)
            now = self._now()
            if now - start > cfg.placement_limit:
                return self._give_up_placement("placement took too long")
            frame = self.robot.camera_image()
            next_look = frame.time + cfg.look_interval
            det = self.detector.detect(frame)
            pose = det.T_torso_instrument if det.found else det.estimate
            rough = not det.found and pose is not None
            if pose is None:  # the head searches only with the arms still
                self._wait_until(self.pointing.until)
            self.looking.after(pose, self.detector.instrument.corners)
            advice = self.advisor.advise(pose, rough, by_colours=det.reason is Reason.ROUGH)
            self.looking.eyes("searching" if pose is None else "good" if advice.kind is AdviceKind.GOOD else "seen")
            self._emit(self._preview(frame, det, pose, advice))
            unseen = 0 if pose is not None else unseen + 1
            seen_once = seen_once or pose is not None
            if seen_once and 0 < unseen < len(self.looking.gaze.search):
                continue  # moved out of this view: look round once before asking for it again
            if advice.kind in (AdviceKind.TABLE_HIGH, AdviceKind.TABLE_LOW):
                table_looks += 1  # seen so on a few looks in a row: nothing the visitor can slide fixes it
                if table_looks >= cfg.good_looks:
                    return self._give_up_placement(f"the table is {advice.amount:g} cm too "
                                                   f"{'high' if advice.kind is AdviceKind.TABLE_HIGH else 'low'}",
                                                   advice.kind.value)
                continue
            table_looks = 0
            if advice.kind is AdviceKind.GOOD:
                good_looks += 1
                if pacing.last is None or pacing.last.kind is not AdviceKind.GOOD:
                    pacing.said(advice, pose, now, self.advisor, self._speech_seconds(self.say("good", advice)))
                    good_at = now
                if good_looks >= cfg.good_looks:
                    self.result.placed = True
                    self.result.placement_seconds = good_at - start
                    self.looking.toward(HOME)
                    self._wait_until(self.pointing.until)
                    self._emit(Placed(now, good_at - start))
                    if not self._ask_and_wait("press_head", "press_head_again"):
                        return self._give_up_placement("no touch on my head", "give_up_touch")
                    self.looking.eyes("neutral")
                    return True
                continue
            good_looks = 0
            if not self._instruct(pacing, advice, pose, now):
                return self._give_up_placement("the instrument kept moving the wrong way")

    def _instruct(self, pacing: Pacing, advice: Advice, pose: np.ndarray | None, now: float) -> bool:
        """Say the next instruction if it is time, pointing the way for a long move to a side; asked to start
        over once too often for this placement: False."""
        key = pacing.decide(advice, pose, now, self.advisor, self.config)
        if key is None:
            return True
        if key == "start_over":
            if self._restarts >= self.config.max_restarts:
                return False
            self._restarts += 1
            self.result.restarts = self._restarts
            self.advisor.reset()
            pacing.said(Advice(AdviceKind.NOT_SEEN), pose, now, self.advisor,
                        self._speech_seconds(self.say("start_over")), restart=True)
            return True
        if key.endswith(".wrong_way_explicit"):  # the other way twice: one thing, said the long way
            advice = replace(advice, also=None)
        seconds = self._speech_seconds(self.say(key, advice))
        self.result.advice_given += 1
        pacing.said(advice, pose, now, self.advisor, seconds)
        self.pointing.show(advice, seconds)
        return True

    def _speech_seconds(self, text: str) -> float:
        return len(text.split()) / self.config.words_per_second

    def _give_up_placement(self, why: str, words: str = "give_up") -> bool:
        self.looking.toward(HOME)
        self._wait_until(self.pointing.until)
        self.say(words)
        self.result.reason = why
        self._problem(why)
        return False

    def _preview(self, frame: CameraImage, det: Detection, pose: np.ndarray | None,
                 advice: Advice | None) -> Preview:
        return placement_preview(frame, det, pose, advice, self.region, self.detector.calibration,
                                 self.detector.instrument.corners)

    # --- grip --------------------------------------------------------------------------------------------
    def grip(self, sides: Sequence[Side] = SIDES, ask: GripAsk = "beater_request") -> bool:
        """Ask for each beater (prompt `ask`.<side>): open the hand, wait for a head touch (or continue),
        close the hand."""
        self._set_stage(Stage.GRIP)
        for side in sides:
            self.robot.open_hand(side)
            if not self._ask_and_wait(f"{ask}.{side.value}", f"beater_reminder.{side.value}"):
                self.result.reason = f"no {side.value} beater"
                self.say("give_up_beater")
                self._problem(self.result.reason)
                return False
            self.robot.close_hand(side)
            self.say("beater_thanks")
        return True

    # --- calibrate ---------------------------------------------------------------------------------------
    def calibrate(self) -> bool | None:
        """Find the instrument once more and check the aim of both beaters (visual servoing); a beater held
        too far off is asked for again. True: ready to play; False: gave up; None: the instrument is not in
        the region any more (place it again)."""
        self._set_stage(Stage.CALIBRATE)
        self.say("calibrate")
        try:
            perception = self.performer.perceive()
            if not perception.found or not perception.in_region:
                self._problem(perception.message)
                self.say("moved_since")
                return None
            sides: list[Side] = list(SIDES)
            for attempt in range(self.config.regrip_attempts + 1):
                result = self.performer.servo(sides)
                bad = [s for s, r in result.reports.items() if r.status in (ArmStatus.REGRIP, ArmStatus.NOT_SEEN)]
                if not bad:  # (an arm not servoed to the end plays on what it learnt, and says so)
                    converged = all(r.status is ArmStatus.OK for r in result.reports.values())
                    self.say("aim_ok" if converged else "aim_rough")
                    return True
                if attempt == self.config.regrip_attempts:
                    break
                for side in bad:
                    self.performer.estimates.pop(side, None)
                    status = result.reports[side].status
                    self.result.regrips += 1
                    if not self.grip([side], "regrip" if status is ArmStatus.REGRIP else "beater_not_seen"):
                        return False
                self._set_stage(Stage.CALIBRATE)
                sides = bad
        except PerformanceStopped:
            raise GuideStopped() from None
        self.result.reason = "a beater could not be checked"
        self.say("give_up_beater")
        self._problem(self.result.reason)
        return False

    # --- play --------------------------------------------------------------------------------------------
    def play(self, song: Song, tempo: float | None = None) -> PerformanceReport:
        """Play one song (after calibrate). NoteStruck events as it goes."""
        self._set_stage(Stage.PLAY)
        self.say("play_start", title=song.title or "")
        try:
            report = self.performer.play(song, tempo, slower=True)  # too fast for the arms: as fast as they can
            if report.tempo < (tempo or song.tempo.bpm):
                self._problem(f"{song.title}: played at {report.tempo:.0f} beats a minute (too fast for my arms)")
        except Unplayable as exc:
            report = PerformanceReport(song.title or "untitled", tempo or song.tempo.bpm, messages=[str(exc)])
        self.result.report = report
        self.result.reports.append(report)
        if report.stopped or self._stop.is_set():
            if report.stopped and not math.isnan(report.stopped_at):
                self.result.arms_safe_at = report.stopped_at
            raise GuideStopped()
        if report.completed:
            self.result.played = True
            self.say("play_done", title=song.title or "")
        else:
            self.result.reason = "; ".join(report.messages) or "the song was not played to the end"
            self._problem(self.result.reason)
            self.say("play_failed")
        return report

    # --- rest --------------------------------------------------------------------------------------------
    def rest(self) -> None:
        self._set_stage(Stage.REST)
        self.say("bye")
        self.robot.rest()
