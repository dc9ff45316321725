"""Who is who over track ids (``--roles ours``): the matcher's track ids mapped to persons.

A track id split in two (a re-detection after a gap) continues one person's evidence
(``ours_stitch``); a track id that jumps onto another box starts a new person (``ours_jump``),
and one that turned back at another depth, or took a crossing walker's box, hands that person's
boxes back (``ours_turn_height``, ``ours_swap``, ``ours_reclaim``). A part of
:class:`groupleader.roles.ours.OurRoles`, which holds the state (``tracks``, ``_person_of``,
``_pending``, ``group_of``) these methods read and write.
"""

from __future__ import annotations

import statistics

import numpy as np

from groupleader.roles.ours_leader import unit_mean
from groupleader.roles.ours_tracks import TrackEvidence, slope


class PersonIdentity:
    """Person ids over the matcher's track ids (module docstring); a part of OurRoles."""

    def _predicted_gap(self, ev: TrackEvidence, box: np.ndarray, frame: int, *, own: bool = False,
                       carried: int = 0) -> float:
        """Distance (heights) from where ``ev`` should be on ``frame`` to the foot of ``box`` (4,);
        inf when the heights differ by more than ``ours_height_ratio``.

        ``own``: the box's track id already carries this person, for ``carried`` frames. Seen
        on the frame before with the foot where it should be, and carried ``ours_min_common``
        frames, it keeps the person whatever its height (``ours_foot_identity``)."""
        h = float(box[3])
        foot = np.array([box[0] + box[2] / 2, box[1] + box[3]], float)
        expect = ev.foot + (ev.velocity * (frame - ev.last_seen) if ev.velocity is not None else 0.0)
        gap = float(np.hypot(*(foot - expect))) / max(ev.height, 1.0)
        if (own and self.p.ours_foot_identity and frame - ev.last_seen <= 1 and gap <= self.p.ours_same_foot
                and carried >= self.p.ours_min_common):
            # On a ground plane the foot's image row fixes the depth: the same foot under another
            # height is HOG sizing one body differently (a partial body found at another pyramid
            # level) or a walker's box shrinking with depth, not another person, and one such box
            # must not split a person's evidence in two. Only once the track id has carried the
            # person for ``ours_min_common`` frames: a stitch just made is still on trial.
            return gap
        ref = ev.height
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
        d = unit_mean(vs, len(vs))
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
                self._carry(int(tid), int(out[k]), frame)
                continue
            pid = self._person_of.get(tid)
            ev = self.tracks.get(pid) if pid is not None else None
            swap = None
            carried = frame - self._carried_since.get(int(tid), frame)
            if (ev is not None and pid not in taken
                    and self._predicted_gap(ev, boxes[k], frame, own=True, carried=carried) <= self.p.ours_jump):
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
            self._carry(int(tids[k]), int(out[k]), frame)
        return out

    def _carry(self, tid: int, pid: int, frame: int) -> None:
        """Track id ``tid`` carries person ``pid`` from ``frame`` on (since then, if it did not already)."""
        if self._person_of.get(tid) != pid:
            self._carried_since[tid] = frame
        self._person_of[tid] = pid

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
