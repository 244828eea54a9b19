"""`nao-guide instrument measure`: an instrument file proposed from pictures of it.

    nao-guide instrument measure --set keyframes/ours -o ours.toml           # its marked key-frames
    nao-guide instrument measure --camera --robot tcp://nao.local:9559 -o ours.toml   # a picture taken now

From the camera, the robot takes one picture (with where its camera was and how it leaned), the person marks
the outer corners of two bars far apart on it (in the terminal, or `--corners`), and the picture is measured
like a key-frame (core/vision/measure.py). `--save FOLDER` keeps the picture for `keyframes annotate`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from nao_guide.core.vision.calibration import Calibration
    from nao_guide.core.vision.measure import Measurement
    from nao_guide.robot.sim.scenario import Scenario

SETTLE_S = 1.0
"""The robot stands this long before the picture: a sway from its last move dies down."""
SETTLE_FRAMES = 12
"""Frames taken and let go first, so auto exposure and white balance have settled (as for key-frames)."""
PICTURE = "measure.png"
"""The name a picture taken for measuring is saved under (`--save`)."""


def _err(message: str) -> int:
    print(f"nao-guide instrument measure: {message}", file=sys.stderr)
    return 2


def _from_set(args: argparse.Namespace) -> tuple[list[Measurement], list[str]] | int:
    """Each chosen key-frame of --set measured (those that cannot be are said and left out)."""
    from nao_guide.core.vision.keyframes import load_keyframe_set
    from nao_guide.core.vision.measure import CannotMeasure, measure_bars

    kset = load_keyframe_set(args.set)
    wanted = {Path(i).name for i in args.images}
    frames = [f for f in kset.frames if not wanted or f.image in wanted or f.lighting in wanted]
    if not frames:
        return _err(f"no key-frame {', '.join(sorted(wanted))} in {kset.folder}; it has "
                    f"{', '.join(f.image for f in kset.frames)}")
    done, used = [], []
    for f in frames:
        try:
            m = measure_bars(kset.read_image(f), f.corners, kset.calibration, f.T_torso_camera, _bars_top(args),
                             _pitch(args), f.torso_tilt)
        except CannotMeasure as exc:
            print(f"  {f.image}: {exc}", file=sys.stderr)
            continue
        print(f"  {f.image}: {len(m.bars)} bars, {m.pitch * 1000:.1f} mm apart", file=sys.stderr)
        done.append(m)
        used.append(f.image)
    return done, [f"{kset.folder} ({', '.join(used)})"]


def _pitch(args: argparse.Namespace) -> float | None:
    return args.pitch_mm / 1000 if args.pitch_mm else None


def _bars_top(args: argparse.Namespace) -> float | None:
    return args.bars_top_mm / 1000 if args.bars_top_mm is not None else None


def _calibration(args: argparse.Namespace, scenario: Scenario | None) -> Calibration | None:
    """--calibration, else --set's, else in the simulation (`scenario`) its robot's own (`nao-guide calibrate`
    there)."""
    from nao_guide.core.vision.calibration import load_calibration
    from nao_guide.core.vision.keyframes import load_keyframe_set

    if args.calibration:
        return load_calibration(args.calibration)
    if args.set:
        return load_keyframe_set(args.set).calibration
    if scenario is not None:
        from nao_guide.robot.sim.self_calibration import robot_calibration

        return robot_calibration(scenario)
    return None


def _from_camera(args: argparse.Namespace) -> tuple[list[Measurement], list[str]] | int:
    """One picture from the robot's camera, its corners marked by the person, measured."""
    from nao_guide.commands.common import robot_url_from_args, scenario_from_args
    from nao_guide.commands.keyframes import parse_corners
    from nao_guide.core.vision.keyframe_pose import TakenFrom, write_taken_from
    from nao_guide.core.vision.keyframes import write_image
    from nao_guide.core.vision.measure import CannotMeasure, measure_bars
    from nao_guide.core.vision.plane import convex_quadrilateral_problem
    from nao_guide.robot.connect import is_simulation, robot_session

    url = robot_url_from_args(args)
    scenario = scenario_from_args(args) if is_simulation(url) else None
    calibration = _calibration(args, scenario)
    if calibration is None:
        return _err("give the camera's calibration with --calibration FILE.yaml (`nao-guide calibrate` makes it) "
                    "or --set SET (its key-frames' calibration)")
    try:
        corners = parse_corners(args.corners) if args.corners else None
    except ValueError as exc:
        return _err(str(exc))
    with robot_session(url, scenario) as robot:
        robot.wait_until(robot.time() + SETTLE_S)  # the body still, the camera's exposure settled
        for _ in range(SETTLE_FRAMES):
            image = robot.camera_image()
        tilt = robot.torso_tilt()
    if args.save:
        folder = Path(args.save)
        folder.mkdir(parents=True, exist_ok=True)
        picture = write_image(folder, PICTURE, image.bgr)
        write_taken_from(picture, TakenFrom(image.T_torso_camera, tilt))
        print(f"  the picture: {picture}", file=sys.stderr)
    if corners is None:
        from nao_guide.commands.keyframes_annotate import annotate_interactively

        corners = annotate_interactively(image.bgr, "the robot's camera")
        if corners is None:
            print("nothing measured", file=sys.stderr)
            return 1
    problem = convex_quadrilateral_problem(corners)
    if problem:
        return _err(problem)
    try:
        m = measure_bars(image.bgr, corners, calibration, image.T_torso_camera, _bars_top(args), _pitch(args), tilt)
    except CannotMeasure as exc:
        print(f"  the robot's camera: {exc}", file=sys.stderr)
        return [], []
    return [m], [f"the robot's camera ({url or 'the simulation'})"]


