"""Three-frame differencing (paper 4.1) on synthetic frames whose motion box is known to the pixel."""

import numpy as np

from groupleader.detect.motion import MotionDetector, difference_mask, motion_box
from groupleader.detect.params import MotionParams


def frame_with_square(x, y, size=20, shape=(120, 160)):
    img = np.full(shape + (3,), 40, np.uint8)
    img[y:y + size, x:x + size] = 220
    return img


def test_and_of_differences_keeps_current_position_only():
    # A square at x=10, 40, 70 in previous/current/next: |prev-next| marks 10..30 and 70..90,
    # |cur-next| marks 40..60 and 70..90; their AND is the square's *next* position, 70..89.
    prev, cur, nxt = (frame_with_square(x, 50)[:, :, 0] for x in (10, 40, 70))
    mask = difference_mask(prev, cur, nxt, threshold=35, erode=0)
    ys, xs = np.nonzero(mask)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (70, 89, 50, 69)


def test_motion_box_is_bounding_rectangle_of_changed_pixels():
    mask = np.zeros((100, 100), np.uint8)
    mask[10:20, 30:35] = 255
    mask[50, 60] = 255
    box = motion_box(mask, params=MotionParams(min_changed_pixels=1))
    assert (box.x, box.y, box.w, box.h) == (30, 10, 31, 41)


def test_spread_threshold_is_the_coordinates_standard_deviation():
    # Two 1-pixel blobs 100 px apart on one row: var_x = 50^2, var_y = 0, spread exactly 50 px.
    mask = np.zeros((300, 400), np.uint8)
    mask[150, [100, 200]] = 255
    diagonal = float(np.hypot(300, 400))  # 500
    at = MotionParams(min_changed_pixels=1, max_deviation_frac=50 / diagonal)
    below = MotionParams(min_changed_pixels=1, max_deviation_frac=49.9 / diagonal)
    box = motion_box(mask, params=at)
    assert (box.x, box.y, box.w, box.h) == (100, 150, 101, 1)
    assert motion_box(mask, params=below) is None
    # Weighted: three pixels at x = 0, 0, 30 (same column twice): mean 10, var 200.
    mask = np.zeros((10, 40), np.uint8)
    mask[[2, 7, 4], [0, 0, 30]] = 255
    d = float(np.hypot(10, 40))
    spread = np.sqrt(np.var([0, 0, 30]) + np.var([2, 7, 4]))
    assert motion_box(mask, params=MotionParams(min_changed_pixels=3, max_deviation_frac=spread / d)) is not None
    assert motion_box(mask, params=MotionParams(min_changed_pixels=3, max_deviation_frac=spread / d - 1e-6)) is None
    assert motion_box(mask, params=MotionParams(min_changed_pixels=4)) is None


def test_spread_over_whole_image_is_rejected_by_standard_deviation():
    rng = np.random.default_rng(0)
    mask = ((rng.random((200, 200)) > 0.9) * 255).astype(np.uint8)  # changes everywhere
    assert motion_box(mask) is None
    local = np.zeros((200, 200), np.uint8)
    local[90:110, 90:110] = 255
    assert motion_box(local) is not None
    # Verstraeten's variant: the grey-level std of a mask with 10% changes is 255*0.3 = 76.5 > 20.
    assert motion_box(mask, params=MotionParams(deviation_mode="intensity")) is None


def test_motion_must_persist_more_than_one_frame():
    # A single jump (one changed frame) yields raw motion on one triple only: never reported.
    det = MotionDetector(params=MotionParams(erode=0))
    still = frame_with_square(10, 50)
    outputs = [det.update(img) for img in [still, still, still, frame_with_square(40, 50), still, still]]
    assert outputs == [None] * 6
    moving = MotionDetector(params=MotionParams(erode=0))
    boxes = [moving.update(frame_with_square(10 + 25 * k, 50)) for k in range(6)]
    assert boxes[:3] == [None, None, None]  # two frames to fill, then the first motion is not enough
    assert boxes[3] is not None
    # Frames k=1,2,3 hold the square at x=35, 60, 85 (no overlap): the AND is the next square.
    b = boxes[3]
    assert (b.x, b.y, b.w, b.h) == (85, 50, 20, 20)


def test_static_scene_has_no_motion_and_erosion_removes_single_pixels():
    det = MotionDetector()
    img = frame_with_square(10, 10)
    assert all(det.update(img) is None for _ in range(5))
    noisy = [img.copy() for _ in range(3)]
    noisy[1][5, 5] = 255
    noisy[2][5, 5] = 0
    mask = difference_mask(*(n[:, :, 0] for n in noisy), threshold=35, erode=2)
    assert mask.max() == 0


def test_box_motion_share_per_person_box():
    from groupleader.detect.motion import box_motion

    mask = np.zeros((100, 100), np.uint8)
    mask[10:20, 10:20] = 255  # 100 changed pixels
    shares = box_motion(mask, np.array([[10, 10, 10, 10], [10, 10, 20, 10], [50, 50, 10, 10], [95, 95, 20, 20]]))
    # Fully changed; half of a 20x10 box; untouched; clipped to the 5x5 corner, untouched.
    np.testing.assert_allclose(shares, [1.0, 0.5, 0.0, 0.0])
    assert box_motion(None, np.zeros((2, 4))).tolist() == [0.0, 0.0]
