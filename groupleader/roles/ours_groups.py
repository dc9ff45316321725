"""Groups of passers-by from whole trajectories (ours): ``analyze-tracks --set tracks.groups=pairs``.

A trajectory file is known from its first to its last row, so a pair of people is judged on all
the time they share, not on a sliding window decided frame by frame (``--roles ours``, whose
windows count video frames; the OpenTraj sequences are annotated at 0.4 s on 15 and 25 fps
videos). Every time constant here is in seconds, converted with the file's frame rate.

A pair is *linked* when, on at least ``pair_share`` of the common frames on which either of
them walks (speed above ``pair_walk`` heights/s), they are within ``pair_near`` heights of each
other and their velocities differ by at most ``pair_velocity_rel`` of their mean speed (or
``pair_velocity_abs`` heights/s), and they walked together like that for ``pair_min_seconds``
at least, or ``pair_far_seconds`` when they kept more than ``pair_close`` heights apart (the
median over those frames): strangers fall into step at arm's length for a few seconds when
flows merge or one overtakes, so at that distance only a longer time together tells a group.
Frames on which both stand are no evidence either way: strangers wait side by side
at a tram stop, and a group that stops to talk stays the group it was while walking. Groups
are the connected components of the links (people walking in file join through the one
between them). A wide tier (``pair_wide_near`` > 0) lets a person whom the links above leave
alone join a person or a group whose member walks with them within ``pair_wide_near`` heights
on ``pair_wide_share`` of their walking time for ``pair_wide_seconds``: a group of four to six
spreads over 2-3 m, and only a long time in step tells a member there from a stranger. Such a
link never joins two groups the links above made: two groups walking abreast, or a group with
a pair that overtakes it, stay two. Distances are in body heights, as everywhere in the role logics (Hall's
proxemics scaled by the person's height), so pixel boxes and ground-plane metres compare.

Roles: in each group the leader is the one in front along the group's walking direction, with
the runner-up behind them, not beside (along the two's own heading the lead is at least
``ours_primary_margin`` times the sideways offset), on ``ours_front_share`` of the frames the
group walks with two or more members in view: the front rule of ``--roles ours``, the same
test (:func:`groupleader.roles.common.walks_behind`). Nobody qualifies (a pair abreast): no
leader. The group together longest (summed linked seconds over its pairs) carries
leader/member in ``roles``; everyone else is a non-member there and keeps their group id and
in-group role (as ``--roles ours`` does).
"""

from __future__ import annotations

import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, Detections, MotionBox
from groupleader.roles.common import walks_behind
from groupleader.roles.pair_evidence import PairLink, candidate_pairs, evidence_tracks, in_step
from groupleader.roles.pair_model import learned_links

# Paper Table 1's permanent type: decided on the whole file, no later frame changes it.
from groupleader.roles.paper import PERMANENT
from groupleader.roles.params import RoleParams, TracksParams


def judge(link: PairLink, p: TracksParams) -> bool:
    """The link rule of the module docstring on one pair's evidence."""
    need = p.pair_min_seconds if link.apart <= p.pair_close else max(p.pair_min_seconds, p.pair_far_seconds)
    return link.together > 0 and link.together >= need and link.together >= p.pair_share * link.walked


def judge_wide(link: PairLink, p: TracksParams) -> bool:
    """The wide tier of the module docstring on one pair's evidence (False when it is off)."""
    return (p.pair_wide_near > 0 and link.wide > 0 and link.wide >= p.pair_wide_seconds
            and link.wide >= p.pair_wide_share * link.walked)


def pair_links(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray, *, fps: float,
               params: TracksParams = TracksParams()) -> tuple[list[PairLink], dict[int, tuple]]:
    """Every pair that shares a frame and walks together at least once, judged over all their
    common frames (module docstring). Returns the pairs and the tracks (person -> frames, feet,
    heights, velocities in heights/s)."""
    p = params
    tracks = evidence_tracks(frame, ids, xywh, fps=fps, window=p.pair_velocity_window)
    links = []
    for a, b, _, ia, ib, dist in candidate_pairs(tracks, max(p.pair_near, p.pair_wide_near)):
        _, _, walking, moving = in_step(tracks[a][3][ia], tracks[b][3][ib], p)
        close = moving & (dist <= p.pair_near)
        apart = float(np.median(dist[close])) if close.any() else float("inf")
        link = PairLink(a, b, float(walking.sum() / fps), float(close.sum() / fps), apart)
        link.linked = judge(link, p)
        if p.pair_wide_near > 0:
            link.wide = float((moving & (dist <= p.pair_wide_near)).sum() / fps)
            link.wide_linked = judge_wide(link, p)
        links.append(link)
    return links, tracks


