"""Ground-truth aiming: a TEST HELPER that reads the simulation's truth to put a beater head exactly where
asked. Perception and control never use this (they have core.kinematics and visual servoing); tests,
`nao-guide sim strike` and benchmarks use it as the reference "perfect robot".
"""

from __future__ import annotations

import mujoco
import numpy as np

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply, inverse
from nao_guide.robot.sim.world import Simulation

ITERATIONS = 200
POLISH = 40
"""Last iterations that only reach, so the level wish never costs accuracy."""
DAMPING = 1e-3
TOLERANCE = 1e-5
FIRST_MOVE_S = 1.0
CORRECTION_S = 0.3
"""strike_bar's move to the bar, and each move that corrects it, s."""
HOVER_ATTEMPTS = 5
HOVER_TOLERANCE = 0.5e-3
"""strike_bar moves the aim until the true head hovers within this of the hover point (m), at most
HOVER_ATTEMPTS moves."""
LEVEL_WEIGHT = 0.3
"""Weight of the wish that the stick and the forearm stay level (so a WristYaw flick strikes down)."""
SEEDS = (
    (1.38, 0.36, -2.0, -1.2, 1.37),
    (1.0, 0.2, -1.5, -1.0, 1.0),
    (1.2, 0.6, -2.0, -0.8, 1.5),
    (0.8, 0.0, -1.0, -1.4, 0.5),
)
"""Left-arm starting guesses (the right arm mirrors them)."""


def _mirror(q: tuple[float, ...], side: nm.Side) -> np.ndarray:
    s = side.sign
    return np.array([q[0], s * q[1], s * q[2], s * q[3], s * q[4]])


def aim(sim: Simulation, side: nm.Side, target: np.ndarray) -> np.ndarray:
    """True joint angles that put `side`'s beater head at `target` (true torso frame), stick level (with the
    table: MuJoCo's world is level)."""
    target = apply(sim.true_torso_pose(), target)
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = sim.data.qpos
    d.mocap_pos[:] = sim.data.mocap_pos
    d.mocap_quat[:] = sim.data.mocap_quat
    names = nm.arm_joint_names(side)
    qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
    dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in names])
    lo = np.array([nm.JOINTS[n].lower for n in names])
    hi = np.array([nm.JOINTS[n].upper for n in names])
    site = m.site(side.prefix + "BeaterHead").id
    beater = m.body(side.prefix + "Beater").id
    wrist = m.body(side.prefix + "Wrist").id
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    best: tuple[float, np.ndarray] | None = None
    for seed in SEEDS:
        q = np.clip(_mirror(seed, side), lo, hi)
        for it in range(ITERATIONS):
            level = LEVEL_WEIGHT if it < ITERATIONS - POLISH else 0.0
            d.qpos[qadr] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            err = target - d.site_xpos[site]
            stick = d.xmat[beater].reshape(3, 3)[:, 0]
            fore = d.xmat[wrist].reshape(3, 3)[:, 0]
            mujoco.mj_jacSite(m, d, jp, jr, site)
            Jp = jp[:, dadr]
            # d(stick_z)/dq and d(forearm_z)/dq from the angular Jacobians of their bodies.
            mujoco.mj_jacBody(m, d, None, jr, beater)
            Js = np.cross(jr[:, dadr].T, stick)[:, 2]
            mujoco.mj_jacBody(m, d, None, jr, wrist)
            Jf = np.cross(jr[:, dadr].T, fore)[:, 2]
            # Reach first; keep the stick and forearm level with what freedom is left (null space).
            Jp_pinv = Jp.T @ np.linalg.inv(Jp @ Jp.T + DAMPING * np.eye(3))
            dq = Jp_pinv @ err
            J2 = np.vstack([Js, Jf])
            e2 = -np.array([stick[2], fore[2]]) - J2 @ dq
            N = np.eye(len(q)) - Jp_pinv @ Jp
            J2N = J2 @ N
            dq = dq + level * N @ J2N.T @ np.linalg.solve(J2N @ J2N.T + DAMPING * np.eye(2), e2)
            q = np.clip(q + dq, lo, hi)
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        miss = float(np.linalg.norm(target - d.site_xpos[site]))
        if best is None or miss < best[0]:
            best = (miss, q.copy())
        if miss < TOLERANCE:
            break
    assert best is not None
    if best[0] > 1e-3:
        raise ValueError(f"the {side.value} beater cannot reach {np.round(target, 3).tolist()} "
                         f"(closest {best[0] * 1000:.1f} mm away)")
    return best[1]


def flick_direction(sim: Simulation, side: nm.Side, q: np.ndarray) -> float:
    """+1 or -1: the WristYaw direction that moves the head down from pose q (true angles)."""
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = sim.data.qpos
    names = nm.arm_joint_names(side)
    qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
    site = m.site(side.prefix + "BeaterHead").id
    zs = []
    for delta in (0.01, -0.01):
        d.qpos[qadr] = q + np.array([0, 0, 0, 0, delta])
        mujoco.mj_kinematics(m, d)
        zs.append(d.site_xpos[site][2])
    return 1.0 if zs[0] < zs[1] else -1.0


def strike_bar(sim: Simulation, side: nm.Side, bar: int, down_time: float = 0.03,
               settle: float = 0.4) -> float:
    """Move to hover above `bar` (ground truth: corrected until the true head is there), flick down and back.
    Returns the time the flick starts. Commands go through the motors, so a scenario's imprecision (backlash,
    noise of the flick) still applies to the strike itself."""
    from nao_guide.core.kinematics.trajectory import plan

    names = nm.arm_joint_names(side)
    idx = sim.motors.indices(names)
    hover = apply(sim.true_instrument_pose(), sim.instrument.hover_point(bar))
    # Commanded as if the encoders were true; the world's hidden errors (joint offsets, sag, a leaning torso)
    # put the head elsewhere, so the truth measures where it hovers and the aim is moved until it is there.
    goal = hover.copy()
    for attempt in range(HOVER_ATTEMPTS):
        q_cmd = aim(sim, side, goal)
        duration = FIRST_MOVE_S if attempt == 0 else CORRECTION_S
        sim.start_trajectory(plan(names, sim.commanded[idx], [duration], [q_cmd]))
        sim.advance(duration + settle)
        miss = hover - sim.true_beater_head(side)
        if float(np.linalg.norm(miss)) < HOVER_TOLERANCE:
            break
        goal = goal + miss
    reach = sim.instrument.hover_height - nm.BEATER_HEAD_RADIUS + sim.instrument.give
    lever = max(float(np.linalg.norm(sim.true_beater_head(side) - _wrist(sim, side))), 1e-3)
    down = q_cmd.copy()
    down[4] += flick_direction(sim, side, q_cmd) * 2.0 * np.arcsin(min(1.0, reach / lever))
    start = sim.time
    sim.start_trajectory(plan(names, q_cmd, [down_time, 2 * down_time], [down, q_cmd]))
    sim.advance(2 * down_time + settle)
    return start


def _wrist(sim: Simulation, side: nm.Side) -> np.ndarray:
    """The wrist's centre (true torso frame)."""
    return apply(inverse(sim.true_torso_pose()), sim.data.xpos[sim.model.body(side.prefix + "Wrist").id])
