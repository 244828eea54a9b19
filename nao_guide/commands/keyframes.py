"""`nao-guide keyframes capture|annotate|check|list`: the reference images the robot finds the instrument by.

- `capture --set NAME`: in the simulation, one key-frame per lighting preset (the thesis' ten by default),
  annotated from the scene's geometry; written to `keyframes/NAME/` (or `--dir`). With `--robot URL`, one
  picture per light a person sets up (`--lighting` names them), to be marked with `annotate`.
- `annotate IMAGE`: a person marks the four corners on a real robot's picture (a terminal screen, or
  `--corners` to give them directly) and the image joins a set.
- `check SET`: everything wrong with a set, each with what to do; exit status 1 when there are errors.
- `list`: the sets that can be used, where they are and what they hold.

`capture_images(robot, ...)` takes pictures from any Robot (on a real NAO: one per lighting the person sets
up, each after a touch on the head), to be annotated afterwards.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from nao_guide.commands.common import add_instrument_argument, add_robot_argument, scenario_from_args

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers
    from nao_guide.core.instrument import Instrument
    from nao_guide.core.vision.calibration import Calibration
    from nao_guide.robot.base import Robot

DEFAULT_DIR = Path("keyframes")


def _err(message: str) -> int:
    print(f"nao-guide keyframes: {message}", file=sys.stderr)
    return 2


TOUCH_TIMEOUT_S = 300.0




def wait_for_touch(robot: Robot, prompt: str, timeout_s: float = TOUCH_TIMEOUT_S) -> None:
    """Say `prompt` (and print it) and return when someone touches the robot's head."""
    print(prompt, file=sys.stderr, flush=True)
    robot.say(prompt)
    end = robot.time() + timeout_s
    while not robot.head_touched():
        if robot.time() > end:
            raise RuntimeError(f"nobody touched the robot's head for {timeout_s:.0f} s: run the command again when "
                               "you are ready")
        robot.wait_until(robot.time() + 0.1)


def capture_images(robot: Robot, folder: Path, lighting: Sequence[str],
                   before_each: Callable[[str], None] | None = None,
                   progress: Callable[[str], None] | None = None) -> list[Path]:
    """One picture per lighting name, saved as `<lighting>.png` in `folder`; `before_each(name)` lets a person
    set that light up (and returns when they touch the robot's head). Mark them with `keyframes annotate`."""
    from nao_guide.core.vision.keyframe_pose import TakenFrom, write_taken_from
    from nao_guide.core.vision.keyframes import write_image

    say = progress or (lambda _m: None)
    paths = []
    for i, name in enumerate(lighting, start=1):
        if before_each is not None:
            before_each(name)
        image = robot.camera_image()
        paths.append(write_image(folder, f"{name}.png", image.bgr))
        write_taken_from(paths[-1], TakenFrom(image.T_torso_camera, robot.torso_tilt()))  # for measuring
        say(f"picture {i}/{len(lighting)}: {name} -> {paths[-1]}")
    return paths


def _cmd_capture(args: argparse.Namespace) -> int:
    from nao_guide.commands.common import instrument_from_args, robot_url_from_args
    from nao_guide.core.vision.keyframes import is_shipped
    from nao_guide.robot.connect import is_simulation
    from nao_guide.robot.sim.keyframe_capture import THESIS_LIGHTING, capture_simulated_set
    from nao_guide.robot.sim.scenario import LIGHT_PRESETS

    url = robot_url_from_args(args)
    scenario = scenario_from_args(args) if is_simulation(url) else None
    instrument = instrument_from_args(args, scenario)
    lighting = [x.strip() for x in args.lights.split(",") if x.strip()] if args.lights else list(THESIS_LIGHTING)
    name = args.set or instrument.key
    if Path(name).name != name:
        return _err("--set takes a name (letters, digits, - and _), e.g. --set my_room; use --dir for the folder")
    folder = Path(args.dir) / name
    if is_shipped(folder):
        return _err(f"{folder} is the set shipped with nao-guide, which is never changed: choose another --dir")
    if scenario is None:
        return _capture_from_robot(url, folder, lighting, instrument)
    unknown = [x for x in lighting if x not in LIGHT_PRESETS]
    if unknown:
        return _err(f"unknown lighting {', '.join(unknown)}: use presets from {', '.join(LIGHT_PRESETS)}")
    print(f"simulation: {len(lighting)} key-frames of the instrument in the middle of the accepted region, "
          f"annotated from the scene's geometry", file=sys.stderr)
    kset = capture_simulated_set(folder, scenario, lighting, progress=lambda m: print(m, file=sys.stderr))
    print(f"wrote {len(kset)} key-frames to {kset.folder} ({kset.index_path.name}); "
          f"check them with `nao-guide keyframes check {kset.folder}`")
    return 0


