"""The Kalman / ByteTrack / appearance person tracker on synthetic scenes with known answers."""

import numpy as np
import pytest

from groupleader.core.types import Detections
from groupleader.roles.params import RoleParams
from groupleader.track.matching import Matcher
from groupleader.track.params import MatchingParams, TrackingParams
from groupleader.track.tracking import (
    CONFIRMED,
    PersonTrack,
    PersonTracker,
    bhattacharyya,
    make_tracker,
    torso_histograms,
)

W, H = 640, 360
RED, BLUE, GREEN = (30, 30, 220), (220, 60, 30), (40, 200, 40)  # BGR torso colours


def scene(people) -> np.ndarray:
    """Grey frame with each (xywh, bgr) person drawn: dark head and legs, a coloured torso."""
    image = np.full((H, W, 3), 110, np.uint8)
    for (x, y, w, h), colour in people:
        x, y, w, h = (int(round(v)) for v in (x, y, w, h))
        image[y:y + h, x:x + w] = (50, 50, 50)
        image[y + int(0.15 * h):y + int(0.65 * h), x:x + w] = colour
    return image


def step(tracker, people, frame, score=1.0):
    """Feed one frame of (xywh, colour) people, all detected with ``score``; returns {x: id}."""
    boxes = np.array([b for b, _ in people], float).reshape(-1, 4)
    dets = Detections(boxes, np.full(len(boxes), score))
    out = tracker.update(dets, frame, image=scene(people))
    return out


def id_of(out, box) -> int:
    """The id given to the returned box equal to ``box`` (0 when it was not returned)."""
    hit = np.flatnonzero(np.all(np.isclose(out.xywh, np.asarray(box, float)), axis=1))
    return int(out.track_ids[hit[0]]) if len(hit) else 0


def test_bhattacharyya_hand_computed():
    p = np.array([[1.0, 0.0], [0.5, 0.5]])
    q = np.array([[0.5, 0.5], [0.0, 0.0]])
    d = bhattacharyya(p, q)
    # sqrt(1 - sqrt(1 * 0.5)) = sqrt(1 - 0.70711) = 0.54120; identical -> 0; empty -> 1.
    assert d[0, 0] == pytest.approx(0.541196, abs=1e-6)
    assert d[1, 0] == pytest.approx(0.0, abs=1e-7)
    assert d[0, 1] == 1.0 and d[1, 1] == 1.0


def test_torso_histogram_sees_the_torso_colour():
    box = (100, 50, 40, 120)
    hist = torso_histograms(scene([(box, RED)]), np.array([box], float), params=TrackingParams())[0]
    other = torso_histograms(scene([(box, BLUE)]), np.array([box], float), params=TrackingParams())[0]
    assert hist.sum() == pytest.approx(1.0)
    assert bhattacharyya(hist[None], other[None])[0, 0] > 0.9  # red and blue torsos share no bin


def crossing(frames=30):
    """Two people walking towards each other on the same row, boxes overlapping mid-way."""
    for t in range(frames):
        a = (100 + 12 * t, 120, 40, 120)
        b = (100 + 12 * (frames - 1) - 12 * t, 124, 40, 120)
        yield t + 1, a, b


def test_two_people_crossing_keep_their_ids():
    tracker = PersonTracker(params=TrackingParams(n_init=1))
    first = last = None
    for frame, a, b in crossing():
        out = step(tracker, [(a, RED), (b, BLUE)], frame)
        ids = (id_of(out, a), id_of(out, b))
        first = first or ids
        last = ids
    assert first == (1, 2)
    assert last == (1, 2)


def test_crossing_without_appearance_still_kept_by_motion():
    # No image: the Kalman filter's velocity alone carries both through the crossing ...
    tracker = PersonTracker(params=TrackingParams(n_init=1))
    paper = Matcher(params=MatchingParams())
    for frame, a, b in crossing():
        dets = Detections(np.array([a, b], float), np.ones(2))
        out = tracker.update(dets, frame)
        theirs = paper.update(dets, frame)
    assert (id_of(out, a), id_of(out, b)) == (1, 2)
    # ... where the paper's nearest-box matching swaps them (the scene is a real test).
    assert (id_of(theirs, a), id_of(theirs, b)) == (2, 1)


