"""The main thread's vectorised helpers give their slow references' answers to the bit."""

from __future__ import annotations

import cv2
import numpy as np

from groupleader.core.types import Detections
from groupleader.detect.motion import box_motion
from groupleader.detect.params import PipelineParams
from groupleader.detect.propagate import BoxPropagator, PointChain, SegmentInterpolator, group_medians


def _median_loop(values, groups, n, min_count):
    """The per-group loop ``PointChain.step`` ran before (the reference)."""
    out, ok = np.zeros((n, values.shape[1]), values.dtype), np.zeros(n, bool)
    for k in range(n):
        mine = groups == k
        if mine.sum() >= min_count:
            out[k], ok[k] = np.median(values[mine], axis=0), True
    return out, ok


def test_group_medians_match_np_median_per_group():
    rng = np.random.default_rng(7)
    for dtype in (np.float32, np.float64):
        for trial in range(20):
            n = int(rng.integers(1, 9))
            groups = rng.integers(0, n, size=int(rng.integers(0, 120)))
            values = rng.normal(0, 3, size=(len(groups), 2)).astype(dtype)
            values[::5] = np.round(values[::5])  # ties
            got, ok = group_medians(values, groups, n, 4)
            want, want_ok = _median_loop(values, groups, n, 4)
            np.testing.assert_array_equal(ok, want_ok)
            assert got.dtype == want.dtype
            # to the bit, but for the sign of a zero (-0.0 and 0.0 tie in a sort; a shift added
            # to a box corner gives the same corner either way)
            assert (got + 0.0).tobytes() == (want + 0.0).tobytes(), (dtype, trial)


def test_group_medians_known_case():
    # Group 0: odd count, middle value; group 1: even count, mean of the middle pair; group 2:
    # below the minimum count (left at 0); group 3: no rows.
    values = np.array([[5, 1], [1, 2], [3, 3], [10, -4], [20, -2], [0, 8], [40, 0], [7, 7]], np.float32)
    groups = np.array([0, 0, 0, 1, 1, 1, 1, 2])
    got, ok = group_medians(values, groups, 4, 3)
    assert ok.tolist() == [True, True, False, False]
    np.testing.assert_array_equal(got, [[3, 2], [15, -1], [0, 0], [0, 0]])


def _box_motion_loop(mask, xywh):
    """``box_motion`` as a loop over boxes with Python's round() (the reference)."""
    out = np.zeros(len(xywh))
    integral = cv2.integral((mask > 0).astype(np.uint8))
    h, w = mask.shape
    for k, (x, y, bw, bh) in enumerate(np.asarray(xywh, float)):
        x0, y0 = int(np.clip(round(x), 0, w)), int(np.clip(round(y), 0, h))
        x1, y1 = int(np.clip(round(x + bw), 0, w)), int(np.clip(round(y + bh), 0, h))
        if x1 > x0 and y1 > y0:
            total = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
            out[k] = total / ((x1 - x0) * (y1 - y0))
    return out


def test_box_motion_matches_the_loop():
    rng = np.random.default_rng(3)
    mask = np.where(rng.random((60, 80)) < 0.3, 255, 0).astype(np.uint8)
    # Half-pixel corners (round half to even), boxes off every edge, empty and inverted boxes.
    boxes = np.concatenate([rng.uniform(-20, 90, (200, 2)).round(1), rng.uniform(-5, 40, (200, 2)).round(1)], axis=1)
    boxes[:10, :2] = np.array([0.5, 1.5, 2.5, -0.5, 79.5, 59.5, 3.5, 4.5, 10.5, 11.5]).reshape(5, 2).repeat(2, 0)
    got = box_motion(mask, boxes)
    assert got.tobytes() == _box_motion_loop(mask, boxes).tobytes()
    assert box_motion(mask, np.zeros((0, 4))).shape == (0,)


def test_backward_chain_stops_where_its_boxes_are_not_kept():
    """A box found only at the later keyframe, not confident, is kept on the half of the frames
    next to it: those frames get exactly the boxes of the chain carried all the way back, the
    others none, and the chain is not stepped onto them."""
    rng = np.random.default_rng(5)
    big = cv2.GaussianBlur((rng.random((320, 440)) * 255).astype(np.uint8), (0, 0), 2)
    frames = [np.ascontiguousarray(big[40 - t:280 - t, 60 - 2 * t:380 - 2 * t]) for t in range(7)]
    params = PipelineParams(detect_every=6, propagate="interpolate")
    start = Detections(np.array([[100.0, 60.0, 40.0, 100.0]]), np.array([2.0]))
    lone = np.array([[220.0, 90.0, 30.0, 60.0]])  # at frame 6 only, margin 0.5 < interp_confident
    end = Detections(np.concatenate([start.xywh + [12, 6, 0, 0], lone]), np.array([2.0, 0.5]))
    interp = SegmentInterpolator(params=params)
    interp.close(0, frames[0], start)
    for t in range(1, 6):
        interp.add(t, frames[t])
    steps = []
    original = PointChain.step

    def counted(self, previous, current):
        steps.append(current is not None)
        return original(self, previous, current)

    PointChain.step = counted
    try:
        done = dict(interp.close(6, frames[6], end))
    finally:
        PointChain.step = original
    # The reference: the lone box carried back over every held frame.
    chain = PointChain(frames[6], Detections(lone, np.array([0.5])), propagator=BoxPropagator(params=params))
    reference, cur = {}, frames[6]
    for t in range(5, 0, -1):
        reference[t], cur = chain.step(cur, frames[t]), frames[t]
    for t in range(1, 6):
        got = done[t].xywh
        if 2 * t >= 6:
            assert len(got) == 2 and got[1].tobytes() == reference[t].xywh[0].tobytes()
        else:
            assert len(got) == 1
    # One forward step onto frame 6, then the backward chain onto frames 5, 4 and 3 only.
    assert len(steps) == 1 + 3