def components(links: list[PairLink], people: list[int]) -> list[list[int]]:
    """Connected components (size >= 2) of the linked pairs, then each person without a link
    joined through their longest wide-tier link (module docstring); each sorted, by lowest id."""
    parent = {t: t for t in people}

    def root(t: int) -> int:
        while parent[t] != t:
            parent[t] = parent[parent[t]]
            t = parent[t]
        return t

    def join(a: int, b: int) -> None:
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)

    for link in links:
        if link.linked:
            join(link.a, link.b)
    grouped = {t for link in links if link.linked for t in (link.a, link.b)}
    # Each person without a link joins through their longest wide link only: one link per such
    # person can join them to one group, never two groups to each other.
    best: dict[int, PairLink] = {}
    for link in links:
        if link.wide_linked:
            for t in (link.a, link.b):
                if t not in grouped and (t not in best or link.wide > best[t].wide):
                    best[t] = link
    for link in best.values():
        join(link.a, link.b)
    comps: dict[int, list[int]] = {}
    for t in people:
        comps.setdefault(root(t), []).append(t)
    return sorted((c for c in comps.values() if len(c) >= 2), key=lambda c: c[0])


def front_leader(group: list[int], tracks: dict[int, tuple], roles: RoleParams) -> int | None:
    """The member front-most along the group's mean walking direction with the runner-up behind,
    not beside (:func:`walks_behind` along the two's mean velocity, else the group's direction),
    on at least ``ours_front_share`` of the frames it walks with two or more in view."""
    frames = np.unique(np.concatenate([tracks[t][0] for t in group]))
    n = len(frames)
    feet = np.full((len(group), n, 2), np.nan)
    vel = np.full((len(group), n, 2), np.nan)
    height = np.full((len(group), n), np.nan)
    for k, t in enumerate(group):
        fs, pf, h, v = tracks[t]
        at = np.searchsorted(frames, fs)
        feet[k, at], vel[k, at], height[k, at] = pf, v, h
    here = ~np.isnan(height)
    direction = np.nanmean(vel, axis=0)
    norm = np.hypot(*direction.T)
    judged = (here.sum(axis=0) >= 2) & (norm > 0)
    if not judged.any():
        return None
    unit = direction[judged] / norm[judged, None]
    feet, vel = feet[:, judged], vel[:, judged]
    proj = np.where(here[:, judged], (feet * unit[None]).sum(axis=2), -np.inf)
    top = np.argsort(-proj, axis=0)
    cols = np.arange(proj.shape[1])
    first, second = feet[top[0], cols], feet[top[1], cols]
    # The two's own heading (velocities are in heights/s), as on video: a file following a
    # curved path has its front pair's heading, not the whole group's mean.
    pair = vel[top[0], cols] + vel[top[1], cols]
    still = ~(np.hypot(*pair.T) > 0)  # the two stand (or have no velocity): the group's direction
    heading = np.where(still[:, None], unit, pair)
    wins = np.bincount(top[0][walks_behind(first, second, heading, roles.ours_primary_margin)],
                       minlength=len(group))
    best = int(np.argmax(wins))
    return group[best] if wins[best] >= roles.ours_front_share * proj.shape[1] else None


class PairGroupRoles:
    """A role logic whose groups and roles were decided on the whole file beforehand
    (:func:`decide`); frames are released as they come, with those decisions."""

    def __init__(self, group_of: dict[int, int], leader_of: dict[int, int], primary: int | None):
        self.group_of, self.leader_of, self.primary = group_of, leader_of, primary

    def update(self, frame_index: int, detections: Detections, motion: MotionBox | None
               ) -> list[tuple[int, Detections]]:
        out = detections[np.arange(len(detections))]
        for j, tid in enumerate(out.track_ids.tolist()):
            gid = self.group_of.get(int(tid), -1)
            role = LEADER if gid >= 0 and self.leader_of.get(gid) == tid else MEMBER
            out.group_ids[j] = gid
            out.tags[j] = PERMANENT
            if gid < 0:
                out.roles[j] = NON_MEMBER
            elif gid == self.primary:
                out.roles[j] = role
            else:
                out.roles[j], out.group_roles[j] = NON_MEMBER, role
        return [(frame_index, out)]

    def flush(self) -> list[tuple[int, Detections]]:
        return []


def decide(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray, *, fps: float,
           tracks: TracksParams = TracksParams(), roles: RoleParams = RoleParams()) -> PairGroupRoles:
    """Groups, leaders and the group carrying the roles, from a whole file's rows; the links of
    the rule above, or with ``tracks.groups=learned`` those of a fitted pair classifier
    (:mod:`groupleader.roles.pair_model`)."""
    if tracks.groups == "learned":
        links, evidence = learned_links(frame, ids, xywh, fps=fps, params=tracks)
    else:
        links, evidence = pair_links(frame, ids, xywh, fps=fps, params=tracks)
    groups = components(links, sorted(evidence))
    group_of = {t: g for g, members in enumerate(groups) for t in members}
    together = np.zeros(len(groups))
    for link in links:
        if link.linked:
            together[group_of[link.a]] += link.together
        elif link.wide_linked and group_of.get(link.a) == group_of.get(link.b):
            together[group_of[link.a]] += link.wide
    leader_of = {}
    for g, members in enumerate(groups):
        leader = front_leader(members, evidence, roles)
        if leader is not None:
            leader_of[g] = leader
    primary = int(np.argmax(together)) if len(groups) else None
    return PairGroupRoles(group_of, leader_of, primary)
