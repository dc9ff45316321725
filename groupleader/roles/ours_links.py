"""Pair evidence and links (``--roles ours``): whether two people are together now.

A pair is linked on a frame when near and co-moving at one depth (``ours_near``,
``ours_velocity_rel``, depths by heights and image speeds); a pair further apart than
``ours_primary_margin`` times either one's distance to another companion, and beyond
``ours_personal``, is not linked on that frame (near is judged against the group's own spacing as
well); its affinity is the share of its last
``ours_cohesion_window`` common frames linked; linked at ``ours_affinity``. A part of :class:`groupleader.roles.ours.OurRoles`, which holds the
pair state (``pairs``, ``linked``, ``tally``, ``near``).
"""

from __future__ import annotations

import numpy as np

from groupleader.roles.ours_tracks import TrackEvidence


class PairLinks:
    """Pair evidence, affinity and links (module docstring); a part of OurRoles."""

    def _gap(self, a: TrackEvidence, b: TrackEvidence) -> float:
        """Distance between the two feet now, in mean heights; inf when the heights differ by more
        than ``ours_height_ratio`` (another depth)."""
        ha, hb = a.height, b.height
        if max(ha, hb) > self.p.ours_height_ratio * min(ha, hb):
            return float("inf")
        return float(np.hypot(*(b.foot - a.foot))) / (0.5 * (ha + hb))

    def _linked_now(self, a: TrackEvidence, b: TrackEvidence, dist: float) -> int | None:
        """1 when the two, ``dist`` apart (:meth:`_gap`), are near and co-moving on this frame (both
        were just added); None when the frame is no evidence: a velocity still unknown, both
        standing with ``ours_standing_links`` off, or a linked pair
        walking in step further apart than ``ours_near`` (up to ``ours_keep_apart``)."""
        key = (min(a.tid, b.tid), max(a.tid, b.tid))
        keep = self.p.ours_keep_apart if key in self.linked else 0.0
        if dist > max(self.p.ours_near, keep):
            return 0
        if a.velocity is None or b.velocity is None:
            # Two strangers crossing are near for a few frames before either has a velocity;
            # counting those frames as links made them a group for the next window.
            return None
        if not a.moving() and not b.moving():
            return 1 if self.p.ours_standing_links else None  # standing together: Hall's social distance
        # One scale for the pair, as in the gap: one depth, one image velocity (at one pace the
        # image speed grows as 1/depth, so each walker's own height would compare a nearer one's
        # speed in his heights with the far pair's in theirs).
        scale = 0.5 * (a.height + b.height)
        va, vb = a.velocity / scale, b.velocity / scale
        tol = max(self.p.ours_min_speed, self.p.ours_velocity_rel * 0.5 * (np.hypot(*va) + np.hypot(*vb)))
        # In step: co-moving at one depth (a walker in another lane can match the pair's pace).
        in_step = np.hypot(*(va - vb)) <= tol and self._one_depth(a, b)
        if dist <= self.p.ours_near and in_step:
            return 1
        if in_step and dist <= keep and a.moving() and b.moving():
            return None  # a linked pair in step, further apart: a file stretching, not parting
        # Already together and closing in (a visitor stepping up to the guide) keeps the link.
        return int(self.affinity(a.tid, b.tid) >= self.p.ours_affinity and float((b.foot - a.foot) @ (vb - va)) < 0)

    def _companions(self, gaps: dict[tuple[int, int], float], flags: dict[tuple[int, int], int | None]
                    ) -> dict[int, list[tuple[float, int]]]:
        """Each person's two nearest companions seen now, as (distance, person): the pairs of
        ``gaps`` (this frame's :meth:`_gap`) linked, or near and co-moving on this frame
        (``flags``, :meth:`_linked_now`). Two, so that a pair's own link can be left out."""
        out: dict[int, list[tuple[float, int]]] = {}
        for key, d in gaps.items():
            if flags[key] == 1 or key in self.linked:
                for x, y in (key, key[::-1]):
                    out[x] = sorted(out.get(x, []) + [(d, y)])[:2]
        return out

    def _spaced_out(self, key: tuple[int, int], dist: float, companions: dict[int, list[tuple[float, int]]]) -> bool:
        """True when the pair ``key``, ``dist`` apart and within ``ours_near``, is more than
        ``ours_primary_margin`` times further apart than either of them is from another companion
        seen now (:meth:`_companions`), and further apart than ``ours_personal``.

        Near is then judged against the group's own spacing as well as the absolute
        ``ours_near``: a passer-by walking in step beside a pair two or three times their own
        spacing away (PETS09-S2L1: 0.8 heights from a pair 0.3 apart, at another depth) is not
        linked to it on that frame, as he would not be beyond ``ours_near``; within a group that
        spreads out evenly (a file, visitors round their guide) each pair is within the ratio of
        its nearer neighbours. The companion is judged on this frame (not only on the links), so
        a passer-by who walks beside the pair from its first frame is kept out as well."""
        ratio = self.p.ours_primary_margin
        if ratio <= 0 or dist > self.p.ours_near:
            return False
        a, b = key
        own = min([d for d, y in companions.get(a, []) if y != b] + [d for d, y in companions.get(b, []) if y != a],
                  default=float("inf"))
        return dist > max(ratio * own, self.p.ours_personal)  # friends beside a couple arm in arm stay in

    def _one_depth(self, a: TrackEvidence, b: TrackEvidence) -> bool:
        """False when two walkers are at depths more than
        ``ours_height_ratio`` apart by the geometric mean of two estimates of their depth ratio:
        the box heights (one stature: height ~ 1/depth) and the image speeds (one walking pace:
        image speed ~ 1/depth, motion parallax). The speeds come from the box centres alone, so
        they still tell depths apart when HOG sizes one box wrongly (a box on two people)."""
        if not (a.moving() and b.moving()):
            return True
        speeds = float(np.hypot(*a.velocity)) / max(float(np.hypot(*b.velocity)), 1e-9)
        ratio = float(np.sqrt(a.height / b.height * speeds))
        return max(ratio, 1.0 / ratio) <= self.p.ours_height_ratio

    def affinity(self, a: int, b: int) -> float:
        """Share of the pair's last common frames linked; 0 before ``ours_min_common`` of them."""
        flags = self.pairs.get((min(a, b), max(a, b)))
        if not flags or len(flags) < self.p.ours_min_common:
            return 0.0
        return sum(flags) / len(flags)  # 0/1 flags: the same value as np.mean, without its cost per call

    def _contradicted_links(self) -> set[tuple[int, int]]:
        """Links (a, p) that no longer join groups (``ours_stitch_gap``): p unseen for more than
        that many frames, a seen now, and another companion q linked to p seen now, further than
        ``ours_keep_apart`` from a and nearer than a to p's last foot. Once contradicted, a link
        stays so until p is seen again (then it is judged afresh) or it is no longer a link: the
        test needs a and q on one frame, and judged afresh on every frame it came and went with
        whether HOG found q on that frame (on PETS09-S2L1 a member joined and left the group on
        alternate frames, and which of them the last decision fell on differed with a mirror)."""
        stale = self.p.ours_stitch_gap
        now = self._last_frame or 0
        self._contradicted = {k: p for k, p in self._contradicted.items()
                              if k in self.linked and p in self.tracks and self.tracks[p].last_seen < now}
        if stale <= 0 or not self.linked:
            return set(self._contradicted)
        seen = {t for t, ev in self.tracks.items() if ev.last_seen == now}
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
                    self._contradicted[key] = p
        return set(self._contradicted)

    def weight(self, group: list[int]) -> float:
        """Frames the group has been together: linked frames summed over its pairs, not decayed
        (the labels' R5 picks, between groups of one size, the one together for more frames)."""
        return sum(self.tally.get((a, b), 0.0) for i, a in enumerate(group) for b in group[i + 1:])

    def _update_links(self) -> None:
        """The pairs linked now: affinity at least ``ours_affinity``."""
        self.linked = {key for key in self.pairs if self.affinity(*key) >= self.p.ours_affinity}
