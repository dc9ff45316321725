"""``--roles ours`` must not swing on one box: hand-built track scenarios with known roles.

Each scenario is a failure of the role logic before persons, link hysteresis and group ids
(docs/notebook/2026-12-17-lab-notebook.md "Role stability under small perturbations"): a box or a track id that
misbehaves on one frame, a pair abreast at two depths, two groups at once.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from test_roles_ours import frames_of, person, roles_on

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, Detections
from groupleader.roles.ours import OurRoles
from groupleader.roles.params import RoleParams

OURS = RoleParams(mode="ours")


def replay(frames, params=OURS):
    logic = OurRoles(params=params)
    released = []
    for f, dets in frames:
        released += logic.update(f, dets, None)
    return released + logic.flush()


def file_of_three():
    """A guide (id 1) 0.9 heights ahead of two followers, all walking right from frame 5."""
    return {1: person(400, 440, moves=((5, 120, 1.8),)), 2: person(220, 444, moves=((5, 120, 1.8),)),
            3: person(100, 436, moves=((5, 120, 1.8),))}


def test_file_of_three_baseline():
    released = replay(frames_of(file_of_three(), 120))
    assert roles_on(released, 80) == {1: LEADER, 2: MEMBER, 3: MEMBER}


def test_split_track_id_keeps_the_leader_role():
    # The matcher loses the guide on frame 100 and gives her a new id, 99, from frame 101 on:
    # too few frames for 99 to earn the lead afresh before the clip ends.
    frames = frames_of(file_of_three(), 120, absent={(100, 1)})
    for f, dets in frames:
        if f > 100:
            dets.track_ids[dets.track_ids == 1] = 99
    released = replay(frames)
    for f in (101, 110, 120):
        assert roles_on(released, f) == {99: LEADER, 2: MEMBER, 3: MEMBER}


def test_one_stray_box_on_the_leader_id_does_not_take_the_role():
    # On frame 60 the leader's id sits on a box 1.5 heights ahead of her (a false detection the
    # greedy matcher preferred); the next frame her own box is back under her id.
    frames = frames_of(file_of_three(), 120)
    dets = dict(frames)[60]
    dets.xywh[dets.track_ids == 1, 0] += 300.0
    released = replay(frames)
    assert roles_on(released, 60)[1] != LEADER
    for f in (59, 61, 90):
        assert roles_on(released, f) == {1: LEADER, 2: MEMBER, 3: MEMBER}


def test_one_frame_id_swap_keeps_the_leader_on_the_front_box():
    # From frame 60 on the matcher has swapped the ids of the guide (1) and the first follower (2).
    frames = frames_of(file_of_three(), 120)
    for f, dets in frames:
        if f >= 60:
            one, two = dets.track_ids == 1, dets.track_ids == 2
            dets.track_ids[one], dets.track_ids[two] = 2, 1
    released = replay(frames)
    for f in (61, 80, 100):
        dets = dict(released)[f]
        front = int(dets.track_ids[np.argmax(dets.xywh[:, 0])])
        assert front == 2 and roles_on(released, f)[front] == LEADER


def test_pair_abreast_at_two_depths_has_no_leader():
    # PROTOCOL R4 under perspective: side by side (same x), one nearer the camera (200 px tall,
    # foot lower) than the other (170 px). Far from the image origin, a foot over its own height
    # would put the smaller one 0.4 heights "ahead".
    people = {1: person(520, 440, moves=((5, 140, 1.6),)),
              2: person(520, 400, moves=((5, 140, 1.6),), height=170.0)}
    released = replay(frames_of(people, 140))
    for f in (40, 80, 120):
        assert roles_on(released, f) == {1: MEMBER, 2: MEMBER}


def test_two_groups_get_two_persistent_ids_and_their_own_leaders():
    # A file of three on the left and a pair abreast on the right, 600 px apart, all walking.
    people = {**file_of_three(),
              4: person(1100, 440, moves=((5, 120, 1.8),)), 5: person(1100, 470, moves=((5, 120, 1.8),))}
    logic = OurRoles(params=RoleParams(mode="ours"))
    released = []
    for f, dets in frames_of(people, 120):
        released += logic.update(f, dets, None)
    released += logic.flush()
    seen = set()
    for f in range(30, 121, 10):
        dets = dict(released)[f]
        gid = {int(t): int(g) for t, g in zip(dets.track_ids, dets.group_ids)}
        assert gid[1] == gid[2] == gid[3] >= 0 and gid[4] == gid[5] >= 0 and gid[1] != gid[4]
        seen.add((gid[1], gid[4]))
        # The trio carries the roles (the paper's one guided group); the pair's own roles are
        # in group_roles (groups.csv), with nobody leading a pair abreast.
        assert roles_on(released, f) == {1: LEADER, 2: MEMBER, 3: MEMBER, 4: NON_MEMBER, 5: NON_MEMBER}
        assert {int(t): r for t, r in zip(dets.track_ids, dets.group_roles)} == {
            1: "", 2: "", 3: "", 4: MEMBER, 5: MEMBER}
    assert len(seen) == 1  # the same two ids on every frame


def test_second_group_is_non_member_in_roles_by_default_but_keeps_its_group_id():
    people = {**file_of_three(),
              4: person(1100, 440, moves=((5, 120, 1.8),)), 5: person(1100, 470, moves=((5, 120, 1.8),))}
    released = replay(frames_of(people, 120))
    dets = dict(released)[80]
    gid = {int(t): int(g) for t, g in zip(dets.track_ids, dets.group_ids)}
    assert roles_on(released, 80) == {1: LEADER, 2: MEMBER, 3: MEMBER, 4: NON_MEMBER, 5: NON_MEMBER}
    assert gid[4] == gid[5] >= 0 and gid[4] != gid[1]


def test_lone_walkers_are_in_no_group_and_never_lead():
    people = {1: person(100, 440, moves=((5, 120, 1.8),)), 2: person(900, 300, moves=((5, 120, -1.5),)),
              3: person(600, 460, moves=((30, 120, 2.5),))}
    released = replay(frames_of(people, 120))
    for f in range(1, 121, 7):
        dets = dict(released)[f]
        assert LEADER not in set(dets.roles.tolist())
        assert (dets.group_ids == -1).all()


def test_group_ids_are_minus_one_for_untracked_boxes():
    frames = frames_of(file_of_three(), 40)
    f, dets = frames[-1]
    frames[-1] = (f, Detections(dets.xywh, dets.scores, np.array([1, 2, -1]), motion=dets.motion))
    released = replay(frames)
    assert dict(released)[40].group_ids[2] == -1


def test_a_second_group_keeps_its_own_leader_in_its_group_roles():
    # Two files of three, 1000 px apart: the roles are about the first (PROTOCOL R5: the other
    # group's people are non-members), but inside its own group the second file's guide (4) is
    # still its leader, which groups.csv reports through group_roles.
    people = {**file_of_three(), 4: person(1400, 440, moves=((5, 120, 1.8),)),
              5: person(1220, 444, moves=((5, 120, 1.8),)), 6: person(1100, 436, moves=((5, 120, 1.8),))}
    released = replay(frames_of(people, 120))
    dets = dict(released)[80]
    by_id = {int(t): (str(r), str(g)) for t, r, g in zip(dets.track_ids, dets.roles, dets.group_roles)}
    first = {t: by_id[t][0] for t in (1, 2, 3)}
    second = {t: by_id[t] for t in (4, 5, 6)}
    assert first == {1: LEADER, 2: MEMBER, 3: MEMBER} or second == {4: (LEADER, ""), 5: (MEMBER, ""),
                                                                    6: (MEMBER, "")}
    other = second if first[1] == LEADER else {t: by_id[t] for t in (1, 2, 3)}
    assert sorted(g for _, g in other.values()) == [LEADER, MEMBER, MEMBER]
    assert {r for r, _ in other.values()} == {NON_MEMBER}


def one_track(boxes_by_frame):
    """Frames of a single track id 1: {frame: (x, foot_y, h)} -> (frame, Detections)."""
    out = []
    for f, (x, foot, h) in sorted(boxes_by_frame.items()):
        w = 0.35 * h
        out.append((f, Detections(np.array([[x - w / 2, foot - h, w, h]]), np.ones(1), np.array([1]),
                                  motion=np.array([0.15]))))
    return out


def persons_of_track_1(frames, params=OURS):
    """The person id that track id 1 carries after each frame."""
    logic = OurRoles(params=params)
    seen = []
    for f, dets in frames:
        logic.update(f, dets, None)
        seen.append(logic._person_of[1])
    return seen


def test_a_walker_whose_box_shrinks_stays_one_person():
    # Walking away from the camera: the box shrinks from 200 to 110 px over 120 frames, the foot
    # rising with it (one ground plane). The last boxes are 1.4 times smaller than the median of
    # the whole history long before they are 1.4 times smaller than the last dozen.
    boxes = {f: (100 + 1.5 * f, 440 - 0.6 * f, 200 - 0.75 * f) for f in range(1, 121)}
    assert len(set(persons_of_track_1(one_track(boxes)))) == 1


def crossing(other_height: float, back: bool = True, jitter: float = 0.0):
    """Track 1 follows a 200 px walker right (2 px/frame) to frame 60; from frame 61 its box is
    on someone ``other_height`` tall walking left (or on, when not ``back``) from the same foot.
    ``jitter``: the box height alternates by +-jitter/2 (HOG's size noise, ``jitter`` from one
    frame to the next)."""
    def h(f, base):
        return base * (1.0 + 0.5 * jitter * (-1) ** f)
    boxes = {f: (100 + 2 * f, 440, h(f, 200.0)) for f in range(1, 61)}
    boxes.update({f: (220 + (-2 if back else 2) * (f - 60), 440, h(f, other_height)) for f in range(61, 101)})
    return one_track(boxes)


def test_a_box_that_turns_back_at_another_height_is_another_person():
    # 200 / 155 = 1.29: within ours_height_ratio (1.4), so only the turn back tells them apart.
    seen = persons_of_track_1(crossing(155.0))
    assert seen[59] == seen[0] and seen[-1] != seen[0]
    split = seen.index(seen[-1])
    assert 61 <= split + 1 <= 61 + OURS.ours_velocity_frames  # once the new velocity shows it
    assert len(set(seen[split:])) == 1
    off = dataclasses.replace(OURS, ours_turn_height=0.0)
    assert len(set(persons_of_track_1(crossing(155.0), off))) == 1


def test_a_turn_back_within_the_boxes_own_height_noise_of_the_ratio_keeps_the_person():
    # PETS09-S2L1's mirror: a walker who went away and turned back stood 1.257 times below her
    # median height (1.231 on the original); the split handed her box to someone else. Here the
    # ratio is 200 / 158 = 1.27, beyond ours_turn_height (1.25) by less than the boxes' own
    # frame-to-frame height noise (3 %): no split. The same turn without noise splits.
    assert OURS.ours_turn_height < 200 / 158 < OURS.ours_turn_height * 1.03
    assert len(set(persons_of_track_1(crossing(158.0, jitter=0.03)))) == 1
    assert len(set(persons_of_track_1(crossing(158.0)))) == 2
    # Beyond the noise (200 / 150 = 1.33 > 1.25 x 1.03; within ours_height_ratio, 1.4, so only
    # the turn back tells them apart), a noisy box is still another person.
    assert len(set(persons_of_track_1(crossing(150.0, jitter=0.03)))) == 2


def test_a_person_who_turns_back_or_shrinks_alone_stays_one_person():
    assert len(set(persons_of_track_1(crossing(200.0)))) == 1  # turns back, same height
    assert len(set(persons_of_track_1(crossing(155.0, back=False)))) == 1  # shrinks, walks on


def late_guide(lead_px: float, side_px: float = 0.0):
    """A follower (id 2) walking right from frame 5; the guide (id 1), ``lead_px`` ahead and
    ``side_px`` beside the follower's lane, is detected only from frame 96 of a 120-frame clip
    (the detector missed him)."""
    people = {1: person(300 + lead_px, 440 + side_px, moves=((5, 120, 1.8),)),
              2: person(300, 440, moves=((5, 120, 1.8),))}
    return frames_of(people, 120, absent={(f, 1) for f in range(1, 96)})


def test_a_guide_found_late_leads_at_the_end_of_the_clip():
    # 0.6 heights ahead on all 25 frames both are seen (96-120); the pair links on about frame
    # 110, and the clip ends before the frames of the running decision would all be judged.
    released = replay(late_guide(120.0))
    for f in (100, 110, 120):
        assert roles_on(released, f) == {1: LEADER, 2: MEMBER}


def test_the_look_back_needs_min_common_common_sightings():
    # Seen together on the last 25 frames only: enough for a look back that asks 25 common
    # sightings, not for one that asks 26 (ours_min_common also gates the pair's link, so the
    # pair is linked with the default and judged by the look back with the value given here).
    logic = OurRoles(params=OURS)
    for f, dets in late_guide(120.0):
        logic.update(f, dets, None)
    core = sorted(logic.group_of)
    assert len(core) == 2
    assert logic._front_in_hindsight(core) == logic._person_of[1]  # the guide
    logic.p = dataclasses.replace(OURS, ours_min_common=26)
    assert logic._front_in_hindsight(core) is None
    logic.p = dataclasses.replace(OURS, ours_min_common=25)
    assert logic._front_in_hindsight(core) == logic._person_of[1]


def test_a_lead_on_only_some_frames_names_nobody_at_the_end():
    # 50 px ahead and 26 px beside: the lead is just under ours_primary_margin (2) times the
    # sideways offset, and the 2 px box jitter puts the follower behind him (not beside) on 7 of
    # the 25 common frames only (measured along the walk), under ours_front_share (0.6): nobody.
    assert roles_on(replay(late_guide(50.0, 26.0)), 110) == {1: MEMBER, 2: MEMBER}
    # ... 22 px beside is behind on 24 of them; so is a lead of a quarter height straight ahead
    # (50 px, no offset) and one of 20 px (a tenth of a height: no minimum lead is asked along
    # the walk, only the follower behind).
    for frames in (late_guide(50.0, 22.0), late_guide(50.0), late_guide(20.0)):
        assert roles_on(replay(frames), 110) == {1: LEADER, 2: MEMBER}


def test_two_people_each_ahead_on_some_frames_name_nobody_at_the_end():
    # Fast walkers (8 px/frame); the late guide starts 60 px ahead and the follower, speeding up
    # to 13 px/frame on frame 96, passes him: each is front-most, the other behind, on a few frames.
    # With the share asked for lowered to 0.1, only "nobody else front-most" stops a leader.
    people = {1: person(360, 440, moves=((5, 120, 8.0),)), 2: person(300, 440, moves=((5, 95, 8.0), (96, 120, 13.0)))}
    frames = frames_of(people, 120, absent={(f, 1) for f in range(1, 96)})
    # (The look back itself, asked at the clip's end: with the share this low the running rule
    # would name whoever was ahead on the last judged frames.)
    def look_back(frames):
        logic = OurRoles(params=OURS)
        for f, dets in frames:
            logic.update(f, dets, None)
        logic.p = dataclasses.replace(OURS, ours_front_share=0.1)
        core = sorted(logic.group_of)
        assert len(core) == 2
        return logic, logic._front_in_hindsight(core)

    assert look_back(frames)[1] is None
    # The same share with one person front-most (the other behind) on some frames only: he leads.
    logic, leader = look_back(late_guide(50.0, 26.0))
    assert leader == logic._person_of[1]


def test_the_end_of_clip_rule_leaves_a_named_leader_alone():
    # The file of three has its leader long before the end: the look back changes nothing.
    released = replay(frames_of(file_of_three(), 120))
    for f in (60, 100, 120):
        assert roles_on(released, f) == {1: LEADER, 2: MEMBER, 3: MEMBER}


def pair_abreast_and_a_still_gesturer():
    """Two walkers abreast (ids 1, 2: 30 px apart across the walk, 4 px along it) and, far from
    them, a man standing still whose box moves inside (id 3: motion share 0.06, never walking)."""
    return {1: person(100, 440, moves=((5, 120, 1.8),)), 2: person(104, 470, moves=((5, 120, 1.8),)),
            3: person(1100, 440, gestures=((5, 120),))}


def test_a_still_man_apart_does_not_lead_a_walking_group_without_a_leader():
    # TUD-Stadtmitte at every second frame: the walking couple had no leader yet, and the man
    # standing at the shop window took the lead as a lone gesturer. Nobody leads a pair abreast.
    released = replay(frames_of(pair_abreast_and_a_still_gesturer(), 120))
    for f in (30, 60, 90, 120):
        assert roles_on(released, f) == {1: MEMBER, 2: MEMBER, 3: NON_MEMBER}


def test_a_lone_gesturer_still_leads_while_no_group_has_formed():
    # Paper 4.2's hard case: only the leader is detected. A walker passing alone forms no group.
    people = {3: person(1100, 440, gestures=((5, 120),)), 4: person(100, 300, moves=((5, 120, 1.5),))}
    released = replay(frames_of(people, 120))
    for f in (60, 120):
        assert roles_on(released, f) == {3: LEADER, 4: NON_MEMBER}


def guide_seen_22_frames():
    """A guide (id 1) 0.9 heights ahead of her follower (id 2), both walking right at 3.6 px a
    frame and in view on frames 1-22 only (a clip at half the frame rate: 44 frames at full
    rate); a bystander (id 3) stands far off until frame 90."""
    people = {1: person(400, 440, moves=((1, 90, 3.6),)), 2: person(220, 444, moves=((1, 90, 3.6),)),
              3: person(1100, 300)}
    gone = {(f, i) for f in range(23, 91) for i in (1, 2)}
    return frames_of(people, 90, absent=gone)


def test_the_short_guide_is_named_with_windows_of_half_the_frames():
    # The cause of the failure below: every evidence window counts frames. Halved (the windows'
    # seconds at the halved rate), the same boxes name her.
    half = dataclasses.replace(OURS, ours_velocity_frames=6, ours_min_common=4)
    released = replay(guide_seen_22_frames(), half)
    assert roles_on(released, 20) == {1: LEADER, 2: MEMBER, 3: NON_MEMBER}


def test_a_guide_in_view_for_22_frames_is_named_leader():
    # Front-most needs ours_min_common (8) judged frames, as a pair link needs common frames (it
    # needed 25, 1 s at 25 fps, and TUD-Stadtmitte at every second frame never named him).
    released = replay(guide_seen_22_frames())
    assert roles_on(released, 20) == {1: LEADER, 2: MEMBER, 3: NON_MEMBER}


def _parting_people():
    """A guide (1), her follower (2) 0.6 heights behind, and a stranger (3) 0.6 heights behind
    him, all walking right from frame 5; from frame 62 the stranger turns back, so he is more
    than ``ours_keep_apart`` (2 heights) from the guide from frame 95 on."""
    return {1: person(400, 440, moves=((5, 200, 1.8),)), 2: person(280, 444, moves=((5, 200, 1.8),)),
            3: person(160, 436, moves=((5, 61, 1.8), (62, 200, -3.0)))}


def _file_that_parts():
    """The parting people, the follower lost from frame 61 (HOG misses him) while the guide
    walks on along his path."""
    return frames_of(_parting_people(), 200, absent={(f, 2) for f in range(61, 201)})


def test_a_stranger_who_walked_off_leaves_the_group_of_a_lost_follower():
    # The stranger was linked to the follower only (the guide is 1.2 heights from him, never
    # near); with the follower unseen, that link is the one the guide's presence contradicts.
    released = replay(_file_that_parts())
    assert roles_on(released, 30)[3] == MEMBER  # the three walk as one group before the loss
    for f in (130, 170):
        roles = roles_on(released, f)
        assert roles[3] == NON_MEMBER and roles[1] in (LEADER, MEMBER)


def test_the_stranger_stays_out_on_frames_the_guide_is_missed():
    # The contradiction needs the guide and the stranger on one frame. Judged afresh on every
    # frame, the stranger rejoined the group on each frame HOG missed the guide (PETS09-S2L1:
    # a member in and out of the group on alternate frames, the mirror on other frames than
    # the original). Once contradicted, the link stays so until the follower is seen again.
    people = _parting_people()
    absent = {(f, 2) for f in range(61, 201)} | {(f, 1) for f in range(101, 201, 2)}
    released = replay(frames_of(people, 200, absent=absent))
    assert all(roles_on(released, f)[3] == NON_MEMBER for f in range(100, 201))
    assert roles_on(released, 30)[3] == MEMBER


def test_the_lost_follower_seen_again_is_judged_afresh():
    # The follower seen again from frame 150: the contradicted link is released (judged on the
    # frames' evidence again), and she is back in the guide's group.
    people = _parting_people()
    logic = OurRoles(params=OURS)
    held = {}
    released = []
    for f, dets in frames_of(people, 200, absent={(f, 2) for f in range(61, 150)}):
        released += logic.update(f, dets, None)
        held[f] = dict(logic._contradicted)
    released += logic.flush()
    follower = logic._person_of[2]
    assert follower in held[140].values()  # the stranger's link to the lost follower, contradicted
    assert follower not in held[150].values()
    assert roles_on(released, 180)[2] in (LEADER, MEMBER) and roles_on(released, 180)[1] in (LEADER, MEMBER)


def test_without_the_check_the_stranger_stays_a_member_while_the_follower_is_unseen():
    released = replay(_file_that_parts(), dataclasses.replace(OURS, ours_stitch_gap=0))
    assert roles_on(released, 170)[3] != NON_MEMBER


def test_a_pair_whose_partner_is_lost_keeps_its_group():
    # Nobody seen contradicts the link of a pair: the guide stays in her group of two.
    people = {1: person(400, 440, moves=((5, 200, 1.8),)), 2: person(280, 444, moves=((5, 200, 1.8),))}
    frames = frames_of(people, 200, absent={(f, 2) for f in range(61, 201)})
    on, off = replay(frames), replay(frames, dataclasses.replace(OURS, ours_stitch_gap=0))
    for f in (100, 150):
        assert roles_on(on, f) == roles_on(off, f)
