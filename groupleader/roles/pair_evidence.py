"""Pair evidence from whole trajectories: the per-person tracks (feet, heights, velocities in
heights/s) and the pairs that come near each other, shared by the pair rule
(:mod:`groupleader.roles.ours_groups`) and the pair classifier's features
(:mod:`groupleader.roles.pair_features`). Times are in seconds, distances in body heights.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groupleader.roles.common import per_person
from groupleader.roles.params import TracksParams


@dataclass
class PairLink:
    """One pair's evidence over its common frames: ``walked`` seconds on which either walked,
    ``together`` seconds of those near and co-moving, ``apart`` their median distance (heights)
    on those; ``linked`` by :func:`groupleader.roles.ours_groups.judge`; ``wide`` seconds co-moving within
    ``pair_wide_near``, ``wide_linked`` by :func:`groupleader.roles.ours_groups.judge_wide`."""

    a: int
    b: int
    walked: float
    together: float
    apart: float
    linked: bool = False
    wide: float = 0.0
    wide_linked: bool = False


def _tracks(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray) -> dict[int, tuple]:
    """Person -> (frames (K,), feet (K, 2), heights (K,)), frames ascending."""
    out = {}
    for fs, ib, bs in per_person(frame, ids, xywh):
        if len(fs):
            feet = np.c_[bs[:, 0] + bs[:, 2] / 2, bs[:, 1] + bs[:, 3]]
            out[int(ib[0])] = (fs, feet, bs[:, 3].astype(float))
    return out


def velocities(frames: np.ndarray, feet: np.ndarray, *, fps: float, window: float) -> np.ndarray:
    """(K, 2) velocity per row, units per second: the displacement between the rows about
    ``window`` / 2 seconds of frames before and after (fewer at the ends of the track; across a
    gap those rows span more time, and the frames really elapsed divide), which averages out the
    jitter of positions annotated every 0.4 s (Pellegrini et al. 2009, "You'll never walk alone")."""
    k = max(1, int(round(window * fps / 2)))
    n = len(frames)
    if n < 2:
        return np.zeros((n, 2))
    lo = np.maximum(np.arange(n) - k, 0)
    hi = np.minimum(np.arange(n) + k, n - 1)
    # Rows across a gap are still one person: divide by the frames really elapsed.
    dt = (frames[hi] - frames[lo]) / fps
    v = (feet[hi] - feet[lo]) / np.maximum(dt, 1e-9)[:, None]
    v[dt <= 0] = 0.0
    return v


def evidence_tracks(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray, *, fps: float,
                    window: float) -> dict[int, tuple]:
    """Person -> (frames, feet, heights, velocities in heights/s over ``window`` seconds)."""
    tracks = {}
    for pid, (fs, feet, h) in _tracks(frame, ids, xywh).items():
        hm = float(np.median(h))
        tracks[pid] = (fs, feet, h, velocities(fs, feet, fps=fps, window=window) / hm)
    return tracks


def in_step(va: np.ndarray, vb: np.ndarray, p: TracksParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two people's velocities (K, 2) (heights/s) on their common frames -> speeds ``sa``,
    ``sb`` (K,), ``walking`` (either faster than ``pair_walk``) and ``moving`` (walking, with
    velocities within the tolerance of :mod:`groupleader.roles.ours_groups`)."""
    sa, sb = np.hypot(*va.T), np.hypot(*vb.T)
    walking = (sa > p.pair_walk) | (sb > p.pair_walk)
    tol = np.maximum(p.pair_velocity_abs, p.pair_velocity_rel * 0.5 * (sa + sb))
    return sa, sb, walking, walking & (np.hypot(*(va - vb).T) <= tol)


def candidate_pairs(tracks: dict[int, tuple], reach: float):
    """Every pair (a < b) that shares a frame and comes within ``reach`` heights on one: yields
    (a, b, common frames, rows of a, rows of b, distances in heights on them)."""
    people = sorted(tracks)
    first = np.array([tracks[t][0][0] for t in people])
    last = np.array([tracks[t][0][-1] for t in people])
    for x, a in enumerate(people):
        overlap = np.flatnonzero((first[x + 1:] <= last[x]) & (last[x + 1:] >= first[x])) + x + 1
        fa, pa, ha, _ = tracks[a]
        for y in overlap.tolist():
            b = people[y]
            fb, pb, hb, _ = tracks[b]
            common, ia, ib = np.intersect1d(fa, fb, assume_unique=True, return_indices=True)
            if not len(ia):
                continue
            dist = np.hypot(*(pa[ia] - pb[ib]).T) / (0.5 * (ha[ia] + hb[ib]))
            if dist.min() <= reach:
                yield a, b, common, ia, ib, dist
