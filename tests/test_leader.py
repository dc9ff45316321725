"""LeaderTracker (paper 5): init on the first leader box, integrity checks against the evidence,
lost / none states, re-acquisition from the leader's person box."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from groupleader.core.types import LEADER, MEMBER, Detections, Frame, LeaderState
from groupleader.detect.motion import difference_mask
from groupleader.track.leader import LeaderTracker, TrackCheck
from groupleader.track.params import DSSTParams, LeaderCheckParams

SIZE = (240, 320)


def _texture(seed=0, shape=(40, 24)):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur((rng.random((*shape, 3)) * 255).astype(np.uint8), (0, 0), 2.0)


def _frame(index, tex=None, x=100, y=100, background=None):
    img = np.full((*SIZE, 3), 100, np.uint8) if background is None else background.copy()
    if tex is not None:
        img[y : y + tex.shape[0], x : x + tex.shape[1]] = tex
    return Frame(index=index, time_ns=index * 40_000_000, image=img)


def _dets(*boxes, ids=None, roles=None):
    return Detections(np.array(boxes, float).reshape(-1, 4), np.ones(len(boxes)),
                      np.array(ids if ids is not None else range(1, len(boxes) + 1)),
                      np.array(roles if roles is not None else [LEADER] * len(boxes), dtype=object))


def test_none_before_leader_then_tracks_with_heading():
    tex = _texture()
    lt = LeaderTracker()
    for k in (1, 2):
        state = lt.update(_frame(k, tex), None)
        assert state.source == "none" and state.box is None and state.heading is None and not state.lost
    first = lt.update(_frame(3, tex), (100, 100, 24, 40), track_id=7)
    assert first.box == (100.0, 100.0, 24.0, 40.0) and first.source == "detection" and first.track_id == 7
    for k in range(1, 6):  # 2 px/frame to the right
        x = 100 + 2 * k
        state = lt.update(_frame(3 + k, tex, x=x), None, detections=_dets((x, 100, 24, 40), ids=[7], roles=[LEADER]))
        assert state.source == "tracker" and state.track_id == 7
        assert abs(state.box[0] + state.box[2] / 2 - (112 + 2 * k)) < 1.5
    assert state.heading[0] > 1.0 and abs(state.heading[1]) < 0.5
    assert state.magnitude == np.hypot(*state.heading)


def test_lost_on_low_psr_then_reinitialised_from_next_box():
    tex = _texture(1)
    lt = LeaderTracker()
    lt.update(_frame(1, tex), (100, 100, 24, 40))
    assert lt.update(_frame(2, tex), (100, 100, 24, 40)).source == "tracker"
    assert lt.inits == 1  # an agreeing box while tracking does not reset
    gone = lt.update(_frame(3), None)  # the leader vanishes from a flat background
    assert gone.lost and gone.source == "lost" and gone.box is None and gone.heading is None
    assert lt.reason == "psr"
    assert lt.update(_frame(4), None).source == "lost"  # sticky without a box
    back = lt.update(_frame(5, tex, x=200, y=150), (200, 150, 24, 40))
    assert back.source == "detection" and back.box == (200.0, 150.0, 24.0, 40.0) and lt.inits == 2
    follow = lt.update(_frame(6, tex, x=202, y=150), None)
    assert follow.source == "tracker" and abs(follow.box[0] + follow.box[2] / 2 - 214) < 1.5


def _two(index, tex, other, far=(10, 10)):
    frame = _frame(index, tex)
    frame.image[far[1] : far[1] + other.shape[0], far[0] : far[0] + other.shape[1]] = other
    return frame


def test_reinit_after_persistent_disagreement_when_the_box_looks_like_the_leader():
    tex = _texture(2)
    lt = LeaderTracker(dsst=DSSTParams(reinit_frames=2, reinit_iou=0.3),
                       check=LeaderCheckParams(appearance_ratio=1.0, follow_role_box=False))
    lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
    far = (10, 10, 24, 40)  # the role logic says the leader (same track) is elsewhere, and he is there too
    assert lt.update(_two(2, tex, tex), far, track_id=3).box != far and lt.inits == 1
    state = lt.update(_two(3, tex, tex), far, track_id=3)
    assert state.box == (10.0, 10.0, 24.0, 40.0) and state.source == "detection" and lt.inits == 2


def test_leader_id_slid_onto_someone_unlike_keeps_the_tracker():
    """Nearest-box matching hands the leader's id to a neighbour who looks different: the tracker
    stays on the leader and the id stops counting as the leader's (``follow_role_box`` off; by
    default the role logic's box wins)."""
    tex, other = _texture(2), _texture(11)
    lt = LeaderTracker(dsst=DSSTParams(reinit_frames=2, reinit_iou=0.3),
                       check=LeaderCheckParams(appearance_ratio=1.0, follow_role_box=False))
    lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
    far = (10, 10, 24, 40)
    for k in (2, 3, 4, 5):
        state = lt.update(_two(k, tex, other), far, track_id=3)
        assert state.source == "tracker" and abs(state.box[0] - 100) < 1.5 and lt.inits == 1
    assert state.track_id is None  # the leader's person box is unknown now
    default = LeaderTracker(dsst=DSSTParams(reinit_frames=2, reinit_iou=0.3))
    default.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
    default.update(_two(2, tex, other), far, track_id=3)
    assert default.update(_two(3, tex, other), far, track_id=3).source == "detection"


