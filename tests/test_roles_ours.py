"""``--roles ours`` on hand-built box sequences with known answers (issue 6, paper 6.4 failures).

People are 200 px boxes 70 px wide (foot = bottom centre); boxes jitter by up to 2 px (a fixed
seed), as HOG boxes do. ``motion`` is the changed-pixel share the pipeline puts on each box.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, Detections
from groupleader.roles.ours import OurRoles
from groupleader.roles.params import RoleParams

H, W = 200.0, 70.0


def person(x0: float, foot_y: float = 440.0, moves=(), gestures=(), height: float = H):
    """A scripted person: centre x on frame 1, moves = ((start, stop, vx), ...) inclusive frames
    in which x changes by vx, gestures = ((start, stop), ...) frames with motion share 0.06."""
    return {"x0": x0, "y": foot_y, "moves": moves, "gestures": gestures, "h": height}


def frames_of(people: dict[int, dict], n: int, *, seed: int = 0, absent=()):
    """Detections per frame 1..n; ``absent`` = {(frame, id)} not detected on that frame."""
    rng = np.random.default_rng(seed)
    x = {i: p["x0"] for i, p in people.items()}
    out = []
    for f in range(1, n + 1):
        ids, boxes, shares = [], [], []
        for i, p in people.items():
            v = sum(vx for a, b, vx in p["moves"] if a <= f <= b)
            x[i] += v
            share = 0.06 if any(a <= f <= b for a, b in p["gestures"]) else (0.15 if v else 0.0)
            if (f, i) in absent:
                continue
            h = p["h"]
            w = W * h / H
            jit = rng.uniform(-2, 2, 2)
            ids.append(i)
            boxes.append([x[i] - w / 2 + jit[0], p["y"] - h + jit[1], w, h])
            shares.append(share)
        out.append((f, Detections(np.array(boxes).reshape(-1, 4), np.ones(len(ids)), np.array(ids, int),
                                  motion=np.array(shares))))
    return out


def run(people, n, *, params=RoleParams(mode="ours"), **kw):
    """Released (frame, Detections) of the whole sequence, flush included."""
    logic = OurRoles(params=params)
    released = []
    for f, dets in frames_of(people, n, **kw):
        released += logic.update(f, dets, None)
    released += logic.flush()
    return released


def roles_on(released, frame: int) -> dict[int, str]:
    dets = dict(released)[frame]
    return {int(t): str(r) for t, r in zip(dets.track_ids, dets.roles)}


def test_all_move_picks_front_most_in_walking_direction():
    # Video 3 (6.4): everyone starts on frame 10 at the same speed; ids run rear to front so the
    # first-detected box (the paper's pick) is the rear-most.
    people = {1: person(48, 436, moves=((10, 90, 1.8),)), 2: person(160, 458, moves=((10, 90, 1.8),)),
              3: person(275, 422, moves=((10, 90, 1.8),)), 4: person(390, 442, moves=((10, 90, 1.8),))}
    released = run(people, 100)
    for f in (1, 50, 100):
        roles = roles_on(released, f)
        assert roles[4] == LEADER
        assert roles[2] == roles[3] == MEMBER


def test_walking_right_to_left_front_is_the_left_most():
    people = {1: person(500, moves=((10, 90, -1.8),)), 2: person(385, moves=((10, 90, -1.8),)),
              3: person(270, moves=((10, 90, -1.8),))}
    roles = roles_on(run(people, 100), 60)
    assert roles == {1: MEMBER, 2: MEMBER, 3: LEADER}


def test_cameraman_starting_earlier_and_faster_is_not_the_leader():
    # The cameraman scenario: he starts 6 frames before the guide at 1.5x speed, then matches the
    # group's pace ~120 px ahead of the guide; he is in front the whole time.
    people = {1: person(400, 450, moves=((10, 29, 2.4), (30, 95, 1.6))), 2: person(300, 442, moves=((16, 95, 1.6),)),
              3: person(188, 424, moves=((20, 95, 1.6),)), 4: person(78, 458, moves=((22, 95, 1.6),))}
    released = run(people, 110)
    for f in (1, 60, 110):
        assert roles_on(released, f) == {1: NON_MEMBER, 2: LEADER, 3: MEMBER, 4: MEMBER}


def test_cameraman_only_a_third_faster_is_still_the_cameraman():
    # Filmed from a driving robot the cameraman's early image speed is only 1.25-1.4 times the
    # group's (synthetic seed 111): 1.33x here (2.13 against 1.6 px a frame), 6 frames early.
    people = {1: person(400, 450, moves=((10, 29, 2.13), (30, 95, 1.6))), 2: person(300, 442, moves=((16, 95, 1.6),)),
              3: person(188, 424, moves=((20, 95, 1.6),)), 4: person(78, 458, moves=((22, 95, 1.6),))}
    released = run(people, 110)
    assert roles_on(released, 60) == {1: NON_MEMBER, 2: LEADER, 3: MEMBER, 4: MEMBER}


def test_trailing_cameraman_with_a_long_onset_lag_is_a_non_member():
    # Transitory: the guide starts, visitors follow 5 and 8 frames later, the cameraman 16 later.
    people = {1: person(390, 442, moves=((10, 89, 1.8),)), 2: person(275, 422, moves=((15, 94, 1.8),)),
              3: person(160, 458, moves=((18, 97, 1.8),)), 4: person(48, 436, moves=((26, 105, 1.8),))}
    roles = roles_on(run(people, 120), 70)
    assert roles == {1: LEADER, 2: MEMBER, 3: MEMBER, 4: NON_MEMBER}


def test_guide_missed_at_motion_onset_is_still_the_initiator():
    # Video 1 (6.4): the detector misses the guide on the frames where he starts to move.
    people = {1: person(390, moves=((10, 89, 1.8),)), 2: person(275, moves=((16, 95, 1.8),)),
              3: person(160, moves=((20, 99, 1.8),))}
    absent = {(f, 1) for f in range(8, 20)}
    roles = roles_on(run(people, 110, absent=absent), 30)
    assert roles == {1: LEADER, 2: MEMBER, 3: MEMBER}


def test_followers_members_passer_by_and_distant_person_non_members():
    people = {
        1: person(300, moves=((10, 120, 1.6),)),  # guide
        2: person(190, moves=((14, 120, 1.6),)),  # followers
        3: person(80, moves=((17, 120, 1.6),)),
        4: person(700, 470, moves=((10, 120, -2.6),)),  # passer-by walking through, the other way
        5: person(40, 250, height=110),  # distant person standing far back (smaller, higher)
    }
    roles = roles_on(run(people, 130), 100)
    assert roles[1] == LEADER
    assert roles[2] == roles[3] == MEMBER
    assert roles[4] == roles[5] == NON_MEMBER


def test_gesturing_person_in_stationary_group_becomes_leader():
    # Stationary Soft case: nobody walks; id 3 gestures on frames 40-70 (share 0.06, no displacement).
    people = {1: person(95, 432), 2: person(212, 456), 3: person(350, 440, gestures=((40, 70), (100, 120))),
              4: person(478, 428)}
    released = run(people, 150)
    # hindsight: frame 1 is judged with 50 frames of evidence already, so the leader is known
    assert roles_on(released, 1) == {1: MEMBER, 2: MEMBER, 3: LEADER, 4: MEMBER}
    assert roles_on(released, 150) == {1: MEMBER, 2: MEMBER, 3: LEADER, 4: MEMBER}


def test_pair_abreast_has_no_leader():
    # PROTOCOL R4: two walking side by side (same depth row, 60 px apart across the heading).
    people = {1: person(200, 440, moves=((5, 100, 1.8),)), 2: person(200, 470, moves=((5, 100, 1.8),))}
    roles = roles_on(run(people, 100), 60)
    assert roles == {1: MEMBER, 2: MEMBER}


def test_pair_abreast_askew_has_no_leader_a_file_has_one():
    # A pair abreast whose line is askew of the heading: the right one 70 px (0.35 heights) ahead
    # along the walk and 60 px (0.3 heights) beside. The lead is 1.2x the sideways offset, under
    # ours_primary_margin = 2: beside, not behind, so no leader (PROTOCOL R4). Without the cone
    # rule the one ahead is named leader: it is the only test between a lead and a leader.
    askew = {1: person(200, 440, moves=((5, 100, 1.8),)), 2: person(270, 500, moves=((5, 100, 1.8),))}
    assert roles_on(run(askew, 100), 60) == {1: MEMBER, 2: MEMBER}
    off = dataclasses.replace(RoleParams(mode="ours"), ours_primary_margin=0.0)
    assert roles_on(run(askew, 100, params=off), 60) == {1: MEMBER, 2: LEADER}
    # A file: 110 px (0.55 heights) ahead and 20 px (0.1) beside: behind, so the front one leads.
    file = {1: person(200, 440, moves=((5, 100, 1.8),)), 2: person(310, 460, moves=((5, 100, 1.8),))}
    assert roles_on(run(file, 100), 60) == {1: MEMBER, 2: LEADER}


def test_deterministic():
    people = {1: person(400, 450, moves=((10, 29, 2.4), (30, 95, 1.6))), 2: person(300, 442, moves=((16, 95, 1.6),)),
              3: person(188, 424, moves=((20, 95, 1.6),))}
    a, b = run(people, 100, seed=3), run(people, 100, seed=3)
    assert [f for f, _ in a] == [f for f, _ in b]
    for (_, da), (_, db) in zip(a, b):
        assert da.roles.tolist() == db.roles.tolist() and da.tags.tolist() == db.tags.tolist()


@pytest.mark.parametrize("latency", [0, 1, 7, 50])
def test_bounded_latency_in_order_none_lost(latency):
    params = dataclasses.replace(RoleParams(mode="ours"), ours_latency=latency)
    logic = OurRoles(params=params)
    people = {1: person(300, moves=((10, 60, 1.6),)), 2: person(190, moves=((14, 60, 1.6),))}
    frames = frames_of(people, 80)
    # empty frames in the middle are legal input too
    frames[30] = (31, Detections.empty())
    got = []
    for f, dets in frames:
        out = logic.update(f, dets, None)
        got += [g for g, _ in out]
        assert f - (got[-1] if got else 0) <= latency  # frame f - latency is out once f is seen
    before = len(got)
    got += [g for g, _ in logic.flush()]
    assert len(got) - before == min(latency, 80)
    assert got == list(range(1, 81))
    assert logic.flush() == []


def test_released_detections_keep_boxes_and_ids():
    people = {1: person(300), 2: person(190)}
    frames = frames_of(people, 20)
    logic = OurRoles(params=dataclasses.replace(RoleParams(mode="ours"), ours_latency=5))
    released = []
    for f, dets in frames:
        released += logic.update(f, dets, None)
    released += logic.flush()
    for (f, dets), (g, out) in zip(frames, released):
        assert f == g
        np.testing.assert_array_equal(dets.xywh, out.xywh)
        np.testing.assert_array_equal(dets.track_ids, out.track_ids)


def test_strangers_crossing_before_their_velocities_are_known_are_not_linked():
    # Two people walking towards each other meet within one body height on their first frames,
    # before either has a velocity: that nearness is no evidence that they walk together.
    people = {1: person(300, moves=((1, 40, 3.0),)), 2: person(340, moves=((1, 40, -3.0),))}
    quick = RoleParams(mode="ours", ours_latency=0)
    waited = roles_on(run(people, 40, params=quick), 10)
    assert waited[1] == waited[2] == NON_MEMBER


def test_walking_ahead_of_a_trailer_after_the_partner_left_does_not_make_a_leader():
    # A pair abreast (no leader) with one person 0.6 heights behind; on frame 60 one of the pair
    # leaves the view. The other then walks in front of the trailer, but with only 2 of the 3 in
    # view that is not judged, so he does not become the leader of the frames when the pair
    # still walked abreast (a short clip: every frame is decided at its end).
    walk = ((1, 220, 2.0),)
    people = {1: person(400, 440, moves=walk), 2: person(400, 470, moves=walk), 3: person(280, 455, moves=walk)}
    absent = {(f, 1) for f in range(60, 221)}
    late = RoleParams(mode="ours", ours_latency=250)
    quorum = roles_on(run(people, 220, absent=absent, params=late), 40)
    assert quorum[2] == MEMBER and quorum[3] == MEMBER
    anyone = roles_on(run(people, 220, absent=absent, params=dataclasses.replace(late, ours_front_quorum=0.0)), 40)
    assert anyone[2] == LEADER


def groups_on(released, frame: int) -> dict[int, int]:
    dets = dict(released)[frame]
    return {int(t): int(g) for t, g in zip(dets.track_ids, dets.group_ids)}


def test_standing_together_links_only_with_standing_links_on():
    # Two people standing 100 px (0.5 heights) apart all along, never walking: a group (within
    # ours_near, 0.9 heights), nobody's group when standing is no evidence.
    people = {1: person(200), 2: person(300)}
    on = groups_on(run(people, 120), 100)
    assert on[1] == on[2] >= 0
    # Standing is judged at the walking distance: 220 px (1.1 heights) apart is no group.
    apart = groups_on(run({1: person(200), 2: person(420)}, 120), 100)
    assert apart == {1: -1, 2: -1}
    off = groups_on(run(people, 120, params=RoleParams(mode="ours", ours_standing_links=False)), 100)
    assert off == {1: -1, 2: -1}


def test_walking_together_links_whatever_standing_links_says():
    # A pair walking abreast from frame 10 on, then standing: walking is the evidence, and the
    # standing frames after it neither add to nor take from the link.
    people = {1: person(100, 430, moves=((10, 80, 1.5),)), 2: person(200, 450, moves=((10, 80, 1.5),))}
    released = run(people, 140, params=RoleParams(mode="ours", ours_standing_links=False))
    for f in (60, 130):
        g = groups_on(released, f)
        assert g[1] == g[2] >= 0


def test_a_linked_pair_in_step_stays_linked_as_the_file_stretches():
    # Two walkers start 60 px (0.3 heights) apart, the front one at 3 px a frame and the one
    # behind at 2 (in step: their velocities differ by 1 px a frame, under 0.6 of their mean
    # speed), so the gap passes ours_near (0.9 heights) on frame 130 and reaches 1.7 heights
    # by frame 290. Kept within 2 heights, the stretching frames are no evidence against the
    # link; counted against it (keep 0), the pair parts once its 75-frame window holds only them.
    people = {1: person(160, moves=((10, 300, 3.0),)), 2: person(100, moves=((10, 300, 2.0),))}
    kept = groups_on(run(people, 300, params=RoleParams(mode="ours", ours_keep_apart=2.0)), 250)
    assert kept[1] == kept[2] >= 0
    parted = groups_on(run(people, 300, params=RoleParams(mode="ours", ours_keep_apart=0.0)), 250)
    assert parted == {1: -1, 2: -1}


def test_strangers_in_step_further_apart_than_near_are_never_linked():
    # Walking in step 300 px (1.5 heights) apart from the start: never near, so never linked.
    people = {1: person(400, moves=((10, 200, 2.0),)), 2: person(100, moves=((10, 200, 2.0),))}
    got = groups_on(run(people, 200), 150)
    assert got == {1: -1, 2: -1}


def test_walker_in_a_nearer_lane_is_not_linked_to_the_far_pair():
    # A far-lane pair (160 px boxes, 4 px/frame) and a walker in the near lane at the same pace:
    # 1.7 times nearer, so 1.7 times as fast in the image, but HOG sizes his box only 1.3 times
    # theirs (inside the height gate) and his speed in his own heights per frame is theirs. He
    # closes in on them in the image for over 100 frames, within 0.9 heights of both.
    walk = ((1, 150, 4.0),)
    people = {1: person(300, 370, moves=walk, height=160), 2: person(360, 378, moves=walk, height=160),
              3: person(60, 440, moves=((1, 150, 6.8),), height=208)}
    released = run(people, 150, params=RoleParams(mode="ours"))
    one_depth, groups = roles_on(released, 110), groups_on(released, 110)
    assert one_depth[3] == NON_MEMBER and groups[3] == -1
    assert {one_depth[1], one_depth[2]} == {LEADER, MEMBER}  # 2 walks 60 px (0.375 heights) ahead
    assert groups[1] == groups[2] >= 0


def test_passer_by_in_step_beside_a_pair_at_another_depth_is_not_taken_into_it():
    # A pair walking 60 px (0.3 heights) apart and a passer-by nearer the camera (250 px box,
    # foot 30 px lower) at the pair's image speed, 165 px ahead of the front one: 0.75 mean
    # heights from him (within ours_near, 0.9; one depth by heights and speeds, sqrt(1.25 x 1)),
    # so 2.5 times the pair's own spacing. Judged against that spacing he is no companion of
    # theirs; judged on ours_near alone (the test off: ours_personal at ours_near) he joins them
    # and, in front, leads them.
    walk = ((1, 200, 2.0),)
    people = {1: person(300, moves=walk), 2: person(360, moves=walk),
              3: person(525, 470, moves=walk, height=250)}
    released = run(people, 200)
    roles, groups = roles_on(released, 150), groups_on(released, 150)
    assert groups[3] == -1 and roles[3] == NON_MEMBER
    assert groups[1] == groups[2] >= 0
    off = run(people, 200, params=RoleParams(mode="ours", ours_personal=RoleParams().ours_near))
    assert groups_on(off, 150)[3] == groups_on(off, 150)[1] >= 0
    assert roles_on(off, 150)[3] == LEADER


def test_a_walking_group_of_five_spread_half_a_height_to_more_than_one_stays_one_group():
    # Five in step, neighbours 0.54-0.6 heights apart, the two furthest 1.2 heights: every pair
    # within ours_near is within twice the spacing of its nearer neighbours, so nobody is beside
    # the group and it is one group of five (a ratio of 1.1 would split it).
    walk = ((1, 200, 2.0),)
    spots = {1: (100, 440), 2: (210, 440), 3: (320, 440), 4: (160, 540), 5: (280, 540)}
    people = {i: person(x, y, moves=walk) for i, (x, y) in spots.items()}
    groups = groups_on(run(people, 200), 150)
    assert len(set(groups.values())) == 1 and groups[1] >= 0


def test_a_friend_beside_a_couple_arm_in_arm_stays_in_their_group():
    # A couple 40 px (0.2 heights) apart and a friend 110 px (0.55 heights) ahead, in step at
    # one depth: 2.75 times the couple's spacing, but within Hall's personal distance
    # (ours_personal, 0.7 heights), so one group of three; judged on the spacing alone
    # (ours_personal 0) the friend would be left out.
    walk = ((1, 200, 2.0),)
    people = {1: person(300, moves=walk), 2: person(340, moves=walk), 3: person(450, moves=walk)}
    groups = groups_on(run(people, 200), 150)
    assert groups[1] == groups[2] == groups[3] >= 0
    alone = groups_on(run(people, 200, params=RoleParams(mode="ours", ours_personal=0.0)), 150)
    assert alone[3] == -1 and alone[1] == alone[2] >= 0


def test_pair_with_one_box_sized_too_big_is_still_linked():
    # Two people walking abreast at one image speed; HOG's box on one of them is 1.3 times the
    # other's (a box covering two people). The image speeds say one depth, so the depth ratio
    # (geometric mean of 1.3 and 1.0, 1.14) passes and they stay a group.
    walk = ((1, 150, 4.0),)
    people = {1: person(300, 360, moves=walk, height=150), 2: person(380, 380, moves=walk, height=195)}
    g = groups_on(run(people, 150, params=RoleParams(mode="ours")), 110)
    assert g[1] == g[2] >= 0


def test_one_depth_is_the_geometric_mean_of_height_and_image_speed_ratios():
    # Heights 208 / 160 = 1.3 and image speeds 6.8 / 4.0 = 1.7: depth ratio sqrt(1.3 * 1.7) =
    # 1.487, beyond the 1.4 gate and inside a 1.5 one.
    from groupleader.roles.ours_tracks import TrackEvidence

    def walker(tid, h, speed, params):
        ev = TrackEvidence(tid, params=params)
        for f in range(1, 13):
            ev.add(f, np.array([100.0 + speed * f, 400.0 - h, h / 2, h]), 0.1, False)
        return ev

    for ratio, same in ((1.4, False), (1.5, True)):
        p = RoleParams(mode="ours", ours_height_ratio=ratio)
        logic = OurRoles(params=p)
        assert logic._one_depth(walker(1, 208, 6.8, p), walker(2, 160, 4.0, p)) is same
        assert logic._one_depth(walker(2, 160, 4.0, p), walker(1, 208, 6.8, p)) is same


REMOVED_OURS_FIELDS = ("ours_forget", "ours_velocity_abs", "ours_gesture_floor", "ours_max_groups", "ours_swap",
                       "ours_reclaim", "ours_role_groups", "ours_front_final", "ours_foot_identity",
                       "ours_front_chances", "ours_front_keep", "ours_affinity_off",
                       "ours_leader_hold", "ours_wait_velocity", "ours_one_depth", "ours_lone_needs_no_group",
                       "ours_cam_trail_lag", "ours_speed_window", "ours_front_cone", "ours_gesture_margin",
                       "ours_turn_cos", "ours_gesture_min",
                       "ours_same_foot", "ours_stale_link")


def test_removed_ours_fields_are_unknown_parameters():
    # Fields removed for buying nothing on the perturbation suite's report split: --set with
    # one stops with the one-line unknown-parameter error (exit 2), before any input is read.
    from click.testing import CliRunner

    from groupleader.cli.main import cli

    assert not {f.name for f in dataclasses.fields(RoleParams)} & set(REMOVED_OURS_FIELDS)
    for name in ("ours_swap", "ours_leader_hold", "ours_cam_trail_lag"):
        res = CliRunner().invoke(cli, ["analyze", "missing.mp4", "--set", f"roles.{name}=1"])
        assert res.exit_code == 2, res.output
        assert f"unknown parameter 'roles.{name}'" in res.output and "Traceback" not in res.output


def _resumed_id_scene(offsets: tuple[float, float], x0: float = 100.0):
    """A walker (track id 1, from x ``x0``, 4 px/frame to the right) and a bystander (track id 2, standing at
    x 200). The bystander's id is missed on frames 11-40 (longer than ``ours_stitch_gap``), the
    walker's from frame 36 on; on frames 41 and 42 the matcher's id 2 comes back on the walker's
    box, ``offsets`` heights behind where the walker should be. Returns the logic after frame 42."""
    logic = OurRoles(params=RoleParams(mode="ours"))
    rng = np.random.default_rng(3)
    for f in range(1, 43):
        ids, boxes = [], []
        if f <= 35:
            ids.append(1)
            boxes.append([x0 + 4 * f - W / 2, 440 - H, W, H])
        if f <= 10:
            ids.append(2)
            boxes.append([200 - W / 2, 440 - H, W, H])
        if f >= 41:
            ids.append(2)
            boxes.append([x0 + 4 * f - offsets[f - 41] * H - W / 2, 440 - H, W, H])
        xywh = np.array(boxes, float).reshape(-1, 4)
        xywh[:, :2] += rng.uniform(-1, 1, (len(ids), 2))
        logic.update(f, Detections(xywh, np.ones(len(ids)), np.array(ids, int),
                                   motion=np.full(len(ids), 0.15)), None)
        if f == 1:
            walker = logic._person_of[1]
        if f == 10:
            bystander = logic._person_of[2]
    return logic, walker, bystander


def test_an_id_back_after_a_long_gap_on_a_lost_walkers_box_continues_the_walker():
    # The walker's prediction is 0.55 heights from the box on the frame it comes back (just past
    # ours_stitch 0.5) and 0.45 on the next: judged on one frame, a few pixels decide whether the
    # box is the walker or the bystander whose id the matcher kept; on trial for two sightings
    # it is the walker's on both of these and on the mirrored case (0.45 then 0.55).
    for offsets in ((0.55, 0.45), (0.45, 0.55), (0.45, 0.45)):
        logic, walker, bystander = _resumed_id_scene(offsets)
        assert logic._person_of[2] == walker, offsets
    # The id back where its bystander stood, the lost walker 2.3 heights away: it keeps its person.
    logic, walker, bystander = _resumed_id_scene(((500 + 164 - 200) / H, (500 + 168 - 200) / H), x0=500)
    assert logic._person_of[2] == bystander
