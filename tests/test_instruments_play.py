"""Issue 14 in the simulation: other metallophones, each described by a file only, placed by the simulated
visitor as the robot asks, found, servoed and played with every note right (scored by the simulation's hit
events): the wide one of the issue, the 8-bar pentatonic and the 15-bar one, each a tune that reaches its
outermost bars.

Each instrument needs what a new one needs: key-frames taken of it (here three lights, not the thesis' ten, to
keep the suite short) and a reach table (here on a coarser grid than the product's)."""

from __future__ import annotations

import io
from fractions import Fraction
from pathlib import Path

import pytest

from nao_guide.assembly import Knowledge
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.kinematics import load_reach_table
from nao_guide.core.kinematics.reach import ReachSpec
from nao_guide.core.music.abc_writer import song_from_notes
from nao_guide.core.music.song import Tempo
from nao_guide.core.music.songs import Song
from nao_guide.core.vision.keyframes import load_keyframe_set
from nao_guide.headless import demo_scenario, run_session
from nao_guide.robot.sim.keyframe_capture import capture_simulated_set
from nao_guide.robot.sim.scenario import default_scenario, with_overrides

pytestmark = pytest.mark.render

WIDE = Path(__file__).parent / "data" / "wide-12.toml"
LIGHTS = ("overhead", "north", "south")
COARSE = ReachSpec(spacing=0.008)


def _knowledge(instrument: Instrument, folder: Path) -> Knowledge:
    """What a museum makes for its own instrument: key-frames of it, and its reach table."""
    scenario = with_overrides(default_scenario(), instrument__file=instrument.source)
    capture_simulated_set(folder / instrument.key, scenario, LIGHTS)
    kset = load_keyframe_set(folder / instrument.key, instrument)
    return Knowledge(load_reach_table(instrument, spec=COARSE), kset, instrument)


