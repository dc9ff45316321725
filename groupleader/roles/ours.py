"""Our role logic (not in the paper): ``--roles ours``, built to avoid the failures of paper 6.4.

The paper decides roles the moment a box first overlaps one global motion rectangle, so it picks
the wrong leader when the detector misses the guide at that moment (Video 1), a random one when
everyone moves at once (Video 3), can take the cameraman for the leader or a member, and keeps
static false positives. Here roles come from evidence accumulated per tracked person over time
(:mod:`groupleader.roles.ours_tracks`), judged with a bounded hindsight:

* **Groups** (4.2 "a set of people having one leader and his/her current followers"): two people
  are linked when, over their last ``ours_cohesion_window`` common frames, they were mostly near
  (bottom-centre distance <= ``ours_near`` mean heights, heights within ``ours_height_ratio``) and
  co-moving (velocity difference small, both standing counts; walkers at one depth by their
  heights and image speeds, ``ours_one_depth``), with hysteresis
  (``ours_affinity_off``); a linked pair still in step up to ``ours_keep_apart`` heights apart
  keeps its link (a file of visitors stretches behind its guide). Groups merge by average linkage (``ours_group_linkage``), so one
  link cannot chain strangers into a group. A link to someone HOG no longer sees stops counting
  once a companion of that person who stayed nearer to where they were last seen is seen far
  from this one (``ours_stale_link``). Every group gets a persistent id
  (``Detections.group_ids``, kept by the majority of its members) and a leader where the
  evidence supports one; the first ``ours_role_groups`` (the one together longest keeps the
  place, ``ours_primary_margin``) carry leader/member in ``roles``; everyone else is a
  non-member there (passers-by, distant people, static false positives that stand apart).
* **Persons, not track ids**: a track id split in two continues one person's evidence
  (``ours_stitch``), and a track id that jumps onto another box starts a new one (``ours_jump``).
* **Cameraman** (6.4): a group mover who is not following: the first to start, with an early
  speed ``ours_cam_speed_ratio`` times different from the others', or the last to start,
  ``ours_cam_trail_lag`` frames after the first and last in line. He is a non-member (4.2).
* **Leader**, in this order: the initiator (paper 4.2: the leader "initiates the movement"),
  whose onset precedes every other group member's by ``ours_onset_tie`` frames; else the person
  in front in the walking direction by ``ours_front_margin`` heights on ``ours_front_share`` of
  the group's moving frames (so in Video 3 the front-most wins, not the first detection); else,
  for a standing group, the one who gesticulates the most (3.1), by ``ours_gesture_margin``.
  Nobody qualifies (a pair abreast): no leader, all members. The leader is sticky: another
  candidate (or nobody) must win ``ours_leader_hold`` consecutive frames, and a leader who walks
  ahead out of range stays with the group he led for ``ours_cohesion_window`` frames. When the
  video ends, a group still without a leader takes the one person front-most, looking back,
  on its people's common sightings of the last frames (``ours_front_final``): a group that
  formed in the last frames cannot gather ``ours_front_chances`` before the frames run out.

Frame t is released when frame t + ``ours_latency`` has been seen, with the roles decided then;
:meth:`OurRoles.flush` releases the rest. The Transitory/Stationary ``state`` is not needed: each
group is judged moving or standing from its own people.
"""

from __future__ import annotations

import statistics
from collections import deque

import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, UNASSIGNED, Detections, MotionBox
from groupleader.roles.common import overlaps
from groupleader.roles.ours_tracks import TrackEvidence, slope
from groupleader.roles.params import RoleParams

TAG = "transient"  # roles may still change on later frames (paper Table 1's transient type)


