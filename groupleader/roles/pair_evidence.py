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


class OffsetTrend:
    """One pair's offset (second foot minus first, in mean heights) against the frame, fitted by
    least squares with weights decaying by ``decay`` a frame (started afresh after a gap longer
    than the horizon 1 / (1 - ``decay``)): the pair's relative velocity
    (:meth:`slope`, heights/frame) and its standard error from the fit's own residuals.

    Two people standing or drifting together keep one offset up to the jitter of their boxes, so
    their relative velocity is zero within its error however much each box's own velocity jumps
    (HOG's box of a standing person moves by several pixels a frame); a passer-by's offset to
    someone standing changes steadily, so his relative velocity is his walking speed with a small
    error. The error is measured on the pair itself, so it is the boxes' jitter of this video,
    this detector and this resolution, not a constant (Bevington and Robinson 2003, "Data
    Reduction and Error Analysis for the Physical Sciences", 6.4: the slope's variance from
    the residuals). Memory is a few sums, bounded in the length of the video.
    """

    __slots__ = ("decay", "horizon", "origin", "last", "w", "w2", "t", "tt", "d", "td", "dd")

    def __init__(self, decay: float):
        self.decay = decay
        self.horizon = 1.0 / max(1e-9, 1.0 - decay)  # frames: the weights' mean age
        self.origin: int | None = None
        self.last = 0
        self.w = self.w2 = self.t = self.tt = self.dd = 0.0
        self.d = np.zeros(2)
        self.td = np.zeros(2)

    def add(self, frame: int, offset: np.ndarray) -> None:
        """The offset (2,) seen on ``frame`` (frames ascending; gaps decay as frames elapsed)."""
        if self.origin is None or frame - self.last > self.horizon:
            # Unseen longer than the horizon: what the pair did before is no evidence of now (an
            # approach hidden by the gap would read as a steady drift).
            self.__init__(self.decay)
            self.origin = self.last = frame
        k = self.decay ** (frame - self.last)
        self.last = frame
        t = float(frame - self.origin)
        self.w = self.w * k + 1.0
        self.w2 = self.w2 * k * k + 1.0
        self.t = self.t * k + t
        self.tt = self.tt * k + t * t
        self.d = self.d * k + offset
        self.td = self.td * k + t * offset
        self.dd = self.dd * k + float(offset @ offset)

    def samples(self) -> float:
        """Effective number of samples (Kish 1965, "Survey Sampling": (sum w)^2 / sum w^2)."""
        return self.w * self.w / self.w2 if self.w2 > 0 else 0.0

    def slope(self) -> tuple[np.ndarray, float] | None:
        """(relative velocity (2,) in heights/frame, its standard error per axis); None with fewer
        than three effective samples or samples on one frame."""
        n = self.samples()
        stt = self.tt - self.t * self.t / self.w if self.w > 0 else 0.0
        if n <= 2.0 or stt <= 1e-9:
            return None
        mean_d = self.d / self.w
        s = (self.td - self.t * mean_d) / stt
        # Weighted residual sum of squares of the line through (mean_t, mean_d) with slope s,
        # both axes pooled.
        sdd = self.dd - self.w * float(mean_d @ mean_d)
        rss = max(0.0, sdd - stt * float(s @ s))
        # Per axis: rss over 2 axes, (n - 2) degrees of freedom each, weights rescaled to n samples.
        sigma2 = rss / (2.0 * (n - 2.0)) * (n / self.w)
        return s, float(np.sqrt(sigma2 / (stt * n / self.w)))
