"""The simulated world: MuJoCo physics, the bottom camera, motors, beaters and hits.

This object knows the truth (instrument pose, true joint angles, which bar was hit). Perception and control
never read it: they see the world only through SimRobot, which implements the same Robot protocol as a real
NAO. Tests, benchmarks and the simulated visitor use the ground-truth methods here.
"""

from __future__ import annotations

import copy
import heapq
import math
import weakref
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply, instrument_pose, inverse, quaternion_wxyz, rot_x, transform
from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.kinematics.trajectory import Trajectory
from nao_guide.core.nao_model import READY_POSE, mirrored_pose
from nao_guide.core.placement import ACCEPTED
from nao_guide.robot.sim import scene
from nao_guide.robot.sim.body_dynamics import BodyDynamics
from nao_guide.robot.sim.body_xml import draw_body
from nao_guide.robot.sim.camera_effects import CameraEffectsPipeline
from nao_guide.robot.sim.hits import HitDetector, HitEvent
from nao_guide.robot.sim.motors import Motors
from nao_guide.robot.sim.object_motion import ObjectMotion
from nao_guide.robot.sim.offscreen import OffscreenRenderer
from nao_guide.robot.sim.scenario import Grip, LightSetup, Scenario, default_scenario, resolve_lighting

SPOT, DIRECTIONAL = mujoco.mjtLightType.mjLIGHT_SPOT, mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
VISITOR_DROP_X = (0.26, 0.36)
VISITOR_DROP_Y = 0.12
VISITOR_DROP_YAW = math.radians(25.0)
"""Where a visitor first puts the instrument down ("placed by the visitor"): on the table in front of the
robot, roughly facing it, but not where it can play; the guide then talks them into place."""


def initial_instrument_pose(scenario: Scenario) -> np.ndarray:
    """T_torso_instrument at the start: the scenario's pose, or a seeded drop-off for a visitor to fix."""
    p = scenario.instrument
    z = ACCEPTED.nominal_height + p.height
    if p.mode == "visitor":
        rng = np.random.default_rng([scenario.seed, 23])
        return instrument_pose(float(rng.uniform(*VISITOR_DROP_X)), float(rng.uniform(-1, 1) * VISITOR_DROP_Y),
                               z, float(rng.uniform(-1, 1) * VISITOR_DROP_YAW))
    return instrument_pose(p.x, p.y, z, math.radians(p.yaw_deg))


ENDED_MOVES_KEPT = 64
"""The latest moves' ends kept for the robot to learn its latency from (older ones say nothing new)."""


@dataclass
class _ActiveMove:
    trajectory: Trajectory
    start_time: float
    """When the motors start following it: sent + the command latency."""
    indices: np.ndarray
    sent: float


@dataclass
class Performance:
    """What the simulated room heard and saw happen, for tests and benchmarks."""

    speech: list[tuple[float, str]] = field(default_factory=list)


_WORLDS: weakref.WeakSet[Simulation] = weakref.WeakSet()
"""Every world not yet freed (a long run checks that visits do not leave theirs behind)."""


def live_worlds() -> int:
    """How many worlds (MuJoCo models, data and renderers) are still alive in this process."""
    return len(_WORLDS)


