"""Our role logic (not in the paper): ``--roles ours``, built to avoid the failures of paper 6.4.

The paper decides roles the moment a box first overlaps one global motion rectangle, so it picks
the wrong leader when the detector misses the guide at that moment (Video 1), a random one when
everyone moves at once (Video 3), can take the cameraman for the leader or a member, and keeps
static false positives. Here roles come from evidence accumulated per tracked person over time
(:mod:`groupleader.roles.ours_tracks`), judged with a bounded hindsight:

* **Groups** (4.2 "a set of people having one leader and his/her current followers"): two people
  are linked when, over their last ``ours_cohesion_window`` common frames, they were mostly
  (``ours_affinity``) near (bottom-centre distance <= ``ours_near`` mean heights, heights within
  ``ours_height_ratio``) and co-moving (velocity difference small, at one depth by their heights
  and image speeds; both standing that near counts, ``ours_standing_links``), and not more
  than ``ours_primary_margin`` times as far apart as either is from another companion unless
  within ``ours_personal`` (near judged against the group's own spacing: a passer-by beside a
  pair stays out); a
  linked pair still in step up to ``ours_keep_apart`` heights apart keeps its link (a file of
  visitors stretches behind its guide). Groups merge by average linkage
  (``ours_group_linkage``), so one link cannot chain strangers into a group. A link to someone
  HOG no longer sees stops counting once a companion of that person who stayed nearer to where
  they were last seen is seen far from this one (``ours_stitch_gap`` frames after they were last seen),
  and stays uncounted until that person is seen again. Every group gets a
  persistent id (``Detections.group_ids``, kept by the majority of its members) and a leader
  where the evidence supports one; the first group (largest, then together longest; the one
  that carried the roles keeps the place, ``ours_primary_margin``) carries leader/member in
  ``roles``; everyone else is a non-member there (passers-by, distant people, static false
  positives that stand apart), with their own group's roles in ``group_roles``.
* **Persons, not track ids**: a track id split in two continues one person's evidence
  (``ours_stitch``), and a track id that jumps onto another box starts a new one (``ours_jump``).
* **Cameraman** (6.4): a group mover who is not following: the first to start, with an early
  speed ``ours_cam_speed_ratio`` times the others' or more, or the last to start, a
  velocity window (``ours_velocity_frames``) after the first and last in line. He is a
  non-member (4.2).
* **Leader**, in this order: the initiator (paper 4.2: the leader "initiates the movement"),
  whose onset precedes every other group member's by ``ours_onset_tie`` frames; else the person
  in front in the walking direction, with the runner-up behind, not beside (along the two's
  heading a lead of ``ours_primary_margin`` times the sideways offset), on ``ours_front_share`` of
  the frames on which that person was judged with the group (decayed; at least ``ours_min_common``,
  on frames with ``ours_front_quorum`` of the group in view); else, for a standing group, the one who gesticulates the most (3.1),
  by ``ours_primary_margin``. Nobody qualifies (a pair abreast): no leader, all members. An
  initiator is not dropped for nobody, and a leader who walks ahead out of range stays with the
  group he led for ``ours_cohesion_window`` frames. When the video ends, a group still without
  a leader takes the one person front-most, looking back, on its people's common sightings of
  the last frames (at least ``ours_min_common``): a group that formed in the last frames cannot
  gather the judged frames of a running decision before the frames run out.

Frame t is released when frame t + ``ours_latency`` has been seen, with the roles decided then;
:meth:`OurRoles.flush` releases the rest. The Transitory/Stationary ``state`` is not needed: each
group is judged moving or standing from its own people.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, UNASSIGNED, Detections, MotionBox
from groupleader.roles.common import overlaps
from groupleader.roles.ours_grouping import Grouping
from groupleader.roles.ours_identity import PersonIdentity
from groupleader.roles.ours_leader import LeaderChoice
from groupleader.roles.ours_links import PairLinks
from groupleader.roles.ours_tracks import TrackEvidence
from groupleader.roles.params import RoleParams

TAG = "transient"  # roles may still change on later frames (paper Table 1's transient type)
class OurRoles(PersonIdentity, PairLinks, Grouping, LeaderChoice):
    """Group, cameraman and leader reasoning over time; same interface as PaperRoles.

    :meth:`update` is called every frame in order with the matched detections (``track_ids`` and
    the per-box ``motion`` share set) and returns the frames released, in order, each exactly
    once; at most ``ours_latency + 1`` frames are held.
    """

    def __init__(self, *, params: RoleParams = RoleParams()):
        self.p = params
        self.latency = max(0, params.ours_latency)
        # A person unseen for the scores' horizon is forgotten (kept while frames are pending).
        self.forget = max(params.ours_history, self.latency + 1)
        self.tracks: dict[int, TrackEvidence] = {}
        self.pairs: dict[tuple[int, int], deque] = {}  # (i, j), i < j -> deque of 0/1 flags
        self.together: dict[tuple[int, int], float] = {}  # decayed count of linked frames
        self.tally: dict[tuple[int, int], int] = {}  # linked frames, not decayed
        self.last_link: dict[tuple[int, int], int] = {}  # last frame the pair was linked
        self.near: dict[tuple[int, int], int] = {}  # frames within ours_near of each other
        self._primary: int | None = None  # the group id carrying the roles
        self.roles: dict[int, str] = {}
        self.leaders: list[int] = []
        self.cameramen: set[int] = set()
        self._basis: dict[int, str] = {}  # leader -> the rule that made them leader
        self._basis_now = ""
        self._pending: deque[tuple[int, Detections, np.ndarray]] = deque()
        self._last_frame: int | None = None
        # Identity (ours): the matcher's track ids are mapped to persons, so a track id
        # split in two (a re-detection after a gap, a jump) continues one person's evidence, and a
        # track id that jumps onto another person starts a new one.
        self._person_of: dict[int, int] = {}  # matcher track id -> person id
        self._carried_since: dict[int, int] = {}  # matcher track id -> first frame it carried that person
        self._resumed: dict[int, tuple[int, int]] = {}  # track id back after a long gap -> (frame, person on trial)
        self._next_person = 1
        self.linked: set[tuple[int, int]] = set()  # pairs linked now (affinity hysteresis)
        self._contradicted: dict[tuple[int, int], int] = {}  # link -> its unseen person (ours_links)
        # Group ids (ours): persistent, kept by the majority of members from one decision to
        # the next; gid -> (members, last frame seen).
        self.group_of: dict[int, int] = {}
        self._groups_seen: dict[int, tuple[frozenset, int]] = {}
        self._next_group = 0
        self.group_leader: dict[int, int] = {}  # gid -> person id of its leader

    # -- interface -------------------------------------------------------------------------

    def update(self, frame_index: int, detections: Detections, motion: MotionBox | None
               ) -> list[tuple[int, Detections]]:
        persons = self._observe(frame_index, detections)
        self._decide(frame_index)
        self._pending.append((frame_index, detections, persons))
        out = []
        while len(self._pending) > self.latency:
            out.append(self._release(*self._pending.popleft()))
        return out

    def flush(self) -> list[tuple[int, Detections]]:
        """Release every held frame with the roles decided on all evidence seen."""
        if self._pending:
            self._final_leaders()
        out = [self._release(*item) for item in self._pending]
        self._pending.clear()
        return out

    def _release(self, frame_index: int, detections: Detections, persons: np.ndarray) -> tuple[int, Detections]:
        out = detections[np.arange(len(detections))]
        for j, pid in enumerate(persons.tolist()):
            role = self.roles.get(pid, UNASSIGNED) if pid >= 0 else UNASSIGNED
            out.roles[j], out.tags[j] = role, (TAG if role != UNASSIGNED else "")
            gid = out.group_ids[j] = self.group_of.get(pid, -1) if pid >= 0 else -1
            if gid >= 0 and role not in (LEADER, MEMBER):  # a group the roles are not about
                out.group_roles[j] = LEADER if self.group_leader.get(gid) == pid else MEMBER
        return frame_index, out

    # -- evidence --------------------------------------------------------------------------

    def _observe(self, frame: int, dets: Detections) -> np.ndarray:
        """Add the frame's evidence; returns (N,) person ids of the detections (-1: no track)."""
        self._last_frame = frame
        # The frame's boxes in the order of their track ids, not the order they came in: who is
        # who (and so every tie broken by a person id) must not depend on the detector's order.
        keep = np.flatnonzero(dets.track_ids >= 0)
        keep = keep[np.argsort(dets.track_ids[keep], kind="stable")]
        persons = np.full(len(dets), -1, int)
        persons[keep] = self._identify(frame, dets.track_ids[keep].astype(int), dets.xywh[keep])
        ids = persons[keep]
        boxes = dets.xywh[keep]
        shares = dets.motion[keep]
        touch = overlaps(boxes, boxes) if len(boxes) else np.zeros((0, 0), bool)
        np.fill_diagonal(touch, False)
        for k, tid in enumerate(ids.tolist()):
            ev = self.tracks.get(tid)
            if ev is None:
                ev = self.tracks[tid] = TrackEvidence(tid, params=self.p)
            ev.add(frame, boxes[k], float(shares[k]), bool(touch[k].any()))
        present = sorted(set(ids.tolist()))
        decay = 1.0 - 1.0 / max(2, self.p.ours_history)
        for key in self.together:
            self.together[key] *= decay
        gaps = {(a, b): self._gap(self.tracks[a], self.tracks[b])
                for i, a in enumerate(present) for b in present[i + 1:]}
        flags = {key: self._linked_now(self.tracks[key[0]], self.tracks[key[1]], dist) for key, dist in gaps.items()}
        companions = self._companions(gaps, flags)
        for key, dist in gaps.items():
            self.near[key] = self.near.get(key, 0) + int(dist <= self.p.ours_near)
            # Near is also judged against the pair's own group's spacing (``ours_primary_margin``).
            flag = 0 if self._spaced_out(key, dist, companions) else flags[key]
            if flag is None:  # no evidence either way (ours_standing_links)
                continue
            self.pairs.setdefault(key, deque(maxlen=max(1, self.p.ours_cohesion_window))).append(flag)
            self.together[key] = self.together.get(key, 0.0) + flag
            self.tally[key] = self.tally.get(key, 0) + flag
            if flag:
                self.last_link[key] = frame
        self._prune(frame)
        return persons

    def _prune(self, frame: int) -> None:
        gone = [t for t, ev in self.tracks.items() if ev.last_seen < frame - self.forget]
        for t in gone:
            del self.tracks[t]
            self.roles.pop(t, None)
            self._basis.pop(t, None)
        if gone:
            dead_people = set(gone)
            self._person_of = {t: p for t, p in self._person_of.items() if p not in dead_people}
            self._carried_since = {t: f for t, f in self._carried_since.items() if t in self._person_of}
            self._resumed = {t: v for t, v in self._resumed.items() if t in self._person_of}
            self.linked = {k for k in self.linked if k[0] not in dead_people and k[1] not in dead_people}
            for t in gone:
                self.group_of.pop(t, None)
            self.leaders = [t for t in self.leaders if t in self.tracks]
            dead = set(gone)
            for key in [k for k in self.pairs if k[0] in dead or k[1] in dead]:
                del self.pairs[key]
                self.together.pop(key, None)
                self.tally.pop(key, None)
                self.last_link.pop(key, None)
                self.near.pop(key, None)

    # -- decisions -------------------------------------------------------------------------

    def _decide(self, frame: int) -> None:
        self._update_links()
        roles = {t: (NON_MEMBER if len(ev.buf) >= self.p.ours_min_common else UNASSIGNED)
                 for t, ev in self.tracks.items()}
        leaders: list[int] = []
        cameramen: set[int] = set()
        group_of: dict[int, int] = {}
        group_leader: dict[int, int] = {}
        groups = self.groups()
        gids = self._name_groups(groups, frame)
        order = self._role_order(gids, groups)
        rank = 0
        for gid, group in [(gids[k], groups[k]) for k in order]:
            cams = self._cameramen(group)
            core = [t for t in group if t not in cams]
            cameramen |= cams
            if len(core) < 2:
                continue
            self._score_front(core, frame)
            leader = self._sticky(gid, self._candidate(core, gid), core)
            for t in core:
                group_of[t] = gid
            if leader is not None:
                group_leader[gid] = leader
            # The paper's model (4.2) and the labels (PROTOCOL R5) have one guided group per
            # video: the first group carries leader/member in ``roles``; every group's own roles
            # are in ``group_roles`` (groups.csv).
            if rank == 0:
                for t in core:
                    roles[t] = MEMBER
                if leader is not None:
                    roles[leader] = LEADER
                    leaders.append(leader)
            rank += 1
        if not group_leader and not rank:
            # Hard case (4.2): "the leader is the only person not occluded and the one
            # successfully identified"; a lone gesturer leads until the group shows up. Once a
            # group has formed (``rank``), its leader is among its people or nobody: someone
            # standing apart is not leading it.
            lone = self._gesturer([ev for t, ev in self.tracks.items() if t not in group_of])
            if lone is not None:
                roles[lone] = LEADER
                leaders.append(lone)
        self.roles, self.cameramen, self.group_of = roles, cameramen, group_of
        self.group_leader = group_leader
        self.leaders = sorted(set(leaders) | set(group_leader.values()))
