"""The one place that builds a session: the robot (the embedded simulation or a NAO at a URL), what it knows
(the reach table and the key-frame set), the camera calibration, the instrument detector and, in the
simulation, its ear; a Performer or a Guide is then made from these parts.

    knowledge = Knowledge.load(instrument=scenario.instrument.load_instrument())  # slow: load once, share
    with assemble(SessionSpec(url=None, scenario=scenario), knowledge) as parts:
        report = parts.performer(progress=show).play(song)

The app (app/connect.py), the headless session (headless.py), `nao-guide play` and the benchmarks (bench/)
all build their sessions here, so every one of them finds the instrument with the same detector and picks
its camera calibration by the same rule: the one given, else in the simulation the one its simulated owner
made with `nao-guide calibrate` in that world (never the renderer's matrix), else the key-frame set's (a
real NAO).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.kinematics import ReachTable, load_reach_table
from nao_guide.core.kinematics.span import Span, arm_span
from nao_guide.core.placement import ACCEPTED, AcceptedRegion
from nao_guide.core.region_fit import load_region_fit
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision.calibration import Calibration
from nao_guide.core.vision.detector import InstrumentDetector
from nao_guide.core.vision.keyframes import (
    INDEX_FILE,
    KeyFrameSet,
    default_set_name,
    find_keyframe_set,
    has_keyframe_set,
    instrument_problem,
    is_shipped,
    load_keyframe_set,
    user_root,
)
from nao_guide.guide import DEFAULT_GUIDE, Guide, GuideConfig, Listener, SimHooks
from nao_guide.performer import DEFAULT_PLAY, Ear, Performer, PlayConfig, Progress
from nao_guide.robot.base import Robot
from nao_guide.robot.connect import open_robot, safe_stop
from nao_guide.speech import Speaker

if TYPE_CHECKING:
    from nao_guide.robot.sim.scenario import Scenario
    from nao_guide.robot.sim.world import Simulation

TableProgress = Callable[[int, int], None]
"""progress(done, total) while the reach table is worked out (only the first time: it is kept on disk)."""


@dataclass(frozen=True)
class Knowledge:
    """What every session shares and is slow to load: the instrument, its reach table and a key-frame set of
    it (a run of many sessions loads them once)."""

    table: ReachTable
    kset: KeyFrameSet
    instrument: Instrument = field(default_factory=load_instrument)
    region: AcceptedRegion = ACCEPTED
    """Where the instrument is accepted: the thesis' region, or less of it for an instrument that needs
    more exact placing (core/region_fit.py)."""

    @classmethod
    def load(cls, keyframes: str | Path | None = None, table_progress: TableProgress | None = None,
             instrument: Instrument | None = None, simulated: bool = False,
             progress: Callable[[str], None] | None = None) -> Knowledge:
        """For `instrument` (default: the shipped one): its key-frame set (`keyframes`, default the one named
        after it), refused if it shows another instrument, and its reach table. An instrument the arms do
        not span is refused (`arm_span`: the message names the bars). `simulated`: an instrument with no
        set yet gets one taken in the simulation the first time, as its owner would with `nao-guide
        keyframes capture`, and kept in the user's data folder."""
        instrument = instrument or load_instrument()
        name = keyframes or default_set_name(instrument)
        if simulated and keyframes is None and needs_simulated_capture(name, instrument):
            from nao_guide.robot.sim.keyframe_capture import capture_for

            _refuse_too_wide(instrument, arm_span(instrument, edges_too=False))  # before pictures and a table
            ours = user_root() / name
            if (ours / INDEX_FILE).is_file():
                shutil.rmtree(ours)  # the set the simulation took of the file's old shape
            capture_for(instrument, ours, progress)
        kset = load_keyframe_set(name, instrument)
        table = load_reach_table(instrument, progress=table_progress)
        fit = load_region_fit(instrument, table)
        _refuse_too_wide(instrument, fit.span)
        if fit.message() and progress is not None:
            progress(fit.message())
        return cls(table, kset, instrument, fit.region)


def _refuse_too_wide(instrument: Instrument, span: Span) -> None:
    """An instrument the arms do not span: said with the bars they cannot reach."""
    if not span.playable:
        raise FileProblem(instrument.source, span.message(), fix="play an instrument with fewer or narrower bars")


