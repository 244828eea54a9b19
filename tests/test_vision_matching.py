"""Descriptor matching: the matrix-product nearest neighbours are OpenCV's brute force, exactly."""

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_guide.core.vision.features import FeatureConfig, match_descriptors, nearest_two
from nao_guide.core.vision.pipelines import OURS, THESIS


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 60), st.integers(2, 90), st.integers(0, 2**31 - 1))
def test_nearest_two_is_the_brute_force_matchers_answer(n_query, n_train, seed):
    rng = np.random.default_rng(seed)
    # SIFT-like: non-negative, a few hundred long, some descriptors repeated (a bar corner in two key-frames).
    train = (rng.random((n_train, 128)) ** 3 * 200).astype(np.float32)
    query = (rng.random((n_query, 128)) ** 3 * 200).astype(np.float32)
    query[: n_query // 4] = train[rng.integers(0, n_train, n_query // 4)] + rng.normal(0, 2, (n_query // 4, 128))
    nearest, first, second = nearest_two(query, train)
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(query, train, k=2)
    assert np.allclose(np.sqrt(first), [p[0].distance for p in knn], rtol=1e-4, atol=0.05)
    assert np.allclose(np.sqrt(second), [p[1].distance for p in knn], rtol=1e-4, atol=0.05)
    unambiguous = np.array([p[1].distance - p[0].distance > 0.1 for p in knn])
    assert np.array_equal(nearest[unambiguous], np.array([p[0].trainIdx for p in knn])[unambiguous])


def test_the_ratio_test_keeps_what_opencv_would():
    rng = np.random.default_rng(7)
    train = (rng.random((300, 128)) ** 3 * 200).astype(np.float32)
    query = np.vstack([train[:100] + rng.normal(0, 3, (100, 128)), rng.random((100, 128)) * 60]).astype(np.float32)
    config = FeatureConfig()
    q, t, d = match_descriptors(query, train, config)
    expected = [(p[0].queryIdx, p[0].trainIdx) for p in cv2.BFMatcher(cv2.NORM_L2).knnMatch(query, train, k=2)
                if p[0].distance < config.ratio * p[1].distance]
    assert list(zip(q.tolist(), t.tolist(), strict=True)) == expected
    assert 90 <= len(q) <= 110 and np.all(d >= 0)


def test_the_thesis_matcher_is_opencvs_and_finds_the_same_matches():
    rng = np.random.default_rng(11)
    train = (rng.random((250, 128)) ** 3 * 200).astype(np.float32)
    query = np.vstack([train[:80] + rng.normal(0, 3, (80, 128)), rng.random((80, 128)) * 60]).astype(np.float32)
    ours = match_descriptors(query, train, FeatureConfig(ratio=0.6))
    opencv = match_descriptors(query, train, FeatureConfig(ratio=0.6, matching="opencv_ratio"))
    assert np.array_equal(ours[0], opencv[0]) and np.array_equal(ours[1], opencv[1])
    assert np.allclose(ours[2], opencv[2], rtol=1e-4, atol=0.05) and 60 <= len(ours[0]) <= 85
    assert THESIS.features.matching == "opencv_ratio" and OURS.features.matching == "ratio"
