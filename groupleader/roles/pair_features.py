"""Per-pair features over a pair's common time, for a pair classifier (``tracks.groups=learned``).

The features follow those the literature learns group membership from: Yamaguchi, Berg, Ortiz
and Berg 2011 ("Who are you with and where are you going?", CVPR) use distance, speed and
heading differences and time overlap of a pair; Solera, Calderara and Cucchiara 2016 ("Socially
constrained structural learning for groups detection in crowd", TPAMI) add causality, one
walker following the other's direction after a delay, which is measured here as the
time-lagged direction correlation of Nagy, Akos, Biro and Vicsek 2010 ("Hierarchical group
dynamics in pigeon flocks", Nature). Distances are in body heights and times in seconds, as in
:mod:`groupleader.roles.ours_groups`, so that a model fitted on one scene's frame rate and
units applies to another's.

Every pair that shares a frame and comes within ``pair_learned_reach`` heights once is a
candidate; the others are never linked (3 m is past Hall's 1966 "The hidden dimension" social
distance, close phase, and farther than any labelled member of the three sequences keeps from
all the others).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groupleader.roles.pair_evidence import candidate_pairs, evidence_tracks, in_step
from groupleader.roles.params import TracksParams

#: Feature names, in the order of :attr:`PairFeatures.x`'s columns.
FEATURES = ("log_common", "walk_share", "log_dist_median", "log_dist_q10", "log_dist_q90", "near_share",
            "wide_share", "velocity_share", "together_share", "log_together", "heading", "speed_diff",
            "lag_corr", "stand_near_share", "nearest_share", "log_longest")
#: Floor of a distance before its log (heights): two boxes' feet never coincide closer.
_FLOOR = 0.05


@dataclass
class PairFeatures:
    """Candidate pairs ``pairs`` (M, 2) ids (a < b), their features ``x`` (M, len(FEATURES)),
    the seconds they walked together as ``tracks.groups=pairs`` counts it (``together``), and the
    tracks (person -> frames, feet, heights, velocities in heights/s) for the role step."""

    pairs: np.ndarray
    x: np.ndarray
    together: np.ndarray
    tracks: dict


def settings(p: TracksParams) -> dict:
    """The parameters the features depend on (a fitted model records them)."""
    return {k: getattr(p, k) for k in ("pair_near", "pair_walk", "pair_velocity_rel", "pair_velocity_abs",
                                       "pair_velocity_window", "pair_learned_reach", "pair_learned_wide",
                                       "pair_learned_lag")}


def lag_correlation(ua: np.ndarray, ub: np.ndarray, lags: int) -> float:
    """Nagy et al. 2010's C(tau) = mean over t of u_a(t) . u_b(t + tau), maximised over
    |tau| <= ``lags`` rows: ``ua``, ``ub`` (T, 2) unit headings on the same T consecutive frames,
    NaN where a walker stands or is not seen. 0 when no lag has a common frame."""
    best = -np.inf
    n = len(ua)
    lags = min(lags, n - 1)
    for k in range(-lags, lags + 1):
        a = ua[max(0, -k):n - max(0, k)]
        b = ub[max(0, k):n - max(0, -k)]
        dots = (a * b).sum(axis=1)
        dots = dots[~np.isnan(dots)]
        if len(dots):
            best = max(best, float(dots.mean()))
    return best if best > -np.inf else 0.0


def nearest_neighbours(tracks: dict) -> dict[int, np.ndarray]:
    """Person -> (K,) id of the nearest other person on each of their K frames (-1 alone),
    distances in heights (the pair's mean height)."""
    rows = [(fs, np.full(len(fs), pid), feet, h) for pid, (fs, feet, h, _) in tracks.items()]
    if not rows:
        return {}
    frame = np.concatenate([r[0] for r in rows])
    pid = np.concatenate([r[1] for r in rows])
    feet = np.concatenate([r[2] for r in rows])
    h = np.concatenate([r[3] for r in rows])
    order = np.argsort(frame, kind="stable")
    nearest = np.full(len(frame), -1)
    cuts = np.flatnonzero(np.diff(frame[order])) + 1
    for rows_at in np.split(order, cuts):
        if len(rows_at) < 2:
            continue
        d = np.hypot(*(feet[rows_at, None] - feet[None, rows_at]).transpose(2, 0, 1))
        d /= 0.5 * (h[rows_at, None] + h[None, rows_at])
        np.fill_diagonal(d, np.inf)
        nearest[rows_at] = pid[rows_at[np.argmin(d, axis=1)]]
    out, start = {}, 0
    for fs, ids, _, _ in rows:
        out[int(ids[0])] = nearest[start:start + len(fs)]
        start += len(fs)
    return out


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in ``mask``."""
    if not mask.any():
        return 0
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def _dense(fs: np.ndarray, v: np.ndarray, walk: float, lo: int, hi: int) -> np.ndarray:
    """(hi - lo + 1, 2) unit headings on frames lo..hi, NaN where not walking or not seen."""
    out = np.full((hi - lo + 1, 2), np.nan)
    keep = (fs >= lo) & (fs <= hi)
    speed = np.hypot(*v[keep].T)
    unit = v[keep] / np.maximum(speed, 1e-12)[:, None]
    unit[speed <= walk] = np.nan
    out[fs[keep] - lo] = unit
    return out


def pair_features(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray, *, fps: float,
                  params: TracksParams = TracksParams()) -> PairFeatures:
    """Features (:data:`FEATURES`) of every candidate pair (module docstring) over its common frames."""
    p = params
    tracks = evidence_tracks(frame, ids, xywh, fps=fps, window=p.pair_velocity_window)
    lags = int(round(p.pair_learned_lag * fps))
    nearest = nearest_neighbours(tracks)
    pairs, rows, together = [], [], []
    for a, b, common, ia, ib, dist in candidate_pairs(tracks, p.pair_learned_reach):
        (fa, _, _, va), (fb, _, _, vb) = tracks[a], tracks[b]
        feats, seconds = _one(common, dist, va[ia], vb[ib], fps, p)
        lo, hi = int(common[0]), int(common[-1])
        feats[FEATURES.index("lag_corr")] = lag_correlation(
            _dense(fa, va, p.pair_walk, lo, hi), _dense(fb, vb, p.pair_walk, lo, hi), lags)
        feats[FEATURES.index("nearest_share")] = float(((nearest[a][ia] == b) | (nearest[b][ib] == a)).mean())
        pairs.append((a, b))
        rows.append(feats)
        together.append(seconds)
    x = np.array(rows, float).reshape(-1, len(FEATURES))
    return PairFeatures(np.array(pairs, int).reshape(-1, 2), x, np.array(together, float), tracks)


def _one(common: np.ndarray, dist: np.ndarray, va: np.ndarray, vb: np.ndarray, fps: float,
         p: TracksParams) -> tuple[list[float], float]:
    """The features of one pair but ``lag_corr`` and ``nearest_share`` (left 0), and its
    seconds together."""
    sa, sb, walking, moving = in_step(va, vb, p)
    both = (sa > p.pair_walk) & (sb > p.pair_walk)
    n, nw = len(common), int(walking.sum())
    judged = dist[walking] if nw else dist
    q10, q50, q90 = np.quantile(np.maximum(judged, _FLOOR), (0.1, 0.5, 0.9))
    close = moving & (dist <= p.pair_near)
    share = (lambda m: float(m.sum()) / nw) if nw else (lambda m: 0.0)
    if both.any():
        cos = (va[both] * vb[both]).sum(axis=1) / (sa[both] * sb[both])
        heading = float(cos.mean())
        speed_diff = float(np.median(np.abs(sa[both] - sb[both]) / (0.5 * (sa[both] + sb[both]))))
    else:
        heading, speed_diff = 0.0, 1.0
    standing = ~walking
    feats = [np.log1p(n / fps), nw / n, np.log(q50), np.log(q10), np.log(q90), share(walking & (dist <= p.pair_near)),
             share(walking & (dist <= p.pair_learned_wide)), share(moving), share(close),
             np.log1p(close.sum() / fps), heading, min(speed_diff, 2.0), 0.0,
             float((standing & (dist <= p.pair_near)).sum()) / n, 0.0, np.log1p(longest_run(close) / fps)]
    return [float(v) for v in feats], float(close.sum() / fps)
