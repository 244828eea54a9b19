"""Whether an instrument's key-points can be seen wherever the robot accepts it: all four must be in the
bottom camera's picture, with the head straight (where the robot looks for it), at every placement of the
accepted region, or the instrument cannot be found there. Asked of a new instrument file before anything
else (`nao-guide instrument check`), from the nominal camera (a real one differs by a few pixels: hence the
margin).
"""

from __future__ import annotations

import numpy as np

from nao_guide.core.camera import CameraModel, T_torso_camera
from nao_guide.core.frames import apply
from nao_guide.core.instrument import Instrument
from nao_guide.core.placement import ACCEPTED, AcceptedRegion
from nao_guide.core.vision.keyframes import CORNER_ORDER

VIEW_MARGIN_PX = 8.0
"""How far inside the picture's edge a key-point must be: a real camera's mount and lens move it by a few
pixels, and a corner on the edge is found badly."""


def keypoint_margins(instrument: Instrument, region: AcceptedRegion = ACCEPTED,
                     camera: CameraModel | None = None) -> np.ndarray:
    """(4,) the smallest distance (px) of each corner key-point from the picture's edge over the region's
    nominal and eight extreme placements; negative: outside the picture."""
    model = camera or CameraModel()
    T_cam = T_torso_camera()
    worst = np.full(len(instrument.corners), np.inf)
    for T in (region.nominal_pose(), *region.corners()):
        uv = model.project(T_cam, apply(T, instrument.corners))
        edge = np.min(np.stack([uv[:, 0], model.width - uv[:, 0], uv[:, 1], model.height - uv[:, 1]]), axis=0)
        worst = np.minimum(worst, np.where(np.isfinite(edge), edge, -np.inf))
    return worst


def hidden_keypoints(instrument: Instrument, region: AcceptedRegion = ACCEPTED,
                     margin_px: float = VIEW_MARGIN_PX) -> list[str]:
    """The corner key-points ("near-left", ...) that some placement of the region puts out of the picture
    (or within `margin_px` of its edge)."""
    margins = keypoint_margins(instrument, region)
    return [name for name, m in zip(CORNER_ORDER, margins, strict=True) if m < margin_px]


__all__ = ["VIEW_MARGIN_PX", "hidden_keypoints", "keypoint_margins"]
