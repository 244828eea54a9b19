"""What the servo learns of an arm: joint offsets and where the head sits in the hand, fitted to every look.

Per arm, `ArmEstimate`: an offset for each of the five joints (calibration the encoders do not show) and
where the beater head really sits in the hand (a 3-D offset in the hand frame: a beater gripped too far
out, turned or tilted). The head of the real arm commanded with `q` is then at
`pose(q + joint_offsets).head + R_hand(q + joint_offsets) @ head_offset`.

`fit` is Gauss-Newton on all observations so far, in image space: residuals `s_seen - s(theta)` whitened by
their covariance (pixel noise plus the motors' unrepeatability seen through the camera), with Jacobian
`L(X) R_camera^T dh/dtheta`, where `L` is the ball's image Jacobian (camera model) and `dh/dtheta` comes
from our kinematics; a prior keeps the offsets plausible where the views do not pin them down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nao_guide.core.frames import apply, inverse
from nao_guide.core.kinematics import Correction, arm_model
from nao_guide.core.nao_model import Side
from nao_guide.core.servo.config import DEFAULT_SERVO, ServoConfig, ServoPhase
from nao_guide.core.vision.beater import HeadSighting, feature_jacobian, sphere_features
from nao_guide.core.vision.calibration import Calibration

N_JOINTS = 5
"""Joints of an arm, each with its calibration offset: the first entries of an estimate's theta (rad)."""
N_HEAD = 3
"""Then the head's offset in the hand frame (m)."""
N_PARAMS = N_JOINTS + N_HEAD
"""Five joint offsets (rad), then the head's offset in the hand frame (m)."""
JACOBIAN_STEP = 1e-6
"""Finite-difference step of the head's Jacobians (rad for joints and offsets, m for the head's offset)."""
FIT_CONVERGED = 1e-7
"""Gauss-Newton stops once no parameter moves more than this in a step."""
MM_PER_M = 1000.0


def hand_rotation(forearm: np.ndarray, stick: np.ndarray) -> np.ndarray:
    """Rotation of the hand frame in the torso frame: x along the forearm, y along the stick (as held),
    z completing them. (Written out: it runs for every point of every predicted move, where np.cross and
    np.linalg.norm cost more than the kinematics.)"""
    fx, fy, fz = (float(v) for v in forearm)
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    x0, x1, x2 = fx / n, fy / n, fz / n
    sx, sy, sz = (float(v) for v in stick)
    d = sx * x0 + sy * x1 + sz * x2
    y0, y1, y2 = sx - d * x0, sy - d * x1, sz - d * x2
    n = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    y0, y1, y2 = y0 / n, y1 / n, y2 / n
    return np.array([[x0, y0, x1 * y2 - x2 * y1],
                     [x1, y1, x2 * y0 - x0 * y2],
                     [x2, y2, x0 * y1 - x1 * y0]])


@dataclass(frozen=True)
class Observation:
    """One look at one head: the angles the arm held (as its encoders read them), the camera pose and the
    features seen."""

    q: np.ndarray
    T_torso_camera: np.ndarray
    features: np.ndarray
    bar: int
    phase: ServoPhase
    noise_scale: float = 1.0
    """The sighting's own precision relative to a head seen whole (HeadSighting.noise_scale)."""
    carried: int = 0
    """Servos this look has been carried through since it was taken (0: taken in this one). An older look
    counts for less (ServoConfig.carried_inflation): the beater may have crept in the hand since."""