class Simulation:
    """A NAO at a table with a metallophone, built from a scenario."""

    def __init__(self, scenario: Scenario | None = None, instrument: Instrument | None = None) -> None:
        _WORLDS.add(self)
        self.scenario = scenario or default_scenario()
        if instrument is None:
            instrument = load_instrument(self.scenario.instrument.file)
        self.instrument = instrument
        sc = self.scenario
        grips = {nm.Side.LEFT: sc.beaters.left, nm.Side.RIGHT: sc.beaters.right}
        clutter_seed = sc.scene.seed if sc.scene.seed is not None else sc.seed
        clutter = scene.make_clutter(sc.scene.count, clutter_seed, instrument, sc.instrument.height)
        self.body = draw_body(sc.robot.body, sc.seed)
        """This robot's body as built: its tolerances, lean and camera mount (ground truth)."""
        xml, assets = scene.build_mjcf(instrument, grips, sc.instrument.height, clutter, sc.seed, self.body,
                                       lighting=sc.lighting, contacts=sc.contacts)
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        m = self.model
        self._joint_names = tuple(nm.JOINTS)
        self._qpos_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in self._joint_names])
        self._dof_adr = np.array([m.jnt_dofadr[m.joint(n).id] for n in self._joint_names])
        self._act = np.array([m.actuator(n).id for n in self._joint_names])
        self._kp = m.actuator_gainprm[self._act, 0].copy()
        self._bias = m.actuator_biasprm[self._act, :3].copy()
        self._instrument_mocap = m.body_mocapid[m.body("instrument").id]
        self._head_site = {s: m.site(s.prefix + "BeaterHead").id for s in nm.SIDES}
        self._camera_id = m.camera("bottom").id
        self.motors = Motors(sc.robot, sc.seed)
        self.commanded = np.zeros(len(self._joint_names))
        """What the robot has commanded (encoder-frame angles) for every joint."""
        self._moves: list[_ActiveMove] = []
        self._dcm_cycle = sc.robot.body.dcm_cycle
        self._dcm_tick = -1
        self._latency = sc.robot.body.command_latency
        self._stiffness = np.ones(len(self._joint_names))
        self.hits = HitDetector(m, instrument)
        self.performance = Performance()
        self._held: dict[nm.Side, bool] = dict.fromkeys(nm.SIDES, True)
        self._hand_closed: dict[nm.Side, bool] = dict.fromkeys(nm.SIDES, True)
        self._beater_geoms = {s: [m.geom(s.prefix + g).id
                                  for g in ("BeaterStick", "BeaterHead", "BeaterHeadLook", "GripMark")]
                              for s in nm.SIDES}
        self._beater_style = {g: (int(m.geom_matid[g]), float(m.geom_rgba[g, 3]), m.geom_contype[g],
                                  m.geom_conaffinity[g])
                              for gs in self._beater_geoms.values() for g in gs}
        self._head_touch_pending = False
        self._alarms: list[tuple[float, int, Callable[[], None]]] = []
        self._alarm_count = 0
        self.ended_moves: deque[tuple[float, float]] = deque(maxlen=ENDED_MOVES_KEPT)
        """Moves that ran to their end: (sent + duration, when they ended), what a NAOqi future tells; the
        robot takes them (SimRobot.command_latency). A move taken over by a newer one is not among them."""
        self._renderer: OffscreenRenderer | None = None
        self._scene_option = mujoco.MjvOption()
        self._scene_option.geomgroup[scene.HEAD_GROUP] = 0  # the camera does not see its own head
        self._effects = CameraEffectsPipeline(sc.camera, sc.seed, self.model)
        self.object_motion = ObjectMotion(m, self._camera_id, list(self._head_site.values()),
                                           float(self._effects.K[0, 0]))
        self.apply_lighting(resolve_lighting(sc.lighting))
        self.place_instrument(initial_instrument_pose(sc))
        for side in nm.SIDES:
            self._set_beater_present(side, sc.beaters.in_hands)
            self._hand_closed[side] = sc.beaters.in_hands
        ready = mirrored_pose(READY_POSE)
        self.set_true_joint_angles(list(ready), np.array(list(ready.values())))
        self.hits.reset()
        self.dynamics: BodyDynamics | None = None
        """Warming motors and creeping grips, when the scenario has them."""
        if sc.robot.body.warm_stiffness_loss > 0.0 or sc.robot.body.grip_creep_deg > 0.0:
            points = {s: np.array(self.body.arms[s].grip) for s in nm.SIDES}
            self.dynamics = BodyDynamics(sc.robot.body, m, self.data, self._act, self._joint_names, self.hits,
                                         points, sc.seed)

    # --- time ---------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, n: int = 1) -> None:
        """Advance the physics by n steps, driving the actuators along the active moves."""
        d, m = self.data, self.model
        for _ in range(n):
            if self._dcm_due():
                self._update_targets()
                d.ctrl[self._act] = self.motors.true_target(self.commanded)
            mujoco.mj_step(m, d)
            if d.ncon:
                self.hits.observe(d)
            else:
                self.hits.idle(d.time)
            if self.dynamics is not None and self.dynamics.after_step():
                self._apply_gains(np.arange(len(self._joint_names)))

    def _dcm_due(self) -> bool:
        """Whether the motors take a new command now: every step, or on the DCM cycle's boundaries."""
        if not self._dcm_cycle:
            return True
        tick = math.floor(self.data.time / self._dcm_cycle + 1e-6)
        if tick == self._dcm_tick:
            return False
        self._dcm_tick = tick
        return True

    def advance_to(self, t: float) -> None:
        """Run the world until time t (no-op if it has passed), stopping at every alarm due on the way."""
        while self._alarms and self._alarms[0][0] <= t:
            due, _, call = heapq.heappop(self._alarms)
            self._run_to(due)
            call()
        self._run_to(t)

    def _run_to(self, t: float) -> None:
        steps = math.ceil((t - self.time) / self.dt - 1e-9)
        if steps > 0:
            self.step(steps)

    def at(self, t: float, call: Callable[[], None]) -> None:
        """Call `call` when the world reaches time t (at once if it has): a camera's exposure, or a
        benchmark's push of the instrument at a moment of its choosing."""
        if t <= self.time:
            call()
            return
        self._alarm_count += 1
        heapq.heappush(self._alarms, (t, self._alarm_count, call))

    def advance(self, duration: float) -> None:
        self.advance_to(self.time + duration)

    # --- commands (encoder frame, as a robot gives them) -------------------------------------------
    def start_trajectory(self, trajectory: Trajectory) -> None:
        """Begin following a trajectory now; joints of earlier moves that it names are taken over."""
        idx = self.motors.indices(trajectory.names)
        for mv in self._moves:
            keep = ~np.isin(mv.indices, idx)
            if not keep.all():
                mv.indices = mv.indices[keep]
        self._moves = [mv for mv in self._moves if len(mv.indices)]
        self.motors.start_move(trajectory.names, trajectory.angles)
        self._moves.append(_ActiveMove(trajectory, self.time + self._latency, idx, self.time))

    def _update_targets(self) -> None:
        if not self._moves:
            return
        t = self.time
        done = []
        for mv in self._moves:
            local = t - mv.start_time
            q = mv.trajectory.sample(local)
            names = mv.trajectory.names
            own = self.motors.indices(names)
            sel = np.isin(own, mv.indices)
            self.commanded[own[sel]] = q[sel]
            if local >= mv.trajectory.duration:
                done.append(mv)
                self.ended_moves.append((mv.sent + mv.trajectory.duration, t))
        self._moves = [mv for mv in self._moves if mv not in done]

    def hold(self) -> None:
        """Stop every move where it is now (the stop key)."""
        self._update_targets()
        self._moves.clear()

    @property
    def moving(self) -> bool:
        return bool(self._moves)

    def set_stiffness(self, names: list[str] | tuple[str, ...], value: float) -> None:
        """Scale the position servos of some joints (0: limp, the gears' friction still holds the arm)."""
        idx = self.motors.indices(names)
        self._stiffness[idx] = min(max(float(value), 0.0), 1.0)
        self._apply_gains(idx)

    def _apply_gains(self, idx: np.ndarray) -> None:
        """Servo gains of some joints: their stiffness setting, times how much a warm motor has left."""
        value = self._stiffness[idx]
        warm = self.dynamics.warm if self.dynamics is not None else None
        if warm is not None:
            value = value * warm[idx]
        act = self._act[idx]
        self.model.actuator_gainprm[act, 0] = self._kp[idx] * value
        self.model.actuator_biasprm[act, 1] = self._bias[idx, 1] * value
        self.model.actuator_biasprm[act, 2] = self._bias[idx, 2] * np.maximum(value, 0.3)

    def encoder_angles(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        idx = self.motors.indices(names)
        true_all = self.data.qpos[self._qpos_adr]
        return self.motors.encoder(true_all)[idx]

    # --- hands and beaters ---------------------------------------------------------------------------
    def set_hand(self, side: nm.Side, closed: bool) -> None:
        if self._hand_closed[side] and not closed and self._held[side]:
            self._set_beater_present(side, False)  # opening the hand lets the beater go
        self._hand_closed[side] = closed

    def hand_closed(self, side: nm.Side) -> bool:
        return self._hand_closed[side]

    def hand_over_beater(self, side: nm.Side, grip: Grip | None = None) -> None:
        """A person puts a beater into the (open) hand with this grip; the robot must then close it."""
        if grip is not None:
            pos, R = scene.beater_frame(side, grip, self.body.arms[side].grip)
            if self.dynamics is not None:
                self.dynamics.regripped(side)
            b = self.model.body(side.prefix + "Beater").id
            self.model.body_pos[b] = pos
            self.model.body_quat[b] = quaternion_wxyz(R)
        self._set_beater_present(side, True)
        mujoco.mj_forward(self.model, self.data)

    def take_beater(self, side: nm.Side) -> None:
        self._set_beater_present(side, False)

    def beater_held(self, side: nm.Side) -> bool:
        return self._held[side]

    def _set_beater_present(self, side: nm.Side, present: bool) -> None:
        m = self.model
        for g in self._beater_geoms[side]:
            mat, alpha, ct, ca = self._beater_style[g]
            m.geom_matid[g] = mat if present else -1
            m.geom_rgba[g, 3] = alpha if present else 0.0
            m.geom_contype[g] = ct if present else 0
            m.geom_conaffinity[g] = ca if present else 0
        self._held[side] = present

    # --- the head button and speech ---------------------------------------------------------------
    def touch_head(self) -> None:
        self._head_touch_pending = True

    def take_head_touch(self) -> bool:
        touched, self._head_touch_pending = self._head_touch_pending, False
        return touched

    # --- ground truth (tests, benchmarks and the simulated visitor only) ------------------------------
    def true_joint_angles(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        return self.data.qpos[self._qpos_adr[self.motors.indices(names)]].copy()

    def true_joint_velocities(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """rad/s, as the joints really turn (the encoders' differences lag and are quantised)."""
        return self.data.qvel[self._dof_adr[self.motors.indices(names)]].copy()

    def set_true_joint_angles(self, names: list[str] | tuple[str, ...], angles: np.ndarray) -> None:
        """Teleport joints (and hold them there): for setting up a test, never for control."""
        idx = self.motors.indices(names)
        self.data.qpos[self._qpos_adr[idx]] = angles
        self.data.qvel[self._dof_adr[idx]] = 0.0
        self.commanded[idx] = np.asarray(angles) - self.motors.hidden_error()[idx]
        self.motors.place(idx, self.commanded)
        self._moves = [mv for mv in self._moves if not np.isin(mv.indices, idx).any()]
        mujoco.mj_forward(self.model, self.data)

    def true_beater_head(self, side: nm.Side) -> np.ndarray:
        """Centre of the beater's head in the (true) torso frame."""
        return apply(self._world_to_torso(), self.data.site_xpos[self._head_site[side]])

    def true_instrument_pose(self) -> np.ndarray:
        """T_torso_instrument: the instrument in the true torso frame (a leaning torso sees a table that is
        not level and nearer or farther; this is what a perfect perception of the robot would report)."""
        return self._world_to_torso() @ self.instrument_on_table()

    def instrument_on_table(self) -> np.ndarray:
        """T_world_instrument: where the instrument stands on the table, level, in the world frame (where
        the torso would stand welded: scene.py). Where a person puts it; what `place_instrument` takes."""
        k = self._instrument_mocap
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, self.data.mocap_quat[k])
        return transform(R.reshape(3, 3), self.data.mocap_pos[k].copy())

    def place_instrument(self, T_world_instrument: np.ndarray) -> None:
        """Move the instrument (a person placing it) to this pose on the table, in the world frame
        (`instrument_on_table`); its frame must stay level on the table."""
        k = self._instrument_mocap
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(T_world_instrument[:3, :3]).reshape(-1))
        self.data.mocap_pos[k] = T_world_instrument[:3, 3]
        self.data.mocap_quat[k] = q
        mujoco.mj_forward(self.model, self.data)

    def show_checkerboard(self, T_torso_board: np.ndarray | None) -> None:
        """Hold the calibration checkerboard up at this pose (its centre, z out of the printed face), or
        put it away with None. Its pattern: scene.BOARD_INNER_CORNERS, squares of scene.BOARD_SQUARE."""
        k = self.model.body_mocapid[self.model.body("checkerboard").id]
        if T_torso_board is None:
            self.data.mocap_pos[k] = scene.BOARD_PARKED
        else:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, np.ascontiguousarray(T_torso_board[:3, :3]).reshape(-1))
            self.data.mocap_pos[k] = T_torso_board[:3, 3]
            self.data.mocap_quat[k] = q
        mujoco.mj_forward(self.model, self.data)

    def true_torso_pose(self) -> np.ndarray:
        """T_world_torso: where the torso really is (the world frame is where it would stand welded)."""
        b = self.model.body("torso").id
        return transform(self.data.xmat[b].reshape(3, 3).copy(), self.data.xpos[b].copy())

    def _world_to_torso(self) -> np.ndarray:
        return inverse(self.true_torso_pose())

    def true_camera_pose(self) -> np.ndarray:
        """T_torso_camera of the optical frame (x right, y down, z forward) in the true torso frame, from the
        simulation."""
        c = self._camera_id
        R_mj = self.data.cam_xmat[c].reshape(3, 3)
        return self._world_to_torso() @ transform(R_mj @ rot_x(math.pi), self.data.cam_xpos[c].copy())

    def camera_fov(self) -> tuple[float, float]:
        """(horizontal, vertical) field of view of the simulated camera, radians."""
        fx, fy = self.model.cam_intrinsic[self._camera_id][:2] / self.model.cam_sensorsize[self._camera_id]
        res = self.model.cam_resolution[self._camera_id]
        return 2 * math.atan(0.5 / fx), 2 * math.atan(0.5 / fy) if res[1] else 0.0

    # --- lighting and camera -------------------------------------------------------------------------
    def settle_camera(self) -> None:
        """Benchmarks: the camera has streamed this scene long enough for its exposure loops to settle (a room's
        light does not jump from one preset to the next while the robot watches)."""
        self._effects.settle()

    def apply_lighting(self, setup: LightSetup) -> None:
        m = self.model
        m.vis.headlight.ambient[:] = setup.ambient
        for i in range(scene.N_LIGHTS):
            if i < len(setup.lights):
                light = setup.lights[i]
                m.light_dir[i] = light.direction
                m.light_diffuse[i] = light.diffuse
                m.light_specular[i] = light.specular
                m.light_castshadow[i] = light.castshadow
                m.light_type[i] = SPOT if light.spot else DIRECTIONAL
                m.light_pos[i] = light.position
                m.light_attenuation[i] = light.attenuation
                m.light_cutoff[i] = light.cutoff_deg
                m.light_exponent[i] = light.exponent
                m.light_active[i] = 1
            else:
                m.light_diffuse[i] = 0.0
                m.light_specular[i] = 0.0
                m.light_active[i] = 0
        self.lighting = setup

    def snapshot(self) -> mujoco.MjData:
        """A copy of the world's state now: render it on another thread while the physics runs on."""
        return copy.copy(self.data)

    def render_clean(self, state: mujoco.MjData | None = None) -> np.ndarray:
        """The bottom camera's image before sensor effects, RGB uint8 (of `state`, a `snapshot()`, if given)."""
        return self._offscreen().render(self.data if state is None else state, self._camera_id,
                                        self._scene_option)

    def _offscreen(self) -> OffscreenRenderer:
        if self._renderer is None:
            self._renderer = OffscreenRenderer(self.model, nm.IMAGE_HEIGHT, nm.IMAGE_WIDTH)
        return self._renderer

    def render_camera(self, state: mujoco.MjData | None = None) -> np.ndarray:
        """What the bottom camera delivers: BGR uint8 with noise, blur, exposure and lens distortion; a beater
        swinging during the exposure is smeared along its path (robot/sim/object_motion.py)."""
        now = self.data if state is None else state
        rgb = self.render_clean(now)
        exposure = self._effects.exposure_s()
        if exposure > 0.0:
            earlier = self.object_motion.earlier_states(now, exposure)
            if earlier:
                acc = rgb.astype(np.float32)
                for past in earlier:
                    acc += self.render_clean(past)
                rgb = (acc * np.float32(1.0 / (len(earlier) + 1)) + np.float32(0.5)).astype(np.uint8)
        return self._effects.apply(rgb, now)

    def render_view(self, lookat: tuple[float, float, float] = (0.18, 0.0, 0.0), distance: float = 0.9,
                    azimuth: float = 200.0, elevation: float = -35.0) -> np.ndarray:
        """An onlooker's view of the scene (RGB), for people and documentation, never for perception."""
        cam = mujoco.MjvCamera()
        cam.lookat[:] = lookat
        cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
        everything = mujoco.MjvOption()
        everything.geomgroup[:] = 1
        return self._offscreen().render(self.data, cam, everything)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["HitEvent", "Simulation", "live_worlds", "mirrored_pose"]