def _capture_from_robot(url: str | None, folder: Path, lighting: list[str], instrument: Instrument) -> int:
    """A real robot: one picture per light the person sets up; they mark the corners afterwards."""
    from nao_guide.robot.connect import robot_session

    with robot_session(url) as robot:
        paths = capture_images(robot, folder, lighting, lambda name: wait_for_touch(
            robot, f"Put the instrument where I play, set up the light '{name}', then touch my head."),
            lambda m: print(m, file=sys.stderr))
    print(f"saved {len(paths)} pictures in {folder}. Now mark the four corners of each, e.g.\n"
          f"  nao-guide keyframes annotate {paths[0]} --set {folder} --lighting {lighting[0]} --calibration FILE.yaml "
          f"--instrument {instrument.source}\n"
          f"and then run `nao-guide keyframes check {folder}`")
    return 0


def parse_corners(text: str) -> np.ndarray:
    """'u,v u,v u,v u,v' (far-left, near-left, far-right, near-right) -> (4, 2)."""
    try:
        pts = np.array([[float(x) for x in p.split(",")] for p in text.replace(";", " ").split()], float)
    except ValueError as exc:
        raise ValueError(f"--corners {text!r}: write four pixel positions as 'u,v u,v u,v u,v'") from exc
    if pts.shape != (4, 2):
        raise ValueError(f"--corners {text!r}: needs exactly four 'u,v' positions (far-left, near-left, "
                         "far-right, near-right)")
    return pts


def _calibration_for(args: argparse.Namespace, folder: Path) -> Calibration:
    from nao_guide.core.vision.calibration import load_calibration, thesis_calibration
    from nao_guide.core.vision.keyframes import INDEX_FILE, load_keyframe_set

    if args.calibration:
        return load_calibration(args.calibration)
    if (folder / INDEX_FILE).is_file():
        return load_keyframe_set(folder).calibration
    return thesis_calibration(args.robot_version)


def _cmd_annotate(args: argparse.Namespace) -> int:
    import cv2

    from nao_guide.commands.common import instrument_from_args
    from nao_guide.core.vision.keyframe_pose import read_taken_from
    from nao_guide.core.vision.keyframes import KeyFrame, is_shipped, new_keyframe_set, save_keyframe_set, upsert
    from nao_guide.core.vision.plane import convex_quadrilateral_problem

    image_path = Path(args.image)
    bgr = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    if bgr is None:
        return _err(f"cannot read {image_path} as an image: give a PNG from the bottom camera")
    folder = Path(args.set) if args.set else image_path.parent
    if is_shipped(folder):
        return _err(f"{folder} is the set shipped with nao-guide, which is never changed: use --set FOLDER")
    calibration = _calibration_for(args, folder)
    h, w = bgr.shape[:2]
    if (w, h) != calibration.size:
        return _err(f"{image_path} is {w}x{h} but the calibration ({calibration.name}) is for "
                    f"{calibration.width}x{calibration.height}: take pictures at that size")
    if args.corners:
        try:
            corners = parse_corners(args.corners)
        except ValueError as exc:
            return _err(str(exc))
    else:
        from nao_guide.commands.keyframes_annotate import annotate_interactively

        picked = annotate_interactively(bgr, image_path.name, instrument_from_args(args))
        if picked is None:
            print("nothing saved", file=sys.stderr)
            return 1
        corners = picked
    problem = convex_quadrilateral_problem(corners)
    if problem:
        return _err(f"{image_path.name}: {problem}")
    lighting = args.lighting or image_path.stem
    kset = new_keyframe_set(folder, calibration, instrument_from_args(args), rebind=bool(args.instrument))
    target = folder / image_path.name
    if image_path.resolve() != target.resolve():
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(image_path, target)
    taken = read_taken_from(image_path)  # where the robot was, if it took the picture (capture_images)
    upsert(kset, KeyFrame(image_path.name, lighting, corners, "annotated", taken.T_torso_camera,
                          torso_tilt=taken.torso_tilt))
    save_keyframe_set(kset)
    print(f"{image_path.name} ({lighting}) is now a key-frame of {kset.folder} ({len(kset)} in all)")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from nao_guide.commands.common import instrument_from_args
    from nao_guide.core.vision.calibration import load_calibration
    from nao_guide.core.vision.keyframes import check_keyframe_set

    calibration = load_calibration(args.calibration) if args.calibration else None
    problems = check_keyframe_set(args.set, calibration, instrument_from_args(args))
    errors = [p for p in problems if p.severity == "error"]
    for p in problems:
        print(p, file=sys.stderr if p.severity == "error" else sys.stdout)
    if errors:
        print(f"{len(errors)} problem{'s' if len(errors) != 1 else ''} to fix in {args.set}", file=sys.stderr)
        return 1
    print(f"{args.set}: OK" + (f" ({len(problems)} warning{'s' if len(problems) != 1 else ''})" if problems else ""))
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from nao_guide.core.vision.keyframes import INDEX_FILE, load_keyframe_set, shipped_root, user_root

    found = False
    for label, root in (("here", Path(args.dir)), ("yours", user_root()), ("shipped", shipped_root())):
        for index in sorted(root.glob(f"*/{INDEX_FILE}")) if root.is_dir() else []:
            found = True
            try:
                kset = load_keyframe_set(index.parent)
                lights = ", ".join(f.lighting for f in kset.frames)
                print(f"{kset.name:16s} {label:8s} {len(kset):3d} key-frames of {kset.instrument_name or '?'}  "
                      f"{index.parent}  ({lights})")
            except ValueError as exc:
                print(f"{index.parent.name:16s} {label:8s}   ! {exc}")
    if not found:
        print("no key-frame sets: capture one with `nao-guide keyframes capture --set NAME`")
    return 0