def cmd_measure(args: argparse.Namespace) -> int:
    from nao_guide.core.atomic import write_text_atomic
    from nao_guide.core.instrument_draft import draft_text
    from nao_guide.core.vision.measure import combine

    if not args.camera and not args.set:
        return _err("say what to measure: --set SET (key-frames with their corners marked) or --camera (a "
                    "picture the robot takes now)")
    got = _from_camera(args) if args.camera else _from_set(args)
    if isinstance(got, int):
        return got
    done, source = got
    if not done:
        print("nao-guide instrument measure: no picture showed the bars well enough -- take one in brighter "
              "light with the whole instrument in view", file=sys.stderr)
        return 1
    m = combine(done)
    text = draft_text(m, source[0], args.name or "")
    if args.output:
        write_text_atomic(Path(args.output), text)
        print(f"{len(m.bars)} bars, {m.pitch * 1000:.1f} mm apart, {m.width * 1000:.1f} mm wide: proposed in "
              f"{args.output} -- name the notes, check the sizes, then `nao-guide instrument check {args.output}`")
    else:
        print(text, end="")
    return 0


def register_measure(p_sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from nao_guide.commands.common import add_instrument_argument, add_robot_argument

    mea = p_sub.add_parser("measure", help="propose an instrument file from pictures with two bars' corners marked "
                           "(key-frames, or one the robot takes now): bar count, pitch, widths, lengths, colours")
    mea.add_argument("images", metavar="IMAGE", nargs="*", help="key-frames of the set to measure (file or light "
                     "names; default: all of them, each size the median over those that agree)")
    mea.add_argument("--set", metavar="SET", help="the key-frame set (folder or name) they are in")
    mea.add_argument("--camera", action="store_true", help="measure a picture the robot's camera takes now; mark "
                     "the outer corners of two bars far apart on it (or give --corners)")
    mea.add_argument("--corners", metavar="'u,v u,v u,v u,v'", help="with --camera: the corners (far-left, "
                     "near-left, far-right, near-right) in pixels, instead of marking them")
    mea.add_argument("--calibration", metavar="FILE.yaml", help="with --camera: the camera's calibration "
                     "(default: --set's, or in the simulation its robot's own)")
    mea.add_argument("--save", metavar="FOLDER", help=f"with --camera: keep the picture there ({PICTURE})")
    add_robot_argument(mea)
    add_instrument_argument(mea)
    mea.add_argument("-o", "--output", metavar="FILE.toml", help="write the proposal here (default: print it)")
    mea.add_argument("--name", help="the instrument's name in the file")
    mea.add_argument("--pitch-mm", type=float, metavar="MM", help="the pitch measured with a ruler: sets the size")
    mea.add_argument("--bars-top-mm", type=float, metavar="MM", help="the bars' top above (+) or below (-) the "
                     "torso of the robot standing upright, if known (default: where the robot expects it, -20)")
    mea.add_argument("--scenario", metavar="FILE", help="with --camera in the simulation: its world")
    mea.set_defaults(handler=cmd_measure)