def occlusion(tracker, gap, *, with_image=True):
    """Red walks right for 10 frames, is hidden ``gap`` frames, then reappears walking back
    from 150 px behind where it vanished (out of the motion model's reach); blue stands still
    throughout. Returns (red's id before, red's id after, blue's ids)."""
    blue = ((500, 120, 40, 120), BLUE)
    frame, before, blue_ids = 0, None, set()

    def feed(people):
        nonlocal frame
        frame += 1
        boxes = np.array([b for b, _ in people], float)
        out = tracker.update(Detections(boxes, np.ones(len(boxes))), frame,
                             image=scene(people) if with_image else None)
        blue_ids.add(id_of(out, blue[0]))
        return out

    for t in range(10):
        red = (100 + 8 * t, 120, 40, 120)
        before = id_of(feed([(red, RED), blue]), red)
    for _ in range(gap):
        feed([blue])
    for t in range(5):
        red = (30 - 8 * t + 150, 120, 40, 120)
        out = feed([(red, RED), blue])
    return before, id_of(out, red), blue_ids


def test_occluded_person_reidentified_within_the_limit():
    params = TrackingParams(n_init=1, max_lost=3, reid_frames=20)
    before, after, blue = occlusion(PersonTracker(params=params), 10)
    assert before == 1 and after == 1
    assert blue == {2}


def test_occluded_person_gets_a_new_id_after_the_limit():
    params = TrackingParams(n_init=1, max_lost=3, reid_frames=20)
    before, after, blue = occlusion(PersonTracker(params=params), 25)
    assert before == 1 and after == 3
    assert blue == {2}


def test_reidentification_needs_appearance():
    params = TrackingParams(n_init=1, max_lost=3, reid_frames=20)
    before, after, _ = occlusion(PersonTracker(params=params), 10, with_image=False)
    assert before == 1 and after == 3


def test_low_score_box_keeps_a_confirmed_track_alive():
    params = TrackingParams(n_init=3, high_score=0.5, low_score=0.1, new_score=0.5, max_lost=2, reid_frames=0)
    tracker = PersonTracker(params=params)
    ids = []
    for t in range(20):
        box = (100 + 5 * t, 100, 40, 120)
        score = 1.0 if t < 5 or t >= 15 else 0.2  # frames 6-15: only a weak detection
        out = tracker.update(Detections(np.array([box], float), np.array([score])), t + 1)
        ids.append(id_of(out, box))
    # Tentative on frames 1-2 (no id shown), confirmed on 3, then one id throughout.
    assert ids[:2] == [0, 0]
    assert set(ids[2:]) == {1}
    assert tracker.tracks[0].state == CONFIRMED


def test_without_the_low_score_boxes_the_track_is_lost():
    params = TrackingParams(n_init=3, high_score=0.5, low_score=0.1, new_score=0.5, max_lost=2, reid_frames=0)
    tracker = PersonTracker(params=params)
    ids = []
    for t in range(20):
        box = (100 + 5 * t, 100, 40, 120)
        score = 1.0 if t < 5 or t >= 15 else 0.05  # below low_score: ignored
        out = tracker.update(Detections(np.array([box], float), np.array([score])), t + 1)
        ids.append(id_of(out, box))
    assert set(ids[2:5]) == {1}
    assert set(ids[5:15]) == {0}
    assert ids[-1] == 2


def test_low_score_box_does_not_start_a_track():
    params = TrackingParams(n_init=1, high_score=0.5, low_score=0.1, new_score=0.5)
    tracker = PersonTracker(params=params)
    for t in range(10):
        out = tracker.update(Detections(np.array([(100 + 5 * t, 100, 40, 120)], float), np.array([0.3])), t + 1)
        assert len(out) == 0
    assert tracker.tracks == []


def test_confirmed_only_after_n_init_consecutive_hits():
    tracker = PersonTracker(params=TrackingParams(n_init=3))
    box = np.array([(100, 100, 40, 120)], float)
    shown = []
    for frame in range(1, 8):  # frame 3 missed: the tentative track is dropped
        dets = Detections.empty() if frame == 3 else Detections(box, np.ones(1))
        shown.append(len(tracker.update(dets, frame)))
    assert shown == [0, 0, 0, 0, 0, 1, 1]


def test_missing_boxes_follow_the_constant_velocity_prediction():
    tracker = PersonTracker(params=TrackingParams(n_init=1, max_lost=5))
    for t in range(30):
        tracker.update(Detections(np.array([(100 + 4 * t, 100, 40, 120)], float), np.ones(1)), t + 1)
    tracker.update(Detections.empty(), 31)
    (x, y, w, h), = tracker.missing_boxes(31)
    # Frame 31 would have had x = 100 + 4 * 30 = 220: the filter has learnt the 4 px/frame.
    assert x == pytest.approx(220, abs=1.0) and y == pytest.approx(100, abs=1.0)