class OurRoles:
    """Group, cameraman and leader reasoning over time; same interface as PaperRoles.

    :meth:`update` is called every frame in order with the matched detections (``track_ids`` and
    the per-box ``motion`` share set) and returns the frames released, in order, each exactly
    once; at most ``ours_latency + 1`` frames are held.
    """

    def __init__(self, *, params: RoleParams = RoleParams()):
        self.p = params
        self.latency = max(0, params.ours_latency)
        self.forget = max(params.ours_forget, self.latency + 1)
        self.tracks: dict[int, TrackEvidence] = {}
        self.pairs: dict[tuple[int, int], deque] = {}  # (i, j), i < j -> deque of 0/1 flags
        self.together: dict[tuple[int, int], float] = {}  # decayed count of linked frames
        self.tally: dict[tuple[int, int], int] = {}  # linked frames, not decayed
        self.last_link: dict[tuple[int, int], int] = {}  # last frame the pair was linked
        self.near: dict[tuple[int, int], int] = {}  # frames within ours_near of each other
        self._primary: int | None = None  # the group id carrying the roles (ours_role_groups = 1)
        self.roles: dict[int, str] = {}
        self.leaders: list[int] = []
        self.cameramen: set[int] = set()
        self._challenge: dict[int, tuple[int, int]] = {}  # leader -> (challenger, consecutive wins)
        self._basis: dict[int, str] = {}  # leader -> the rule that made them leader
        self._basis_now = ""
        self._pending: deque[tuple[int, Detections, np.ndarray]] = deque()
        self._last_frame: int | None = None
        # Identity (ours): the matcher's track ids are mapped to persons, so a track id
        # split in two (a re-detection after a gap, a jump) continues one person's evidence, and a
        # track id that jumps onto another person starts a new one.
        self._person_of: dict[int, int] = {}  # matcher track id -> person id
        self._next_person = 1
        self.linked: set[tuple[int, int]] = set()  # pairs linked now (affinity hysteresis)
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
        if self._pending and self.p.ours_front_final > 0:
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
        keep = dets.track_ids >= 0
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
        for a in range(len(present)):
            for b in range(a + 1, len(present)):
                key = (present[a], present[b])
                ta, tb = self.tracks[key[0]], self.tracks[key[1]]
                dist = self._gap(ta, tb)
                self.near[key] = self.near.get(key, 0) + int(dist <= self.p.ours_near)
                flag = self._linked_now(ta, tb, dist)
                if flag is None:  # no evidence either way (ours_standing_links)
                    continue
                self.pairs.setdefault(key, deque(maxlen=max(1, self.p.ours_cohesion_window))).append(flag)
                self.together[key] = self.together.get(key, 0.0) + flag
                self.tally[key] = self.tally.get(key, 0) + flag
                if flag:
                    self.last_link[key] = frame
        self._prune(frame)
        return persons

    def _predicted_gap(self, ev: TrackEvidence, box: np.ndarray, frame: int, *, own: bool = False) -> float:
        """Distance (heights) from where ``ev`` should be on ``frame`` to the foot of ``box`` (4,);
        inf when the heights differ by more than ``ours_height_ratio``.

        ``own``: the box's track id already carries this person. Seen on the frame before with
        the foot where it should be, it is held to the person's recent heights
        (``ours_recent_boxes``), not to the median of the whole history, which lags behind a
        walker whose boxes shrink."""
        h = float(box[3])
        foot = np.array([box[0] + box[2] / 2, box[1] + box[3]], float)
        expect = ev.foot + (ev.velocity * (frame - ev.last_seen) if ev.velocity is not None else 0.0)
        gap = float(np.hypot(*(foot - expect))) / max(ev.height, 1.0)
        ref = ev.height
        n = self.p.ours_recent_boxes
        if own and n > 0 and len(ev.buf) > n and frame - ev.last_seen <= 1 and gap <= self.p.ours_same_foot:
            ref = ev.recent_height(n)
        if max(h, ref) > self.p.ours_height_ratio * min(h, ref):
            return float("inf")
        return gap

    def _turned_back(self, ev: TrackEvidence, frame: int, box: np.ndarray, present: frozenset = frozenset()
                     ) -> tuple[bool, int | None]:
        """(True, None) when ``box`` (4,), on ``frame``, is another person walking the other way
        at another depth: its height differs from ``ev``'s median by more than
        ``ours_turn_height`` and, with it, ``ev``'s velocity over the last
        ``ours_velocity_frames`` frames points back (cosine < ``ours_turn_cos``) against the one
        over the frames before, both walking. At one height, (True, that walker's person id)
        when a walker lost nearby (:meth:`_swap_partner`) walked the way the box now walks.
        Else (False, None)."""
        hr = self.p.ours_turn_height
        h = float(box[3])
        no = (False, None)
        if hr <= 0:
            return no
        partner = None
        if max(h, ev.height) <= hr * min(h, ev.height):
            # The cheap tests first: this runs for every box on every frame.
            partner = self._swap_partner(ev, frame, box, present)
            if partner is None:
                return no
        n = max(2, self.p.ours_velocity_frames)
        rows = np.array([r[:3] for r in ev.buf], float).reshape(-1, 3)
        now = np.vstack([rows[rows[:, 0] > frame - n], [[frame, box[0] + box[2] / 2, box[1] + h / 2]]])
        before = rows[(rows[:, 0] <= frame - n) & (rows[:, 0] > frame - 2 * n)]
        if min(len(now), len(before)) < 4 or min(now[-1, 0] - now[0, 0], before[-1, 0] - before[0, 0]) < n / 2:
            return no  # too few boxes for two velocities (the same coverage as TrackEvidence's)
        va, vb = slope(before[:, 0], before[:, 1:3]), slope(now[:, 0], now[:, 1:3])
        sa, sb = float(np.hypot(*va)), float(np.hypot(*vb))
        walking = self.p.ours_min_speed * max(ev.height, 1.0)
        if not (sa > walking and sb > walking and float(va @ vb) < self.p.ours_turn_cos * sa * sb):
            return no
        if partner is None:
            return True, None
        # At one height the box may be the person turning back; it is the other walker only if
        # it now walks the way that one walked.
        pid, v = partner
        if float(v @ vb) <= -self.p.ours_turn_cos * float(np.hypot(*v)) * sb:
            return no
        return True, pid

    def _swap_partner(self, ev: TrackEvidence, frame: int, box: np.ndarray, present: frozenset
                      ) -> tuple[int, np.ndarray] | None:
        """(person id, velocity) of a walker who could have taken ``ev``'s track id at a
        crossing: a moving person other than ``ev``, whose track id is not on this frame (not
        among ``present``, the persons of this frame's track ids), seen within
        ``ours_stitch_gap`` frames, predicted within ``ours_swap`` heights of ``box``'s foot;
        None if nobody (or ``ours_swap`` 0). Two people crossing in one HOG box leave one track
        id on it, and the tracker cannot tell from the boxes whose it is."""
        if self.p.ours_swap <= 0:
            return None
        best, out = self.p.ours_swap, None
        for pid, other in self.tracks.items():
            if (other is ev or pid in present or other.velocity is None or not other.moving()
                    or frame - other.last_seen > self.p.ours_stitch_gap):
                continue
            gap = self._predicted_gap(other, box, frame)
            if gap <= best:
                best, out = gap, (pid, other.velocity)
        return out

    def _hand_over(self, src: int, dst: int) -> None:
        """Person ``src``'s boxes since ``dst`` was last seen become ``dst``'s, in the evidence
        buffers and in the frames not yet released: the track id that carried ``src`` had been
        on ``dst`` since the two crossed (the tracker gave the one box to the wrong id). Pair
        evidence of those frames stays with ``src``."""
        a, b = self.tracks[src], self.tracks[dst]
        since = b.last_seen
        moved = [r for r in a.buf if r[0] > since]
        kept = [r for r in a.buf if r[0] <= since]
        if not moved or not kept:
            return
        a.replace_boxes(kept)
        b.replace_boxes(list(b.buf) + moved)
        for f, _, persons in self._pending:
            if f > since:
                persons[persons == src] = dst
        self._front_on(dst, moved)

    def _front_on(self, dst: int, rows: list) -> None:
        """Judge ``dst``'s front-most frames among ``rows`` (buffer rows just handed to it), as
        :meth:`_score_front` would have with its group, the others' feet from their buffers;
        aged like every score. Only ``dst``'s own counts change: its group's frames without it
        were judged without it (or not at all)."""
        gid = self.group_of.get(dst)
        core = [t for t, g in self.group_of.items() if g == gid and t in self.tracks] if gid is not None else []
        if len(core) < 2 or dst not in core:
            return
        ev = self.tracks[dst]
        vs = [self.tracks[t].velocity / self.tracks[t].height for t in core if self.tracks[t].moving()]
        d = _unit_mean(vs, len(vs))
        if d is None:
            return
        age = 1.0 - 1.0 / max(2, self.p.ours_history)
        feet = {t: {int(r[0]): (r[3], r[4], r[5]) for r in self.tracks[t].buf} for t in core if t != dst}
        for r in rows:
            f = int(r[0])
            here = {t: v[f] for t, v in feet.items() if f in v}
            if len(here) + 1 < max(2, self.p.ours_front_quorum * len(core)):
                continue
            scale = float(statistics.median([r[5]] + [v[2] for v in here.values()]))
            mine = float(np.array([r[3], r[4]]) @ d) / scale
            best = max(float(np.array(v[:2]) @ d) / scale for v in here.values())
            k = age ** (ev.last_seen - f)
            ev.front_chances += k
            if mine - best >= self.p.ours_front_margin:
                ev.front_wins += k

    def _identify(self, frame: int, tids: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Person ids of this frame's track ids (K,), boxes (K, 4).

        A track id keeps its person while its box stays within ``ours_jump`` heights of where
        that person should be. A new track id, or one that jumped, continues a person unseen for
        at most ``ours_stitch_gap`` frames whose predicted foot is within ``ours_stitch`` heights
        (nearest pairs first); otherwise it is a new person."""
        out = np.full(len(tids), -1, int)
        taken: set[int] = set()
        fresh = []
        # Box index -> the person its track id carried and jumped off: that person is not a
        # candidate to stitch it back to (held to the whole history instead of the recent
        # heights, it could be taken back on the frame it left).
        left: dict[int, int] = {}
        swaps: dict[int, int] = {}  # box index -> the walker it turned out to be (_swap_partner)
        present = frozenset(self._person_of.get(t) for t in tids.tolist()) if self.p.ours_swap > 0 else frozenset()
        reclaimed = self._reclaims(frame, tids, boxes)
        for k, pid in reclaimed.items():
            out[k] = pid
            taken.add(pid)
        for k, tid in enumerate(tids.tolist()):
            if k in reclaimed:
                self._person_of[int(tid)] = int(out[k])
                continue
            pid = self._person_of.get(tid)
            ev = self.tracks.get(pid) if pid is not None else None
            swap = None
            if ev is not None and pid not in taken and self._predicted_gap(ev, boxes[k], frame, own=True) <= self.p.ours_jump:
                turned, swap = self._turned_back(ev, frame, boxes[k], present)
                if not turned:
                    out[k] = pid
                    taken.add(pid)
                    continue
            if pid is not None:
                left[k] = pid
                if swap is not None:
                    swaps[k] = swap
            fresh.append(k)
        pairs = []
        for k in fresh:
            for pid, ev in self.tracks.items():
                if pid in taken or ev.last_seen >= frame or frame - ev.last_seen > self.p.ours_stitch_gap or left.get(k) == pid:
                    continue
                gap = self._predicted_gap(ev, boxes[k], frame)
                if gap <= self.p.ours_stitch:
                    pairs.append((gap, k, pid))
        for _, k, pid in sorted(pairs):
            if out[k] < 0 and pid not in taken:
                out[k] = pid
                taken.add(pid)
                if swaps.get(k) == pid:
                    self._hand_over(left[k], pid)
        for k in fresh:
            if out[k] < 0:
                out[k] = self._next_person
                self._next_person += 1
            self._person_of[int(tids[k])] = int(out[k])
        return out

    def _reclaims(self, frame: int, tids: np.ndarray, boxes: np.ndarray) -> dict[int, int]:
        """Box index -> person seen on the frame before whom that box continues although its
        track id carried nobody seen then (``ours_reclaim``): its foot is within
        ``ours_reclaim`` heights of where she should be, and her own track id's box is missing
        or further off than that and twice as far. Nearest pairs first, one box per person."""
        r = self.p.ours_reclaim
        if r <= 0:
            return {}
        own: dict[int, int] = {}  # person -> index of the box her track id carries
        for k, tid in enumerate(tids.tolist()):
            pid = self._person_of.get(tid)
            if pid is not None:
                own[pid] = k
        recent = [(pid, ev) for pid, ev in self.tracks.items() if ev.last_seen == frame - 1]
        pairs = []
        for k, tid in enumerate(tids.tolist()):
            mine = self.tracks.get(self._person_of.get(tid, -1))
            if mine is not None and mine.last_seen >= frame - 1:
                continue  # its track id carried someone seen on the frame before
            for pid, ev in recent:
                gap = self._predicted_gap(ev, boxes[k], frame)
                if gap > r:
                    continue
                j = own.get(pid)
                theirs = float("inf") if j is None else self._predicted_gap(ev, boxes[j], frame, own=True)
                if theirs > r and theirs >= 2.0 * gap:
                    pairs.append((gap, k, pid))
        out: dict[int, int] = {}
        for _, k, pid in sorted(pairs):
            if k not in out and pid not in out.values():
                out[k] = pid
        # The two ids were swapped: her own box continues the person the reclaiming id carried
        # when it fits her (within ``ours_stitch``), before any other stitch can take it.
        for k, pid in list(out.items()):
            j = own.get(pid)
            q = self._person_of.get(int(tids[k]))
            if j is None or j in out or q is None or q not in self.tracks or q in out.values():
                continue
            if self._predicted_gap(self.tracks[q], boxes[j], frame) <= self.p.ours_stitch:
                out[j] = q
        return out

    def _gap(self, a: TrackEvidence, b: TrackEvidence) -> float:
        """Distance between the two feet now, in mean heights; inf when the heights differ by more
        than ``ours_height_ratio`` (another depth)."""
        ha, hb = a.height, b.height
        if max(ha, hb) > self.p.ours_height_ratio * min(ha, hb):
            return float("inf")
        return float(np.hypot(*(b.foot - a.foot))) / (0.5 * (ha + hb))

    def _linked_now(self, a: TrackEvidence, b: TrackEvidence, dist: float) -> int | None:
        """1 when the two, ``dist`` apart (:meth:`_gap`), are near and co-moving on this frame (both
        were just added); None when the frame is no evidence: a velocity still unknown
        (``ours_wait_velocity``), both standing with ``ours_standing_links`` off, or a linked pair
        walking in step further apart than ``ours_near`` (up to ``ours_keep_apart``)."""
        key = (min(a.tid, b.tid), max(a.tid, b.tid))
        keep = self.p.ours_keep_apart if key in self.linked else 0.0
        if dist > max(self.p.ours_near, self.p.ours_social, keep):
            return 0
        if a.velocity is None or b.velocity is None:
            # Two strangers crossing are near for a few frames before either has a velocity;
            # counting those frames as links made them a group for the next window.
            if self.p.ours_wait_velocity or not self.p.ours_standing_links:
                return None
            return int(dist <= self.p.ours_near)
        if not a.moving() and not b.moving():
            return 1 if self.p.ours_standing_links else None  # standing together: Hall's social distance
        if self.p.ours_one_depth:  # one scale for the pair, as in the gap: one depth, one image velocity
            scale = 0.5 * (a.height + b.height)
            va, vb = a.velocity / scale, b.velocity / scale
        else:
            va, vb = a.velocity / a.height, b.velocity / b.height
        tol = max(self.p.ours_velocity_abs, self.p.ours_velocity_rel * 0.5 * (np.hypot(*va) + np.hypot(*vb)))
        # In step: co-moving at one depth (a walker in another lane can match the pair's pace).
        in_step = np.hypot(*(va - vb)) <= tol and self._one_depth(a, b)
        if dist <= self.p.ours_near and in_step:
            return 1
        if in_step and dist <= keep and a.moving() and b.moving():
            return None  # a linked pair in step, further apart: a file stretching, not parting
        # Already together and closing in (a visitor stepping up to the guide) keeps the link.
        return int(self.affinity(a.tid, b.tid) >= self.p.ours_affinity and float((b.foot - a.foot) @ (vb - va)) < 0)

    def _one_depth(self, a: TrackEvidence, b: TrackEvidence) -> bool:
        """False when ``ours_one_depth`` and two walkers are at depths more than
        ``ours_height_ratio`` apart by the geometric mean of two estimates of their depth ratio:
        the box heights (one stature: height ~ 1/depth) and the image speeds (one walking pace:
        image speed ~ 1/depth, motion parallax). The speeds come from the box centres alone, so
        they still tell depths apart when HOG sizes one box wrongly (a box on two people)."""
        if not self.p.ours_one_depth or not (a.moving() and b.moving()):
            return True
        speeds = float(np.hypot(*a.velocity)) / max(float(np.hypot(*b.velocity)), 1e-9)
        ratio = float(np.sqrt(a.height / b.height * speeds))
        return max(ratio, 1.0 / ratio) <= self.p.ours_height_ratio

    def _prune(self, frame: int) -> None:
        gone = [t for t, ev in self.tracks.items() if ev.last_seen < frame - self.forget]
        for t in gone:
            del self.tracks[t]
            self.roles.pop(t, None)
            self._challenge.pop(t, None)
            self._basis.pop(t, None)
        if gone:
            dead_people = set(gone)
            self._person_of = {t: p for t, p in self._person_of.items() if p not in dead_people}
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

    def affinity(self, a: int, b: int) -> float:
        """Share of the pair's last common frames linked; 0 before ``ours_min_common`` of them."""
        flags = self.pairs.get((min(a, b), max(a, b)))
        if not flags or len(flags) < self.p.ours_min_common:
            return 0.0
        return sum(flags) / len(flags)  # 0/1 flags: the same value as np.mean, without its cost per call

    def groups(self) -> list[list[int]]:
        """Groups (size >= 2) of linked people, largest first ((size, frames together, lowest
        id) decides the order, so it is deterministic).

        Average linkage, not connected components: two clusters merge when at least
        ``ours_group_linkage`` of their pairs that have been near each other (``ours_near``,
        ``ours_min_common`` frames) are linked, best first. Pairs never near are no evidence
        (the head and the tail of a file), but a pair near and not co-moving is evidence
        against, so one spurious link (strangers pausing at one shop window) cannot chain two
        groups and a bystander into one big group that takes the roles."""
        clusters = [[t] for t in sorted(self.tracks)]
        links = self.linked - self._contradicted_links()

        def linkage(a: list[int], b: list[int]) -> float:
            known = linked = 0
            for x in a:
                for y in b:
                    key = (min(x, y), max(x, y))
                    if key in links:
                        known += 1
                        linked += 1
                    elif self.near.get(key, 0) >= self.p.ours_min_common:
                        known += 1
            return linked / known if linked else 0.0

        while True:
            best = None
            for i in range(len(clusters)):
                for j in range(i + 1, len(clusters)):
                    v = linkage(clusters[i], clusters[j])
                    if v >= self.p.ours_group_linkage and (best is None or v > best[0]):
                        best = (v, i, j)
            if best is None:
                break
            _, i, j = best
            clusters[i] = sorted(clusters[i] + clusters[j])
            del clusters[j]
        comps = {c[0]: c for c in clusters}
        where = {t: c[0] for c in clusters for t in c}
        # A leader who walked ahead out of range stays with the group he led (4.2: "a leader will
        # act as such throughout the entire video sequence").
        # Only for ``ours_cohesion_window`` frames after the last link: a lone walker who once
        # walked in front of a pair does not lead it for the rest of the video.
        recent = (self._last_frame or 0) - self.p.ours_cohesion_window
        for leader in self.leaders:
            if leader in where and len(comps[where[leader]]) == 1:
                best = max(((self.together.get((min(leader, t), max(leader, t)), 0.0), -where[t]) for t in where
                            if t != leader and len(comps[where[t]]) > 1
                            and self.last_link.get((min(leader, t), max(leader, t)), -10**9) >= recent),
                           default=None)
                if best is not None and best[0] > 0:
                    del comps[where[leader]]
                    where[leader] = -best[1]
                    comps[-best[1]].append(leader)
                    comps[-best[1]].sort()
        groups = [sorted(g) for g in comps.values() if len(g) >= 2]
        return sorted(groups, key=lambda g: (-len(g), -self.weight(g), g[0]))

    def _contradicted_links(self) -> set[tuple[int, int]]:
        """Links (a, p) that no longer join groups (``ours_stale_link``): p unseen for more than
        that many frames, a seen now, and another companion q linked to p seen now, further than
        ``ours_keep_apart`` from a and nearer than a to p's last foot. The link itself is kept:
        p seen again is judged afresh."""
        stale = self.p.ours_stale_link
        if stale <= 0 or not self.linked:
            return set()
        now = self._last_frame or 0
        seen = {t for t, ev in self.tracks.items() if ev.last_seen == now}
        out = set()
        for key in self.linked:
            for a, p in (key, key[::-1]):
                if a not in seen or p in seen or self.tracks[p].last_seen >= now - stale:
                    continue
                # Of two companions that have parted, the one nearer to where p was last seen
                # keeps p: the one who walked off is the one the missing evidence would contradict.
                where = self.tracks[p].foot
                mine = float(np.hypot(*(self.tracks[a].foot - where)))
                if any((min(p, q), max(p, q)) in self.linked
                       and self._gap(self.tracks[a], self.tracks[q]) > self.p.ours_keep_apart
                       and float(np.hypot(*(self.tracks[q].foot - where))) < mine
                       for q in seen if q != a):
                    out.add(key)
        return out

    def weight(self, group: list[int]) -> float:
        """Frames the group has been together: linked frames summed over its pairs, not decayed
        (the labels' R5 picks, between groups of one size, the one together for more frames)."""
        return sum(self.tally.get((a, b), 0.0) for i, a in enumerate(group) for b in group[i + 1:])

    def _update_links(self) -> None:
        """Hysteresis on pair links: a pair links at affinity >= ``ours_affinity`` and unlinks
        only below ``ours_affinity_off``, so an affinity near the threshold does not make the
        group (and everyone's role) flicker."""
        for key in self.pairs:
            a = self.affinity(*key)
            if key in self.linked:
                if a < self.p.ours_affinity_off:
                    self.linked.discard(key)
            elif a >= self.p.ours_affinity:
                self.linked.add(key)

    def _name_groups(self, groups: list[list[int]], frame: int) -> list[int]:
        """Persistent ids for ``groups``: each takes the id of the recent group (seen within
        ``ours_latency`` frames) with which it shares the most members, at least half of its
        own or of that group's (greedy, most shared first, ties by lower id); else a new id."""
        recent = {g: m for g, (m, last) in self._groups_seen.items() if frame - last <= max(1, self.latency)}
        cands = []
        for k, g in enumerate(groups):
            members = set(g)
            for gid, old in recent.items():
                shared = len(members & old)
                if shared and 2 * shared >= min(len(members), len(old)):
                    cands.append((-shared, gid, k))
        out = [-1] * len(groups)
        used: set[int] = set()
        for _, gid, k in sorted(cands):
            if out[k] < 0 and gid not in used:
                out[k] = gid
                used.add(gid)
        for k, g in enumerate(groups):
            if out[k] < 0:
                out[k] = self._next_group
                self._next_group += 1
            self._groups_seen[out[k]] = (frozenset(g), frame)
        self._groups_seen = {g: v for g, v in self._groups_seen.items() if frame - v[1] <= max(1, self.latency)}
        return out

    def _together(self, group: list[int]) -> float:
        """Mean linked frames per pair of the group (not decayed): how long it has been one."""
        n = len(group)
        return self.weight(group) / max(1, n * (n - 1) // 2)

    def _role_order(self, gids: list[int], groups: list[list[int]]) -> list[int]:
        """Indices of ``groups`` in the order they take roles: the group that carried the roles
        last keeps the first place, while any of its people is remembered, until another has
        been together ``ours_primary_margin`` times as long per pair (the labels' R5: one group
        per sequence; hysteresis: the roles do not jump to a crowd that forms later)."""
        order = list(range(len(groups)))
        if self._primary in gids:
            k = gids.index(self._primary)
            top = order[0]
            if top != k and self._together(groups[top]) < self.p.ours_primary_margin * self._together(groups[k]):
                order.remove(k)
                order.insert(0, k)
        self._primary = gids[order[0]] if order else self._primary
        return order

    def _decide(self, frame: int) -> None:
        self._update_links()
        roles = {t: (NON_MEMBER if len(ev.buf) >= self.p.ours_min_common else UNASSIGNED)
                 for t, ev in self.tracks.items()}
        leaders: list[int] = []
        cameramen: set[int] = set()
        group_of: dict[int, int] = {}
        group_leader: dict[int, int] = {}
        groups = self.groups()
        if self.p.ours_max_groups > 0:
            groups = groups[:self.p.ours_max_groups]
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
            # video: the first ``ours_role_groups`` groups carry leader/member in ``roles``.
            if rank < self.p.ours_role_groups:
                for t in core:
                    roles[t] = MEMBER
                if leader is not None:
                    roles[leader] = LEADER
                    leaders.append(leader)
            rank += 1
        if not group_leader and self.p.ours_role_groups > 0 and not (self.p.ours_lone_needs_no_group and rank):
            # Hard case (4.2): "the leader is the only person not occluded and the one
            # successfully identified"; a lone gesturer leads until the group shows up. Once a
            # group has formed (``rank``), its leader is among its people or nobody: someone
            # standing apart is not leading it (``ours_lone_needs_no_group``).
            lone = self._gesturer([ev for t, ev in self.tracks.items() if t not in group_of])
            if lone is not None:
                roles[lone] = LEADER
                leaders.append(lone)
        self.roles, self.cameramen, self.group_of = roles, cameramen, group_of
        self.group_leader = group_leader
        self.leaders = sorted(set(leaders) | set(group_leader.values()))

    def _final_leaders(self) -> None:
        """At the end of the video, each group with nobody leading takes the leader its last
        frames show in hindsight (:meth:`_front_in_hindsight`), if they show one: no more frames
        will come to complete the ``ours_front_chances`` a running decision waits for."""
        cores: dict[int, list[int]] = {}
        for t, gid in self.group_of.items():
            cores.setdefault(gid, []).append(t)
        for gid, core in sorted(cores.items()):
            leader = None if gid in self.group_leader else self._front_in_hindsight(core)
            if leader is None:
                continue
            self.group_leader[gid] = leader
            if self.roles.get(leader) == MEMBER:  # a group that carries the roles
                self.roles[leader] = LEADER
            self.leaders = sorted(set(self.leaders) | {leader})

    def _front_in_hindsight(self, core: list[int]) -> int | None:
        """The one person front-most (by ``ours_front_margin``, in the group's walking direction
        now) on at least ``ours_front_share`` of the last ``ours_cohesion_window`` frames on
        which all of ``core`` were seen, at least ``ours_front_final`` of them, with nobody else
        front-most on any; else None. The running front rule only counts frames on which the
        group already existed and everyone's velocity was known; looking back, every common
        sighting of the window counts."""
        evs = [self.tracks[t] for t in core]
        d = _unit_mean([ev.velocity / ev.height for ev in evs if ev.moving()], len(evs))
        if d is None:
            return None
        since = (self._last_frame or 0) - self.p.ours_cohesion_window
        feet = [{int(r[0]): np.array((r[3], r[4])) for r in ev.buf if r[0] > since} for ev in evs]
        common = sorted(set.intersection(*(set(f) for f in feet)))
        if len(common) < max(1, self.p.ours_front_final):
            return None
        scale = float(statistics.median([ev.height for ev in evs]))  # one scale, as in _score_front
        wins: dict[int, int] = {}
        for frame in common:
            proj = sorted(((float(f[frame] @ d) / scale, ev.tid) for f, ev in zip(feet, evs)), reverse=True)
            if proj[0][0] - proj[1][0] >= self.p.ours_front_margin:
                wins[proj[0][1]] = wins.get(proj[0][1], 0) + 1
        if len(wins) != 1:
            return None
        ((leader, won),) = wins.items()
        return leader if won >= self.p.ours_front_share * len(common) else None

    def _direction(self, core: list[int], frame: int) -> np.ndarray | None:
        """Unit walking direction of the group's people moving on ``frame``, or None."""
        vs = [self.tracks[t].velocity / self.tracks[t].height for t in core
              if self.tracks[t].last_seen == frame and self.tracks[t].moving()]
        return _unit_mean(vs, sum(self.tracks[t].last_seen == frame for t in core))

    def _score_front(self, core: list[int], frame: int) -> None:
        """The front-most present member (by ``ours_front_margin`` heights) wins this frame."""
        d = self._direction(core, frame)
        here = [t for t in core if self.tracks[t].last_seen == frame]
        if d is None or len(here) < 2 or len(here) < self.p.ours_front_quorum * len(core):
            return
        # One scale for everyone: dividing each foot by its own height would turn a few pixels
        # of HOG box-size jitter into a lead of many heights far from the image origin.
        scale = float(statistics.median([self.tracks[t].height for t in here]))
        proj = sorted(((float(self.tracks[t].foot @ d) / scale, t) for t in here), reverse=True)
        for _, t in proj:
            self.tracks[t].front_chances += 1.0
        if proj[0][0] - proj[1][0] >= self.p.ours_front_margin:
            self.tracks[proj[0][1]].front_wins += 1.0

    def _cameramen(self, group: list[int]) -> set[int]:
        """Movers who are not following (6.4): a leading sprinter or a late trailer."""
        cams: set[int] = set()
        known = sorted((self.tracks[t].onset, t) for t in group
                       if self.tracks[t].onset is not None and not self.tracks[t].censored)
        if len(known) < 3:
            return cams
        first, second = known[0], known[1]
        speeds = [self.tracks[t].early_speed for _, t in known[1:] if self.tracks[t].early_speed is not None]
        lead = self.tracks[first[1]].early_speed
        if second[0] - first[0] >= self.p.ours_onset_tie and lead is not None and speeds:
            ratio = lead / max(float(np.median(speeds)), 1e-9)
            if ratio >= self.p.ours_cam_speed_ratio:  # "earlier than the leader and even faster"
                cams.add(first[1])
                known = known[1:]
        last = known[-1]
        # Judged only once everyone in the group has set off (the trailer is the last of all).
        waiting = any(self.tracks[t].onset is None for t in group)
        d = self.tracks[last[1]].early_velocity
        if not waiting and len(known) >= 3 and last[0] - known[0][0] >= self.p.ours_cam_trail_lag and d is not None:
            # Last in line along the trailer's own early walking direction.
            proj = {t: float(self.tracks[t].foot @ d) for _, t in known}
            if proj[last[1]] == min(proj.values()):
                cams.add(last[1])
        return cams

    def _incumbent(self, gid: int, core: list[int]) -> int | None:
        """The group's leader so far: its own, else a leader of the last decision now in it."""
        t = self.group_leader.get(gid)
        if t in core:
            return t
        return next((t for t in self.leaders if t in core), None)

    def _candidate(self, core: list[int], gid: int) -> int | None:
        cand, self._basis_now = self._candidate_basis(core, self._incumbent(gid, core))
        return cand

    def _candidate_basis(self, core: list[int], incumbent: int | None = None) -> tuple[int | None, str]:
        """The leader the evidence points to now (initiator, front-most, top gesturer) or None.

        Front-most needs ``ours_front_chances`` judged frames; a front-most incumbent stays the
        candidate while their share is at least ``ours_front_keep`` and nobody else reaches
        ``ours_front_share`` (hysteresis: a share wobbling about one threshold does not flip)."""
        evs = [self.tracks[t] for t in core]
        walked = [ev for ev in evs if ev.onset is not None]
        if 2 * len(walked) >= len(evs):
            known = sorted((ev.onset, ev.tid) for ev in walked if not ev.censored)
            if len(known) >= 2 and known[1][0] - known[0][0] >= self.p.ours_onset_tie:
                return known[0][1], "initiator"
            need = max(self.p.ours_min_common, self.p.ours_front_chances)
            fronts = sorted(((ev.front_wins / ev.front_chances, ev.tid) for ev in evs
                             if ev.front_chances >= need), reverse=True)
            if fronts and fronts[0][0] >= self.p.ours_front_share:
                return fronts[0][1], "front"
            share = dict((t, v) for v, t in fronts)
            if incumbent is not None and share.get(incumbent, 0.0) >= self.p.ours_front_keep:
                return incumbent, "front"
        return self._gesturer(evs), "gesture"

    def _gesturer(self, evs: list[TrackEvidence]) -> int | None:
        """The one who gesticulates the most (3.1) among those who never walked, or None."""
        gest = sorted(((ev.gesture, ev.tid) for ev in evs if ev.onset is None), reverse=True)
        if not gest:
            return None
        top, second = gest[0][0], (gest[1][0] if len(gest) > 1 else 0.0)
        if top >= self.p.ours_gesture_min and top >= self.p.ours_gesture_margin * second:
            return gest[0][1]
        return None

    def _sticky(self, gid: int, candidate: int | None, core: list[int]) -> int | None:
        """Hysteresis: the incumbent keeps the lead until another answer (a challenger, or
        nobody) has won ``ours_leader_hold`` consecutive decisions; one box, one frame or one
        wobbling share cannot flip it. An initiator (4.2: the leader "initiates the movement")
        is not dropped for nobody."""
        incumbent = self._incumbent(gid, core)
        if incumbent is not None and self._basis.get(incumbent) == "gesture" and self.tracks[incumbent].onset is not None:
            incumbent = None  # the "gesture" was the first steps of a walk: no claim left
        if incumbent is None:
            self._challenge.pop(gid, None)
            if candidate is not None:
                self._basis[candidate] = self._basis_now
            return candidate
        if candidate == incumbent:
            self._challenge.pop(gid, None)
            return incumbent
        if candidate is None and self._basis.get(incumbent) == "initiator":
            return incumbent
        who, wins = self._challenge.get(gid, (candidate, 0))
        wins = wins + 1 if who == candidate else 1
        if wins >= self.p.ours_leader_hold:
            self._challenge.pop(gid, None)
            if candidate is not None:
                self._basis[candidate] = self._basis_now
            return candidate
        self._challenge[gid] = (candidate, wins)
        return incumbent


def _unit_mean(vs: list[np.ndarray], present: int) -> np.ndarray | None:
    """Unit mean of the velocities ``vs`` (each (2,)) of the movers among ``present`` people;
    None when fewer than half of them move."""
    if not vs or 2 * len(vs) < present:
        return None
    v = np.mean(vs, axis=0)
    n = float(np.hypot(*v))
    return v / n if n > 0 else None
