"""The region an instrument is accepted in, fitted to its shape.

The accepted region (core/placement.py) was chosen for the thesis' twelve bars: wherever in it the instrument
stands, every bar is in reach and all four key-points are in the picture. A wider instrument, or one whose
reference bars sit near the picture's edge, may have those only nearer the middle: its region is the
accepted one shrunk about its middle until both hold at its eight extreme placements (or, for an instrument
too wide for the arms even in the middle, not at all: `Span.beyond_reach` names the bars). The guide then
asks for a more exact placement, and the performer plays only there. Worked out once for an instrument and
kept beside its reach table.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from nao_guide.core.atomic import write_text_atomic
from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics.reach import ReachTable, default_cache_dir
from nao_guide.core.kinematics.span import Span, arm_span
from nao_guide.core.placement import ACCEPTED, AcceptedRegion
from nao_guide.core.vision.view import hidden_keypoints

SHRINK = 0.7
"""Each step keeps this share of the region's tolerances (about its middle)."""
STEPS = 4
"""At most this many steps: after them (a quarter of the tolerances) the region is what it is."""
CACHE_VERSION = 1


@dataclass(frozen=True)
class RegionFit:
    region: AcceptedRegion
    span: Span
    """The arms' reach over `region`."""
    hidden: tuple[str, ...]
    """Key-points that still leave the picture somewhere in `region` (empty when it fits)."""

    @property
    def fits(self) -> bool:
        return self.span.playable and not self.span.beyond_reach_at_edges and not self.hidden

    def message(self, base: AcceptedRegion = ACCEPTED) -> str:
        """What a person should know, or "" when the instrument fits the whole accepted region."""
        if not self.span.playable:
            return self.span.message()
        if self.region == base and self.fits:
            return ""
        share = (self.region.x_max - self.region.x_min) / (base.x_max - base.x_min)
        return (f"the {self.span.instrument} must stand more exactly than the thesis' instrument: within "
                f"{share:.0%} of the usual place ({self.region.y_tolerance * 1000:.0f} mm to a side, "
                f"{math.degrees(self.region.yaw_tolerance):.1f} degrees turned)")


def shrunk(region: AcceptedRegion, share: float) -> AcceptedRegion:
    """`region` with its distance, side and turn tolerances scaled by `share` about its middle."""
    half = (region.x_max - region.x_min) / 2 * share
    return replace(region, x_min=region.nominal_x - half, x_max=region.nominal_x + half,
                   y_tolerance=region.y_tolerance * share, yaw_tolerance=region.yaw_tolerance * share)


def fit_region(instrument: Instrument, table: ReachTable | None = None, base: AcceptedRegion = ACCEPTED) -> RegionFit:
    """The largest of `base` shrunk step by step in which every bar is in reach and every key-point in view."""
    middle = arm_span(instrument, base, table=table, edges_too=False)
    if not middle.playable:  # too wide: no region helps
        return RegionFit(base, middle, tuple(hidden_keypoints(instrument, base)))
    region = base
    for step in range(STEPS + 1):
        last = step == STEPS
        hidden = tuple(hidden_keypoints(instrument, region))
        if not hidden or last:  # the picture first: it costs nothing to ask
            fit = RegionFit(region, arm_span(instrument, region, table=table), hidden)
            if fit.fits or last:
                return fit
        region = shrunk(region, SHRINK)
    raise AssertionError("unreachable")


def load_region_fit(instrument: Instrument, table: ReachTable, base: AcceptedRegion = ACCEPTED,
                    cache_dir: Path | str | None = None) -> RegionFit:
    """`fit_region`, kept on disk beside the reach table (keyed by it, the instrument's shape and `base`)."""
    facts = json.dumps({"v": CACHE_VERSION, "table": table.key, "shape": instrument.geometry_id,
                        "base": asdict(base)}, sort_keys=True)
    key = hashlib.sha256(facts.encode()).hexdigest()[:24]
    path = (Path(cache_dir) if cache_dir is not None else default_cache_dir()) / f"region-{key}.json"
    try:
        node = json.loads(path.read_text(encoding="utf-8"))
        kept = node["span"]
        span = Span(str(kept["instrument"]), tuple(kept["beyond_reach"]), tuple(kept["beyond_reach_at_edges"]))
        return RegionFit(AcceptedRegion(**node["region"]), span, tuple(node["hidden"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    fit = fit_region(instrument, table, base)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps({"region": asdict(fit.region), "span": asdict(fit.span),
                                            "hidden": list(fit.hidden)}, indent=1) + "\n")
    except OSError:
        pass  # not kept: worked out again next time
    return fit


__all__ = ["RegionFit", "fit_region", "load_region_fit", "shrunk"]
