"""The servo loop as pure steps: both arms to the hover points above the E bars, look, correct, move again,
until the head is seen where it should be (usually the second look); then one look at a few more bars per
arm (a survey) so the correction holds from the arm's outermost bar to the middle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from nao_guide.core.frames import apply, inverse
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics import ReachTable, Unreachable, arm_model
from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.servo.config import DEFAULT_SERVO, ServoConfig, ServoPhase
from nao_guide.core.servo.estimate import MM_PER_M, ArmEstimate, Observation, carried_over, fit, plausible
from nao_guide.core.servo.geometry import (
    corrected_solution,
    crossing,
    inside_view,
    local_step,
    playable_bars,
    raised,
    servo_bars,
    step_toward,
    turned_camera,
)
from nao_guide.core.servo.report import (
    USABLE,
    ArmCommand,
    ArmReport,
    ArmStatus,
    ServoMessage,
    ServoResult,
    ServoStep,
    given_up,
)
from nao_guide.core.servo.state import ArmState
from nao_guide.core.vision.beater import HeadSighting, NotSeen, sphere_features
from nao_guide.core.vision.calibration import Calibration

REJECTS_TO_RESTART = 2
"""Implausible sightings in a row that throw the estimate away (once may be a bad frame; twice means the
estimate is wrong: start over from what is seen now)."""
SEARCH_WIDENING = 0.5
"""An arm not seen yet is searched for this much (of `search_radius`) farther out per miss."""
ALONG_THE_STICK = 0.7
"""A grip offset at least this share along the stick is told as "too far out/in", else as a distance."""
LOWEST_SEEN = 0.0
"""A head seen with its centre lower than this (m) above the bars' top is something else: over the bars a
head cannot be lower than its radius (12.5 mm) less the bar's give, and the detector's depth errors are 2-6
mm. Measured: demo --random visit 45 (seed 0, dark) took a dark patch 54 mm below the left head (at the
table's height) for it, moved the arm 50 mm up after it and never saw the head again (0 of 17 notes)."""


class VisualServo:
    """The servo as a state machine without I/O: `first()` gives a step, `update(step, ...)` the next step
    or a `ServoResult`. The executor moves the arms, takes a frame and detects the heads in between.

    `sides`: the arms to servo (e.g. only one to re-servo it after missed notes); `estimates`: where to
    start from (a previous result), else no offsets."""

    def __init__(self, T_torso_instrument: np.ndarray, instrument: Instrument, calibration: Calibration,
                 table: ReachTable | None = None, config: ServoConfig = DEFAULT_SERVO,
                 sides: Sequence[Side] = SIDES, estimates: Mapping[Side, ArmEstimate] | None = None) -> None:
        self.T = T_torso_instrument
        self.instrument = instrument
        self.calibration = calibration
        self.table = table
        self.config = config
        self.sides = tuple(sides)
        self.arms: dict[Side, ArmState] = {s: self._arm_state(s, estimates) for s in self.sides}
        self.points = servo_bars(instrument)
        self.head_yaw = 0.0
        self._turned_for: Side | None = None
        self._camera0: np.ndarray | None = None
        """The camera pose of the last frame taken with the head straight (for the survey's view)."""
        self._survey_planned = False

    def _arm_state(self, side: Side, estimates: Mapping[Side, ArmEstimate] | None) -> ArmState:
        """An arm's state at the start: a fresh estimate, or one from earlier servos with its looks."""
        if not estimates or side not in estimates:
            return ArmState(side, ArmEstimate(side))
        estimate = carried_over(estimates[side], self.config)
        return ArmState(side, estimate, carried=len(estimate.observations))

    @property
    def estimates(self) -> dict[Side, ArmEstimate]:
        """Each arm's estimate so far."""
        return {s: arm.estimate for s, arm in self.arms.items()}

    # --- geometry ------------------------------------------------------------------------------------
    def hover(self, bar: int) -> np.ndarray:
        return apply(self.T, self.instrument.hover_point(bar))

    def _command(self, side: Side, bar: int, above: float = 0.0) -> ArmCommand | None:
        """Where to send the arm so its head hovers over `bar` (`above` metres higher than the hover point);
        None if the corrected arm cannot get there."""
        arm = self.arms[side]
        hover = self.hover(bar)
        wanted = hover + self.T[:3, 2] * above
        estimate = arm.estimate
        last = arm.last_q.get(bar)
        if arm.measured is not None and bar == self.points[side]:
            # Servoing: from where the head was just seen, the smallest change of the posture that closes
            # the error (through the arm's model, as IBVS does), so the posture stays where the arm was
            # seen. From the angles the encoders read there, not the command: the motion layer takes each
            # arm's sag off its commands once it has read it (core/kinematics/sag.py), but not on the first
            # move, where the arm held 0.3 to 0.9 degrees off its command, and a step from the command
            # fell 7 to 10 mm short of the bar (bench play lab trials 4-7, seed 0).
            q_seen, head_seen = arm.measured
            q = local_step(estimate, q_seen, head_seen, hover)
            arm.last_q[bar] = q
            if above > 0:
                q = raised(estimate, q, above)
            return ArmCommand(side, bar, q, wanted, wanted)
        if last is not None:
            q = step_toward(estimate, last, hover)
        else:
            try:
                q = corrected_solution(estimate, hover, self.table)[0].q
            except Unreachable:
                return None
        arm.last_q[bar] = q
        if above > 0:
            q = raised(estimate, q, above)
        return ArmCommand(side, bar, q, estimate.head(q), wanted)

    def _servo_commands(self, sides: Sequence[Side]) -> dict[Side, ArmCommand]:
        """Commands to the servo points (the first look from higher up, so that a head far lower than the
        model thinks does not land on the bars); an arm whose corrected head cannot get there must be
        re-gripped."""
        out: dict[Side, ArmCommand] = {}
        cfg = self.config
        for side in sides:
            arm = self.arms[side]
            above = (cfg.approach_height + cfg.unseen_retry_height * max(arm.misses - 1, 0) if not arm.seen
                     else cfg.retry_height * arm.lost)  # a look from elsewhere after a miss
            command = self._command(side, self.points[side], above)
            if command is None:
                arm.status = ArmStatus.REGRIP
                arm.message = ServoMessage("regrip", side, "unreachable")
            else:
                out[side] = command
        return out

    def _survey_bars(self, side: Side, T_torso_camera: np.ndarray) -> list[int]:
        """Bars for the survey: farthest-point sampling over the bars the arm plays, starting from the servo
        point, among those whose hover point is well inside the image."""
        n = len(self.instrument.bars)
        seen = [self.points[side]]
        turned = turned_camera(T_torso_camera, self.config.search_yaw * side.sign)
        margin = self.config.survey_margin_px
        candidates = []
        for b in playable_bars(side, n, self.config.beyond_middle):
            if b in seen:
                continue
            if inside_view(self.calibration, T_torso_camera, self.hover(b), margin):
                candidates.append(b)
            elif inside_view(self.calibration, turned, self.hover(b), margin):
                candidates.append(b)
                self.arms[side].survey_turned.add(b)
        middle = (n - 1) / 2
        chosen: list[int] = []
        while candidates and len(chosen) < self.config.survey:  # far from those seen, then from the middle
            best = max(candidates, key=lambda b: (min(abs(b - c) for c in seen + chosen), abs(b - middle)))
            chosen.append(best)
            candidates.remove(best)
        return chosen

    # --- steps ---------------------------------------------------------------------------------------
    def first(self) -> ServoStep | ServoResult:
        commands = self._servo_commands(self.sides)
        if not commands:
            return self.result()
        return self._step("servo", commands, self.config.search_radius)

    def update(self, step: ServoStep, T_torso_camera: np.ndarray, sightings: Mapping[Side, HeadSighting],
               joints: Mapping[Side, np.ndarray] | None = None) -> ServoStep | ServoResult:
        """Take in what one look saw; the next step, or the result when every arm is done.

        `joints`: each arm's angles as its encoders read them at the look. A joint can stop short of its
        command (at a stop the estimate does not know of yet: a calibration offset moves it), and what the
        look saw belongs to the angles the arm really holds; without them the commands are taken as held."""
        for side, command in step.commands.items():
            held = np.asarray(joints[side], float).copy() if joints and side in joints else command.q.copy()
            self._take_in(self.arms[side], step, command, T_torso_camera, self._possible(sightings.get(side)), held)
        if step.head_yaw == 0.0:
            self._camera0 = T_torso_camera.copy()
        self._check_grip()
        servoing = self._next_servo_step()
        if servoing is not None:
            return servoing
        surveying = self._next_survey_step(T_torso_camera)
        return surveying if surveying is not None else self.result()

    def _possible(self, sighting: HeadSighting | None) -> HeadSighting | None:
        """The sighting, or, where it puts the head below the bars' top (`LOWEST_SEEN`), the same not found."""
        if sighting is None or not sighting.found or sighting.position_torso is None:
            return sighting
        height = float(apply(inverse(self.T), sighting.position_torso)[2])
        if height >= LOWEST_SEEN:
            return sighting
        return replace(sighting, found=False, reason=NotSeen.WEAK,
                       message=f"what looked like the head was {-height * MM_PER_M:.0f} mm below the bars' top")

    def _take_in(self, arm: ArmState, step: ServoStep, command: ArmCommand, T_torso_camera: np.ndarray,
                 sighting: HeadSighting | None, held: np.ndarray) -> None:
        """One arm's part of a look: fit what was seen, or count the miss; decide the arm if it is done."""
        servoing = step.phase == "servo"
        if servoing:
            arm.iterations += 1
        obs = self._observation(arm, step, command, T_torso_camera, sighting, held)
        arm.widen = obs is None
        if obs is None:
            found = sighting is not None and sighting.found
            if servoing and not found:
                self._missed(arm, sighting)
            elif (not servoing and not found and command.bar != self.points[arm.side]  # (not out of the way)
                  and command.bar not in arm.survey_raised):
                arm.survey_raised.add(command.bar)
                arm.survey.insert(0, command.bar)  # again, from higher up
        else:
            self._learn(arm, obs, command, held, T_torso_camera, sighting, servoing)
        if servoing and arm.status is None and arm.iterations >= self.config.max_iterations:
            self._give_up(arm)

    def _observation(self, arm: ArmState, step: ServoStep, command: ArmCommand, T_torso_camera: np.ndarray,
                     sighting: HeadSighting | None, held: np.ndarray) -> Observation | None:
        """The look at a head found, if it is to be fitted: one the estimate cannot explain is left out,
        and a second in a row restarts the estimate from it."""
        if sighting is None or not sighting.found or sighting.features is None:
            return None
        obs = Observation(held, T_torso_camera.copy(), sighting.features.copy(), command.bar, step.phase,
                          sighting.noise_scale)
        if plausible(arm.estimate, obs, self.calibration, self.config):
            return obs
        arm.rejects += 1
        if arm.rejects < REJECTS_TO_RESTART:
            return None
        arm.rejects = 0
        arm.restarts += 1
        arm.measured = None
        arm.estimate = ArmEstimate(arm.side)
        arm.carried = 0
        arm.last_q.clear()
        if arm.status is not ArmStatus.NOT_SEEN:
            arm.status = None  # servo again over the E bar from the new estimate
        arm.survey = []
        return obs

    def _missed(self, arm: ArmState, sighting: HeadSighting | None) -> None:
        """A look at the servo point that did not find the head."""
        arm.misses += 1
        if arm.seen:
            arm.lost += 1
        arm.reason = sighting.message if sighting is not None else "no frame"
        if arm.seen and arm.lost >= self.config.max_misses - 1:
            # Seen before, but not over the bar (a dark bar in dim light): keep what was learnt and let the
            # survey add to it.
            arm.status = ArmStatus.NOT_CONVERGED
            arm.message = ServoMessage("not_over_bar", arm.side)
        elif not arm.seen and arm.misses >= self.config.unseen_looks:
            # (An arm seen before is given up on only after misses in a row: a head seen in every other
            # frame, just at the edge of what the detector accepts, is still seen.)
            if arm.carried:
                # Seen by the session's earlier servos, not by this one (a worn robot's re-servo in the dark
                # stopped its song here): keep what they learnt, as for a head lost over a dark bar.
                arm.status = ArmStatus.NOT_CONVERGED
                arm.message = ServoMessage("not_over_bar", arm.side)
            else:
                arm.status = ArmStatus.NOT_SEEN
                arm.message = ServoMessage("not_seen", arm.side)

    def _learn(self, arm: ArmState, obs: Observation, command: ArmCommand, held: np.ndarray, T_torso_camera: np.ndarray,
               sighting: HeadSighting | None, servoing: bool) -> None:
        """Fit a look that found the head; at the servo point, converged once it is seen where wanted."""
        cfg = self.config
        arm.rejects = 0
        arm.lost = 0
        if servoing and sighting is not None and sighting.position_torso is not None:
            arm.measured = (held.copy(), sighting.position_torso.copy())
        estimate = replace(arm.estimate, observations=(*arm.estimate.observations, obs))
        arm.estimate = fit(estimate, self.calibration, cfg)
        if servoing and len(arm.estimate.observations) > 1:
            wanted = sphere_features(apply(inverse(T_torso_camera), command.wanted_head), self.calibration)
            error = obs.features - wanted
            arm.error_px = float(np.hypot(error[0], error[1]))
            if arm.error_px <= cfg.tolerance_px and abs(error[2]) <= cfg.tolerance_rho_px:
                arm.status = ArmStatus.OK

    def _next_servo_step(self) -> ServoStep | None:
        """The next look at the servo points, if an arm is still being servoed there. An arm not seen yet
        after a miss is looked for with the head turned toward it, alone (the other arm's head may leave the
        view); once seen, the head stays turned until that arm is done."""
        pending = [s for s in self.sides if self.arms[s].status is None]
        turned = [s for s in pending if self.arms[s].misses and not self.arms[s].seen]
        if self.head_yaw != 0.0:
            turned = [s for s in pending if s is self._turned_for] or turned
        if turned:
            side = turned[0]
            self._turned_for = side
            self.head_yaw = self.config.search_yaw * side.sign
            pending = [side]
        else:
            self.head_yaw = 0.0
        commands = self._servo_commands(pending)
        if commands:
            radius = max(self._search_radius(s) for s in commands)
            return self._step("servo", commands, radius)
        self.head_yaw = 0.0
        return None

    def _next_survey_step(self, T_torso_camera: np.ndarray) -> ServoStep | None:
        """The next survey look: one bar per arm per look (arms that are done and seen)."""
        if not self._survey_planned:
            camera = self._camera0 if self._camera0 is not None else T_torso_camera
            for side in self.sides:
                arm = self.arms[side]
                arm.survey = self._survey_bars(side, camera) if arm.status in USABLE else []
            self._survey_planned = True
        commands, turn_for = self._survey_commands()
        survey_yaw = self.config.search_yaw * turn_for.sign if turn_for is not None else 0.0
        if len(commands) == 2 and crossing(commands[Side.LEFT].bar, commands[Side.RIGHT].bar):
            self.arms[Side.RIGHT].survey.insert(0, commands.pop(Side.RIGHT).bar)  # one at a time
        self._out_of_the_way(commands)
        if commands:
            return self._step("survey", commands, self.config.refined_search_radius, survey_yaw)
        return None

    def _survey_commands(self) -> tuple[dict[Side, ArmCommand], Side | None]:
        """The next survey bar of each arm, and the arm to turn the head toward (its bar is looked at alone)."""
        cfg = self.config
        commands: dict[Side, ArmCommand] = {}
        turn_for: Side | None = None
        for side in self.sides:
            arm = self.arms[side]
            while arm.survey:
                bar = arm.survey[0]
                alone = bar in arm.survey_turned
                if alone and commands:
                    break  # a look with the head turned toward this arm comes on its own, next
                arm.survey.pop(0)
                found = self._command(side, bar, cfg.survey_height
                                      + (cfg.survey_retry_height if bar in arm.survey_raised else 0.0))
                if found is not None:
                    commands[side] = found
                    turn_for = side if alone else None
                    break
            if turn_for is not None:
                break
        return commands, turn_for

    def _out_of_the_way(self, commands: dict[Side, ArmCommand]) -> None:
        """An arm left where the other is sent close to goes back over its servo point."""
        for side, command in list(commands.items()):
            other_arm = self.arms.get(side.other)
            other = other_arm.at if other_arm is not None else None
            if other is not None and side.other not in commands:
                left, right = (command.bar, other) if side is Side.LEFT else (other, command.bar)
                away = self._command(side.other, self.points[side.other]) if crossing(left, right) else None
                if away is not None:
                    commands[side.other] = away  # out of the way

    def _step(self, phase: ServoPhase, commands: dict[Side, ArmCommand], search_radius: float,
              head_yaw: float | None = None) -> ServoStep:
        for side, command in commands.items():
            self.arms[side].at = command.bar
        return ServoStep(phase, commands, search_radius, self.head_yaw if head_yaw is None else head_yaw)

    def _search_radius(self, side: Side) -> float:
        """Narrow once the arm has been seen; wider again after a look that did not find it."""
        cfg = self.config
        arm = self.arms[side]
        if not arm.seen:
            return cfg.search_radius * (1.0 + SEARCH_WIDENING * arm.misses)
        return cfg.search_radius if arm.widen else cfg.refined_search_radius

    def _give_up(self, arm: ArmState) -> None:
        arm.status, arm.message = given_up(arm.side, arm.seen, arm.error_px, arm.iterations)

    def _check_grip(self) -> None:
        """A head that sits farther from where the model puts it than any calibration error explains is a
        beater held wrong: the combined offset at the servo point, which the looks pin down well (unlike
        how it splits into joint offsets and grip)."""
        for side in self.sides:
            arm = self.arms[side]
            if arm.status is ArmStatus.NOT_SEEN or not arm.seen:
                continue
            q = arm.estimate.observations[0].q
            offset = arm.estimate.head(q) - arm_model(side).head(q)
            along = float(offset @ arm_model(side).pose(q).stick)
            off = float(np.linalg.norm(offset))
            if abs(along) > self.config.regrip_along or off > self.config.regrip_offset:
                if abs(along) > ALONG_THE_STICK * off:
                    arm.message = ServoMessage("regrip", side, "too_far_out" if along > 0 else "too_far_in",
                                               abs(along) * MM_PER_M)
                else:
                    arm.message = ServoMessage("regrip", side, "off", off * MM_PER_M)
                arm.status = ArmStatus.REGRIP

    def result(self) -> ServoResult:
        reports = {s: ArmReport(a.status or ArmStatus.NOT_CONVERGED, a.iterations, a.error_px, a.message, a.reason)
                   for s, a in self.arms.items()}
        return ServoResult(self.estimates, reports)