def needs_simulated_capture(name: str | Path, instrument: Instrument) -> bool:
    """Whether the simulation must take key-frames of `instrument`: it has no set yet, or the one it took
    before shows it as it was before its file was changed (`Knowledge.load` then replaces that one)."""
    if not has_keyframe_set(name):
        return True
    folder = find_keyframe_set(name)
    if folder.resolve() != (user_root() / name).resolve() or is_shipped(folder):
        return False  # a set someone made: used as it is (and refused if it is of another instrument)
    kset = load_keyframe_set(folder)
    return instrument_problem(kset, instrument) is not None and all(f.source == "simulation" for f in kset.frames)


KnowledgeSource = Knowledge | Callable[[], Knowledge]
"""Knowledge already loaded, or how to load it once the robot is connected (the app connects first, so a
robot that cannot be reached is said before the reach table is worked out)."""


@dataclass(frozen=True)
class SessionSpec:
    """Which robot, in which room, seen through which camera calibration."""

    url: str | None = None
    """None or "sim": the embedded simulation built from `scenario`; else a NAO (tcp://HOST:9559)."""
    scenario: Scenario | None = None
    """The simulated room (None: the default scenario); not used for a NAO."""
    calibration: Calibration | None = None
    """The camera's calibration when one is given (`--calibration`); None: in the simulation, the one made by
    calibrating that simulated robot (robot/sim/self_calibration.py), on a NAO the key-frame set's."""
    prepare_views: bool = False
    """Make the detector's synthesised views at once (else the first wide search makes them)."""


@dataclass
class Assembly:
    """A session's parts: a connected robot and what perceives and plays with it. Closing it closes the
    robot; as a `with` block it also stops and rests the robot if the block ends with an error."""

    robot: Robot
    detector: InstrumentDetector
    table: ReachTable
    region: AcceptedRegion = ACCEPTED
    """Where this instrument is accepted (`Knowledge.region`)."""
    sim: Simulation | None = None
    """The simulation behind the robot (None on a NAO): for the simulated visitor, scoring and sound."""
    ear: Ear | None = None
    """What hears the bars (the simulation's microphone; None on a NAO)."""

    def performer(self, progress: Progress | None = None, servo_enabled: bool = True,
                  config: PlayConfig = DEFAULT_PLAY) -> Performer:
        return Performer(self.robot, self.detector, table=self.table, config=config, progress=progress, ear=self.ear,
                         servo_enabled=servo_enabled, region=self.region)

    def guide(self, listener: Listener | None = None, speaker: Speaker | None = None, lang: str = "en",
              sim_hooks: SimHooks | None = None, config: GuideConfig = DEFAULT_GUIDE) -> Guide:
        return Guide(self.robot, self.detector, listener=listener, speaker=speaker, lang=lang, table=self.table,
                     ear=self.ear, sim_hooks=sim_hooks, config=config, region=self.region)

    def close(self) -> None:
        self.robot.close()

    def __enter__(self) -> Assembly:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if exc_type is not None:
                safe_stop(self.robot)
        finally:
            self.close()


def assemble(spec: SessionSpec, knowledge: KnowledgeSource) -> Assembly:
    """Connect to the robot of `spec` and build the detector and the ear for it. The robot is closed
    again if anything after connecting fails."""
    robot = open_robot(spec.url, spec.scenario)
    try:
        known = knowledge if isinstance(knowledge, Knowledge) else knowledge()
        sim = robot.sim
        if sim is not None and sim.instrument.geometry_id != known.instrument.geometry_id:
            raise FileProblem(known.instrument.source, f"the robot was told it plays '{known.instrument.name}', "
                              f"but the simulated table has '{sim.instrument.name}' ({sim.instrument.source})",
                              fix="give the same instrument to both (--instrument FILE sets both)")
        if spec.calibration is not None:
            calibration = spec.calibration
        elif sim is not None:
            from nao_guide.robot.sim.self_calibration import robot_calibration

            calibration = robot_calibration(sim.scenario)  # `nao-guide calibrate` in that world, kept on disk
        else:
            calibration = known.kset.calibration
        detector = InstrumentDetector.from_set(known.kset, calibration, instrument=known.instrument)
        if spec.prepare_views:
            detector.prepare_views()
        ear: Ear | None = None
        if sim is not None:
            from nao_guide.robot.sim.ear import SimEar

            ear = SimEar(sim)
    except BaseException:
        robot.close()
        raise
    return Assembly(robot, detector, known.table, known.region, sim, ear)


__all__ = ["Assembly", "Knowledge", "KnowledgeSource", "SessionSpec", "TableProgress", "assemble",
           "needs_simulated_capture"]
