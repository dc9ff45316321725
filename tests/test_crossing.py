"""People crossing between keyframes (``pipeline.interp_crossing``): hand-built boxes with known answers.

On a flat grey frame no corner can be followed, so a carried box stays where it was found; every
overlap below is then worked out from the boxes alone (all 100 px tall at y = 50):

    A (t0)  x 100-140      B (t0)  x 130-170      M (t1, one box for both)  x 118-162
    IoU(A, M) = 22 / 62 = 0.35    IoU(B, M) = 32 / 52 = 0.62    IoU(A, B) = 10 / 70 = 0.14

Overlap alone pairs B with M and leaves A beside it. HOG on the middle frame (t0 + 3) finds
A's box at x 108-148: IoU 32 / 48 = 0.67 with A, 18 / 62 = 0.29 with B, 30 / 54 = 0.56 with M,
so A -> middle -> M: M was A's box.
"""

from __future__ import annotations

import numpy as np

from groupleader.core.types import Detections, Frame
from groupleader.detect.params import PipelineParams
from groupleader.detect.propagate import SegmentInterpolator, chain_pairs, crossing
from groupleader.detect.strategy import Interpolate

A, B = [100.0, 50.0, 40.0, 100.0], [130.0, 50.0, 40.0, 100.0]
M = [118.0, 50.0, 44.0, 100.0]
MIDDLE = [108.0, 50.0, 40.0, 100.0]
FLAT = np.full((240, 320), 90, np.uint8)


def params(crossing_iou: float = 0.3, **kw) -> PipelineParams:
    return PipelineParams(detect_every=6, propagate="interpolate", interp_crossing=crossing_iou, **kw)


def boxes(*rows, score: float = 2.0) -> Detections:
    return Detections(np.array(rows, float).reshape(-1, 4), np.full(len(rows), score))


def segment(interp: SegmentInterpolator, start: Detections, end: Detections, detect=None) -> dict:
    interp.close(0, FLAT, start)
    for t in range(1, 6):
        assert interp.add(t, FLAT) == []
    return dict(interp.close(6, FLAT, end, detect))


def test_crossing_is_a_box_left_unpaired_beside_a_paired_one():
    iou = np.array([[0.35], [0.62]])  # A and B carried onto t1, against M
    assert crossing(iou, np.array([[1, 0]]), 0.3)  # B took M, A (0.35) is left beside it
    assert not crossing(iou, np.array([[1, 0]]), 0.4)  # A's overlap is below the threshold
    # Side by side, each with a box of their own: overlapping boxes, but no doubt.
    side = np.array([[0.8, 0.35], [0.35, 0.8]])
    assert not crossing(side, np.array([[0, 0], [1, 1]]), 0.3)
    # One box becomes two: the second found box is left beside the paired carried one.
    assert crossing(np.array([[0.62, 0.35]]), np.array([[0, 0]]), 0.3)
    assert not crossing(np.zeros((2, 0)), np.zeros((0, 2), int), 0.3)


def test_chain_pairs_links_through_the_middle_box():
    first = np.array([[0, 2], [1, 0], [3, 1]])  # t0 -> middle
    second = np.array([[0, 5], [2, 4]])  # middle -> t1; middle box 1 goes nowhere
    np.testing.assert_array_equal(chain_pairs(first, second), [[0, 4], [1, 5]])
    assert chain_pairs(first, np.zeros((0, 2), int)).shape == (0, 2)


def test_middle_detection_decides_whose_box_the_merged_one_is():
    start, end = boxes(A, B), boxes(M)
    calls = []

    def detect(payload):
        calls.append(payload)
        return boxes(MIDDLE)

    plain = segment(SegmentInterpolator(params=params(0.0)), start, end, detect)  # off: detect unused
    fixed_interp = SegmentInterpolator(params=params())
    fixed = segment(fixed_interp, start, end, detect)
    assert calls == [3] and fixed_interp.extra_detections == 1
    for t in range(1, 6):
        w = t / 6
        # Off: M is blended from B, and A (confident) is carried on where it was.
        np.testing.assert_allclose(plain[t].xywh, [(1 - w) * np.array(B) + w * np.array(M), A])
        # On: M is blended from A, B carried; the middle frame too is a blend, not HOG's box.
        np.testing.assert_allclose(fixed[t].xywh, [(1 - w) * np.array(A) + w * np.array(M), B])
    assert fixed[6].xywh.tolist() == [M]


def test_inside_a_crossing_a_height_jump_is_not_the_same_person():
    # The middle frame's box is 1.5 times A's height: a box over two people. Nobody is paired
    # through it, so all three boxes are carried from their own ends (all confident).
    tall = [108.0, 50.0, 40.0, 150.0]
    done = segment(SegmentInterpolator(params=params()), boxes(A, B), boxes(M), lambda _: boxes(tall))
    for t in range(1, 6):
        np.testing.assert_allclose(done[t].xywh, [A, B, M])
    # Allowed a factor of 1.6, the same box links A to M again.
    loose = segment(SegmentInterpolator(params=params(interp_crossing_height=1.6)), boxes(A, B), boxes(M),
                    lambda _: boxes(tall))
    np.testing.assert_allclose(loose[3].xywh, [0.5 * np.array(A) + 0.5 * np.array(M), B])


def test_halves_still_in_doubt_are_split_again():
    # The middle frame (3) sees one box where both could be again (IoU 28 / 56 = 0.5 with A,
    # 32 / 52 = 0.62 with B), so the first half (frames 1-2, middle frame 2) is split too; there
    # HOG finds A alone (IoU 38 / 42 = 0.9 with A, 30 / 54 = 0.56 with frame 3's box). The second
    # half (frame 3's box -> M, IoU 38 / 50 = 0.76, nobody left over) needs nothing more.
    both = [112.0, 50.0, 44.0, 100.0]
    seen = {2: boxes([102.0, 50.0, 40.0, 100.0]), 3: boxes(both)}
    calls = []

    def detect(payload):
        calls.append(payload)
        return seen[payload]

    interp = SegmentInterpolator(params=params())
    done = segment(interp, boxes(A, B), boxes(M), detect)
    assert calls == [3, 2] and interp.extra_detections == 2
    for t in range(1, 6):
        w = t / 6
        np.testing.assert_allclose(done[t].xywh, [(1 - w) * np.array(A) + w * np.array(M), B])


def test_interpolate_strategy_detects_the_middle_frame_in_order():
    images = {k: np.full((240, 320, 3), 90, np.uint8) for k in range(1, 8)}
    seen = {1: boxes(A, B), 7: boxes(M), 4: boxes(MIDDLE)}
    calls = []

    def detect(frame, box):
        calls.append(frame.index)
        return seen.get(frame.index, Detections.empty())

    strategy = Interpolate(params=params(hog_threads=0), detect=detect)
    out = {}
    for k in range(1, 8):
        for item, dets in strategy.submit(Frame(k, k, images[k]), None, None):
            out[item.frame.index] = dets
    for item, dets in strategy.flush():
        out[item.frame.index] = dets
    assert calls == [1, 7, 4] and sorted(out) == list(range(1, 8))
    np.testing.assert_allclose(out[4].xywh, [0.5 * np.array(A) + 0.5 * np.array(M), B])
