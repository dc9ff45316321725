"""Farnebäck heading constrained to the leader box (paper 5.2)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from groupleader.track.heading import HeadingEstimator
from groupleader.track.params import HeadingParams

W, H = 40, 100  # person-shaped box


def _texture(seed=1):
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur((rng.random((H, W)) * 255).astype(np.uint8), (0, 0), 2)
    return cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX)


def _frame(tex, x0, y0, size=(240, 320)):
    """Flat grey frame with the textured box at sub-pixel (x0, y0); returns (grey, box)."""
    m = np.float32([[1, 0, x0], [0, 1, y0]])
    warped = cv2.warpAffine(tex, m, (size[1], size[0]))
    inside = cv2.warpAffine(np.full((H, W), 255, np.uint8), m, (size[1], size[0]), flags=cv2.INTER_NEAREST)
    img = np.full(size, 128, np.uint8)
    img[inside > 0] = warped[inside > 0]
    return img, (x0, y0, W, H)


def _run(params, velocity, n, tex=None, start=(60.0, 40.0)):
    tex = _texture() if tex is None else tex
    est = HeadingEstimator(params=params)
    prev, _ = _frame(tex, *start)
    out = []
    for t in range(1, n + 1):
        gray, box = _frame(tex, start[0] + velocity[0] * t, start[1] + velocity[1] * t)
        out.append(est.update(prev, gray, box))
        prev = gray
    return out


@pytest.mark.parametrize("mode", ["body", "axis", "centroid"])
def test_heading_angle_and_speed(mode):
    # 2 px/frame at 30 degrees (image axes, y down): (2 cos 30, 2 sin 30) = (1.732, 1.0).
    angle = math.radians(30)
    v = (2 * math.cos(angle), 2 * math.sin(angle))
    dx, dy, mag = _run(HeadingParams(mode=mode, interval=5), v, 5)[-1]
    assert math.degrees(math.atan2(dy, dx)) == pytest.approx(30, abs=5)
    assert mag == pytest.approx(2.0, rel=0.15)


@pytest.mark.parametrize("mode", ["body", "centroid"])
def test_shrunk_roi_keeps_the_heading_in_full_size_pixels(mode):
    # The ROI (box + 10 % margins = 120 px tall) is flowed at 60 px, then scaled back: the
    # same 2 px/frame at 30 degrees, within the full-size test's tolerances.
    angle = math.radians(30)
    v = (2 * math.cos(angle), 2 * math.sin(angle))
    full = _run(HeadingParams(mode=mode, interval=5), v, 5)[-1]
    small = _run(HeadingParams(mode=mode, interval=5, max_height=60), v, 5)[-1]
    assert math.degrees(math.atan2(small[1], small[0])) == pytest.approx(30, abs=5)
    assert small[2] == pytest.approx(2.0, rel=0.15)
    # A limit above the ROI's height changes nothing.
    assert _run(HeadingParams(mode=mode, interval=5, max_height=500), v, 5)[-1] == full


def test_interval_semantics():
    # Interval 3: running mean until 3 flows are in, then the last completed interval only.
    params = HeadingParams(interval=3)
    est = HeadingEstimator(params=params)
    tex = _texture(2)
    pos = np.array([60.0, 40.0])
    prev, _ = _frame(tex, *pos)
    steps = [(2, 0)] * 3 + [(0, 2)] * 3
    values = []
    for step in steps:
        pos = pos + step
        gray, box = _frame(tex, *pos)
        values.append(est.update(prev, gray, box))
        prev = gray
    for v in values[:5]:  # rightwards, until the second interval completes
        assert v[0] == pytest.approx(2, abs=0.3) and abs(v[1]) < 0.3
    assert abs(values[5][0]) < 0.3 and values[5][1] == pytest.approx(2, abs=0.3)


def test_box_outside_image_gives_no_flow_and_bad_mode_rejected():
    est = HeadingEstimator()
    gray = np.zeros((50, 50), np.uint8)
    assert est.update(gray, gray, (100, 100, 10, 20)) is None
    with pytest.raises(ValueError):
        HeadingEstimator(params=HeadingParams(mode="head"))
