"""benchmarks/robustness.py: the ground truth of a perturbed copy moves exactly as its pixels.

Hand-built boxes with hand-computed expected values; no real data needed.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def rb():
    spec = importlib.util.spec_from_file_location("robustness", ROOT / "benchmarks" / "robustness.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_mirror_boxes_by_hand(rb):
    # [10, 40) in a 100 px wide image -> [60, 90); [-5, 15) (reaching past the left edge) -> [85, 105)
    got = rb.mirror_boxes(np.array([[10, 20, 30, 40], [-5, 0, 20, 10]]), 100)
    np.testing.assert_array_equal(got, [[60, 20, 30, 40], [85, 0, 20, 10]])


def test_mirroring_twice_gives_the_original(rb):
    boxes = np.array([[10.25, 20, 30.5, 40], [0, 0, 1, 1], [99, 3, 1, 2], [-5, 0, 20, 10]])
    np.testing.assert_array_equal(rb.mirror_boxes(rb.mirror_boxes(boxes, 768), 768), boxes)


def test_mirror_box_follows_the_mirrored_pixels(rb):
    image = np.zeros((60, 100, 3), np.uint8)
    image[5:45, 10:40] = 255  # box (10, 5, 30, 40)
    out = rb.transform_image(image, rb.Copy("m", mirror=True), 1)
    ys, xs = np.nonzero(out[:, :, 0])
    x, y, w, h = rb.mirror_boxes(np.array([[10, 5, 30, 40]]), 100)[0]
    assert (xs.min(), xs.max() + 1, ys.min(), ys.max() + 1) == (x, x + w, y, y + h) == (60, 90, 5, 45)


def test_resize_boxes_and_size_by_hand(rb):
    assert rb.scaled_size(768, 576, 0.9) == (691, 518)  # 691.2, 518.4 rounded
    assert rb.scaled_size(640, 480, 1.1) == (704, 528)
    got = rb.resize_boxes(np.array([[10, 20, 30, 40]]), 0.9, 1.1)
    np.testing.assert_allclose(got, [[9, 22, 27, 44]])


def test_resized_box_follows_the_resized_pixels(rb):
    image = np.zeros((100, 200, 3), np.uint8)
    image[20:60, 40:80] = 255
    out = rb.transform_image(image, rb.Copy("r", scale=1.1), 1)
    assert out.shape[:2] == (110, 220)
    ys, xs = np.nonzero(out[:, :, 0] > 127)
    x, y, w, h = rb.resize_boxes(np.array([[40, 20, 40, 40]]), 220 / 200, 110 / 100)[0]
    assert (x, y, x + w, y + h) == pytest.approx((44, 22, 88, 66))
    assert abs(xs.min() - x) <= 1 and abs(xs.max() + 1 - (x + w)) <= 1
    assert abs(ys.min() - y) <= 1 and abs(ys.max() + 1 - (y + h)) <= 1


def test_crop_boxes_by_hand(rb):
    boxes = np.array([
        [50, 5, 10, 10],    # inside: moves left by 10 -> (40, 5, 10, 10)
        [5, 0, 20, 10],     # [-5, 15): clipped to [0, 15), 15 of 20 left -> kept
        [0, 0, 20, 10],     # [-10, 10): exactly half left -> kept as (0, 0, 10, 10)
        [-2, 0, 20, 10],    # [-12, 8): 8 of 20 left -> dropped
        [0, 0, 10, 10],     # [-10, 0): nothing left -> dropped
        [95, 1, 30, 10],    # past the right edge of the original: the right side is not clipped
    ])
    got, kept = rb.crop_boxes(boxes, 10)
    assert kept.tolist() == [True, True, True, False, False, True]
    np.testing.assert_array_equal(got, [[40, 5, 10, 10], [0, 0, 15, 10], [0, 0, 10, 10], [85, 1, 30, 10]])


def test_cropped_box_follows_the_cropped_pixels(rb):
    image = np.zeros((50, 100, 3), np.uint8)
    image[10:30, 5:25] = 255  # box (5, 10, 20, 20); the crop cuts the left 10 columns
    out = rb.transform_image(image, rb.Copy("c", crop_left=0.10), 1)
    assert out.shape[:2] == (50, 90)
    ys, xs = np.nonzero(out[:, :, 0])
    box, kept = rb.crop_boxes(np.array([[5, 10, 20, 20]]), 10)
    assert kept.tolist() == [True]
    x, y, w, h = box[0]
    assert (xs.min(), xs.max() + 1, ys.min(), ys.max() + 1) == (x, x + w, y, y + h) == (0, 15, 10, 30)


def test_frame_dropping_by_hand(rb):
    frames = np.array([1, 2, 3, 4, 5, 6, 7])
    assert rb.kept_frames(frames, 2).tolist() == [True, False, True, False, True, False, True]
    assert rb.renumber_frames(np.array([1, 3, 5, 7]), 2).tolist() == [1, 2, 3, 4]
    # the kept frames of 2..6 are 3 and 5 = new 2 and 3; open ends stay open
    assert rb.renumber_range(2, 6, 2) == (2, 3)
    assert rb.renumber_range(3, 3, 2) == (2, 2)
    assert rb.renumber_range(None, 300, 2) == (None, 150)
    assert rb.renumber_range(4, 4, 2) == (3, 2)  # no kept frame: an empty range
    assert rb.copy_sampling_rate(10, 2) == 5  # every 10th = every 5th of the halved frames
    assert rb.copy_sampling_rate(5, 2) == 5  # kept: samples every 10 original frames


def test_gt_rows_of_combined_and_dropped_copies(rb):
    # frame, id, x, y, w, h, conf, wx, wy, wz
    rows = np.array([[1, 7, 10, 20, 30, 40, 1, -1, -1, -1],
                     [2, 7, 12, 20, 30, 40, 1, -1, -1, -1],
                     [3, 7, 14, 20, 30, 40, 1, -1, -1, -1],
                     [9, 7, 14, 20, 30, 40, 1, -1, -1, -1]])
    # mirror (x -> 100 - x - 30), then 0.9x of 100x50 -> 90x45 (ratio 0.9 both ways); frame 9 past end
    got = rb.transform_gt_rows(rows, rb.Copy("mr", mirror=True, scale=0.9), 100, 50, end=3)
    np.testing.assert_allclose(got[:, :6], [[1, 7, 54, 18, 27, 36], [2, 7, 52.2, 18, 27, 36],
                                            [3, 7, 50.4, 18, 27, 36]])
    np.testing.assert_array_equal(got[:, 6:], rows[:3, 6:])
    # every second frame: 1 and 3 kept, renumbered 1 and 2; boxes untouched
    half = rb.transform_gt_rows(rows, rb.Copy("h", step=2), 100, 50, end=None)
    np.testing.assert_array_equal(half[:, :6], [[1, 7, 10, 20, 30, 40], [2, 7, 14, 20, 30, 40],
                                                [5, 7, 14, 20, 30, 40]])


def test_half_rate_roles_keep_their_roles(rb, tmp_path):
    src = tmp_path / "roles.csv"
    src.write_text("id,role,first_frame,last_frame\n1,leader,,\n2,member,2,6\n3,member,4,4\n")
    rb._write_roles(src, tmp_path / "out.csv", rb.BY_NAME["half-rate"])
    assert (tmp_path / "out.csv").read_text() == "id,role,first_frame,last_frame\n1,leader,,\n2,member,2,3\n"


# --- the fresh report split (FRESH_COPIES): not run by default ---------------------------------


def test_fresh_split_is_separate_from_the_suite(rb):
    suite = {c.name for c in rb.COPIES}
    fresh = {c.name for c in rb.FRESH_COPIES}
    assert not suite & fresh and 6 <= len(fresh) <= 9
    assert rb.SPLITS["suite"] == rb.COPIES  # the default command runs exactly the suite
    assert [c.name for c in rb.SPLITS["fresh"]] == ["original"] + [c.name for c in rb.FRESH_COPIES]
    assert rb.BY_NAME["drop-5th"].family == "original"  # its frames are the original's pixels


def test_scale_075_and_125_by_hand(rb):
    assert rb.scaled_size(640, 480, 0.75) == (480, 360)
    assert rb.scaled_size(768, 576, 1.25) == (960, 720)
    rows = np.array([[1, 3, 100, 40, 20, 60, 1, -1, -1, -1]])
    got = rb.transform_gt_rows(rows, rb.BY_NAME["resize-0.75x"], 640, 480, end=None)
    np.testing.assert_allclose(got[0, :6], [1, 3, 75, 30, 15, 45])
    got = rb.transform_gt_rows(rows, rb.BY_NAME["resize-1.25x"], 640, 480, end=None)
    np.testing.assert_allclose(got[0, :6], [1, 3, 125, 50, 25, 75])


def test_mirror_then_1_1x_by_hand(rb):
    # 100 x 80: [10, 30) mirrors to [70, 90); 1.1x -> 110 x 88, ratios exactly 1.1
    rows = np.array([[1, 3, 10, 0, 20, 40, 1, -1, -1, -1]])
    got = rb.transform_gt_rows(rows, rb.BY_NAME["mirror-1.1x"], 100, 80, end=None)
    np.testing.assert_allclose(got[0, :6], [1, 3, 77, 0, 22, 44])


def test_crop_right_and_top_by_hand(rb):
    # 100 x 80 image, right 10 columns and top 8 rows cut: the new image is 90 x 72
    boxes = np.array([
        [85, 2, 10, 20],    # x [85, 95) -> [85, 90): 5 of 10 left; y [-6, 14) -> [0, 14): 14 of 20 -> kept
        [88, 30, 10, 20],   # x [88, 98) -> [88, 90): 2 of 10 left -> dropped
        [-5, 40, 20, 20],   # past the uncut left edge: not clipped there, y moves up by 8
        [10, 0, 20, 10],    # y [-8, 2) -> [0, 2): 2 of 10 left -> dropped
        [30, 70, 10, 20],   # past the uncut bottom edge (y to 90 > 80): stays, moves to 62
    ])
    got, kept = rb.crop_sides(boxes, 100, 80, right=10, top=8)
    assert kept.tolist() == [True, False, True, False, True]
    np.testing.assert_array_equal(got, [[85, 0, 5, 14], [-5, 32, 20, 20], [30, 62, 10, 20]])
    assert rb.crop_pixels(100, 80, rb.BY_NAME["crop-right-top-10"]) == (0, 10, 8)
    # the left crop is the same function cutting one side
    left, lk = rb.crop_boxes(boxes, 10)
    left2, lk2 = rb.crop_sides(boxes, 100, 80, left=10)
    np.testing.assert_array_equal(left, left2)
    assert lk.tolist() == lk2.tolist()


def test_crop_right_top_box_follows_the_pixels(rb):
    image = np.zeros((80, 100, 3), np.uint8)
    image[2:22, 85:95] = 255  # box (85, 2, 10, 20)
    out = rb.transform_image(image, rb.BY_NAME["crop-right-top-10"], 1)
    assert out.shape[:2] == (72, 90)
    ys, xs = np.nonzero(out[:, :, 0])
    rows = np.array([[1, 3, 85, 2, 10, 20, 1, -1, -1, -1]])
    x, y, w, h = rb.transform_gt_rows(rows, rb.BY_NAME["crop-right-top-10"], 100, 80, end=None)[0, 2:6]
    assert (xs.min(), xs.max() + 1, ys.min(), ys.max() + 1) == (x, x + w, y, y + h) == (85, 90, 0, 14)


def test_every_fifth_frame_dropped_by_hand(rb):
    frames = np.arange(1, 12)
    kept = rb.dropped_kept(frames, 5)
    assert frames[~kept].tolist() == [5, 10]
    assert rb.dropped_renumber(frames[kept], 5).tolist() == [1, 2, 3, 4, 5, 6, 7, 8, 9]  # old 6 -> 5, 11 -> 9
    assert rb.dropped_range(4, 6, 5) == (4, 5)
    assert rb.dropped_range(5, 5, 5) == (5, 4)  # only a dropped frame: an empty range
    assert rb.dropped_range(5, 10, 5) == (5, 8)  # old 6..9
    assert rb.dropped_range(None, 300, 5) == (None, 240)  # 300 dropped: old 299 = new 240
    assert rb.dropped_sampling_rate(10, 5) == 8 and rb.dropped_sampling_rate(5, 5) == 4
    rows = np.array([[f, 7, 10, 20, 30, 40, 1, -1, -1, -1] for f in (4, 5, 6, 10, 11)])
    got = rb.transform_gt_rows(rows, rb.BY_NAME["drop-5th"], 100, 50, end=None)
    assert got[:, 0].tolist() == [4, 5, 9]
    np.testing.assert_array_equal(got[:, 2:], rows[[0, 2, 4], 2:])


def test_dropped_frame_roles_keep_their_roles(rb, tmp_path):
    src = tmp_path / "roles.csv"
    src.write_text("id,role,first_frame,last_frame\n1,leader,,\n2,member,4,11\n3,member,10,10\n")
    rb._write_roles(src, tmp_path / "out.csv", rb.BY_NAME["drop-5th"])
    assert (tmp_path / "out.csv").read_text() == "id,role,first_frame,last_frame\n1,leader,,\n2,member,4,9\n"


def test_contrast_brightness_and_blur_by_hand(rb):
    lut = rb.linear_lut(0.7, 0.0)
    # 127.5 + 0.7 (x - 127.5): 0 -> 38.25, 255 -> 216.75, 128 -> 127.85
    assert (lut[0], lut[255], lut[128]) == (38, 217, 128)
    lut = rb.linear_lut(1.0, 25.0)
    assert (lut[0], lut[100], lut[240]) == (25, 125, 255)  # clipped at white
    image = np.full((20, 30, 3), 100, np.uint8)
    image[:, 15:] = 200
    out = rb.transform_image(image, rb.BY_NAME["bright+25"], 1)
    assert out[0, 0].tolist() == [125] * 3 and out[0, 29].tolist() == [225] * 3
    blurred = rb.transform_image(image, rb.BY_NAME["blur-1.5"], 1)
    assert blurred.shape == image.shape
    assert blurred[10, 0, 0] == 100 and blurred[10, 29, 0] == 200  # far from the edge: unchanged
    assert 100 < blurred[10, 14, 0] < blurred[10, 15, 0] < 200  # the edge is smoothed, in order


def test_within_row_counts_by_hand(rb):
    acc = {("original", "s1"): 90, ("original", "s2"): 80, ("a", "s1"): 88, ("a", "s2"): 70,
           ("b", "s1"): 91, ("b", "s2"): 78}
    records = [{"copy": c, "sequence": s, "mode": "ours", "speed": "all", "accuracy": float(v)}
               for (c, s), v in acc.items()]
    text = rb.table(records, "ours", "all", ["original", "a", "b"], ["s1", "s2"], within=3)
    # s1: 88 and 91 >= 87; s2: only 78 >= 77; general 85: a 79 no, b 84.5 yes
    assert text.splitlines()[-1] == "| **within 3 of the original** | 2/2 | 1/2 | 1/2 | | 3/4 cells |"
    assert "within" not in rb.table(records, "ours", "all", ["original", "a", "b"], ["s1", "s2"])
    # no original run: nothing to count against
    text = rb.table([r for r in records if r["copy"] != "original"], "ours", "all", ["a", "b"], ["s1", "s2"], within=3)
    assert text.splitlines()[-1] == "| **within 3 of the original** | - | - | - | | 0/0 cells |"
