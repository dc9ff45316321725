"""The paper's role logic (4.2, Table 1), faithfully: ``--roles paper``.

Table 1 ("Logic behind people detection categorization"):

=====  =========  =====================  ===============================  ==============================
Tag    Type       Role                   Transitory state                 Stationary state
=====  =========  =====================  ===============================  ==============================
1      Permanent  Group Member           Detection box overlapping with   Potential group member not
                                         motion box or with group         selected as the leader
                                         members boxes
2      Permanent  Non-Group Member       Detection box not overlapping    Detection boxes not tagged as
                                         with motion box nor group        potential group members
                                         members boxes
3      Permanent  Group Leader           First people detection box to    Potential group member which
                                         overlap with motion box          first overlaps with motion box
4      Transient  Potential Group Mem.   NA                               Detection boxes significantly
                                                                          close to each other
=====  =========  =====================  ===============================  ==============================
"""

from __future__ import annotations

import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, POTENTIAL_MEMBER, UNASSIGNED, Detections, MotionBox
from groupleader.roles.common import box_gaps, decide_state, overlaps, overlaps_motion
from groupleader.roles.params import RoleParams

PERMANENT = "permanent"
#: Table 1 knows one group (4.2: "a set of people having one leader and his/her current
#: followers"); its id in ``groups.csv``.
GROUP_ID = 1


def the_group(roles: np.ndarray) -> np.ndarray:
    """(N,) roles -> (N,) group ids: :data:`GROUP_ID` for the leader and members, -1 otherwise."""
    roles = np.asarray(roles, dtype=object)
    return np.where((roles == LEADER) | (roles == MEMBER), GROUP_ID, -1).astype(int)


TRANSIENT = "transient"


