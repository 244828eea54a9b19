"""The MuJoCo world as MJCF, built from nao_model and the instrument description (nothing repeats a number).

The world frame is where NAO's torso frame is when the torso is welded (NAO stands at a table), and the
table and its instrument are placed in it. With [robot.body] torso_lean_deg or torso_sway_nm_per_rad the
torso stands on sprung ankles instead and leans and sways away from it (Simulation.true_torso_pose gives
where it really is; the Simulation's true_* poses are in that true torso frame); body_xml.py builds the
body's pieces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.camera import T_HEAD_CAMERA
from nao_guide.core.frames import quaternion_wxyz, rot_x, rot_z
from nao_guide.core.instrument import Instrument
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.sim import body_xml as bx
from nao_guide.robot.sim import textures as tex
from nao_guide.robot.sim.contacts import Contacts, bar_contact_attributes
from nao_guide.robot.sim.scenario import Grip, Lighting

TIMESTEP = 0.0005
"""Physics step, s: short enough that a beater head at 2 m/s moves 1 mm per step into a bar's give."""
TORSO_HEIGHT = 0.40
"""Torso origin above the floor for a NAO standing at a table."""
HEAD_GROUP = 3
"""Geom group of the robot's own head: hidden from its own camera so it never blocks the view."""
N_LIGHTS = 4
LAMP_NUMQUADS = 8
"""MuJoCo lights per vertex, and a box face is numquads x numquads quads (4 by default): a spot lamp's
hot spot and a polished bar's highlight need finer faces than even light does."""
HEAD_LOOK_SUBDIVISION = 4
"""MuJoCo draws a sphere as a polyhedron, 28 slices by 16 stacks by default, whose outline falls some 0.4 %
inside the sphere's: the servo saw a beater head about 1 mm farther than it was (measured against the truth in
the lab, 2.5 mm before, 1.5 after). No real ball does that. A beater head is therefore drawn as MuJoCo's
icosphere subdivided 4 times (5120 faces, its faces within 0.1 % of the sphere) over an invisible collision
sphere; finer slices for every sphere and capsule instead doubled the time a camera frame takes."""
SHADOW_SIZE = 4096
"""Shadow map texels a side for a far (directional) lamp."""
LAMP_SHADOW_SIZE = 2048
"""... and for a point or spot lamp, whose perspective shadow map costs about twice as much to draw at the same
size on a software renderer (a lab frame at 4096: 2.0x the directional one; at 2048: about 1.45x). Its cone
spans about 1.7 m at the table, so a texel is under 1 mm there: the arms' shadows stay sharp."""
FELT_THICKNESS = 0.003
PIN_RADIUS = 0.0015
PIN_ABOVE_BAR = 0.003
NODE_FRACTION = 0.224
"""A free-free bar rests on its vibration nodes, 22.4 % of its length from each end."""
HANDLE_BEHIND_GRIP = 0.035
GRIP_MARK_LENGTH = 0.004
ROBOT_RGBA = "0.93 0.93 0.92 1"
ROBOT_DARK_RGBA = "0.25 0.27 0.30 1"
TABLE_SIZE = (0.80, 1.20, 0.025)
BOARD_INNER_CORNERS = (9, 6)
"""Checkerboard shown for camera calibration: inner corners along its x and y."""
BOARD_SQUARE = 0.015
"""Side of one checkerboard square, metres."""
BOARD_BORDER = 0.01
BOARD_PARKED = (0.0, 0.0, -5.0)
"""Where the board waits, out of sight below the floor, when nobody holds it up."""
TABLE_NEAR_EDGE = 0.06
ROOM_HALF = (1.8, 1.4, 1.3)

# Joint dynamics: NAO's geared servos are stiff position controllers.
KP = {"ShoulderPitch": 60.0, "ShoulderRoll": 60.0, "ElbowYaw": 30.0, "ElbowRoll": 30.0, "WristYaw": 100.0,
      "HeadYaw": 10.0, "HeadPitch": 10.0}
