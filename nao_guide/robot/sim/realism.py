"""`realism`: one scenario key that sets every effect of the simulated world at once (DESIGN.md section 8).

- `"lab"`: every effect a real NAO at a lab table has, at the values the sections name as their `LAB_...`
  constants (body and motors, the camera as NAO's delivers it, a spot lamp and anodised bars, a mallet's
  contact, the soundfont instrument in a reverberant, noisy room), and a robot with calibration errors of its
  own (`profile = "random"`, drawn from the seed).
- `"ideal"`: every effect off (no noise, blur, clutter or room noise), for debugging a single algorithm.
- `"twin"`: the world as it was before the lab effects existed (a little camera noise and blur, clutter, a
  perfect robot): the controller's twin, whose errors are the ones its estimators fit. Tests of one algorithm
  against its own model use it; no figure is earned in it.
- left out: `"lab"` (DEFAULT_REALISM).

A key written in the file always wins over the realism's value for it: `realism = "lab"` with
`[camera] fps = 30` is the lab with a cabled camera. The realism is applied to the file's TOML before it is
read, so its values go through the same range checks as anyone's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from nao_guide.robot.sim.body import LAB_BODY
from nao_guide.robot.sim.camera_settings import LAB_CAMERA
from nao_guide.robot.sim.contacts import LAB_CONTACTS
from nao_guide.robot.sim.lighting import LAB_LIGHTING
from nao_guide.robot.sim.sound.settings import LAB_SOUND

Realism = Literal["lab", "ideal", "twin"]
REALISMS: tuple[Realism, ...] = ("lab", "ideal", "twin")
DEFAULT_REALISM: Realism = "lab"
"""A file that does not say is the lab: the world a NAO owner's robot lives in."""

LAB_PROFILE = "random"
"""A real NAO's joints are off by calibration errors of their own: drawn from the seed (robot/sim/imprecision.py)."""
LAB_GENERIC_NOISE = 0.0
"""The old catch-all sensor noise (grey levels) is replaced in the lab by shot and read noise."""


def _plain(value: object) -> object:
    """TOML's shapes: tuples become lists (tomllib gives lists, and the readers check for them)."""
    return list(value) if isinstance(value, tuple) else value


def _table(mapping: Mapping[str, object]) -> dict[str, object]:
    return {key: _plain(value) for key, value in mapping.items()}


def fragment(realism: Realism) -> dict[str, Any]:
    """The scenario TOML (as tomllib would read it) that `realism` stands for."""
    if realism == "twin":
        return {}
    if realism == "lab":
        return {
            "robot": {"profile": LAB_PROFILE, "body": _table(LAB_BODY)},
            "camera": {**_table(LAB_CAMERA), "noise": LAB_GENERIC_NOISE},
            "lighting": _table(LAB_LIGHTING),
            "contacts": _table(LAB_CONTACTS),
            "sound": _table(LAB_SOUND),
        }
    return {
        "camera": {"noise": 0.0, "blur": 0.0, "exposure": 1.0, "distortion": "none"},
        "scene": {"count": 0},
        "robot": {"profile": "none", "backlash_deg": 0.0, "noise_deg": 0.0},
        "sound": {"room_noise": 0.0},
    }


def merged(data: dict[str, Any], defaults: Mapping[str, Any]) -> dict[str, Any]:
    """`data` with every key of `defaults` it does not set itself (tables merged key by key)."""
    out = dict(data)
    for key, value in defaults.items():
        if key not in out:
            out[key] = value
        elif isinstance(value, Mapping) and isinstance(out[key], dict):
            out[key] = merged(out[key], value)
    return out


__all__ = ["DEFAULT_REALISM", "LAB_GENERIC_NOISE", "LAB_PROFILE", "REALISMS", "Realism", "fragment", "merged"]