class PaperRoles:
    """Table 1 as a stateful stage; :meth:`update` is called every frame, in order.

    Returns a list of ``(frame_index, detections with roles)`` ready for output: with
    ``state="auto"`` the first ``state_frames`` frames are held back until the state is decided
    from them, then released together; afterwards each frame is returned at once.
    """

    def __init__(self, *, params: RoleParams = RoleParams()):
        self.params = params
        self.state: str | None = None if params.state == "auto" else params.state
        if self.state not in (None, "transitory", "stationary"):
            raise ValueError(f"unknown state {params.state!r}")
        self._held: list[tuple[int, Detections, MotionBox | None]] = []
        self.roles: dict[int, str] = {}  # permanent roles by track id
        self.leader_id: int | None = None
        self._last_box: dict[int, np.ndarray] = {}

    def update(self, frame_index: int, detections: Detections, motion: MotionBox | None
               ) -> list[tuple[int, Detections]]:
        if self.state is None:
            self._held.append((frame_index, detections, motion))
            if len(self._held) < self.params.state_frames:
                return []
            return self.flush()
        return [(frame_index, self._categorise(detections, motion))]

    def flush(self) -> list[tuple[int, Detections]]:
        """Release held frames (end of video, or state just decided)."""
        if not self._held:
            return []
        if self.state is None:
            self.state = decide_state([d for _, d, _ in self._held], params=self.params)
        held, self._held = self._held, []
        return [(i, self._categorise(d, m)) for i, d, m in held]

    # -- Table 1 -----------------------------------------------------------------------------

    def _categorise(self, detections: Detections, motion: MotionBox | None) -> Detections:
        out = detections[np.arange(len(detections))]
        for tid, box in zip(out.track_ids, out.xywh):
            self._last_box[int(tid)] = box
        if self.state == "transitory":
            self._transitory(out, motion)
        else:
            self._stationary(out, motion)
        for j, tid in enumerate(out.track_ids):
            role = self.roles.get(int(tid))
            if role is not None:
                out.roles[j], out.tags[j] = role, PERMANENT
            elif out.roles[j] == POTENTIAL_MEMBER:
                out.tags[j] = TRANSIENT
            else:
                out.roles[j], out.tags[j] = UNASSIGNED, ""
        out.group_ids = the_group(out.roles)
        return out

    def _assign_first_overlap(self, out: Detections, motion: MotionBox | None, eligible: np.ndarray) -> None:
        """Tag 3: "First people detection box to overlap with motion box".

        Paper 6.4: when every box overlaps a large motion rectangle, "the system will choose as
        group leader the first box that was detected and analyzed by the people detector" — we
        keep that: the first in detector order wins, which is what makes the paper's Video 3 fail.
        """
        hits = np.flatnonzero(overlaps_motion(out.xywh, motion) & eligible)
        if len(hits):
            self.leader_id = int(out.track_ids[hits[0]])
            self.roles[self.leader_id] = LEADER

    def _group_boxes(self) -> np.ndarray:
        """Last known boxes of the role-assigned people (leader and members), (K, 4)."""
        ids = [t for t, r in self.roles.items() if r in (LEADER, MEMBER) and t in self._last_box]
        return np.array([self._last_box[t] for t in sorted(ids)]).reshape(-1, 4)

    def _undecided(self, out: Detections):
        """(index, track id, box) of the boxes without a permanent role yet, in detector order."""
        for j, tid in enumerate(out.track_ids):
            if int(tid) not in self.roles:
                yield j, int(tid), out.xywh[j]

    def _true_member(self, box: np.ndarray, group: np.ndarray) -> bool:
        """True Member filter (4.2): "evaluates box overlapping with other role-assigned boxes
        or, failing that, how close they are to these boxes in terms of pixels distance"."""
        if len(group) == 0:
            return False
        if overlaps(box[None], group).any():
            return True
        return bool(box_gaps(box[None], group).min() <= self.params.true_member_distance * box[3])

    def _transitory(self, out: Detections, motion: MotionBox | None) -> None:
        undecided = np.array([int(t) not in self.roles for t in out.track_ids], bool)
        if self.leader_id is None:
            self._assign_first_overlap(out, motion, undecided)
            if self.leader_id is None:
                return
        in_motion = overlaps_motion(out.xywh, motion)
        # Members found on this frame can make others candidates ("or with group members
        # boxes"), so repeat until nothing changes.
        changed = True
        while changed:
            changed = False
            group = self._group_boxes()
            for j, tid, box in self._undecided(out):
                candidate = in_motion[j] or (len(group) and overlaps(box[None], group).any())
                if candidate and self._true_member(box, group):
                    self.roles[tid] = MEMBER
                    changed = True
        # Whoever is still undecided neither overlaps the motion box nor the group: Tag 2.
        for tid in out.track_ids:
            self.roles.setdefault(int(tid), NON_MEMBER)

    def _potential(self, out: Detections) -> np.ndarray:
        """Tag 4: "Detection boxes significantly close to each other" (transient).

        A box is a potential member when its gap to another box is at most ``proximity`` box
        heights. With a single detection on the frame (the Hard case: "the leader is the only
        person not occluded and the one successfully identified", 4.2) that box is the potential
        group, so a gesturing leader alone in view can still be selected.
        """
        n = len(out)
        if n == 1:
            return np.ones(1, bool)
        gaps = box_gaps(out.xywh, out.xywh)
        np.fill_diagonal(gaps, np.inf)
        heights = np.minimum(out.xywh[:, 3][:, None], out.xywh[:, 3][None, :])
        return (gaps <= self.params.proximity * heights).any(axis=1)

    def _stationary(self, out: Detections, motion: MotionBox | None) -> None:
        if self.leader_id is None:
            potential = self._potential(out)
            self._assign_first_overlap(out, motion, potential)
            if self.leader_id is None:
                out.roles[potential] = POTENTIAL_MEMBER
                return
            # The leader is spotted: "tags become permanent and roles are automatically assigned".
            for j, tid in enumerate(out.track_ids):
                self.roles.setdefault(int(tid), MEMBER if potential[j] else NON_MEMBER)
            return
        # People first seen after the leader: potential members of the group join it (the Hard
        # case's late-detected visitor, Fig. 7), the rest are non-members.
        group = self._group_boxes()
        for _, tid, box in self._undecided(out):
            close = len(group) and (box_gaps(box[None], group).min() <= self.params.proximity * box[3])
            self.roles[tid] = MEMBER if close else NON_MEMBER