def test_by_default_the_same_track_elsewhere_never_pulls_the_tracker():
    """Paper 5.1 feeds the tracker the first leader box only (reinit_frames = 0): the role logic's
    box of the same track away from the tracked one, however long, leaves the tracker on its
    person; a leader box of another track still re-initialises (next test)."""
    tex = _texture(2)
    lt = LeaderTracker()
    lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
    for k in range(2, 12):
        state = lt.update(_two(k, tex, _texture(11)), (10, 10, 24, 40), track_id=3)
        assert state.source == "tracker" and abs(state.box[0] - 100) < 1.5
    assert lt.inits == 1


def test_lost_track_recovered_from_the_person_box_that_looks_like_the_leader():
    """Lost (PSR) with no leader box to re-acquire from: of the person boxes near where the track
    was lost, the one that looks like the leader did on the first frame re-initialises it; a
    person who looks different, or one too far away, does not."""
    tex, other = _texture(4), _texture(12)

    def run(check):
        lt = LeaderTracker(check=check)
        lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
        assert lt.update(_frame(2), None, detections=Detections.empty()).source == "lost"  # gone: flat frame
        frame = _two(3, other, tex, far=(130, 100))  # someone unlike him where he was, he a bit right
        frame.image[100:140, 100:124] = other
        dets = _dets((100, 100, 24, 40), (130, 100, 24, 40), ids=[8, 5], roles=[MEMBER, MEMBER])
        return lt, lt.update(frame, None, detections=dets)

    lt, state = run(LeaderCheckParams(recover_similarity=0.3))
    assert state.source == "detection" and state.box == (130.0, 100.0, 24.0, 40.0) and state.track_id == 5
    assert lt.inits == 2
    assert run(LeaderCheckParams(recover_similarity=None))[1].source == "lost"
    assert run(LeaderCheckParams(recover_similarity=0.3, recover_heights=0.1))[1].source == "lost"  # out of reach


def test_new_leader_track_reinitialises_at_once():
    tex = _texture(3)
    lt = LeaderTracker()
    lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
    other = (10, 10, 24, 40)
    state = lt.update(_frame(2, tex), other, track_id=9)  # the role logic named someone else
    assert state.source == "detection" and state.box == (10.0, 10.0, 24.0, 40.0) and state.track_id == 9


def _still_scene():
    """A textured static sign on a textured background: what the DSST keeps once the person left."""
    rng = np.random.default_rng(5)
    background = cv2.GaussianBlur((rng.random((*SIZE, 3)) * 255).astype(np.uint8), (0, 0), 3.0)
    return background