def random_scene(seed):
    rng = np.random.default_rng(seed)
    starts = rng.uniform([0, 0], [500, 200], size=(6, 2))
    vel = rng.uniform(-6, 6, size=(6, 2))
    for frame in range(1, 41):
        boxes = [(*(s + v * frame), 40, 110) for s, v in zip(starts, vel) if rng.random() > 0.2]
        yield frame, np.array(boxes, float).reshape(-1, 4), rng.uniform(0.2, 3.0, len(boxes))


def test_same_input_same_ids():
    runs = []
    for _ in range(2):
        tracker = PersonTracker()
        ids = []
        for frame, boxes, scores in random_scene(3):
            ids.append(tracker.update(Detections(boxes, scores), frame).track_ids.tolist())
        runs.append(ids)
    assert runs[0] == runs[1]
    assert any(runs[0])  # somebody was tracked, so the comparison means something


def test_auto_picks_the_paper_matcher_for_the_paper_role_logics():
    for mode, kind in (("paper", Matcher), ("exponential", Matcher), ("ours", PersonTracker)):
        assert isinstance(make_tracker(matching=MatchingParams(), tracking=TrackingParams(), role_mode=mode), kind)
    assert isinstance(make_tracker(matching=MatchingParams(kind="kalman"), tracking=TrackingParams(),
                                   role_mode="paper"), PersonTracker)
    with pytest.raises(ValueError):
        make_tracker(matching=MatchingParams(kind="nope"), tracking=TrackingParams(), role_mode=RoleParams().mode)


def test_show_tentative_returns_every_new_box_with_the_id_it_keeps():
    tracker = PersonTracker(params=TrackingParams(n_init=3, show_tentative=True))
    ids = []
    for frame in range(1, 6):
        out = tracker.update(Detections(np.array([(100 + 3 * frame, 100, 40, 120)], float), np.ones(1) * 2), frame)
        ids.append(out.track_ids.tolist())
    assert ids == [[1]] * 5


def test_kalman_prediction_covariance_hand_computed():
    tracker = PersonTracker()
    mean, cov = tracker._initiate(np.array([50.0, 80.0, 0.4, 100.0]))
    mean, cov = tracker._predict(mean[None], cov[None], 1)
    # var(x) = (2 * h / 20)^2 + (10 * h / 160)^2 [velocity carried in] + (h / 20)^2 [process noise]
    #        = 100 + 39.0625 + 25 at h = 100; the mean does not move (no velocity yet).
    assert cov[0, 0, 0] == pytest.approx(164.0625)
    assert cov[0, 0, 4] == pytest.approx(39.0625)  # cov(x, vx) = var(vx) after one step
    np.testing.assert_allclose(mean[0, :4], [50.0, 80.0, 0.4, 100.0])


def test_second_box_on_a_tracked_person_starts_no_track():
    # HOG often finds one person twice (whole body and a shorter box at another pyramid level):
    # IoU of (100, 100, 40, 120) and (100, 130, 40, 90) = 3600 / 4800 = 0.75.
    def run(birth_iou):
        tracker = PersonTracker(params=TrackingParams(n_init=2, birth_iou=birth_iou))
        ids = set()
        for t in range(10):
            body = (100 + 3 * t, 100, 40, 120)
            part = (100 + 3 * t, 130, 40, 90)
            out = tracker.update(Detections(np.array([body, part], float), np.array([2.0, 1.5])), t + 1)
            ids |= set(out.track_ids.tolist())
        return ids

    assert run(0.5) == {1}
    assert run(1.0) == {1, 2}  # without the check the second box becomes a second person


def test_a_person_apart_from_the_tracked_one_still_starts_a_track():
    # IoU of (100, 100, 40, 120) and (130, 100, 40, 120) = 1200 / 8400 = 0.14, under 0.5.
    tracker = PersonTracker(params=TrackingParams(n_init=2, birth_iou=0.5))
    for t in range(5):
        out = tracker.update(Detections(np.array([(100, 100, 40, 120), (130, 100, 40, 120)], float),
                                        np.array([2.0, 2.0])), t + 1)
    assert sorted(out.track_ids.tolist()) == [1, 2]