def _outer_tune(instrument: Instrument) -> Song:
    """The outermost bars and the middle, a beat each: a tune only arms that span the instrument play."""
    first, last, middle = (instrument.bars[i].midi for i in (0, -1, len(instrument.bars) // 2))
    run = [first, middle, last, middle, first, last]
    notes = [(Fraction(k), Fraction(1), (m,)) for k, m in enumerate(run)]
    return song_from_notes("Outer bars", notes, instrument, unit=Fraction(1, 4), tempo=Tempo(90))


@pytest.mark.parametrize("name", [str(WIDE), "pentatonic-8", "fifteen-bar"], ids=["wide-12", "pentatonic-8",
                                                                               "fifteen-bar"])
def test_another_metallophone_is_placed_found_servoed_and_played_to_its_outermost_bars(tmp_path: Path,
                                                                                        name: str) -> None:
    instrument = load_instrument(name)
    scenario = with_overrides(demo_scenario(), instrument__file=instrument.source)
    out = io.StringIO()
    summary = run_session(scenario, _outer_tune(instrument), "en", out, _knowledge(instrument, tmp_path))
    assert summary["placed"], out.getvalue()
    assert summary["played"], out.getvalue()
    assert summary["ground_truth"] == {"right": 6, "wrong": 0, "missed": 0, "notes": 6}, out.getvalue()
    text = out.getvalue()
    assert "checking my aim" in text and "good position" in text


def test_instrument_measure_counts_the_bars_and_their_pitch_in_simulated_key_frames(tmp_path: Path) -> None:
    """Each shipped instrument's key-frames (the overhead lamp and the north one, in the lab world) are
    measured: the bar count exactly, the reference bars the corners were marked on, and the pitch within 1 mm.
    The size rests on where the robot expects the bars' top on a level table; the lab robot's lean (1-2°),
    which would make the pitch 3-4 % large, is taken out with its inertial unit's angles, and its camera mount
    and head errors leave 1-2 % (0.2 mm of 18, 0.6 of 30); a pitch measured with a ruler (--pitch-mm) sets
    it. The proposal reads back as an instrument file."""
    from nao_guide.cli import main
    from nao_guide.core.instrument import shipped_instruments

    for name in shipped_instruments():
        truth = load_instrument(name)
        folder = tmp_path / name
        capture_simulated_set(folder, with_overrides(default_scenario(), instrument__file=truth.source),
                              ("overhead", "north"))
        out = tmp_path / f"{name}-measured.toml"
        assert main(["instrument", "measure", "--set", str(folder), "-o", str(out)]) == 0
        measured = load_instrument(out)
        pitch, true_pitch = (measured.bars[1].x - measured.bars[0].x), (truth.bars[1].x - truth.bars[0].x)
        assert len(measured.bars) == len(truth.bars), name
        assert abs(pitch - true_pitch) <= 0.001, (name, pitch, true_pitch)
        ref = [measured.bars.index(measured.bar(n)) for n in _reference_notes(measured)]
        assert ref == [b.index for b in (truth.bar(n) for n in _reference_notes(truth))], name
        ruler = tmp_path / f"{name}-ruler.toml"
        assert main(["instrument", "measure", "--set", str(folder), "-o", str(ruler),
                     "--pitch-mm", f"{true_pitch * 1000:.2f}"]) == 0
        by_hand = load_instrument(ruler)
        assert abs((by_hand.bars[1].x - by_hand.bars[0].x) - true_pitch) < 0.0002, name
        assert abs(by_hand.bars[0].width - truth.bars[0].width) < 0.0015, name


def _reference_notes(instrument: Instrument) -> list[str]:
    """The notes of the bars an instrument's key-points are on (the outermost corners' nearest bars)."""
    xs = [instrument.corners[0, 0], instrument.corners[2, 0]]
    return [min(instrument.bars, key=lambda b: abs(abs(b.x - x) - b.width / 2)).note for x in xs]


def test_instrument_measure_from_the_robots_camera(tmp_path: Path) -> None:
    """`instrument measure --camera`: the robot takes a picture now (in the simulation, the children's
    metallophone under the north lamp), the person marks two bars' corners (here `--corners`, where the
    simulation's truth puts them: what a careful person marks), and the file is proposed; the picture and
    where the robot was are kept with `--save`. (Under the lab's spot lamp or the overhead one the hands'
    shadow falls across the first bar and it proposes seven: the proposal is for a person to check.)"""
    from nao_guide.cli import main
    from nao_guide.core.instrument import instrument_file
    from nao_guide.core.vision.keyframe_pose import read_taken_from
    from nao_guide.robot.sim.keyframe_capture import true_corners
    from nao_guide.robot.sim.robot import SimRobot
    from nao_guide.robot.sim.world import Simulation

    truth = load_instrument("pentatonic-8")
    scenario_file = tmp_path / "north.toml"
    scenario_file.write_text(f'[lighting]\npreset = "north"\n\n[instrument]\n'
                             f'file = "{instrument_file("pentatonic-8")}"\n')
    sim = Simulation(with_overrides(default_scenario(), lighting__preset="north",
                                    instrument__file=instrument_file("pentatonic-8")))
    try:
        corners = true_corners(sim, SimRobot(sim).camera_image())
    finally:
        sim.close()
    out = tmp_path / "ours.toml"
    assert main(["instrument", "measure", "--camera", "--scenario", str(scenario_file), "--save", str(tmp_path / "pic"),
                 "--corners", " ".join(f"{u:.1f},{v:.1f}" for u, v in corners), "-o", str(out)]) == 0
    measured = load_instrument(out)
    assert len(measured.bars) == len(truth.bars)
    assert abs((measured.bars[1].x - measured.bars[0].x) - (truth.bars[1].x - truth.bars[0].x)) <= 0.001
    taken = read_taken_from(tmp_path / "pic" / "measure.png")
    assert taken.T_torso_camera is not None and taken.torso_tilt is not None
    assert main(["instrument", "measure", "--corners", "1,1 1,9 9,1 9,9"]) == 2  # neither --set nor --camera