DAMPING_RATIO = 1.0
ARMATURE = {"ShoulderPitch": 0.004, "ShoulderRoll": 0.004, "ElbowYaw": 0.002, "ElbowRoll": 0.002,
            "WristYaw": 0.0006, "HeadYaw": 0.002, "HeadPitch": 0.002}
JOINT_DAMPING = 0.05


@dataclass(frozen=True)
class ClutterItem:
    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    rgba: tuple[float, float, float, float]
    texture: int


def _v(a: np.ndarray | tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{float(x):.6g}" for x in a)


def _quat(R: np.ndarray) -> str:
    """MuJoCo quaternion (w x y z) of a rotation matrix, for the XML."""
    return _v(quaternion_wxyz(R))


def beater_frame(side: nm.Side, grip: Grip,
                 grip_point: tuple[float, float, float] = nm.GRIP_FROM_WRIST) -> tuple[np.ndarray, np.ndarray]:
    """Pose (position, rotation) of a beater's body in the wrist frame: its x axis runs grip to head
    (`grip_point`: where this robot's hand really holds it, bx.ArmBuild.grip)."""
    direction = nm.beater_direction(side)
    # Base rotation taking x -> stick direction, z stays z (a quarter turn about z, sign by side).
    base = rot_z(-side.sign * math.pi / 2)
    R = rot_x(grip.around) @ rot_z(side.sign * grip.tilt) @ base
    pos = np.array(grip_point) - grip.along * (R @ np.array([1.0, 0.0, 0.0]))
    assert np.allclose(base @ np.array([1.0, 0.0, 0.0]), direction)
    return pos, R


def table_top(instrument: Instrument, height_offset: float) -> float:
    """Torso z of the table top the instrument stands on."""
    return ACCEPTED.nominal_height + height_offset - instrument.frame.height


INSTRUMENT_LOOK_SEED = 0
"""Seed of the instrument's own grain (the frame's wood, the bars' brushing): one physical instrument looks the
same in every room, so a key-frame taken in one room shows the bars a session in another room sees. The room's
surfaces (table, wall, floor, clutter prints) follow the scenario's seed."""


def build_mjcf(instrument: Instrument, grips: dict[nm.Side, Grip], height_offset: float,
               clutter: list[ClutterItem], seed: int, body: bx.BodyBuild | None = None,
               lighting: Lighting | None = None, contacts: Contacts | None = None) -> tuple[str, dict[str, bytes]]:
    """The whole world as MJCF text plus its in-memory texture files. `body`: the robot's body as built (None:
    the ideal one); `lighting` gives the bars' finish and whether lamps need finer faces (its lights themselves
    are set at run time); `contacts` the bars'."""
    body = body or bx.ideal_build()
    lighting = lighting or Lighting()
    contacts = contacts or Contacts()
    finish = lighting.finish
    assets: dict[str, bytes] = {}
    look = INSTRUMENT_LOOK_SEED
    assets["wood_frame.png"] = tex.png(tex.wood((256, 1024), instrument.frame.colour, look, rings=14))
    assets["wood_table.png"] = tex.png(tex.wood((512, 512), (0.72, 0.55, 0.36), seed + 1, rings=8))
    assets["wall.png"] = tex.png(tex.wall(seed + 2))
    assets["floor.png"] = tex.png(tex.floor(seed + 3))
    for bar in instrument.bars:
        top = tex.bar_top(bar, look + 10 + bar.index, NODE_FRACTION, finish.streaks)
        side_face = tex.brushed_metal((64, 256), tuple(0.7 * c for c in bar.colour), look + bar.index,  # type: ignore[arg-type]
                                      finish.streaks)
        assets[f"bar{bar.index}.png"] = tex.png(tex.cube_texture(
            {"+z": top, "+x": side_face, "-x": side_face, "+y": side_face, "-y": side_face},
            tex.to_bgr255(bar.colour)))
    board = tex.checkerboard(*BOARD_INNER_CORNERS, square_px=64, border_px=int(64 * BOARD_BORDER / BOARD_SQUARE))
    assets["checkerboard.png"] = tex.png(tex.cube_texture({"+z": board}, (255, 255, 255)))
    for k in {c.texture for c in clutter}:
        assets[f"print{k}.png"] = tex.png(tex.printed_pattern(seed + 100 + k))

    fine = lighting.local_lamp or lighting.bar_finish != "matte"
    parts = [_header(fine, lighting.local_lamp), _assets_xml(instrument, clutter, lighting), "<worldbody>",
             _room_xml(), _lights_xml(), _table_xml(instrument, height_offset), _instrument_xml(instrument, contacts),
             _robot_xml(grips, body), _clutter_xml(clutter), _checkerboard_xml(), "</worldbody>",
             _actuators_xml(body), _contact_xml(), "</mujoco>"]
    return "\n".join(parts), assets


def _header(fine_faces: bool = False, local_lamp: bool = False) -> str:
    w, h = nm.IMAGE_WIDTH, nm.IMAGE_HEIGHT
    quads = f' numquads="{LAMP_NUMQUADS}"' if fine_faces else ""
    shadow = LAMP_SHADOW_SIZE if local_lamp else SHADOW_SIZE
    return f"""<mujoco model="nao-guide">
<compiler angle="radian" autolimits="true"/>
<option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic" noslip_iterations="0"/>
<visual>
  <global offwidth="{w}" offheight="{h}"/>
  <quality shadowsize="{shadow}" offsamples="4"{quads}/>
  <headlight ambient="0.3 0.3 0.3" diffuse="0 0 0" specular="0 0 0"/>
  <map znear="0.005" zfar="20"/>
</visual>"""


def _assets_xml(instrument: Instrument, clutter: list[ClutterItem], lighting: Lighting) -> str:
    finish = lighting.finish
    lines = ["<asset>",
             '<texture name="wood_frame" type="2d" file="wood_frame.png"/>',
             '<material name="wood_frame" texture="wood_frame" texrepeat="12 12" texuniform="true" specular="0.15"/>',
             '<texture name="wood_table" type="2d" file="wood_table.png"/>',
             '<material name="wood_table" texture="wood_table" texrepeat="2 2" texuniform="true" specular="0.2"/>',
             '<texture name="wall" type="2d" file="wall.png"/>',
             '<material name="wall" texture="wall" texrepeat="1 1" texuniform="true"/>',
             '<texture name="floor" type="2d" file="floor.png"/>',
             '<material name="floor" texture="floor" texrepeat="6 6" texuniform="true"/>',
             '<material name="window" rgba="0.85 0.92 1 1" emission="0.3"/>',
             '<material name="felt" rgba="0.45 0.08 0.10 1"/>',
             '<material name="pin" rgba="0.75 0.75 0.78 1" specular="0.8" shininess="0.9"/>',
             f'<material name="robot" rgba="{ROBOT_RGBA}" specular="0.3"/>',
             f'<material name="robot_dark" rgba="{ROBOT_DARK_RGBA}"/>',
             '<material name="beater_stick" rgba="0.80 0.62 0.40 1"/>',
             '<material name="beater_head" rgba="0.12 0.12 0.14 1" specular="0.1"/>',
             f'<mesh name="beater_head" builtin="sphere" params="{HEAD_LOOK_SUBDIVISION}" '
             f'scale="{nm.BEATER_HEAD_RADIUS} {nm.BEATER_HEAD_RADIUS} {nm.BEATER_HEAD_RADIUS}"/>',
             '<material name="grip_mark" rgba="1.0 0.85 0.0 1"/>']
    for bar in instrument.bars:
        lines.append(f'<texture name="bar{bar.index}" type="cube" file="bar{bar.index}.png" '
                     f'gridsize="{tex.CUBE_GRID}" gridlayout="{tex.CUBE_LAYOUT}"/>')
        lines.append(f'<material name="bar{bar.index}" texture="bar{bar.index}" specular="{finish.specular:g}" '
                     f'shininess="{finish.shininess:g}"/>')
    lines.append('<texture name="checkerboard" type="cube" file="checkerboard.png" '
                 f'gridsize="{tex.CUBE_GRID}" gridlayout="{tex.CUBE_LAYOUT}"/>')
    lines.append('<material name="checkerboard" texture="checkerboard" specular="0.05"/>')
    for k in sorted({c.texture for c in clutter}):
        lines.append(f'<texture name="print{k}" type="2d" file="print{k}.png"/>')
        lines.append(f'<material name="print{k}" texture="print{k}" texuniform="false"/>')
    lines.append("</asset>")
    return "\n".join(lines)


def _room_xml() -> str:
    hx, hy, hz = ROOM_HALF
    floor_z = -TORSO_HEIGHT
    return f"""<geom name="floor" type="plane" size="{hx} {hy} 0.1" pos="{hx - 0.6} 0 {floor_z}" material="floor"/>
<geom name="wall_far" type="box" size="0.02 {hy} {hz}" pos="{2 * hx - 0.6} 0 {floor_z + hz}" material="wall"/>
<geom name="wall_back" type="box" size="0.02 {hy} {hz}" pos="-0.6 0 {floor_z + hz}" material="wall"/>
<geom name="wall_left" type="box" size="{hx} 0.02 {hz}" pos="{hx - 0.6} {hy} {floor_z + hz}" material="wall"/>
<geom name="wall_right" type="box" size="{hx} 0.02 {hz}" pos="{hx - 0.6} {-hy} {floor_z + hz}" material="wall"/>
<geom name="window" type="box" size="0.45 0.005 0.35" pos="0.6 {hy - 0.03} {floor_z + 1.2}" material="window"
      contype="0" conaffinity="0"/>"""


def _lights_xml() -> str:
    # Directions, colours and which are on are set from the scenario at run time (world.apply_lighting).
    return "\n".join(
        f'<light name="light{i}" directional="true" pos="0 0 1.5" dir="0 0 -1" diffuse="0 0 0" '
        f'specular="0 0 0" castshadow="{"true" if i == 0 else "false"}"/>' for i in range(N_LIGHTS))


def _table_xml(instrument: Instrument, height_offset: float) -> str:
    top = table_top(instrument, height_offset)
    lx, ly, th = TABLE_SIZE
    cx = TABLE_NEAR_EDGE + lx / 2
    leg_h = (top - th * 2 + TORSO_HEIGHT) / 2
    legs = "\n".join(
        f'<geom type="box" size="0.02 0.02 {leg_h:.4f}" pos="{x:.3f} {y:.3f} {-TORSO_HEIGHT + leg_h:.4f}" '
        f'material="wood_table"/>'
        for x in (TABLE_NEAR_EDGE + 0.05, TABLE_NEAR_EDGE + lx - 0.05) for y in (-ly / 2 + 0.05, ly / 2 - 0.05))
    return f"""<body name="table" pos="{cx:.4f} 0 {top - th:.4f}">
  <geom name="table_top" type="box" size="{lx / 2} {ly / 2} {th}" material="wood_table" friction="0.8"/>
</body>
{legs}"""


def node_y(length: float) -> float:
    """Distance from a bar's centre to its support nodes along the bar."""
    return (0.5 - NODE_FRACTION) * length


def _instrument_xml(instrument: Instrument, contacts: Contacts) -> str:
    bars, fr = instrument.bars, instrument.frame
    t = instrument.thickness
    lines = ['<body name="instrument" mocap="true" pos="0.2 0 0">']
    # Bars: each its own geom, textured; solref softens contact so a bar yields about its `give`.
    contact = bar_contact_attributes(contacts, instrument.give)
    for b in bars:
        lines.append(
            f'<geom name="bar{b.index}" type="box" size="{b.width / 2:.5f} {b.length / 2:.5f} {t / 2:.5f}" '
            f'pos="{b.x:.5f} 0 {-t / 2:.5f}" material="bar{b.index}" {contact} group="1"/>')
    # Felt-topped rails under the nodes, slanted as the bars get shorter, and a pin through each node.
    rail_top = -t - FELT_THICKNESS
    rail_h = (fr.height - t - FELT_THICKNESS) / 2
    x0, x1 = bars[0].x, bars[-1].x
    for sgn in (1, -1):
        y0, y1 = sgn * node_y(bars[0].length), sgn * node_y(bars[-1].length)
        ang = math.atan2(y1 - y0, x1 - x0)
        half = math.hypot(x1 - x0, y1 - y0) / 2 + bars[0].width
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        q = _quat(rot_z(ang))
        lines.append(f'<geom name="rail{"far" if sgn > 0 else "near"}" type="box" size="{half:.4f} '
                     f'{fr.rail_width / 2} {rail_h:.4f}" pos="{cx:.4f} {cy:.4f} {rail_top - rail_h:.4f}" '
                     f'quat="{q}" material="wood_frame"/>')
        lines.append(f'<geom type="box" size="{half:.4f} {fr.rail_width / 2 * 0.8:.4f} {FELT_THICKNESS / 2}" '
                     f'pos="{cx:.4f} {cy:.4f} {rail_top + FELT_THICKNESS / 2:.4f}" quat="{q}" material="felt" '
                     f'contype="0" conaffinity="0"/>')
        for b in bars:
            pin_top = PIN_ABOVE_BAR
            pin_half = (pin_top - rail_top) / 2
            lines.append(f'<geom type="cylinder" size="{PIN_RADIUS} {pin_half:.4f}" pos="{b.x:.4f} '
                         f'{sgn * node_y(b.length):.4f} {rail_top + pin_half:.4f}" material="pin" '
                         f'contype="0" conaffinity="0"/>')
    # The wooden box: a base board and four walls, top edges just under the bars.
    ex0, ex1 = instrument.extent_x
    ey = instrument.extent_y
    wall_top = -t - 0.002
    wall_h = (fr.height - t - 0.002) / 2
    wall_w = 0.008
    base_h = 0.004
    lines.append(f'<geom name="frame_base" type="box" size="{(ex1 - ex0) / 2:.4f} {ey:.4f} {base_h}" '
                 f'pos="0 0 {-fr.height + base_h:.4f}" material="wood_frame"/>')
    for sgn in (1, -1):
        lines.append(f'<geom name="frame_side{"far" if sgn > 0 else "near"}" type="box" '
                     f'size="{(ex1 - ex0) / 2:.4f} {wall_w / 2} {wall_h:.4f}" '
                     f'pos="0 {sgn * (ey - wall_w / 2):.4f} {wall_top - wall_h:.4f}" material="wood_frame"/>')
        lines.append(f'<geom name="frame_end{"left" if sgn < 0 else "right"}" type="box" '
                     f'size="{wall_w / 2} {ey:.4f} {wall_h:.4f}" '
                     f'pos="{(ex1 if sgn > 0 else ex0) - sgn * wall_w / 2:.4f} 0 {wall_top - wall_h:.4f}" '
                     f'material="wood_frame"/>')
    lines.append("</body>")
    return "\n".join(lines)


def _joint_xml(name: str) -> str:
    spec = nm.JOINTS[name]
    joint = name[1:] if name[0] in "LR" and name[1:] in nm.ARM_JOINTS else name
    return (f'<joint name="{name}" type="hinge" axis="{_v(spec.axis)}" range="{spec.lower} {spec.upper}" '
            f'armature="{ARMATURE[joint]}" damping="{JOINT_DAMPING}"/>')


def _robot_xml(grips: dict[nm.Side, Grip], body: bx.BodyBuild) -> str:
    head_cam_pos, head_cam_R = bx.camera_mount(body, T_HEAD_CAMERA[:3, 3], T_HEAD_CAMERA[:3, :3])
    # MuJoCo cameras look down their -z with y up: the optical frame turned half a turn about x.
    cam_R = head_cam_R @ rot_x(math.pi)
    fx = (nm.IMAGE_WIDTH / 2) / math.tan(nm.CAMERA_HFOV / 2)
    fy = (nm.IMAGE_HEIGHT / 2) / math.tan(nm.CAMERA_VFOV / 2)
    lines = [
        bx.torso_open(body),
        '<geom name="torso" type="box" size="0.035 0.055 0.075" pos="-0.015 0 0.02" material="robot" '
        'contype="0" conaffinity="0"/>',
        '<geom type="capsule" fromto="0 -0.04 -0.07 0 0.04 -0.07" size="0.045" material="robot_dark" '
        'contype="0" conaffinity="0"/>',
        f'<body name="head" pos="{_v(nm.NECK_POSITION)}" gravcomp="{bx.gravcomp(body)}">',
        _joint_xml("HeadYaw"), _joint_xml("HeadPitch"),
        bx.head_inertial(body, '<inertial pos="0 0 0.05" mass="0.6" diaginertia="0.002 0.002 0.002"/>'),
        f'<geom name="head" type="sphere" size="0.052" pos="-0.005 0 0.058" material="robot" '
        f'group="{HEAD_GROUP}" contype="0" conaffinity="0"/>',
        f'<camera name="bottom" pos="{_v(head_cam_pos)}" quat="{_quat(cam_R)}" '
        f'resolution="{nm.IMAGE_WIDTH} {nm.IMAGE_HEIGHT}" sensorsize="1 1" '
        f'focalpixel="{fx:.4f} {fy:.4f}" principalpixel="0 0"/>',
        '</body>',
    ]
    for side in nm.SIDES:
        lines.append(_arm_xml(side, grips.get(side, Grip()), body))
    lines.append(bx.torso_close(body))
    return "\n".join(lines)


def _arm_xml(side: nm.Side, grip: Grip, body: bx.BodyBuild) -> str:
    p = side.prefix
    m = nm.LINK_MASSES
    arm = body.arms[side]
    bpos, bR = beater_frame(side, grip, arm.grip)
    head_x = arm.beater_length
    stick_end = head_x - nm.BEATER_HEAD_RADIUS * 0.8
    g = bx.gravcomp(body)
    ideal = {"Shoulder": f'<inertial pos="0 0 0" mass="{m["shoulder"]}" diaginertia="1e-4 1e-4 1e-4"/>',
             "Bicep": f'<inertial pos="{nm.UPPER_ARM_LENGTH / 2} 0 0" mass="{m["bicep"]}" '
                      'diaginertia="1e-4 3e-4 3e-4"/>',
             "Elbow": f'<inertial pos="0 0 0" mass="{m["elbow"]}" diaginertia="5e-5 5e-5 5e-5"/>',
             "ForeArm": f'<inertial pos="{nm.LOWER_ARM_LENGTH / 2} 0 0" mass="{m["forearm"]}" '
                        'diaginertia="5e-5 1e-4 1e-4"/>',
             "Wrist": f'<inertial pos="0.03 0 0" mass="{m["hand"]}" diaginertia="5e-5 1e-4 1e-4"/>'}
    i = {link: bx.arm_inertial(body, side, link, text) for link, text in ideal.items()}

    return f"""<body name="{p}Shoulder" pos="{_v(arm.shoulder)}" gravcomp="{g}">
  {_joint_xml(p + "ShoulderPitch")}
  {i["Shoulder"]}
  <geom type="sphere" size="0.028" material="robot" contype="0" conaffinity="0"/>
  <body name="{p}Bicep" gravcomp="{g}">
    {_joint_xml(p + "ShoulderRoll")}
    {i["Bicep"]}
    <geom type="capsule" fromto="0.02 0 0 {nm.UPPER_ARM_LENGTH - 0.02} 0 0" size="0.024" material="robot"
          contype="0" conaffinity="0"/>
    <body name="{p}Elbow" pos="{_v(arm.elbow)}" gravcomp="{g}">
      {_joint_xml(p + "ElbowYaw")}
      {i["Elbow"]}
      <geom type="sphere" size="0.021" material="robot_dark" contype="0" conaffinity="0"/>
      <body name="{p}ForeArm" gravcomp="{g}">
        {_joint_xml(p + "ElbowRoll")}
        {i["ForeArm"]}
        <geom type="capsule" fromto="0.015 0 0 {nm.LOWER_ARM_LENGTH} 0 0" size="0.02" material="robot"
              contype="0" conaffinity="0"/>
        <body name="{p}Wrist" pos="{_v(arm.wrist)}" gravcomp="{g}">
          {_joint_xml(p + "WristYaw")}
          {i["Wrist"]}
          <geom name="{p}Hand" type="box" size="0.032 0.017 0.013" pos="0.03 0 {-nm.HAND_OFFSET_Z / 2}"
                material="robot" contype="0" conaffinity="0"/>
          <geom type="capsule" fromto="{nm.HAND_OFFSET_X - 0.005} {-0.012 * side.sign} -0.012
                {nm.HAND_OFFSET_X + 0.012} {-0.012 * side.sign} 0.004" size="0.007" material="robot_dark"
                contype="0" conaffinity="0"/>
          <body name="{p}Beater" pos="{_v(bpos)}" quat="{_quat(bR)}" gravcomp="{g}">
            <inertial pos="{head_x * 0.7} 0 0" mass="{nm.BEATER_MASS}" diaginertia="1e-6 5e-5 5e-5"/>
            <geom name="{p}BeaterStick" type="capsule" fromto="{-HANDLE_BEHIND_GRIP} 0 0 {stick_end} 0 0"
                  size="{nm.BEATER_STICK_RADIUS}" material="beater_stick" contype="2" conaffinity="1"/>
            <geom name="{p}GripMark" type="cylinder" fromto="{-GRIP_MARK_LENGTH / 2} 0 0 {GRIP_MARK_LENGTH / 2} 0 0"
                  size="{nm.BEATER_STICK_RADIUS * 1.15}" material="grip_mark" contype="0" conaffinity="0"/>
            <geom name="{p}BeaterHead" type="sphere" size="{nm.BEATER_HEAD_RADIUS}" pos="{head_x} 0 0"
                  rgba="0 0 0 0" contype="2" conaffinity="1" friction="0.6" solref="0.004 0.6"/>
            <geom name="{p}BeaterHeadLook" type="mesh" mesh="beater_head" pos="{head_x} 0 0"
                  material="beater_head" contype="0" conaffinity="0"/>
            <site name="{p}BeaterHead" pos="{head_x} 0 0" size="0.002"/>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>"""


def _clutter_xml(items: list[ClutterItem]) -> str:
    lines = []
    for i, c in enumerate(items):
        q = _quat(rot_z(c.yaw))
        rgba = _v(c.rgba)
        if c.kind == "book":
            lines.append(f'<geom name="clutter{i}" type="box" size="{_v(c.size)}" pos="{_v(c.pos)}" quat="{q}" '
                         f'material="print{c.texture}"/>')
        elif c.kind == "mug":
            lines.append(f'<geom name="clutter{i}" type="cylinder" size="{c.size[0]} {c.size[2]}" '
                         f'pos="{_v(c.pos)}" rgba="{rgba}"/>')
        elif c.kind == "ball":
            lines.append(f'<geom name="clutter{i}" type="sphere" size="{c.size[0]}" pos="{_v(c.pos)}" '
                         f'rgba="{rgba}"/>')
        elif c.kind == "pencil":
            lines.append(f'<geom name="clutter{i}" type="capsule" size="{c.size[1]} {c.size[0]}" '
                         f'pos="{_v(c.pos)}" quat="{_quat(rot_z(c.yaw) @ rot_x(math.pi / 2))}" rgba="{rgba}"/>')
        else:  # block
            lines.append(f'<geom name="clutter{i}" type="box" size="{_v(c.size)}" pos="{_v(c.pos)}" quat="{q}" '
                         f'rgba="{rgba}"/>')
    return "\n".join(lines)


def board_size() -> tuple[float, float]:
    """Outer size (x, y) of the calibration board, metres."""
    cols, rows = BOARD_INNER_CORNERS
    return ((cols + 1) * BOARD_SQUARE + 2 * BOARD_BORDER, (rows + 1) * BOARD_SQUARE + 2 * BOARD_BORDER)


def _checkerboard_xml() -> str:
    # A printed board on stiff card; its frame's origin is the board's centre, z out of the printed face.
    w, h = board_size()
    return (f'<body name="checkerboard" mocap="true" pos="{_v(BOARD_PARKED)}">'
            f'<geom name="checkerboard" type="box" size="{w / 2:.4f} {h / 2:.4f} 0.001" pos="0 0 -0.001" '
            f'material="checkerboard" contype="0" conaffinity="0"/></body>')


def _actuators_xml(body: bx.BodyBuild) -> str:
    lines = ["<actuator>"]
    for name in nm.JOINTS:
        joint = name[1:] if name[1:] in nm.ARM_JOINTS else name
        kp = bx.servo_gain(body, joint, KP[joint])
        lines.append(f'<position name="{name}" joint="{name}" kp="{kp}" dampratio="{DAMPING_RATIO}" '
                     f'ctrlrange="{nm.JOINTS[name].lower - 0.2} {nm.JOINTS[name].upper + 0.2}"'
                     f'{bx.torque_limit_xml(body, joint)}/>')
    lines.append("</actuator>")
    return "\n".join(lines)


def _contact_xml() -> str:
    # The two beaters may cross without colliding with each other (the arms never cross in play).
    return """<contact>
  <exclude body1="LBeater" body2="RBeater"/>
</contact>"""


CLUTTER_KINDS = ("book", "mug", "ball", "pencil", "block")


HANDS_CLEAR_Y = 0.40
"""Clutter centres stay this far to the side while they are near the robot: the hands and the beaters'
handles reach about 0.29 m sideways over the outer bars, a beater held off in the hand reaches further,
and a clutter object is up to 0.06 m across its centre."""


def make_clutter(count: int, seed: int, instrument: Instrument, height_offset: float) -> list[ClutterItem]:
    """Objects on the table around (never on) the instrument and out of the arms' way."""
    rng = np.random.default_rng(seed)
    top = table_top(instrument, height_offset)
    items: list[ClutterItem] = []
    clear_x = ACCEPTED.x_max + instrument.extent_y + 0.06
    clear_y = max(instrument.extent_x[1] + 0.08, HANDS_CLEAR_Y)
    tries = 0
    while len(items) < count and tries < 200 * (count + 1):
        tries += 1
        x = rng.uniform(0.0, TABLE_NEAR_EDGE + TABLE_SIZE[0] - 0.05)
        y = rng.uniform(-TABLE_SIZE[1] / 2 + 0.05, TABLE_SIZE[1] / 2 - 0.05)
        if x < clear_x and abs(y) < clear_y:
            continue
        if any(math.hypot(x - c.pos[0], y - c.pos[1]) < 0.09 for c in items):
            continue
        kind = CLUTTER_KINDS[int(rng.integers(len(CLUTTER_KINDS)))]
        r, g, b = (float(v) for v in rng.uniform(0.1, 0.95, 3))
        rgba = (r, g, b, 1.0)
        yaw = float(rng.uniform(-math.pi, math.pi))
        if kind == "book":
            size = (float(rng.uniform(0.06, 0.1)), float(rng.uniform(0.04, 0.07)), float(rng.uniform(0.008, 0.02)))
        elif kind == "mug":
            r = float(rng.uniform(0.03, 0.04))
            size = (r, r, float(rng.uniform(0.035, 0.05)))
        elif kind == "ball":
            r = float(rng.uniform(0.025, 0.045))
            size = (r, r, r)
        elif kind == "pencil":
            size = (float(rng.uniform(0.06, 0.08)), 0.004, 0.004)
        else:
            s = float(rng.uniform(0.015, 0.03))
            size = (s, s, s)
        z = top + size[2] if kind != "pencil" else top + size[1]
        items.append(ClutterItem(kind, (float(x), float(y), float(z)), size, yaw, rgba, int(rng.integers(4))))
    return items
