"""The detector's pipelines: every threshold of one, named, and the pipelines that can be chosen by name.

`nao-guide bench vision` measures them side by side (see `detector` for what each step does).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

from nao_guide.core.vision.features import ORB_FEATURES, FeatureConfig
from nao_guide.core.vision.preprocess import Preprocessing

PoseMethod = Literal["inliers", "keypoints"]
"""How the pose is solved: IPPE + LM on every inlier, or the thesis' solvePnP on the five key-points."""
KeyframeSearch = Literal["pooled", "single", "most_matches"]
"""How key-frames are matched: several at once, one at a time, or the thesis' one with most matches."""


@dataclass(frozen=True)
class PipelineConfig:
    """Every threshold of a pipeline, named."""

    name: str
    preprocessing: Preprocessing = "clahe"
    features: FeatureConfig = field(default_factory=lambda: FeatureConfig(scale=0.75))
    quick_scale: float = 0.4
    """A first look at the frame's features detected at this scale (SIFT is scale-invariant: they match the
    key-frames' at `features.scale`), and the full scale only if that finds nothing; 0: no first look. A
    two-fifths picture costs a third of the three-quarter one, and its coarser features hold up in grain and
    blur: in the lab it finds the instrument in more frames than the full scale alone (README)."""
    quick_confident_inliers: int = 25
    """The first look's search stops at a pool with this many inliers (its smaller picture has fewer): the
    key-frames most alike in light are then not searched again together with the rest. Measured in the lab
    (bench vision, 330 trials, seed 2026): 25 finds the same placements as 40, as close (0.60 mm median in
    the camera's frame either way), in an eighth less time."""
    mask_keyframes: bool = True
    """Key-frame features only on the bars' top faces (on the plane the pose is solved for)."""
    pose: PoseMethod = "inliers"
    """"inliers": IPPE + LM on every inlier; "keypoints": solvePnP ITERATIVE on the five key-points."""
    keyframe_search: KeyframeSearch = "pooled"
    """"pooled": match the `pool_size` key-frames taken in the most similar light at once (a shadow may match
    one, the lit bars another), then, if that was not convincing, the whole set; "single": one key-frame at a
    time in that order, keeping the best; "most_matches": the thesis, the key-frame with most good matches."""
    pool_size: int = 6
    ransac_iterations: int = 2000
    """Most RANSAC iterations of a pooled search (OpenCV's default)."""
    quick_ransac_iterations: int = 1000
    """The same for the first look: when its fewer, coarser matches need more, the full look follows."""
    ransac_rounds: int = 3
    """RANSAC reruns without a non-rigid consensus (see `rigid_homography`)."""
    wide_search: bool = True
    """When the key-frames as taken find nothing, match synthesised views of them (the instrument farther,
    turned, to a side: reference.VIEW_OFFSETS), as the guide needs where a visitor first puts it down."""
    wide_keyframes: int = 2
    """Key-frames (most alike in light first) whose views the wide search tries."""
    wide_min_inliers: int = 25
    """Inliers a wide-search pose needs: more than min_inliers, because far off the two octaves' look-alike
    bars (same colours, same letters) can agree on a pose shifted by seven bars with about 20 points."""
    min_matches: int = 12
    """Good matches a key-frame needs before a homography is tried."""
    ransac_px: float = 3.0
    min_inliers: int = 15
    confident_inliers: int = 60
    """A key-frame with this many inliers ends the search."""
    max_candidates: int = 0
    """Searches ("single": key-frames; "pooled": pools) tried at most (0: all)."""
    inlier_px: float = 2.0
    """Pose refinement keeps points within this reprojection error."""
    max_rms_px: float = 1.5
    max_tilt_deg: float = 15.0
    """The instrument lies on a table: its plane within this of level in the torso frame."""
    min_spread: float = 0.08
    """The inliers' convex hull must cover this fraction of the bars' area."""
    min_visible: float = 0.6
    """Fraction of the bars' area that must be inside the image."""
    distance_range: tuple[float, float] = (0.05, 1.2)
    """Camera-to-instrument distances that are believed, metres."""
    checks: bool = True
    """Apply the plausibility checks above (the thesis had none)."""
    coarse: bool = True
    """When the key-frames find nothing, look for the bars by their colours (coarse.py): a rough estimate
    (`Reason.ROUGH`) to guide a visitor by, wherever on the table they put it."""


OURS = PipelineConfig("ours")
THESIS = PipelineConfig(
    "thesis", preprocessing="thesis_edges",
    features=FeatureConfig("sift", sift_contrast=0.04, ratio=0.6, matching="opencv_ratio"),
    quick_scale=0.0, mask_keyframes=False, pose="keypoints", keyframe_search="most_matches", min_matches=25,
    ransac_px=5.0, min_inliers=4, checks=False, coarse=False,
)
ORB = replace(OURS, name="orb", features=FeatureConfig("orb", max_features=ORB_FEATURES, ratio=0.8))
FULL_SIZE = replace(OURS, name="ours_full_size", features=FeatureConfig(scale=1.0))
ONE_SCALE = replace(OURS, name="ours_one_scale", quick_scale=0.0)
PIPELINES: dict[str, PipelineConfig] = {"ours": OURS, "thesis": THESIS, "orb": ORB,
                                        "ours_keypoints": replace(OURS, name="ours_keypoints", pose="keypoints"),
                                        "ours_gray": replace(OURS, name="ours_gray", preprocessing="gray"),
                                        "ours_full_size": FULL_SIZE, "ours_one_scale": ONE_SCALE}
"""Selectable pipelines (`--pipeline NAME`): ours, the thesis' baseline, and variants that change one step."""
