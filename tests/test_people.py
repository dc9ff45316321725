"""HOG people detector and NMS (paper 3.2)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from groupleader.core.boxes import associate
from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector, non_max_suppression
from groupleader.evaluation.matching import iou_matrix


@pytest.fixture(scope="module")
def shared_dir() -> Path:
    path = Path(__file__).resolve().parents[1].parent / "shared"
    if not (path / "datasets").is_dir():
        pytest.skip(f"shared datasets not found at {path}")
    return path


def gt_boxes(shared: Path, sequence: str, frame: int) -> np.ndarray:
    rows = np.loadtxt(shared / "datasets" / sequence / "gt" / "gt.txt", delimiter=",", ndmin=2)
    return rows[rows[:, 0] == frame, 2:6]


def matched(det: np.ndarray, gt: np.ndarray) -> int:
    """Ground-truth boxes matched one-to-one at IoU >= 0.5 (as ``evaluate`` matches them)."""
    return len(associate(det, gt, iou_threshold=0.5)[0])


# --- non_max_suppression on hand-made boxes -----------------------------------------------


def test_nms_hand_computed():
    boxes = np.array(
        [
            [0, 0, 10, 10],  # 0: score 0.9
            [1, 1, 10, 10],  # 1: 9*9/100 = 0.81 of it inside box 0 > 0.65 -> dropped
            [5, 0, 10, 10],  # 2: 5*10/100 = 1/2 inside box 0 <= 0.65 -> kept
            [20, 20, 4, 4],  # 3: best score, alone -> kept first
            [2, 2, 4, 4],  # 4: all of it inside box 0 (IoU only 16/100) -> dropped
        ],
        dtype=float,
    )
    scores = np.array([0.9, 0.8, 0.7, 0.95, 0.5])
    assert non_max_suppression(boxes, scores, 0.65).tolist() == [3, 0, 2]
    # At overlap 0.4 box 2 (1/2 inside box 0) goes too; at 0.85 box 1 (0.81) survives.
    assert non_max_suppression(boxes, scores, 0.4).tolist() == [3, 0]
    assert non_max_suppression(boxes, scores, 0.85).tolist() == [3, 0, 1, 2]


def test_nms_suppression_uses_the_kept_box_only():
    boxes = np.array(
        [
            [0, 0, 10, 10],  # 0: best, kept
            [2, 0, 10, 10],  # 1: 8*10/100 = 4/5 inside box 0 -> dropped
            [10, 0, 2, 10],  # 2: all inside box 1, but box 1 is gone; touches box 0 at an edge only
        ],
        dtype=float,
    )
    assert non_max_suppression(boxes, np.array([3.0, 2.0, 1.0]), 0.65).tolist() == [0, 2]


def test_nms_ties_keep_lower_index_and_empty_input():
    same = np.array([[5, 5, 10, 20], [5, 5, 10, 20], [5, 5, 10, 20]], dtype=float)
    assert non_max_suppression(same, np.ones(3), 0.65).tolist() == [0]
    assert non_max_suppression(same[[2, 1]], np.ones(2), 0.65).tolist() == [0]
    assert non_max_suppression(np.zeros((0, 4)), np.zeros(0), 0.65).tolist() == []


def test_nms_rejects_mismatched_scores():
    with pytest.raises(ValueError):
        non_max_suppression(np.zeros((2, 4)), np.zeros(3), 0.5)


# --- PeopleDetector on inputs with known answers -------------------------------------------


def test_empty_and_too_small_images_give_empty_detections():
    detector = PeopleDetector(params=HOGParams(upscale=2.0))
    for shape in [(0, 0, 3), (10, 200, 3), (63, 31, 3)]:  # 63x31 * 2 = 126x62 < 128x64 window
        out = detector.detect(np.zeros(shape, np.uint8))
        assert len(out) == 0 and out.xywh.shape == (0, 4)
    assert len(PeopleDetector(params=HOGParams(upscale=1.0)).detect(np.full((127, 300, 3), 128, np.uint8))) == 0
    # Big enough but blank: nothing to find.
    assert len(detector.detect(np.full((200, 200, 3), 128, np.uint8))) == 0


def test_bad_image_raises():
    with pytest.raises(ValueError, match="uint8"):
        PeopleDetector().detect(np.zeros((200, 100), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        PeopleDetector().detect(np.zeros((200, 100, 3), np.float32))


def test_finds_the_people_of_a_real_frame(shared_dir):
    cap = cv2.VideoCapture(str(shared_dir / "datasets" / "tud-stadtmitte" / "TUD-Stadtmitte.mp4"))
    ok, image = cap.read()  # video frame 1 = GT frame 1
    cap.release()
    assert ok
    gt = gt_boxes(shared_dir, "tud-stadtmitte", 1)
    out = PeopleDetector().detect(image)
    assert out.xywh.shape[1] == 4 and np.all(np.diff(out.scores) <= 0)
    # 7 GT people, one half hidden behind another; 5 are matched at IoU >= 0.5 (observed at
    # upscale 1.0 and 1.5), so 4 leaves a margin of one.
    assert matched(out.xywh, gt) >= 4


def test_detection_is_deterministic(shared_dir):
    image = cv2.imread(str(shared_dir / "datasets" / "tud-campus" / "img1" / "000010.jpg"))
    a = PeopleDetector().detect(image)
    b = PeopleDetector().detect(image)
    assert np.array_equal(a.xywh, b.xywh) and np.array_equal(a.scores, b.scores)


@pytest.fixture(scope="module")
def small_person(shared_dir):
    """A real person (tud-campus frame 1, id 3, 82x288 px) shrunk to 1/4 and pasted on grey.

    Returns (image, expected tight box). 72 px tall is below the 96 px person of the 64x128
    window, so only an upscaled frame can find it.
    """
    frame = cv2.imread(str(shared_dir / "datasets" / "tud-campus" / "img1" / "000001.jpg"))
    x, y, w, h = 63, 153, 82, 288  # gt.txt row "1,3,63,153,82,288"
    margin = 40  # keep some real surroundings: HOG was trained on people in context
    crop = frame[max(0, y - margin) : y + h + margin, max(0, x - margin) : x + w + margin]
    off_x, off_y = x - max(0, x - margin), y - max(0, y - margin)
    crop = cv2.resize(crop, (crop.shape[1] // 4, crop.shape[0] // 4), interpolation=cv2.INTER_AREA)
    canvas = np.full((240, 320, 3), 128, np.uint8)
    px, py = 150, 60
    canvas[py : py + crop.shape[0], px : px + crop.shape[1]] = crop
    expected = np.array([px + off_x / 4, py + off_y / 4, w / 4, h / 4])
    return canvas, expected


def test_upscale_maps_boxes_back(small_person):
    image, expected = small_person
    found = PeopleDetector(params=HOGParams(upscale=2.0)).detect(image)
    assert len(found) >= 1
    assert iou_matrix(found.xywh, expected).max() >= 0.5
    # Upscale 2 runs HOG on exactly this 2x image, so its boxes are these halved, to the pixel.
    big = cv2.resize(image, (640, 480), interpolation=cv2.INTER_LINEAR)
    at_one = PeopleDetector(params=HOGParams(upscale=1.0)).detect(big)
    np.testing.assert_allclose(found.xywh * 2, at_one.xywh)
    np.testing.assert_array_equal(found.scores, at_one.scores)


def test_max_width_caps_the_upscale(small_person):
    image, expected = small_person  # 320 px wide: max_width 320 undoes upscale 2 -> too small
    capped = PeopleDetector(params=HOGParams(upscale=2.0, max_width=320)).detect(image)
    assert len(capped) == 0 or iou_matrix(capped.xywh, expected).max() < 0.5


def test_detect_regions_matches_full_frame_inside_the_region(shared_dir):
    image = cv2.imread(str(shared_dir / "datasets" / "tud-campus" / "img1" / "000001.jpg"))
    detector = PeopleDetector()
    full = detector.detect(image)
    assert len(detector.detect_regions(image, [])) == 0
    person = full.xywh[0]
    region = detector.detect_regions(image, [tuple(person)])
    assert len(region) >= 1
    assert iou_matrix(region.xywh, person).max() >= 0.8
    # Two identical regions: the merge NMS does not count anyone twice.
    twice = detector.detect_regions(image, [tuple(person), tuple(person)])
    assert np.array_equal(twice.xywh, region.xywh)


def test_calibrate_lowers_the_resize_for_tall_people_only():
    """auto_upscale: the factor fits the shortest window seen (times the margin) into 128 px."""
    from groupleader.core.types import Detections

    class Fixed(PeopleDetector):
        def __init__(self, heights, **kw):
            super().__init__(**kw)
            self._heights = heights

        def detect(self, image):  # boxes as people.detect reports them (shrunk by box_fraction)
            h = np.array(self._heights, float) * self.params.box_fraction[1]
            return Detections(np.column_stack([np.zeros_like(h), np.zeros_like(h), h / 2, h]))

    params = HOGParams(upscale=1.5, auto_upscale=True, auto_margin=0.8, auto_min=0.5)
    # Shortest window 320 px: 128 / (0.8 * 320) = 1/2.
    assert Fixed([320, 400], params=params).calibrate([None]) == pytest.approx(0.5)
    # Shortest 200 px: 128 / 160 = 0.8.
    assert Fixed([200, 500], params=params).calibrate([None]) == pytest.approx(0.8)
    # Small people (80 px windows) would need 2.0: capped at upscale.
    assert Fixed([80], params=params).calibrate([None]) == pytest.approx(1.5)
    # Nobody seen: upscale unchanged.
    assert Fixed([], params=params).calibrate([None]) == pytest.approx(1.5)
