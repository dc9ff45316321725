"""Pair evidence and links (``--roles ours``): whether two people are together now.

A pair is linked on a frame when near and co-moving at one depth (``ours_near``,
``ours_velocity_rel``, depths by heights and image speeds); its affinity is the share of its last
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
        were just added), or near and both standing (``ours_standing_links``); None when the
        frame is no evidence: a velocity still unknown, or both standing with
        ``ours_standing_links`` off."""
        if dist > self.p.ours_near:
            return 0
        if a.velocity is None or b.velocity is None:
            # Two strangers crossing are near for a few frames before either has a velocity;
            # counting those frames as links made them a group for the next window.
            return None
        if not a.moving() and not b.moving():
            return 1 if self.p.ours_standing_links else None  # standing together
        # One scale for the pair, as in the gap: one depth, one image velocity (at one pace the
        # image speed grows as 1/depth, so each walker's own height would compare a nearer one's
        # speed in his heights with the far pair's in theirs).
        scale = 0.5 * (a.height + b.height)
        va, vb = a.velocity / scale, b.velocity / scale
        tol = max(self.p.ours_min_speed, self.p.ours_velocity_rel * 0.5 * (np.hypot(*va) + np.hypot(*vb)))
        # In step: co-moving at one depth (a walker in another lane can match the pair's pace).
        if np.hypot(*(va - vb)) <= tol and self._one_depth(a, b):
            return 1
        # Already together and closing in (a visitor stepping up to the guide) keeps the link.
        return int(self.affinity(a.tid, b.tid) >= self.p.ours_affinity and float((b.foot - a.foot) @ (vb - va)) < 0)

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

    def weight(self, group: list[int]) -> float:
        """Frames the group has been together: linked frames summed over its pairs, not decayed
        (the labels' R5 picks, between groups of one size, the one together for more frames)."""
        return sum(self.tally.get((a, b), 0.0) for i, a in enumerate(group) for b in group[i + 1:])

    def _update_links(self) -> None:
        """The pairs linked now: affinity at least ``ours_affinity``."""
        self.linked = {key for key in self.pairs if self.affinity(*key) >= self.p.ours_affinity}
