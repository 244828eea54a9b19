"""How far a simulated robot's joints are from where it believes them to be: calibration offsets (an
invented table, "v5" or "v6", or random), gear backlash and per-move noise; and its body ([robot.body], body.py)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from nao_guide.core.nao_model import HEAD_JOINTS, JOINTS, SIDES, arm_joint_names
from nao_guide.robot.sim.body import Body
from nao_guide.robot.sim.ranges import Range, check_choice, check_ranges

ARM_JOINT_NAMES: tuple[str, ...] = tuple(n for side in SIDES for n in arm_joint_names(side))


PROFILES = ("none", "v5", "v6", "random", "worn")
PROFILE_OFFSETS_DEG: dict[str, dict[str, float]] = {
    # Unreported joint calibration errors (true angle = encoder angle + offset), degrees. INVENTED tables,
    # not measurements: nobody measured the joint offsets of the thesis' V5 and V6 (it reports only its
    # cameras' intrinsics), and these are not any real robot's. They are named after its two robots and
    # were scaled until the no-servo baseline landed near what the thesis saw without visual servoing (its
    # section 4.2: 50 % each way, beaters held right, code tuned on the other robot). Measured with `bench
    # play` (beaters held right, no servoing): v6 hits about 55-65 %; the v5 table was 5 % larger before
    # and hit about 20 % (its errors all add up over the left half sideways and over the right half in
    # height), now about 55 %.
    "v5": {
        "LShoulderPitch": 2.0, "LShoulderRoll": -1.15, "LElbowYaw": 1.5, "LElbowRoll": -2.3,
        "LWristYaw": 0.85,
        "RShoulderPitch": -1.7, "RShoulderRoll": 1.3, "RElbowYaw": -0.8, "RElbowRoll": 2.55,
        "RWristYaw": -1.05,
    },
    "v6": {
        "LShoulderPitch": -1.5, "LShoulderRoll": 2.2, "LElbowYaw": -2.8, "LElbowRoll": 1.0,
        "LWristYaw": -1.9,
        "RShoulderPitch": 2.6, "RShoulderRoll": -0.9, "RElbowYaw": 1.7, "RElbowRoll": -1.3,
        "RWristYaw": 2.0,
    },
}
RANDOM_OFFSET_LIMIT_DEG = 3.0
WORN_OFFSET_LIMIT_DEG = 4.0
WORN_BACKLASH_DEG = 1.2
WORN_NOISE_DEG = 0.4
WORN_HEAD_OFFSET_DEG = 1.5
"""A "worn" robot (issue 13): an old NAO whose joints have drifted from their factory zero (random offsets up
to ±4°), whose gears have play (1.2°) and whose moves scatter (0.4° a move), with its head's joints off by
up to ±1.5° (at least; [robot.body] head_offset_deg may say more). Like the random profile, seeded."""
RANDOM_OFFSET_STREAM = 0x0FF5E7
"""Mixed into the scenario seed so the random offsets do not repeat another seeded draw."""
HEAD_OFFSET_STREAM = 0x4EAD
"""The same for the head joints' offsets ([robot.body] head_offset_deg)."""
PROFILE_BACKLASH_DEG = 0.4
PROFILE_NOISE_DEG = 0.15
OFFSET_LIMIT_DEG = 10.0
IMPRECISION_RANGES: dict[str, Range] = {
    "backlash_deg": (0.0, 3.0, "degrees"),
    "noise_deg": (0.0, 2.0, "degrees"),
}


@dataclass(frozen=True)
class Imprecision:
    """How far the robot's joints are from where it believes them to be."""

    profile: str = "none"
    offsets_deg: Mapping[str, float] = field(default_factory=dict, hash=False)
    """Per-joint calibration offsets, degrees, replacing the profile's for the joints named."""
    backlash_deg: float | None = None
    """Play in the gears, degrees; None: 0 for profile "none", PROFILE_BACKLASH_DEG otherwise."""
    noise_deg: float | None = None
    """Standard deviation of each move's random error, degrees; None: like backlash_deg."""
    body: Body = field(default_factory=Body)
    """The body and motors as physical things ([robot.body]): sag, tolerances, stance, DCM cycle."""

    def __post_init__(self) -> None:
        check_choice(self, "profile", PROFILES)
        check_ranges(self, IMPRECISION_RANGES)
        for name, value in self.offsets_deg.items():
            if name not in JOINTS:
                raise ValueError(f"unknown joint {name!r} in offsets_deg; use one of: {', '.join(JOINTS)}")
            if not -OFFSET_LIMIT_DEG <= value <= OFFSET_LIMIT_DEG:
                raise ValueError(f"offsets_deg[{name!r}] = {value} is outside ±{OFFSET_LIMIT_DEG:g} degrees")
        object.__setattr__(self, "offsets_deg", MappingProxyType(dict(self.offsets_deg)))

    @property
    def backlash(self) -> float:
        """Radians."""
        return math.radians(self._or_profile(self.backlash_deg, PROFILE_BACKLASH_DEG, WORN_BACKLASH_DEG))

    @property
    def noise(self) -> float:
        """Radians (standard deviation per move)."""
        return math.radians(self._or_profile(self.noise_deg, PROFILE_NOISE_DEG, WORN_NOISE_DEG))

    def _or_profile(self, value: float | None, profile_value: float, worn_value: float) -> float:
        if value is not None:
            return value
        return {"none": 0.0, "worn": worn_value}.get(self.profile, profile_value)


def resolve_offsets(imprecision: Imprecision, seed: int) -> dict[str, float]:
    """Calibration offset of every arm joint (and of any head joint named in offsets_deg), radians.
    The true joint angle is the encoder angle plus this."""
    if imprecision.profile in ("random", "worn"):
        limit = WORN_OFFSET_LIMIT_DEG if imprecision.profile == "worn" else RANDOM_OFFSET_LIMIT_DEG
        rng = np.random.default_rng([seed, RANDOM_OFFSET_STREAM])
        draws = rng.uniform(-limit, limit, len(ARM_JOINT_NAMES))
        degrees = {n: float(d) for n, d in zip(ARM_JOINT_NAMES, draws, strict=True)}
    else:
        table = PROFILE_OFFSETS_DEG.get(imprecision.profile, {})
        degrees = {n: table.get(n, 0.0) for n in ARM_JOINT_NAMES}
    head_limit = imprecision.body.head_offset_deg
    if imprecision.profile == "worn":
        head_limit = max(head_limit, WORN_HEAD_OFFSET_DEG)
    if head_limit > 0.0:
        head = np.random.default_rng([seed, HEAD_OFFSET_STREAM]).uniform(-head_limit, head_limit, len(HEAD_JOINTS))
        degrees.update({n: float(d) for n, d in zip(HEAD_JOINTS, head, strict=True)})
    degrees.update(imprecision.offsets_deg)
    return {n: math.radians(d) for n, d in degrees.items()}

