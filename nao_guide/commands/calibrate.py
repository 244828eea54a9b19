"""`nao-guide calibrate -o FILE.yaml`: measure the bottom camera's intrinsics and lens distortion.

A person holds a checkerboard (9 x 6 inner corners, 15 mm squares) in front of the robot at different
distances and angles; the robot takes one picture per pose. In the simulation the board is shown at varied
poses with the lens distortion of a real NAO on (`--distortion`, default v5). With `--robot URL` the robot
raises its head, asks for each pose and takes the picture when its head is touched (robot/calibration.py
takes the pictures and calibrates, for any Robot).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from nao_guide.commands.common import add_robot_argument, scenario_from_args
from nao_guide.robot.calibration import DEFAULT_VIEWS, calibrate_robot, look_up

if TYPE_CHECKING:
    from nao_guide.commands.common import Subparsers
    from nao_guide.core.vision.calibration import Calibration, CalibrationResult

def _cmd_calibrate(args: argparse.Namespace) -> int:
    from nao_guide.commands.common import robot_url_from_args
    from nao_guide.robot.connect import is_simulation

    if args.views < 5:
        print("nao-guide calibrate: --views must be at least 5", file=sys.stderr)
        return 2
    try:
        cols, rows = (int(x) for x in args.board.lower().split("x"))
    except ValueError:
        print(f"nao-guide calibrate: --board {args.board!r}: write the inner corners as COLSxROWS, e.g. 9x6",
              file=sys.stderr)
        return 2
    url = robot_url_from_args(args)
    if is_simulation(url):
        return _calibrate_simulation(args)
    return _calibrate_real(args, url, (cols, rows), args.square_mm / 1000.0)


def _report(result: CalibrationResult, output: Path) -> Calibration:
    from nao_guide.core.vision.calibration import field_of_view_deg, save_calibration

    cal = result.calibration
    path = save_calibration(cal, output, views=result.views)
    hfov, vfov = field_of_view_deg(cal)
    print(f"wrote {path}: fx {cal.fx:.2f} fy {cal.fy:.2f} cx {cal.cx:.2f} cy {cal.cy:.2f}, distortion "
          f"[{', '.join(f'{d:.5f}' for d in cal.distortion)}], field of view {hfov:.1f} x {vfov:.1f} deg, "
          f"reprojection error {result.rms_px:.3f} px over {result.views} views")
    return cal


def _calibrate_real(args: argparse.Namespace, url: str | None, board: tuple[int, int], square: float) -> int:
    """A person holds the board up at a new angle for each picture and touches the robot's head."""
    from nao_guide.commands.keyframes import wait_for_touch
    from nao_guide.core.nao_model import HEAD_JOINTS
    from nao_guide.robot.connect import robot_session

    with robot_session(url) as robot:
        head = look_up(robot)
        prompts = ("in the middle", "near the left edge", "near the right edge", "near the top", "near the bottom",
                   "tilted to the left", "tilted to the right", "tilted back", "tilted forward", "close to me",
                   "farther away")

        def before_view(k: int) -> None:
            wait_for_touch(robot, f"Picture {k + 1} of {args.views}: hold the checkerboard "
                           f"{prompts[k % len(prompts)]}, still, and touch my head.")

        result = calibrate_robot(robot, args.views, board, square, before_view,
                                 lambda m: print(m, file=sys.stderr), name=f"calibrated ({args.output})")
        robot.move_joints(HEAD_JOINTS, head, 1.0)
    _report(result, Path(args.output))
    return 0


def _calibrate_simulation(args: argparse.Namespace) -> int:
    from nao_guide.robot.sim import scene
    from nao_guide.robot.sim.camera_lens import rendered_calibration
    from nao_guide.robot.sim.robot import SimRobot
    from nao_guide.robot.sim.scenario import with_overrides
    from nao_guide.robot.sim.self_calibration import calibrate_in_simulation
    from nao_guide.robot.sim.world import Simulation

    scenario = scenario_from_args(args)
    distortion = args.distortion or (scenario.camera.distortion if scenario.camera.distortion != "none" else "v5")
    scenario = with_overrides(scenario, camera__distortion=distortion)
    sim = Simulation(scenario)
    robot = SimRobot(sim)
    truth = rendered_calibration(scenario.camera, scenario.seed)  # this robot's own camera, not the datasheet's
    print(f"simulation: a person shows the {scene.BOARD_INNER_CORNERS[0]}x{scene.BOARD_INNER_CORNERS[1]} "
          f"checkerboard ({scene.BOARD_SQUARE * 1000:.0f} mm squares) at {args.views} poses; lens distortion "
          f"'{distortion}'", file=sys.stderr)
    try:
        result = calibrate_in_simulation(sim, robot, args.views, args.seed, lambda m: print(m, file=sys.stderr),
                                         name=f"calibrated ({args.output})")
    finally:
        robot.close()
    cal = _report(result, Path(args.output))
    errors = [abs(a - b) / b for a, b in ((cal.fx, truth.fx), (cal.fy, truth.fy), (cal.cx, truth.cx),
                                          (cal.cy, truth.cy))]
    print(f"check against the simulated camera: intrinsics within {max(errors):.2%}; "
          f"{'distortion matches' if cal.mismatch(truth) is None else cal.mismatch(truth)}")
    return 0


def register(sub: Subparsers) -> None:
    p = sub.add_parser("calibrate", help="measure the bottom camera's intrinsics from checkerboard views "
                       "(in the simulation: a board shown at varied poses)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.yaml", help="OpenCV FileStorage YAML to write")
    p.add_argument("--scenario", metavar="FILE")
    p.add_argument("--views", type=int, default=DEFAULT_VIEWS, help=f"board views to use (default {DEFAULT_VIEWS})")
    p.add_argument("--distortion", choices=("none", "v5", "v6"),
                   help="simulated lens distortion (default: the scenario's, else v5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated board poses")
    p.add_argument("--board", default="9x6", help="a real board's inner corners, COLSxROWS (default 9x6)")
    p.add_argument("--square-mm", type=float, default=15.0, help="a real board's square side, mm (default 15)")
    add_robot_argument(p, "the embedded simulation, where a board is shown at varied poses")
    p.set_defaults(handler=_cmd_calibrate)