def register(sub: Subparsers) -> None:
    from nao_guide.robot.sim.scenario import LIGHT_PRESETS

    kf = sub.add_parser("keyframes", help="key-frames: capture, annotate, check, list")
    kf_sub = kf.add_subparsers(dest="keyframes_command", required=True)

    cap = kf_sub.add_parser("capture", help="take a key-frame set (in the simulation: every lighting preset, "
                            "annotated from the scene's geometry)")
    cap.add_argument("--set", metavar="NAME", help="name of the set (a folder under --dir; default: the "
                     "instrument's file name, the set `play --instrument` looks for)")
    cap.add_argument("--dir", default=str(DEFAULT_DIR), help=f"where sets are written (default {DEFAULT_DIR}/)")
    cap.add_argument("--lighting", dest="lights", metavar="A,B,...",
                     help="lighting presets, comma-separated (default: the thesis' ten); "
                     f"known: {', '.join(LIGHT_PRESETS)}")
    cap.add_argument("--scenario", metavar="FILE")
    add_instrument_argument(cap)
    add_robot_argument(cap, "the embedded simulation, where key-frames are annotated from the scene's geometry")
    cap.set_defaults(handler=_cmd_capture)

    ann = kf_sub.add_parser("annotate", help="mark the four corners on an image and add it to a set")
    ann.add_argument("image", metavar="IMAGE", help="a PNG from the bottom camera")
    ann.add_argument("--set", metavar="FOLDER", help="the set to add it to (default: the image's folder)")
    ann.add_argument("--lighting", help="what light it was taken in (default: the file's name)")
    ann.add_argument("--corners", metavar="'u,v u,v u,v u,v'",
                     help="give the corners (far-left, near-left, far-right, near-right) instead of marking them")
    ann.add_argument("--calibration", metavar="FILE.yaml", help="for a new set: the camera's calibration")
    ann.add_argument("--robot-version", choices=("v5", "v6"), default="v6",
                     help="for a new set without --calibration: the thesis' intrinsics of this NAO (default v6)")
    add_instrument_argument(ann)
    ann.set_defaults(handler=_cmd_annotate)

    chk = kf_sub.add_parser("check", help="validate a set: files, sizes, corners, calibration")
    chk.add_argument("set", metavar="SET", help="a set's folder or name")
    chk.add_argument("--calibration", metavar="FILE.yaml", help="the robot's calibration the set must match")
    add_instrument_argument(chk)
    chk.set_defaults(handler=_cmd_check)

    lst = kf_sub.add_parser("list", help="the key-frame sets that can be used")
    lst.add_argument("--dir", default=str(DEFAULT_DIR))
    lst.set_defaults(handler=_cmd_list)