def stop_while_hidden(recover_iou):
    """A person walks right at 10 px/frame for 10 frames, is missed 8 frames while stopping,
    and is found where they were last seen: the velocity carries the prediction 90 px on
    (IoU 0, centre 0.75 heights away: cost 1 + 0.5 * 0.75 > max_cost 1.2). No image, so no
    re-identification by appearance. Returns the ids before and after."""
    tracker = PersonTracker(params=TrackingParams(n_init=1, max_lost=30, recover_iou=recover_iou))
    for t in range(10):
        before = tracker.update(Detections(np.array([(100 + 10 * t, 100, 40, 120)], float), np.ones(1)), t + 1)
    for t in range(10, 18):
        tracker.update(Detections.empty(), t + 1)
    after = tracker.update(Detections(np.array([(191, 100, 40, 120)], float), np.ones(1)), 19)
    return before.track_ids.tolist(), after.track_ids.tolist()


def test_person_stopping_while_hidden_is_recovered_from_the_last_box():
    assert stop_while_hidden(0.5) == ([1], [1])
    assert stop_while_hidden(1.0) == ([1], [2])  # without it: a new person


def test_a_shorter_box_on_the_same_person_stays_in_the_gate():
    # 10 frames at height 120, then HOG's shorter box (height 80, the predicted centre (140, 160)
    # and aspect): squared Mahalanobis distance 14.6 with the gate's height noise at 120 / 20 =
    # 6 px, over the gate of 9.49; 7.3 with it doubled.
    def after(noise):
        tracker = PersonTracker(params=TrackingParams(n_init=1, gate_height_noise=noise, recover_iou=1.0))
        for t in range(10):
            tracker.update(Detections(np.array([(100 + 2 * t, 100, 40, 120)], float), np.ones(1)), t + 1)
        out = tracker.update(Detections(np.array([(140 - 40 / 3, 120, 80 / 3, 80)], float), np.ones(1)), 11)
        return out.track_ids.tolist()

    assert after(2.0) == [1]
    assert after(1.0) == [2]  # gated out: a second person


class _Fixed:
    """Stands in for a frame's lazily computed histograms."""

    def __init__(self, features):
        self.features, self.asked = features, set()

    def get(self, index):
        self.asked |= {int(j) for j in index}
        return self.features[np.asarray(index, int)]


def test_appearance_on_disputed_pairs_only_assigns_as_on_every_pair():
    rng = np.random.default_rng(5)
    p = TrackingParams(appearance_weight=0.3)
    tracker = PersonTracker(params=p)
    asked_fewer = 0
    for _ in range(200):
        t, n = rng.integers(1, 6, size=2)
        cost = np.where(rng.random((t, n)) < 0.4, rng.uniform(0, 1.2, (t, n)), 1e9)
        tracks = [PersonTrack(i, np.zeros(8), np.eye(8), 0, 0, feature=rng.dirichlet(np.ones(4))) for i in range(t)]
        features = _Fixed(rng.dirichlet(np.ones(4), size=n))
        dets = np.arange(n)
        full = cost + p.appearance_weight * bhattacharyya(np.stack([k.feature for k in tracks]), features.features)
        lazy = tracker._with_appearance(cost, tracks, features, dets)
        assert tracker._assign(lazy, p.max_cost) == tracker._assign(full, p.max_cost)
        asked_fewer += len(features.asked) < n
    assert asked_fewer > 50  # and it did skip histograms


def scene_clipped(people) -> np.ndarray:
    """:func:`scene` with boxes clipped to the frame."""
    image = np.full((H, W, 3), 110, np.uint8)
    for (x, y, w, h), colour in people:
        x0, y0, x1, y1 = max(int(round(x)), 0), max(int(round(y)), 0), min(int(round(x + w)), W), min(int(round(y + h)), H)
        if x1 > x0 and y1 > y0:
            image[y0:y1, x0:x1] = (50, 50, 50)
            image[max(int(y + 0.15 * h), 0):int(y + 0.65 * h), x0:x1] = colour
    return image


def leave_and_enter(gap, row_a=20, row_b=240):
    """A walks right along row ``row_a`` at 4 px/frame and leaves at the right edge; ``gap``
    frames later B, dressed alike, enters at the right edge on row ``row_b``, walking left.
    Returns (A's id, B's id)."""
    tracker = PersonTracker(params=TrackingParams(n_init=1))
    frame = 0

    def feed(boxes):
        nonlocal frame
        frame += 1
        b = np.array(boxes, float).reshape(-1, 4)
        return tracker.update(Detections(b, np.ones(len(b))), frame, image=scene_clipped([(x, RED) for x in boxes]))

    for x in range(400, W - 32 + 1, 4):
        a = feed([(x, row_a, 32, 80)]).track_ids.tolist()
    for _ in range(gap):
        feed([])
    for t in range(6):
        b = feed([(W - 32 - 4 * t, row_b, 32, 80)]).track_ids.tolist()
    return a, b