@dataclass(frozen=True)
class ArmEstimate:
    """Joint offsets and the head's offset in the hand, with their covariance and the looks behind them."""

    side: Side
    theta: np.ndarray = field(default_factory=lambda: np.zeros(N_PARAMS))
    covariance: np.ndarray | None = None
    observations: tuple[Observation, ...] = ()

    @property
    def joint_offsets(self) -> np.ndarray:
        return self.theta[:N_JOINTS]

    @property
    def head_offset(self) -> np.ndarray:
        """Where the head is in the hand frame relative to a beater held right (m: x along the forearm,
        y along the stick, outward from the hand)."""
        return self.theta[N_JOINTS:]

    def head(self, q: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Where the real head is (torso frame) for the command `q`."""
        t = self.theta if theta is None else theta
        pose = arm_model(self.side).pose(np.asarray(q, float) + t[:N_JOINTS])
        return pose.head + hand_rotation(pose.forearm, pose.stick) @ t[N_JOINTS:]

    def correction(self, q: np.ndarray, lower_by: float = 0.0) -> Correction:
        """The `Correction` IK and the strike apply near the posture `q`: the joint offsets, and the head's
        offset turned into the torso frame there (minus `lower_by` metres of height: see PlayConfig)."""
        model_q = np.asarray(q, float) + self.joint_offsets
        pose = arm_model(self.side).pose(model_q)
        offset = hand_rotation(pose.forearm, pose.stick) @ self.head_offset
        return Correction(self.joint_offsets.copy(), offset + np.array([0.0, 0.0, lower_by]))

    def describe(self) -> str:
        d = self.head_offset * MM_PER_M
        j = np.degrees(self.joint_offsets)
        return (f"{self.side.value}: head {d[1]:+.1f} mm along the stick, {d[0]:+.1f} mm along the forearm, "
                f"{d[2]:+.1f} mm across; joints {', '.join(f'{v:+.1f}' for v in j)} degrees")


def feature_model(estimate: ArmEstimate, obs: Observation, theta: np.ndarray, calibration: Calibration
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Predicted features and their Jacobian (u, v, rho: 3 x N_PARAMS) for one observation."""
    T_cam_torso = inverse(obs.T_torso_camera)
    head = estimate.head(obs.q, theta)
    p = apply(T_cam_torso, head)
    s = sphere_features(p, calibration)
    L = feature_jacobian(p, calibration) @ T_cam_torso[:3, :3]
    J = np.empty((len(head), N_PARAMS))
    for i in range(N_PARAMS):
        t = theta.copy()
        t[i] += JACOBIAN_STEP
        J[:, i] = (estimate.head(obs.q, t) - head) / JACOBIAN_STEP
    return s, L @ J


def whitener(obs: Observation, estimate: ArmEstimate, theta: np.ndarray, calibration: Calibration,
             config: ServoConfig) -> np.ndarray:
    """Inverse Cholesky factor of a look's feature covariance: image noise plus the motors' scatter."""
    T_cam_torso = inverse(obs.T_torso_camera)
    p = apply(T_cam_torso, estimate.head(obs.q, theta))
    L = feature_jacobian(p, calibration) @ T_cam_torso[:3, :3]
    k = obs.noise_scale ** 2
    turn = (0.5 * (calibration.fx + calibration.fy) * config.camera_sigma) ** 2
    cov = config.motor_sigma ** 2 * (L @ L.T) + np.diag([turn, turn, 0.0]) + k * np.diag(
        [config.pixel_sigma ** 2, config.pixel_sigma ** 2, config.rho_sigma ** 2])
    cov *= config.carried_inflation ** obs.carried
    return np.linalg.inv(np.linalg.cholesky(cov))


def carried_over(estimate: ArmEstimate, config: ServoConfig = DEFAULT_SERVO) -> ArmEstimate:
    """The estimate as a new servo starts from it: its looks kept, each counted one servo older (those
    older than `max_carried` dropped), so what the session has seen still pins the offsets down."""
    kept = tuple(replace(o, carried=o.carried + 1) for o in estimate.observations
                 if o.carried < config.max_carried)
    return replace(estimate, observations=kept)


def fit(estimate: ArmEstimate, calibration: Calibration, config: ServoConfig = DEFAULT_SERVO) -> ArmEstimate:
    """The most probable offsets given every look (Gauss-Newton on whitened image residuals, with the prior)."""
    prior = np.concatenate([np.full(N_JOINTS, config.joint_prior), np.full(N_HEAD, config.head_prior)])
    theta = estimate.theta.copy()
    H = np.diag(1.0 / prior ** 2)
    for _ in range(config.gauss_newton_steps):
        rows = [np.diag(1.0 / prior)]
        residuals = [-theta / prior]
        for obs in estimate.observations:
            s, J = feature_model(estimate, obs, theta, calibration)
            W = whitener(obs, estimate, theta, calibration, config)
            rows.append(W @ J)
            residuals.append(W @ (obs.features - s))
        A = np.vstack(rows)
        b = np.concatenate(residuals)
        step = np.linalg.lstsq(A, b, rcond=None)[0]
        theta = theta + step
        H = A.T @ A
        if float(np.max(np.abs(step))) < FIT_CONVERGED:
            break
    return replace(estimate, theta=theta, covariance=np.linalg.inv(H))


def plausible(estimate: ArmEstimate, obs: Observation, calibration: Calibration,
              config: ServoConfig = DEFAULT_SERVO) -> bool:
    """Is a sighting consistent with the estimate so far (within `gate` standard deviations)? Always
    true for an arm not seen yet (the prior is broad)."""
    if not estimate.observations or estimate.covariance is None:
        return True
    s, J = feature_model(estimate, obs, estimate.theta, calibration)
    W = whitener(obs, estimate, estimate.theta, calibration, config)
    noise = np.linalg.inv(W.T @ W)
    cov = noise + J @ estimate.covariance @ J.T
    r = obs.features - s
    return float(r @ np.linalg.solve(cov, r)) <= config.gate ** 2


def slipped(estimate: ArmEstimate, q: np.ndarray, sighting: HeadSighting, config: ServoConfig = DEFAULT_SERVO
            ) -> float | None:
    """How far (m) a head seen while hovering at command `q` is from where the estimate puts it, if more
    than `slip_distance` (the beater moved in the hand); None if it is where expected."""
    if not sighting.found or sighting.position_torso is None:
        return None
    distance = float(np.linalg.norm(sighting.position_torso - estimate.head(q)))
    return distance if distance > config.slip_distance else None
