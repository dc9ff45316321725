"""Groups (``--roles ours``): who forms a group, its persistent id, which group carries the roles,
and who in it is a cameraman (paper 6.4) rather than a follower.

A part of :class:`groupleader.roles.ours.OurRoles`, which holds the state (``tracks``,
``linked``, ``leaders``, ``_groups_seen``).
"""

from __future__ import annotations

import numpy as np


class Grouping:
    """Groups, their ids and order, cameramen (module docstring); a part of OurRoles."""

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
        if not waiting and len(known) >= 3 and last[0] - known[0][0] >= self.p.ours_velocity_frames and d is not None:
            # Last in line along the trailer's own early walking direction.
            proj = {t: float(self.tracks[t].foot @ d) for _, t in known}
            if proj[last[1]] == min(proj.values()):
                cams.add(last[1])
        return cams
