"""The paper's Table 1 on hand-built box sequences: each cell, the Soft and Hard cases of 4.2,
the Video 3 failure of 6.4 and the 25-frame activeness filter."""

import numpy as np

from groupleader.core.types import Detections, MotionBox
from groupleader.roles.common import ActivenessFilter, decide_state
from groupleader.roles.exponential import ExponentialRoles
from groupleader.roles.paper import PaperRoles
from groupleader.roles.params import RoleParams


def dets(*boxes, ids=None):
    boxes = np.array(boxes, float).reshape(-1, 4)
    return Detections(boxes, track_ids=np.arange(1, len(boxes) + 1) if ids is None else ids)


def step(logic, frame, detections, motion=None):
    (out,) = logic.update(frame, detections, motion)
    assert out[0] == frame
    return dict(zip(out[1].track_ids.tolist(), out[1].roles.tolist())), dict(
        zip(out[1].track_ids.tolist(), out[1].tags.tolist()))


# Person boxes 40 x 100 px: A the guide, B and C visitors beside, D far away.
A, B, C, D = [100, 100, 40, 100], [150, 100, 40, 100], [195, 100, 40, 100], [500, 100, 40, 100]


def transitory():
    return PaperRoles(params=RoleParams(state="transitory"))


def stationary():
    return PaperRoles(params=RoleParams(state="stationary"))


def test_transitory_no_roles_before_motion():
    roles, tags = step(transitory(), 1, dets(A, B, D))
    assert set(roles.values()) == {"unassigned"} and set(tags.values()) == {""}


def test_transitory_tag3_leader_is_first_box_to_overlap_motion():
    logic = transitory()
    step(logic, 1, dets(A, B, D))
    roles, tags = step(logic, 2, dets(A, B, D), MotionBox(95, 120, 30, 30))  # overlaps A only
    assert roles[1] == "leader" and tags[1] == "permanent"


def test_transitory_tag1_member_overlapping_motion_or_members_and_tag2_non_member():
    logic = transitory()
    # Motion over A and B; C touches B's box (a member's box) but not the motion; D is far.
    C_touching = [185, 100, 40, 100]
    roles, tags = step(logic, 1, dets(A, B, C_touching, D), MotionBox(95, 120, 80, 30))
    assert roles == {1: "leader", 2: "member", 3: "member", 4: "non-member"}
    assert set(tags.values()) == {"permanent"}


def test_transitory_true_member_filter_rejects_a_far_box_inside_the_motion():
    logic = transitory()
    # One large motion box spans A and D, but D is far from every role-assigned box.
    roles, _ = step(logic, 1, dets(A, D), MotionBox(90, 110, 470, 40))
    assert roles == {1: "leader", 2: "non-member"}


def test_tags_are_permanent():
    logic = transitory()
    step(logic, 1, dets(A, D), MotionBox(95, 120, 30, 30))
    # D walks right next to the leader later: its permanent non-member tag stays.
    roles, _ = step(logic, 2, dets(A, [145, 100, 40, 100]), MotionBox(95, 120, 90, 30))
    assert roles == {1: "leader", 2: "non-member"}


def test_video3_failure_everyone_in_one_motion_box_first_detection_wins():
    logic = transitory()
    # The detector lists the visitor C first; everyone overlaps the big rectangle.
    roles, _ = step(logic, 1, dets(C, A, B, ids=np.array([3, 1, 2])), MotionBox(90, 90, 160, 120))
    assert roles[3] == "leader" and roles[1] == "member" and roles[2] == "member"


def test_stationary_tag4_potential_members_are_transient():
    roles, tags = step(stationary(), 1, dets(A, B, D))
    assert roles == {1: "potential-member", 2: "potential-member", 3: "unassigned"}
    assert tags == {1: "transient", 2: "transient", 3: ""}


def test_stationary_leader_must_be_a_potential_member():
    logic = stationary()
    step(logic, 1, dets(A, B, D))
    # Motion over the lone D first: D is not a potential member, so no leader yet.
    roles, _ = step(logic, 2, dets(A, B, D), MotionBox(510, 120, 20, 20))
    assert "leader" not in roles.values()
    roles, tags = step(logic, 3, dets(A, B, D), MotionBox(110, 110, 10, 10))  # A gestures
    assert roles == {1: "leader", 2: "member", 3: "non-member"}
    assert set(tags.values()) == {"permanent"}


