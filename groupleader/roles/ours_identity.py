"""Who is who over track ids (``--roles ours``): the matcher's track ids mapped to persons.

A track id split in two (a re-detection after a gap) continues one person's evidence
(``ours_stitch``); a track id that jumps onto another box starts a new person (``ours_jump``),
and so does one that turned back at another depth (``ours_turn_height``). A track id back
after more than ``ours_stitch_gap`` frames holds its person on trial for two sightings, on
which a person lost within the window and predicted within ``ours_stitch`` takes its box. A part of
:class:`groupleader.roles.ours.OurRoles`, which holds the state (``tracks``, ``_person_of``,
``_pending``, ``group_of``) these methods read and write.
"""

from __future__ import annotations

import numpy as np

from groupleader.roles.ours_tracks import TrackEvidence, slope


class PersonIdentity:
    """Person ids over the matcher's track ids (module docstring); a part of OurRoles."""

    def _predicted_gap(self, ev: TrackEvidence, box: np.ndarray, frame: int, *, own: bool = False,
                       carried: int = 0) -> float:
        """Distance (heights) from where ``ev`` should be on ``frame`` to the foot of ``box`` (4,);
        inf when the heights differ by more than ``ours_height_ratio``.

        ``own``: the box's track id already carries this person, for ``carried`` frames. Seen
        on the frame before with the foot where it should be, and carried ``ours_min_common``
        frames, it keeps the person whatever its height."""
        h = float(box[3])
        foot = np.array([box[0] + box[2] / 2, box[1] + box[3]], float)
        expect = ev.foot + (ev.velocity * (frame - ev.last_seen) if ev.velocity is not None else 0.0)
        gap = float(np.hypot(*(foot - expect))) / max(ev.height, 1.0)
        if (own and frame - ev.last_seen <= 1 and gap <= self.p.ours_onset_rest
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

    def _turned_back(self, ev: TrackEvidence, frame: int, box: np.ndarray) -> bool:
        """True when ``box`` (4,), on ``frame``, is another person walking the other way at another
        depth: its height differs from ``ev``'s median by more than ``ours_turn_height``, widened
        by the track's own height noise, and, with it, ``ev``'s velocity over the last
        ``ours_velocity_frames`` frames points back (negative cosine) against the one over the
        frames before, both walking."""
        hr = self.p.ours_turn_height
        h = float(box[3])
        # The cheap tests first: this runs for every box on every frame.
        if hr <= 0 or max(h, ev.height) <= hr * min(h, ev.height):
            return False
        n = max(2, self.p.ours_velocity_frames)
        rows = np.array([r[:3] + [r[5]] for r in ev.buf], float).reshape(-1, 4)
        recent = rows[rows[:, 0] > frame - 2 * n]
        # A margin of the detector's own noise: the median relative change of the box height
        # from one sighting to the next over the two velocity windows. A ratio within it of the
        # threshold is as likely crossed by HOG noise as by another person: on PETS09-S2L1 a
        # walker who went away and turned back stood 1.257 against 1.25 on the mirror and 1.231
        # on the original (docs/notebook/2026-12-24-mirror-2.md), and the split it made handed
        # her box to another person.
        if len(recent) >= 2:
            noise = float(np.median(np.abs(np.diff(recent[:, 3])) / recent[:-1, 3]))
            if max(h, ev.height) <= hr * (1.0 + noise) * min(h, ev.height):
                return False
        rows = rows[:, :3]
        now = np.vstack([rows[rows[:, 0] > frame - n], [[frame, box[0] + box[2] / 2, box[1] + h / 2]]])
        before = rows[(rows[:, 0] <= frame - n) & (rows[:, 0] > frame - 2 * n)]
        if min(len(now), len(before)) < 4 or min(now[-1, 0] - now[0, 0], before[-1, 0] - before[0, 0]) < n / 2:
            return False  # too few boxes for two velocities (the same coverage as TrackEvidence's)
        va, vb = slope(before[:, 0], before[:, 1:3]), slope(now[:, 0], now[:, 1:3])
        sa, sb = float(np.hypot(*va)), float(np.hypot(*vb))
        walking = self.p.ours_min_speed * max(ev.height, 1.0)
        return sa > walking and sb > walking and float(va @ vb) < 0.0

    def _identify(self, frame: int, tids: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Person ids of this frame's track ids (K,), boxes (K, 4).

        A track id keeps its person while its box stays within ``ours_jump`` heights of where
        that person should be. A new track id, or one that jumped, continues a person unseen for
        at most ``ours_stitch_gap`` frames whose predicted foot is within ``ours_stitch`` heights
        (nearest pairs first); otherwise it is a new person. A track id back after more than
        ``ours_stitch_gap`` frames unseen keeps its person on trial (``_retake``)."""
        out = np.full(len(tids), -1, int)
        taken: set[int] = set()
        fresh = []
        # Box index -> the person its track id carried and jumped off: that person is not a
        # candidate to stitch it back to (held to the whole history instead of the recent
        # heights, it could be taken back on the frame it left).
        left: dict[int, int] = {}
        held = {self._person_of.get(t) for t in tids.tolist()}  # persons whose own id is on this frame
        for k, tid in enumerate(tids.tolist()):
            pid = self._person_of.get(tid)
            ev = self.tracks.get(pid) if pid is not None else None
            carried = frame - self._carried_since.get(int(tid), frame)
            if (ev is not None and pid not in taken
                    and self._predicted_gap(ev, boxes[k], frame, own=True, carried=carried) <= self.p.ours_jump
                    and not self._turned_back(ev, frame, boxes[k])):
                if frame - ev.last_seen > self.p.ours_stitch_gap > 0:
                    # Back after longer than a stitch would bridge: the matcher kept the id
                    # through a gap no person is followed across, so it holds its person on
                    # trial for this sighting and the next (``_retake``).
                    self._resumed[int(tid)] = (frame, pid)
                trial = self._resumed.get(int(tid))
                if trial is not None and (trial[1] != pid or frame > trial[0]):
                    del self._resumed[int(tid)]  # the second sighting is the trial's last
                if trial is not None and trial[1] == pid and self._retake(k, pid, frame, trial[0], boxes, out, taken, held):
                    self._resumed.pop(int(tid), None)
                    self._carry(int(tid), int(out[k]), frame)
                    continue
                out[k] = pid
                taken.add(pid)
                continue
            if pid is not None:
                left[k] = pid
            fresh.append(k)
        pairs = [(gap, k, pid) for k in fresh
                 for gap, pid in self._lost_near(boxes[k], frame, before=frame, exclude=taken | {left.get(k)})]
        for _, k, pid in sorted(pairs):
            if out[k] < 0 and pid not in taken:
                out[k] = pid
                taken.add(pid)
        for k in fresh:
            if out[k] < 0:
                out[k] = self._next_person
                self._next_person += 1
            self._carry(int(tids[k]), int(out[k]), frame)
        return out

    def _retake(self, k: int, pid: int, frame: int, since: int, boxes: np.ndarray, out: np.ndarray,
                taken: set[int], held: set) -> bool:
        """True when box ``k``, whose track id came back after more than ``ours_stitch_gap`` frames
        and holds person ``pid`` on trial since ``since``, goes instead to a person lost within
        the stitch window (unseen since before ``since``, her own id not on this frame) whose
        predicted foot is within ``ours_stitch`` heights of it (the nearest), as a new track id
        would (``out`` and ``taken`` updated).

        Judged on the return and the next sighting, not only the first: the id and the person it
        lost pass through the same box, and whether the lost person's prediction falls within
        ``ours_stitch`` of it on one given frame is a few pixels of HOG noise (on a mirrored
        PETS09-S3-MF1 at --fast the leader's was 0.55 on the frame the id came back and 0.50 on
        the next; on the original a new id took her box at 0.50). Not longer: a person lost
        within the window whom the returning id walks past many frames later is not her
        (docs/notebook/2026-12-24-mirror-2.md, third pass)."""
        near = self._lost_near(boxes[k], frame, before=since, exclude=taken | held | {pid})
        if not near:
            return False
        q = min(near, key=lambda c: c[0])[1]  # the nearest; the first in person order on a tie
        out[k] = q
        taken.add(q)
        return True

    def _lost_near(self, box: np.ndarray, frame: int, *, before: int, exclude: set) -> list[tuple[float, int]]:
        """(gap, person) for each person not in ``exclude``, unseen since before frame ``before`` and
        for at most ``ours_stitch_gap`` frames, whose predicted foot is within ``ours_stitch``
        heights of ``box`` (in person order): who a new track id, or a returning one on trial,
        may continue."""
        near = []
        for q, ev in self.tracks.items():
            if q in exclude or ev.last_seen >= before or frame - ev.last_seen > self.p.ours_stitch_gap:
                continue
            gap = self._predicted_gap(ev, box, frame)
            if gap <= self.p.ours_stitch:
                near.append((gap, q))
        return near

    def _carry(self, tid: int, pid: int, frame: int) -> None:
        """Track id ``tid`` carries person ``pid`` from ``frame`` on (since then, if it did not already)."""
        if self._person_of.get(tid) != pid:
            self._carried_since[tid] = frame
        self._person_of[tid] = pid