def test_box_left_on_still_background_is_lost_then_reacquired():
    """The person the tracker follows leaves; the box stays on the static textured background
    (high PSR, so PSR alone never notices): lost within ``still_frames`` frames, re-acquired when
    the leader's box comes back, and nothing between is reported as the leader's position."""
    check = LeaderCheckParams()
    background = _still_scene()
    # The person fills a third of the box; the rest of the box is the background's texture, so
    # once the person is gone the filter still finds most of what it learned.
    person = np.full((56, 10, 3), (40, 60, 200), np.uint8)
    lt = LeaderTracker(check=check)
    grays = []

    def step(index, px, box, dets):
        frame = _frame(index, person if px is not None else None, *(px or (0, 0)), background=background)
        grays.append(cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY))
        mask = difference_mask(*grays[-3:]) if len(grays) >= 3 else None
        return lt.update(frame, box, track_id=None if box is None else 4, detections=dets, mask=mask)

    box = (150, 90, 30, 60)
    assert step(1, (160, 92), box, _dets(box, ids=[4])).source == "detection"
    assert step(2, (160, 92), box, _dets(box, ids=[4])).source == "tracker"
    # The person vanishes (walked out of view): nobody detected, nothing moves in the box.
    states = [step(k, None, None, Detections.empty()) for k in range(3, 3 + check.still_frames + 4)]
    sources = [s.source for s in states]
    assert "lost" in sources
    first_lost = sources.index("lost")
    assert first_lost <= check.still_frames + 2  # the frame the person left moves pixels
    assert all(s.psr > DSSTParams().psr_threshold for s in states[:first_lost])  # PSR never noticed
    assert lt.reason == "still", [round(s.psr or 0, 1) for s in states]
    assert all(s.box is None and s.heading is None for s in states[first_lost:])
    # The leader's box comes back elsewhere: re-acquired from it.
    k = 3 + len(states)
    back = (60, 120, 30, 60)
    state = step(k, (70, 122), back, _dets(back, ids=[4]))
    assert state.source == "detection" and state.box == (60.0, 120.0, 30.0, 60.0) and state.track_id == 4
    state = step(k + 1, (72, 122), None, _dets((62, 120, 30, 60), ids=[4]))
    assert state.source == "tracker" and abs(state.box[0] - 62) < 2


def test_psr_counts_consecutive_low_frames_only():
    tc = TrackCheck(params=LeaderCheckParams(psr_frames=3), psr_threshold=5.0)
    box = (100, 100, 24, 40)
    # low, low, high resets the count; then three lows in a row: lost on the third.
    assert [tc.update(box, v) for v in (4.0, 4.9, 5.0, 1.0, 2.0, 3.0)] == [None] * 5 + ["psr"]
    assert TrackCheck(params=LeaderCheckParams(psr_frames=1), psr_threshold=5.0).update(box, 4.9) == "psr"


