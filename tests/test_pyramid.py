"""The HOG pyramid rebuilt level by level (groupleader/detect/pyramid.py, issue 8)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector
from groupleader.detect.pyramid import LevelDetector, group_rectangles, level_scales

ROOT = Path(__file__).resolve().parents[1]


def _hog() -> cv2.HOGDescriptor:
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    return hog


def test_level_scales_stop_before_the_window_no_longer_fits():
    # 200 x 300 at step 2: 1 (200x300), 2 (100x150); 4 would give 50x75 < 64x128.
    assert level_scales((200, 300), scale=2.0) == [1.0, 2.0]
    # 100 x 150 / 1.25 = 80 x 120 < 128 tall: one level only.
    assert level_scales((100, 150), scale=1.25) == [1.0]
    # Smaller than the window, or a step of 1: OpenCV still keeps one level.
    assert level_scales((10, 10), scale=1.1) == [1.0]
    assert level_scales((1000, 1000), scale=1.0) == [1.0]


def test_group_rectangles_hand_computed():
    rects = np.array([
        [100, 100, 64, 128], [102, 101, 64, 128], [101, 103, 64, 128],  # A: 3 alike hits
        [300, 50, 64, 128], [303, 52, 64, 128],  # B: only 2 hits, threshold 2 drops it
        [110, 120, 20, 40], [111, 121, 20, 40], [110, 122, 20, 40],  # C: inside A, 3 hits
    ])
    weights = np.array([0.5, 1.5, 1.0, 2.0, 2.0, 3.0, 0.1, 0.2])
    out, best = group_rectangles(rects, weights, threshold=2)
    # A's mean: x (100+102+101)/3 = 101, y (100+101+103)/3 = 101.33 -> 101; best weight 1.5.
    # C lies inside A (grown by 0.2 * 64 = 12.8 -> 13 px, 0.2 * 128 = 25.6 -> 26 px), but A
    # has 3 hits, not more than max(3, 3), and C has 3 (not < 3): C stays.
    assert out.tolist() == [[101, 101, 64, 128], [110, 121, 20, 40]]
    assert best.tolist() == [1.5, 3.0]
    # With a fourth hit on A, A has more than max(3, 3) hits and swallows C.
    out, best = group_rectangles(np.vstack([rects, [[100, 100, 64, 128]]]), np.append(weights, 0.0), threshold=2)
    assert out.tolist() == [[101, 101, 64, 128]] and best.tolist() == [1.5]
    # Threshold 0 returns the input as it is (OpenCV's rule).
    same, w = group_rectangles(rects, weights, threshold=0)
    assert np.array_equal(same, rects) and np.array_equal(w, weights)


def test_group_rectangles_chains_and_rounds_half_to_even():
    # 0~1 and 1~2 are alike (delta = 0.2 * (64 + 128) / 2 = 19.2), 0 and 2 are not: one cluster.
    rects = np.array([[0, 0, 64, 128], [15, 0, 64, 128], [30, 0, 64, 128], [1, 0, 64, 128]])
    out, _ = group_rectangles(rects, np.zeros(4), threshold=1)
    # x mean = 46 / 4 = 11.5 -> 12 (half to even), y 0.
    assert out.tolist() == [[12, 0, 64, 128]]
    # x (2 + 3) / 2 = 2.5 -> 2 as cvRound gives, where rounding half up would give 3.
    out, _ = group_rectangles(np.array([[2, 0, 64, 128], [3, 0, 64, 128]]), np.zeros(2), threshold=1)
    assert out.tolist() == [[2, 0, 64, 128]]


def _synthetic_frame(scene: str = "transitory", index: int = 40) -> np.ndarray:
    cap = cv2.VideoCapture(str(ROOT / "datasets" / "synthetic" / scene / "video.mp4"))
    cap.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, image = cap.read()
    cap.release()
    assert ok
    return image


@pytest.mark.parametrize("scene", ["transitory", "false-positive"])
def test_every_level_reproduces_detect_multiscale(scene):
    image = cv2.resize(_synthetic_frame(scene), None, fx=1.5, fy=1.5)
    hog = _hog()
    args = dict(hitThreshold=0.0, winStride=(8, 8), padding=(16, 16), scale=1.1, groupThreshold=2)
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the reference: on more threads detectMultiScale may mis-pair weights
    try:
        expected, margins = hog.detectMultiScale(image, **args)
    finally:
        cv2.setNumThreads(before)
    ours = LevelDetector(hog, hit_threshold=0.0, win_stride=(8, 8), padding=(16, 16), scale=1.1, group_threshold=2)
    rects, weights = ours.detect(image)
    assert len(expected) > 0
    a = sorted(zip(map(tuple, np.asarray(expected).reshape(-1, 4).tolist()), np.asarray(margins).ravel()))
    b = sorted(zip(map(tuple, rects.tolist()), weights))
    assert [r for r, _ in a] == [r for r, _ in b]
    assert np.allclose([w for _, w in a], [w for _, w in b], atol=1e-9)


def test_min_level_keeps_the_boxes_found_on_kept_levels():
    image = _synthetic_frame()
    full = PeopleDetector(params=HOGParams()).detect(image)
    assert len(full) > 0
    # The scene's people are ~ 150 px tall: windows of ~ 190 px, level log(190 * 1.5 / 128) /
    # log(1.1) ~ 8. Skipping levels 0-2 leaves their clusters whole.
    cut = PeopleDetector(params=HOGParams(min_level=3)).detect(image)
    assert np.array_equal(full.xywh, cut.xywh) and np.array_equal(full.scores, cut.scores)
    # Skipping every level that can hold them loses them all.
    none = PeopleDetector(params=HOGParams(min_level=30)).detect(image)
    assert len(none) == 0


def test_calibrate_levels_from_the_people_seen():
    image = _synthetic_frame()
    people = PeopleDetector(params=HOGParams(auto_levels=True, levels_margin=2))
    level = people.calibrate_levels([image])
    raw = PeopleDetector(params=HOGParams()).detect(image)
    window = raw.xywh[:, 3] / 0.8 * 1.5  # person box back to the window, in the resized frame
    expected = int(np.rint(np.log(window / 128) / np.log(1.1)).min()) - 2
    assert level == max(0, expected) and level > 0
    # Nobody on a blank frame: nothing is skipped.
    assert people.calibrate_levels([np.full((240, 320, 3), 128, np.uint8)]) == 0


def test_level_options_refuse_meanshift_grouping_and_negative_levels():
    with pytest.raises(ValueError, match="meanshift"):
        HOGParams(min_level=2, use_meanshift_grouping=True)
    with pytest.raises(ValueError, match="meanshift"):
        HOGParams(auto_levels=True, use_meanshift_grouping=True)
    with pytest.raises(ValueError, match=">= 0"):
        HOGParams(min_level=-1)


class _NoMultiScale:
    """A HOG descriptor that counts ``detect`` calls and refuses ``detectMultiScale``."""

    def __init__(self):
        self._hog = _hog()
        self.detect_calls = 0

    def __getattr__(self, name):
        return getattr(self._hog, name)

    def setSVMDetector(self, detector):
        self._hog.setSVMDetector(detector)

    def detect(self, *args, **kwargs):
        self.detect_calls += 1
        return self._hog.detect(*args, **kwargs)

    def detectMultiScale(self, *args, **kwargs):
        raise AssertionError("detectMultiScale pairs windows with weights by thread timing")


def test_people_detector_scores_every_level_itself(monkeypatch):
    """OpenCV's detectMultiScale appends a level's rectangles and its weights under two separate
    locks, so with its levels on several threads a rectangle can get another window's weight (once
    in 350 calls on 8 threads under load). With the default grouping the pyramid therefore runs
    level by level, in level order, whatever ``min_level``; its boxes are those of a one-thread
    detectMultiScale."""
    import groupleader.detect.people

    image = _synthetic_frame()
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        reference = PeopleDetector(params=HOGParams())
        rects, weights = reference._hog.detectMultiScale(
            cv2.resize(image, None, fx=1.5, fy=1.5, interpolation=cv2.INTER_LINEAR), hitThreshold=0.0,
            winStride=(8, 8), padding=(16, 16), scale=1.1, groupThreshold=2)
    finally:
        cv2.setNumThreads(before)
    fake = _NoMultiScale()
    monkeypatch.setattr(groupleader.detect.people.cv2, "HOGDescriptor", lambda: fake)
    found = PeopleDetector(params=HOGParams()).detect(image)
    height, width = image.shape[:2]  # 640 x 480, HOG on 960 x 720
    assert fake.detect_calls == len(level_scales((960, 720), scale=1.1))  # one call per level
    # The same boxes as the one-thread detectMultiScale, shrunk to the person as _finish does.
    expected = reference._finish(np.asarray(rects, float).reshape(-1, 4) * (width / 960),
                                 np.asarray(weights, float).reshape(-1))
    assert len(found) >= 3
    assert np.array_equal(found.xywh, expected.xywh) and np.array_equal(found.scores, expected.scores)