def test_soft_case_three_detections_no_motion_then_gesture():
    logic = stationary()
    for frame in range(1, 35):
        roles, _ = step(logic, frame, dets(A, B, C))
        assert set(roles.values()) == {"potential-member"}
    roles, _ = step(logic, 35, dets(A, B, C), MotionBox(200, 120, 20, 20))  # C gestures
    assert roles == {1: "member", 2: "member", 3: "leader"}


def test_hard_case_one_detection_becomes_leader_and_late_member_joins():
    logic = stationary()
    for frame in range(1, 6):
        roles, _ = step(logic, frame, dets(A))
        assert roles == {1: "potential-member"}
    roles, _ = step(logic, 6, dets(A), MotionBox(100, 100, 15, 15))
    assert roles == {1: "leader"}
    # Frame 97: a visitor is detected at last, close to the leader; another far away.
    roles, _ = step(logic, 97, dets(A, B, D, ids=np.array([1, 2, 3])))
    assert roles == {1: "leader", 2: "member", 3: "non-member"}


def test_auto_state_holds_opening_frames_then_decides():
    params = RoleParams(state_frames=10)
    walking = [dets([100 + 8 * k, 100, 40, 100], [150 + 8 * k, 100, 40, 100]) for k in range(10)]
    assert decide_state(walking, params=params) == "transitory"
    standing = [dets(A, B) for _ in range(10)]
    assert decide_state(standing, params=params) == "stationary"
    logic = PaperRoles(params=params)
    released = [logic.update(k + 1, d, None) for k, d in enumerate(walking)]
    assert released[:9] == [[]] * 9 and [i for i, _ in released[9]] == list(range(1, 11))
    assert logic.state == "transitory"


def test_activeness_filter_drops_static_box_after_25_frames_keeps_moving_one():
    filt = ActivenessFilter(params=RoleParams(activeness_window=25))
    kept_static = []
    for frame in range(1, 31):
        d = dets([300, 50, 40, 100], [100 + frame, 100, 40, 100])
        d.roles[:] = "non-member"
        keep = filt.keep(d)
        kept_static.append(bool(keep[0]))
        assert keep[1]  # the walking person is never removed
        filt.observe(d[keep], frame)
    assert all(kept_static[:25]) and not any(kept_static[25:])
    # The "statue" moves after all: it is active again.
    d = dets([310, 50, 40, 100], [200, 100, 40, 100])
    assert filt.keep(d).all()


def test_activeness_counts_tag_changes_as_activity():
    filt = ActivenessFilter(params=RoleParams(activeness_window=25))
    for frame in range(1, 26):
        d = dets([300, 50, 40, 100])
        d.roles[:] = "potential-member" if frame < 20 else "member"
        filt.observe(d, frame)
    assert filt.keep(dets([300, 50, 40, 100])).all()


def test_exponential_votes_decide_next_window():
    params = RoleParams(state="transitory", exponential_window=10, exponential_tau=0)
    logic = ExponentialRoles(params=params)
    # Window 1 (frames 1-10): B gestures and is leader every frame; A (10 px away, outside the
    # motion) is a non-member.
    for frame in range(1, 11):
        (out,) = logic.update(frame, dets(A, B), MotionBox(150, 120, 20, 20))
    # Window 2: the reset logic would pick A (motion over A), but window 1's votes rule.
    (out,) = logic.update(11, dets(A, B), MotionBox(100, 120, 20, 20))
    assert dict(zip(out[1].track_ids.tolist(), out[1].roles.tolist())) == {1: "non-member", 2: "leader"}
    for frame in range(12, 21):
        logic.update(frame, dets(A, B), MotionBox(100, 120, 20, 20))
    # Window 3: window 2's reset logic chose A as leader on all its frames, B non-member.
    (out,) = logic.update(21, dets(A, B), None)
    assert dict(zip(out[1].track_ids.tolist(), out[1].roles.tolist())) == {1: "leader", 2: "non-member"}