def test_one_frame_psr_dip_does_not_hand_the_tracker_to_a_slid_id():
    """The checks saw the leader's id slide onto someone unlike him, away from the tracked box
    (nearest-box matching after a miss); a passer-by then occludes the leader for one frame and
    the PSR dips. Re-acquiring from that id's box would hand the tracker to the neighbour, so the
    dip has to last ``psr_disputed_frames`` frames; without a role box to re-acquire from, or at
    1, it is lost at once as before."""
    tex, other = _texture(2), _texture(11)
    far = (10, 10, 24, 40)  # where the slid id's (role leader) box is: on someone else

    def run(n, role_box=far):
        lt = LeaderTracker(dsst=DSSTParams(psr_threshold=7.0), check=LeaderCheckParams(psr_disputed_frames=n))
        lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=3)
        dets = _dets(far, ids=[3], roles=[LEADER])
        for k in range(2, 6):
            assert lt.update(_two(k, tex, other), far, track_id=3, detections=dets).source == "tracker"
        assert lt._check.switched == {3}
        occluded = _two(6, tex, other)
        occluded.image[100:140, 100:124] = (np.random.default_rng(1).random((40, 24, 3)) * 255).astype(np.uint8)
        dip = lt.update(occluded, role_box, track_id=3, detections=dets)
        reason, inits = lt.reason, lt.inits
        return dip, reason, inits, lt.update(_two(7, tex, other), far, track_id=3, detections=dets)

    dip, reason, inits, after = run(2)
    assert dip.source == "tracker" and dip.psr < 7.0 and abs(dip.box[0] - 100) < 1.5 and inits == 1
    assert after.source == "tracker" and abs(after.box[0] - 100) < 1.5 and after.psr > 7.0
    dip, reason, inits, _ = run(1)  # as before: lost, re-acquired from the neighbour's box
    assert dip.source == "detection" and dip.box == (10.0, 10.0, 24.0, 40.0) and inits == 2
    dip, reason, _, _ = run(2, role_box=None)  # no disputed box: the dip alone is a loss
    assert dip.source == "lost" and reason == "psr"


def test_leader_track_seen_elsewhere_is_lost():
    check = LeaderCheckParams()
    tc = TrackCheck(params=check)
    box = (100, 100, 24, 40)
    for _k in range(check.elsewhere_frames - 1):
        assert tc.update(box, 20.0, boxes=np.array([[10, 10, 24, 40], [101, 100, 24, 40]]),
                         track_ids=np.array([4, 8]), leader_id=4) is None
    assert tc.update(box, 20.0, boxes=np.array([[10, 10, 24, 40]]), track_ids=np.array([4]), leader_id=4) == "elsewhere"
    tc.reset()
    # Covered by a person box on every frame: never lost, however long.
    for _ in range(3 * check.uncovered_frames):
        assert tc.update(box, 20.0, boxes=np.array([[102, 101, 24, 40]]), track_ids=np.array([8]), leader_id=4) is None


def test_box_mostly_outside_the_frame_is_lost():
    """The leader walks out of view and the filter's box follows him off the edge: lost once more
    than ``outside_share`` of the box is outside the frame (hand-computed shares)."""
    from groupleader.track.leader import outside

    assert outside((0, 0, 10, 20), (100, 200)) == 0.0
    assert outside((195, 0, 10, 20), (100, 200)) == 0.5  # 5 of 10 columns past x = 200
    assert abs(outside((-6, 90, 10, 20), (100, 200)) - (1 - 4 * 10 / 200)) < 1e-12  # left and bottom
    tc = TrackCheck(params=LeaderCheckParams(outside_share=0.5))
    assert tc.update((194, 10, 10, 20), 20.0, frame_shape=(100, 200)) is None  # 40 % outside
    assert tc.update((196, 10, 10, 20), 20.0, frame_shape=(100, 200)) == "outside"  # 60 %
    assert TrackCheck(params=LeaderCheckParams(outside_share=None)).update((196, 10, 10, 20), 20.0,
                                                                           frame_shape=(100, 200)) is None


def test_own_track_beside_the_box_is_not_elsewhere():
    """The leader's id seen on the person at his shoulder (centre 0.35 box heights away, no
    overlap) is not evidence that the box left him; 1.5 heights away it is."""
    box = (100, 100, 12, 40)
    beside, far = np.array([[114, 100, 12, 40]]), np.array([[160, 100, 12, 40]])  # 14 px = 0.35 h; 60 px
    for params, other, expected in ((LeaderCheckParams(), beside, None), (LeaderCheckParams(), far, "elsewhere"),
                                    (LeaderCheckParams(beside_heights=0.0), beside, "elsewhere")):
        tc = TrackCheck(params=params)
        verdicts = [tc.update(box, 20.0, boxes=other, track_ids=np.array([4]), leader_id=4)
                    for _ in range(params.elsewhere_frames)]
        assert verdicts[-1] == expected and verdicts[:-1] == [None] * (params.elsewhere_frames - 1)


