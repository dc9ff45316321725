"""Values no other test pins, each against an answer known by construction.

Every test here was checked to fail on a deliberate one-line bug (the motion threshold moved,
IoU pairing at ``>`` instead of ``>=`` or ignoring its threshold, a video's ``--start``/``--end``
off by one, role logic ``ours`` serving the smallest group first).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from groupleader.core.boxes import associate
from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, Detections
from groupleader.detect.motion import MotionDetector, difference_mask
from groupleader.detect.params import MotionParams
from groupleader.evaluation.matching import pair_video
from groupleader.io.sources import open_source
from groupleader.roles.ours import OurRoles
from groupleader.roles.params import RoleParams

# -- motion threshold (paper 4.1: a grey-level difference counts as change above the threshold) --


def moving_square(k: int, contrast: int, *, background: int = 100) -> np.ndarray:
    """(120, 200, 3) frame: a 20 px square ``contrast`` grey levels above the background, at
    x = 10 + 25 k, so consecutive positions never overlap and |difference| is exactly ``contrast``."""
    img = np.full((120, 200, 3), background, np.uint8)
    img[50:70, 10 + 25 * k:30 + 25 * k] = background + contrast
    return img


def boxes_for(contrast: int, params: MotionParams = MotionParams()) -> list:
    det = MotionDetector(params=params)
    return [det.update(moving_square(k, contrast)) for k in range(6)]


@pytest.mark.parametrize("threshold", [35, 50])
def test_difference_mask_marks_exactly_the_differences_above_the_threshold(threshold):
    # previous / current are the background; next holds five 10x10 blocks raised by d. Both
    # differences are d there, and cv2.THRESH_BINARY keeps d > threshold.
    background = np.full((40, 200), 100, np.uint8)
    nxt = background.copy()
    raised = [5, 20, threshold, threshold + 1, threshold + 100]
    for k, d in enumerate(raised):
        nxt[10:20, 10 + 35 * k:20 + 35 * k] = 100 + d
    mask = difference_mask(background, background, nxt, threshold=threshold, erode=0)
    marked = [bool(mask[15, 15 + 35 * k]) for k in range(len(raised))]
    assert marked == [False, False, False, True, True]
    assert int((mask > 0).sum()) == 2 * 100  # the two blocks above, nothing else


def test_motion_detector_uses_its_threshold_parameter():
    # Default threshold 35: a square 36 grey levels brighter moves, one 35 brighter does not.
    found = boxes_for(36)
    assert found[:3] == [None] * 3 and all(b is not None for b in found[3:])
    # The AND of the differences is the square's next position, x = 10 + 25*4 = 110 on update 5;
    # the 2x2 erosion (anchor at its centre, pixel (1, 1)) takes one pixel off the left and top.
    b = found[4]
    assert (b.x, b.y, b.w, b.h) == (111, 51, 19, 19)
    assert boxes_for(35) == [None] * 6
    assert boxes_for(20) == [None] * 6  # well below: no fixed small threshold either
    # A raised threshold is honoured: 50 levels is not enough at 50, 51 is.
    assert boxes_for(50, MotionParams(threshold=50)) == [None] * 6
    assert boxes_for(51, MotionParams(threshold=50))[4] is not None
    # and a lowered one: 20 levels count at threshold 10
    assert boxes_for(20, MotionParams(threshold=10))[4] is not None


# -- evaluation pairing: IoU >= threshold makes a pair (paper 6.3; py-motmetrics convention) --

GT = np.array([[0.0, 0.0, 10.0, 10.0]])


def test_iou_exactly_at_the_threshold_pairs():
    # 20x10 over 10x10 at the same corner: intersection 100, union 200, IoU 1/2 exactly.
    matches, lone_pred, lone_gt = associate(np.array([[0.0, 0.0, 20.0, 10.0]]), GT, iou_threshold=0.5)
    assert matches.tolist() == [[0, 0]] and len(lone_pred) == len(lone_gt) == 0
    # just below 1/2 (union 201): no pair
    matches, lone_pred, lone_gt = associate(np.array([[0.0, 0.0, 20.1, 10.0]]), GT, iou_threshold=0.5)
    assert len(matches) == 0 and lone_pred.tolist() == [0] and lone_gt.tolist() == [0]


def _pair(pred_xywh, threshold):
    one = np.array([1])
    return pair_video(one, np.asarray(pred_xywh, float), np.array(["leader"], dtype=object), one, GT,
                      np.array(["leader"], dtype=object), one, iou_threshold=threshold)


def test_pair_video_honours_its_iou_threshold():
    third = [[5.0, 0.0, 10.0, 10.0]]  # shifted by half a width: 50 / 150 = IoU 1/3
    paired = _pair(third, 0.3)
    assert paired.pred.tolist() == [0] and paired.gt.tolist() == [0]
    assert paired.iou[0] == pytest.approx(1 / 3)
    assert paired.pred_role.tolist() == paired.true_role.tolist() == ["leader"]
    # at the default 0.5 the same boxes are a false positive and a miss
    apart = _pair(third, 0.5)
    assert sorted(zip(apart.pred.tolist(), apart.gt.tolist())) == [(-1, 0), (0, -1)]
    # and a threshold above the default refuses the IoU-1/2 box the default would accept
    half = [[0.0, 0.0, 20.0, 10.0]]
    assert _pair(half, 0.5).gt.tolist() == [0]
    assert sorted(_pair(half, 0.6).gt.tolist()) == [-1, 0]  # unpaired both sides


# -- a video's --start / --end (1-based, inclusive) --


@pytest.fixture(scope="module")
def numbered_video(tmp_path_factory):
    """An 8-frame MJPG video whose frame k (1-based) is a uniform grey 25 * k."""
    path = tmp_path_factory.mktemp("video") / "numbered.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    assert writer.isOpened()
    for k in range(1, 9):
        writer.write(np.full((48, 64, 3), 25 * k, np.uint8))
    writer.release()
    return path


def _grey(frame) -> int:
    return int(round(float(frame.image.mean()) / 25))


@pytest.mark.parametrize("start,end,expected", [(3, 6, [3, 4, 5, 6]), (1, 1, [1]), (8, None, [8]),
                                                (2, None, [2, 3, 4, 5, 6, 7, 8]), (1, 3, [1, 2, 3])])
def test_video_start_and_end_are_inclusive_one_based(numbered_video, start, end, expected):
    source = open_source(numbered_video, start=start, end=end)
    assert source.kind == "video"
    frames = list(source)
    assert [f.index for f in frames] == expected
    # the frame numbered k is the k-th frame of the file (its grey level says which it is)
    assert [_grey(f) for f in frames] == expected
    assert source.frames_to_read == len(expected)


# -- role logic ``ours``: the largest group gets the roles (paper 4.2: one guided group) --


def _walkers(people: dict[int, tuple[float, int]], n: int) -> list[tuple[int, Detections]]:
    """Detections of people {id: (x on frame 1, first moving frame)} walking right at 1.8 px a
    frame, feet on y = 440, 200 px tall and 70 wide, with the same 2 px jitter as HOG boxes."""
    rng = np.random.default_rng(0)
    out = []
    for f in range(1, n + 1):
        ids = sorted(people)
        boxes, shares = [], []
        for i in ids:
            x0, onset = people[i]
            x = x0 + 1.8 * max(0, f - onset + 1)
            jit = rng.uniform(-2, 2, 2)
            boxes.append([x - 35 + jit[0], 240 + jit[1], 70, 200])
            shares.append(0.15 if f >= onset else 0.0)
        out.append((f, Detections(np.array(boxes), np.ones(len(ids)), np.array(ids), motion=np.array(shares))))
    return out


def _roles(people, n, params):
    logic = OurRoles(params=params)
    released = []
    for f, dets in _walkers(people, n):
        released += logic.update(f, dets, None)
    released += logic.flush()
    return {f: {int(t): str(r) for t, r in zip(d.track_ids, d.roles)} for f, d in released}


@pytest.mark.parametrize("big_first", [True, False])
def test_ours_gives_the_roles_to_the_largest_group(big_first):
    # Two groups 1000 px apart, each led by whoever sets off first (6 frames ahead of the rest):
    # three people, and a pair. With one group served (the paper's one guided group), the trio's
    # initiator leads and the pair are non-members, whichever group has the lower ids.
    trio = [(300.0, 10), (200.0, 16), (100.0, 16)]
    pair = [(1300.0, 10), (1200.0, 16)]
    order = trio + pair if big_first else pair + trio
    people = {i + 1: p for i, p in enumerate(order)}
    trio_ids = [1, 2, 3] if big_first else [3, 4, 5]
    pair_ids = [4, 5] if big_first else [1, 2]
    roles = _roles(people, 100, RoleParams(mode="ours"))[70]
    assert roles[trio_ids[0]] == LEADER
    assert roles[trio_ids[1]] == roles[trio_ids[2]] == MEMBER
    assert roles[pair_ids[0]] == roles[pair_ids[1]] == NON_MEMBER
