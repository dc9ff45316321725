"""Nearest-box matching and accumulated differences (paper 3.2) on hand-made boxes."""

import numpy as np

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import Detections
from groupleader.track.matching import Matcher, match_nearest
from groupleader.track.params import MatchingParams


def test_iou_matrix_hand_computed():
    a = np.array([[0, 0, 10, 10]])
    b = np.array([[5, 0, 10, 10], [20, 20, 5, 5], [0, 0, 10, 10]])
    # Overlap 5x10 = 50, union 150 -> 1/3; disjoint -> 0; identical -> 1.
    np.testing.assert_allclose(iou_matrix(a, b), [[1 / 3, 0, 1]])


def test_nearest_one_to_one_with_gate():
    prev = np.array([[0, 0, 10, 20], [100, 0, 10, 20]], float)
    cur = np.array([[102, 1, 10, 20], [3, 0, 10, 20], [300, 0, 10, 20]], float)
    matches, un_prev, un_cur = match_nearest(prev, cur, max_distance=0.75)
    assert sorted(map(tuple, matches)) == [(0, 1), (1, 0)]
    assert un_prev.tolist() == [] and un_cur.tolist() == [2]


def test_two_current_boxes_compete_for_one_previous():
    prev = np.array([[0, 0, 10, 20]], float)
    cur = np.array([[6, 0, 10, 20], [2, 0, 10, 20]], float)
    matches, _, un_cur = match_nearest(prev, cur)
    assert matches.tolist() == [[0, 1]] and un_cur.tolist() == [0]


def test_empty_inputs():
    m, up, uc = match_nearest(np.zeros((0, 4)), np.zeros((2, 4)))
    assert m.shape == (0, 2) and up.tolist() == [] and uc.tolist() == [0, 1]


def test_persistent_ids_and_accumulated_differences_with_threshold():
    matcher = Matcher(params=MatchingParams(diff_threshold=0.25, max_missed=2))
    boxes = [[10, 10, 40, 100], [12, 10, 42, 103], [14, 10, 43, 160], [16, 10, 44, 161]]
    ids = [matcher.update(Detections(np.array([b], float)), i + 1).track_ids[0] for i, b in enumerate(boxes)]
    assert ids == [1, 1, 1, 1]
    track = matcher.tracks[1]
    # Width changes 2 + 1 + 1 all pass; height changes 3, 57 (> 0.25 * 103: filtered), 1.
    assert track.acc_dw == 4 and track.acc_dh == 4
    # Unseen for longer than max_missed: the person is forgotten and comes back as a new id.
    for frame in range(5, 9):
        matcher.update(Detections.empty(), frame)
    assert matcher.update(Detections(np.array([[16, 10, 44, 161]], float)), 9).track_ids[0] == 2


def test_missing_boxes_are_the_history_of_undetected_people():
    matcher = Matcher()
    matcher.update(Detections(np.array([[0, 0, 10, 20], [100, 0, 10, 20]], float)), 1)
    matcher.update(Detections(np.array([[1, 0, 10, 20]], float)), 2)
    assert matcher.missing_boxes(2) == [(100.0, 0.0, 10.0, 20.0)]