def test_someone_entering_elsewhere_does_not_take_the_id_of_someone_who_left():
    # A's 4 px/frame carries A's last box out of the frame within the 30 or 50 frames: A left
    # the view. The reach the tracker used to give, 1 + 0.05 x 50 heights (280 px) from A's
    # last box in any direction, gave B, 220 px lower, A's id at 50 (as on rendered Zara01).
    assert leave_and_enter(50) == ([1], [2])
    assert leave_and_enter(30) == ([1], [2])


def test_someone_off_a_hidden_persons_path_does_not_take_their_id():
    """A walks right at 2 px/frame and vanishes mid-frame for 50 frames; then B, dressed alike,
    appears 100 px on and 220 px (2.75 heights) below where A vanished, off A's path. A's own
    displacement reaches 100 px along the path, plus 1 height and half of 100 px across it (130
    px): B is someone else. The old reach (1 + 0.05 x 50 heights = 280 px in any direction, B
    at 242 px) gave B A's id. Returns (A's id, B's id)."""
    tracker = PersonTracker(params=TrackingParams(n_init=1))
    for t in range(20):
        a = (260 + 2 * t, 20, 32, 80)
        first = tracker.update(Detections(np.array([a], float), np.ones(1)), t + 1, image=scene([(a, RED)]))
    for t in range(20, 70):
        tracker.update(Detections.empty(), t + 1, image=scene([]))
    for t in range(70, 75):
        b = (400 + 2 * (t - 70), 240, 32, 80)
        out = tracker.update(Detections(np.array([b], float), np.ones(1)), t + 1, image=scene([(b, RED)]))
    assert (first.track_ids.tolist(), out.track_ids.tolist()) == ([1], [2])


def test_person_walking_on_behind_a_companion_keeps_their_id():
    """A (red, 4 px/frame) catches up with B (blue, 3 px/frame, in front of A), is hidden by
    B from the first frame their boxes overlap until A is clear of B again (63 frames, past
    ``max_lost``: only appearance can bring A back), then walks on ahead."""
    tracker = PersonTracker(params=TrackingParams(n_init=1))
    a_ids, b_ids = set(), set()
    for t in range(110):
        a, b = (130 + 4 * t, 100, 32, 80), (200 + 3 * t, 120, 32, 80)
        hidden = a[0] + a[2] > b[0] and a[0] < b[0] + b[2]
        people = [(b, BLUE)] if hidden else [(a, RED), (b, BLUE)]
        boxes = np.array([box for box, _ in people], float)
        out = tracker.update(Detections(boxes, np.ones(len(boxes))), t + 1, image=scene_clipped(people))
        if not hidden:
            a_ids.add(id_of(out, a))
        b_ids.add(id_of(out, b))
    assert a_ids == {1} and b_ids == {2}


def hidden_walker(step):
    """A (red) walks right at 4 px/frame for 20 frames, is hidden for 60 frames while walking on
    (past ``max_lost`` 3: only appearance can bring A back) and is seen for 5 more; ``step`` 2
    keeps every second frame (the same walk at half the frame rate: 8 px/frame, 30 hidden
    frames). Blue stands still at the right. Returns A's ids before and after."""
    tracker = PersonTracker(params=TrackingParams(n_init=1, max_lost=3))
    blue = ((560, 200, 32, 80), BLUE)
    for k, t in enumerate(range(0, 85, step)):
        a = ((40 + 4 * t, 60, 32, 80), RED)
        people = [blue] if 20 <= t < 80 else [a, blue]
        boxes = np.array([box for box, _ in people], float)
        out = tracker.update(Detections(boxes, np.ones(len(boxes))), k + 1, image=scene(people))
        if t < 20:
            before = id_of(out, a[0])
    return before, id_of(out, a[0])


def test_hidden_walker_reidentified_at_either_frame_rate():
    # A reappears 240 px (3 heights) from where A was last seen, where A's own displacement
    # per frame carries A over the gap, at either rate. The reach the tracker used to give,
    # 1 + 0.05 heights per frame, was 4 heights after 60 frames but 2.5 after 30: at half the
    # frame rate A came back as someone new.
    assert hidden_walker(1) == (1, 1)
    assert hidden_walker(2) == (1, 1)


def test_someone_entering_where_another_left_gets_a_new_id():
    # A's box carried by A's 4 px/frame over the 50 frames lies wholly outside the frame: A
    # left the view, so B is someone new, although B enters where A was last seen.
    assert leave_and_enter(50, row_a=100, row_b=100) == ([1], [2])