def test_uncovered_still_box_beside_a_person_is_not_still():
    """An uncovered box with nothing moving in it and unlike the leader counts as resting on the
    background, unless a person box stands at its shoulder (one of a standing group HOG misses)."""
    box, still_mask = (100, 100, 12, 40), np.zeros((200, 300), np.uint8)
    for others, expected in ((np.array([[114, 100, 12, 40]]), None), (np.array([[200, 100, 12, 40]]), "still")):
        tc = TrackCheck(params=LeaderCheckParams())
        tc.moved = True  # it held a moving person once
        verdicts = [tc.update(box, 20.0, boxes=others, track_ids=np.array([8]), leader_id=None, mask=still_mask,
                              appearance=lambda b: 0.1) for _ in range(LeaderCheckParams().still_frames)]
        assert verdicts[-1] == expected


def test_person_tracker_id_back_on_the_box_is_the_leader_again():
    """The checks saw id 4 slide off the leader (seen away, looking less like him). Later id 4 is
    on the tracked box: with the nearest-box matcher the tracker followed the neighbour
    ("other"); the person tracker hands an id back when it re-identifies its owner, so id 4 is
    the leader's own track again."""
    box = (100, 100, 12, 40)
    far, on = np.array([[200, 100, 12, 40]]), np.array([[101, 100, 12, 40]])
    looks = {tuple(map(float, far[0])): 0.1}
    verdicts = {}
    for person_tracker in (False, True):
        tc = TrackCheck(params=LeaderCheckParams(jump_heights=None), person_tracker=person_tracker)
        for _ in range(3):
            tc.update(box, 20.0, boxes=far, track_ids=np.array([4]), leader_id=4,
                      appearance=lambda b: looks.get(tuple(map(float, b)), 0.5))
        assert tc.switched == {4} and tc.own_id is None
        verdicts[person_tracker] = [tc.update(box, 20.0, boxes=on, track_ids=np.array([4]), leader_id=4)
                                    for _ in range(3)]
        assert (tc.own_id, tc.switched) == ((4, set()) if person_tracker else (None, {4}))
    assert verdicts == {False: [None, None, "other"], True: [None, None, None]}


def test_uncovered_too_long_is_lost_even_when_moving():
    check = LeaderCheckParams()
    tc = TrackCheck(params=check)
    moving = np.full((200, 200), 255, np.uint8)  # every pixel changed
    verdicts = [tc.update((50, 50, 20, 40), 20.0, boxes=np.zeros((0, 4)), track_ids=np.zeros(0, int),
                          leader_id=None, mask=moving) for _ in range(check.uncovered_frames)]
    assert verdicts[:-1] == [None] * (check.uncovered_frames - 1) and verdicts[-1] == "uncovered"


def test_demoted_leader_or_long_gap_means_no_leader():
    tex = _texture(7)
    lt = LeaderTracker(check=LeaderCheckParams(leader_gap=3))
    lt.update(_frame(1, tex), (100, 100, 24, 40), track_id=2)
    state = lt.update(_frame(2, tex), None, detections=_dets((100, 100, 24, 40), ids=[2], roles=[MEMBER]))
    assert state.source == "none" and state.box is None and state.track_id is None
    lt.update(_frame(3, tex), (100, 100, 24, 40), track_id=2)
    sources = [lt.update(_frame(k, tex), None).source for k in (4, 5, 6, 7)]
    assert sources == ["tracker", "tracker", "none", "none"]


def test_leader_state_box_matches_source():
    with pytest.raises(ValueError, match="lost and none have none"):
        LeaderState(box=(0, 0, 1, 1), psr=1.0, lost=True, source="lost")
    with pytest.raises(ValueError, match="unknown leader source"):
        LeaderState(box=None, psr=None, lost=False, source="gone")


