"""The leader of a group (``--roles ours``): initiator, else front-most, else top gesturer, with
and a last look back when the video ends.

A part of :class:`groupleader.roles.ours.OurRoles`, which holds the state (``tracks``,
``group_of``, ``group_leader``, ``_basis``).
"""

from __future__ import annotations

import numpy as np

from groupleader.core.types import LEADER, MEMBER
from groupleader.roles.common import walks_behind
from groupleader.roles.ours_tracks import TrackEvidence


class LeaderChoice:
    """The leader of each group (module docstring); a part of OurRoles."""

    def _final_leaders(self) -> None:
        """At the end of the video, each group with nobody leading takes the leader its last
        frames show in hindsight (:meth:`_front_in_hindsight`), if they show one: no more frames
        will come to complete the judged frames a running decision waits for."""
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
        """The one person front-most (in the group's walking direction now, with the runner-up
        behind, not beside: :func:`walks_behind`) on at least ``ours_front_share`` of the last
        ``ours_cohesion_window`` frames on which all of ``core`` were seen, at least
        ``ours_min_common`` of them (the common frames a pair link needs), with nobody else
        front-most on any; else None. The running front rule only counts frames on which the
        group already existed and everyone's velocity was known; looking back, every common
        sighting of the window counts."""
        evs = [self.tracks[t] for t in core]
        d = unit_mean([ev.velocity / ev.height for ev in evs if ev.moving()], len(evs))
        if d is None:
            return None
        since = (self._last_frame or 0) - self.p.ours_cohesion_window
        feet = [{int(r[0]): np.array((r[3], r[4])) for r in ev.buf if r[0] > since} for ev in evs]
        common = sorted(set.intersection(*(set(f) for f in feet)))
        if len(common) < max(1, self.p.ours_min_common):
            return None
        wins: dict[int, int] = {}
        for frame in common:
            proj = sorted(((float(f[frame] @ d), ev.tid, k) for k, (f, ev) in enumerate(zip(feet, evs))),
                          reverse=True)
            (_, tid, first), (_, _, second) = proj[0], proj[1]
            if walks_behind(feet[first][frame], feet[second][frame], self._heading(evs[first], evs[second], d),
                            self.p.ours_primary_margin):
                wins[tid] = wins.get(tid, 0) + 1
        if len(wins) != 1:
            return None
        ((leader, won),) = wins.items()
        return leader if won >= self.p.ours_front_share * len(common) else None

    def _direction(self, core: list[int], frame: int) -> np.ndarray | None:
        """Unit walking direction of the group's people moving on ``frame``, or None."""
        vs = [self.tracks[t].velocity / self.tracks[t].height for t in core
              if self.tracks[t].last_seen == frame and self.tracks[t].moving()]
        return unit_mean(vs, sum(self.tracks[t].last_seen == frame for t in core))

    def _score_front(self, core: list[int], frame: int) -> None:
        """The front-most present member wins this frame while the runner-up walks behind, not
        beside (:func:`walks_behind`): a lead along the walk alone is no test, since two people
        abreast always show one of them a little ahead."""
        d = self._direction(core, frame)
        here = [t for t in core if self.tracks[t].last_seen == frame]
        if d is None or len(here) < 2 or len(here) < self.p.ours_front_quorum * len(core):
            return
        # Only the order of the projections counts (the behind test is a ratio): no scale, and no
        # foot divided by its own height, which would let a few pixels of HOG box-size jitter
        # reorder people far from the image origin.
        proj = sorted(((float(self.tracks[t].foot @ d), t) for t in here), reverse=True)
        for _, t in proj:
            self.tracks[t].front_chances += 1.0
        (_, first), (_, second) = proj[0], proj[1]
        one, two = self.tracks[first], self.tracks[second]
        if walks_behind(one.foot, two.foot, self._heading(one, two, d), self.p.ours_primary_margin):
            one.front_wins += 1.0

    @staticmethod
    def _heading(one: TrackEvidence, two: TrackEvidence, d: np.ndarray) -> np.ndarray:
        """The unit heading of two people walking (their mean velocity in heights), else ``d``: a
        file following a curved path has its front pair's heading, not the whole file's mean."""
        if one.velocity is None or two.velocity is None:
            return d
        v = one.velocity / one.height + two.velocity / two.height
        n = float(np.hypot(*v))
        return v / n if n > 0 else d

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

        Front-most needs ``ours_min_common`` judged frames (as a pair link needs common frames)
        and a share of at least ``ours_front_share`` of them; the hysteresis is the leader's own
        (:meth:`_sticky`)."""
        evs = [self.tracks[t] for t in core]
        walked = [ev for ev in evs if ev.onset is not None]
        if 2 * len(walked) >= len(evs):
            known = sorted((ev.onset, ev.tid) for ev in walked if not ev.censored)
            if len(known) >= 2 and known[1][0] - known[0][0] >= self.p.ours_onset_tie:
                return known[0][1], "initiator"
            fronts = sorted(((ev.front_wins / ev.front_chances, ev.tid) for ev in evs
                             if ev.front_chances >= self.p.ours_min_common), reverse=True)
            if fronts and fronts[0][0] >= self.p.ours_front_share:
                return fronts[0][1], "front"
        return self._gesturer(evs), "gesture"

    def _gesturer(self, evs: list[TrackEvidence]) -> int | None:
        """The one who gesticulates the most (3.1) among those who never walked, or None."""
        gest = sorted(((ev.gesture, ev.tid) for ev in evs if ev.onset is None), reverse=True)
        if not gest:
            return None
        top, second = gest[0][0], (gest[1][0] if len(gest) > 1 else 0.0)
        # Any gesture at all: a floor on the summed share (0.02) changed no suite or synthetic
        # table (docs/notebook/2026-12-24-fewer-knobs.md, "Second pass").
        if top > 0 and top >= self.p.ours_primary_margin * second:
            return gest[0][1]
        return None

    def _sticky(self, gid: int, candidate: int | None, core: list[int]) -> int | None:
        """The candidate leads, except that an initiator (4.2: the leader "initiates the
        movement") is not dropped for nobody. The evidence behind a candidate is itself
        accumulated over time (onsets, decayed front-most shares), so no further hysteresis."""
        incumbent = self._incumbent(gid, core)
        if incumbent is not None and self._basis.get(incumbent) == "gesture" and self.tracks[incumbent].onset is not None:
            incumbent = None  # the "gesture" was the first steps of a walk: no claim left
        if incumbent is not None and candidate is None and self._basis.get(incumbent) == "initiator":
            return incumbent
        if candidate is not None and candidate != incumbent:
            self._basis[candidate] = self._basis_now
        return candidate


def unit_mean(vs: list[np.ndarray], present: int) -> np.ndarray | None:
    """Unit mean of the velocities ``vs`` (each (2,)) of the movers among ``present`` people;
    None when fewer than half of them move."""
    if not vs or 2 * len(vs) < present:
        return None
    v = np.mean(vs, axis=0)
    n = float(np.hypot(*v))
    return v / n if n > 0 else None
