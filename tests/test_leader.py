"""LeaderTracker (paper 5): init on the first leader box, lost on low PSR, re-init."""

from __future__ import annotations

import cv2
import numpy as np

from groupleader.leader import LeaderTracker
from groupleader.params import DSSTParams
from groupleader.types import Frame

SIZE = (240, 320)


def _texture(seed=0):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur((rng.random((40, 24, 3)) * 255).astype(np.uint8), (0, 0), 2.0)


def _frame(index, tex=None, x=100, y=100):
    img = np.full((*SIZE, 3), 100, np.uint8)
    if tex is not None:
        img[y : y + tex.shape[0], x : x + tex.shape[1]] = tex
    return Frame(index=index, time_ns=index * 40_000_000, image=img)


def test_none_before_leader_then_tracks_with_heading():
    tex = _texture()
    lt = LeaderTracker()
    assert lt.update(_frame(1, tex), None) is None
    assert lt.update(_frame(2, tex), None) is None
    first = lt.update(_frame(3, tex), (100, 100, 24, 40))
    assert first.box == (100.0, 100.0, 24.0, 40.0) and not first.lost
    for k in range(1, 6):  # 2 px/frame to the right
        state = lt.update(_frame(3 + k, tex, x=100 + 2 * k), None)
        assert not state.lost
        assert abs(state.box[0] + state.box[2] / 2 - (112 + 2 * k)) < 1.5
    assert state.heading[0] > 1.0 and abs(state.heading[1]) < 0.5
    assert state.magnitude == np.hypot(*state.heading)


def test_lost_then_reinitialised_from_next_box():
    tex = _texture(1)
    lt = LeaderTracker()
    lt.update(_frame(1, tex), (100, 100, 24, 40))
    assert not lt.update(_frame(2, tex), (100, 100, 24, 40)).lost
    assert lt.inits == 1  # a box while tracking does not reset
    gone = lt.update(_frame(3), None)  # the leader vanishes
    assert gone.lost and gone.heading is None
    assert lt.update(_frame(4), None).lost  # sticky without a box
    back = lt.update(_frame(5, tex, x=200, y=150), (200, 150, 24, 40))
    assert not back.lost and back.box == (200.0, 150.0, 24.0, 40.0) and lt.inits == 2
    follow = lt.update(_frame(6, tex, x=202, y=150), None)
    assert not follow.lost and abs(follow.box[0] + follow.box[2] / 2 - 214) < 1.5


def test_reinit_after_persistent_disagreement():
    tex = _texture(2)
    lt = LeaderTracker(dsst=DSSTParams(reinit_frames=2, reinit_iou=0.3))
    lt.update(_frame(1, tex), (100, 100, 24, 40))
    far = (10, 10, 24, 40)  # the role logic says the leader is elsewhere
    assert lt.update(_frame(2, tex), far).box != far and lt.inits == 1
    state = lt.update(_frame(3, tex), far)
    assert state.box == (10.0, 10.0, 24.0, 40.0) and lt.inits == 2