def test_synthetic_scene_box_on_nobody_is_lost_within_25_frames_then_reacquired():
    """A rendered museum scene (exact GT): the role logic names a box on the bare wall (a false
    positive), the detector sees the real people. The box must not rest on nobody for more than
    25 frames without being marked lost, and the real leader's box re-acquires the track."""
    from groupleader.synth.render import iter_scenario_frames

    check = LeaderCheckParams()
    lt = LeaderTracker(check=check)
    motion_grays, states, gts = [], [], []
    wall = (20.0, 40.0, 50.0, 120.0)  # top-left of the room: wall, nobody ever stands there
    for k, image, rows in iter_scenario_frames("transitory", frames=50):
        people = [r for r in rows if not r.get("static")]
        boxes = np.array([[r["x"], r["y"], r["w"], r["h"]] for r in people], float)
        ids = np.array([r["id"] for r in people])
        lead = next(r for r in people if r["role"] == LEADER)
        gts.append((boxes, (lead["x"], lead["y"], lead["w"], lead["h"]), int(lead["id"])))
        assert all(_iou1(wall, b) == 0.0 for b in boxes)
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        motion_grays.append(gray)
        mask = difference_mask(*motion_grays[-3:]) if len(motion_grays) >= 3 else None
        roles = np.array([MEMBER] * len(people), dtype=object)
        frame = Frame(index=k, time_ns=k * 40_000_000, image=image)
        if k <= 2:  # the role logic's (wrong) leader box, on the wall, unmatched to anyone
            box, tid = wall, 99
        elif k >= 40:  # the real leader named from frame 40 on
            box, tid = gts[-1][1], gts[-1][2]
            roles = np.where(ids == tid, LEADER, MEMBER).astype(object)
        else:
            box, tid = None, None
        states.append(lt.update(frame, box, track_id=tid, detections=Detections(boxes, np.ones(len(ids)), ids, roles),
                                mask=mask))
    rest = longest = 0
    for s, (boxes, _, _) in zip(states, gts):
        on_nobody = s.box is not None and max(_iou1(s.box, b) for b in boxes) < 0.1
        rest = rest + 1 if on_nobody else 0
        longest = max(longest, rest)
    assert 1 <= longest <= 25  # it did rest on the wall, and not for long
    assert any(s.source == "lost" for s in states[2:39])
    assert states[39].source == "detection" and states[39].track_id == gts[39][2]
    assert all(s.source == "tracker" and _iou1(s.box, g[1]) > 0.5 for s, g in zip(states[40:], gts[40:]))


def _iou1(a, b):
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def test_no_leader_run_writes_none_rows(tmp_path):
    """A video without people: the role logic never names a leader, and leader.csv says so on
    every frame (source none, no box, no heading)."""
    from click.testing import CliRunner

    from groupleader.cli.main import cli

    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 7):
        img = np.full((96, 128, 3), 30, np.uint8)
        img[20:40, 10 + 6 * k : 22 + 6 * k] = 200  # a moving blob, no person
        cv2.imwrite(str(folder / f"f{k:03d}.png"), img)
    out = tmp_path / "run"
    assert CliRunner().invoke(cli, ["analyze", str(folder), "--out", str(out), "-q", "--no-video"]).exit_code == 0
    lines = (out / "leader.csv").read_text().splitlines()
    assert lines[0] == "frame,source,track_id,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude"
    assert lines[1:] == [f"{k},none,-1,,,,,,0,,," for k in range(1, 7)]


def test_optional_check_fields_can_be_switched_off_from_the_command_line():
    from groupleader.pipeline.params import AnalyzeParams

    check = AnalyzeParams().with_overrides({"leader.recover_similarity": "none", "leader.jump_heights": "None"}).leader
    assert check.recover_similarity is None and check.jump_heights is None
    assert AnalyzeParams().with_overrides({"leader.recover_similarity": "0.45"}).leader.recover_similarity == 0.45
    with pytest.raises(ValueError):  # a field that is never None keeps refusing it
        AnalyzeParams().with_overrides({"leader.still_frames": "none"})
