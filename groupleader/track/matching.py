"""Detection matching across frames and accumulated box differences (paper 3.2).

"The coordinates of each detection box in the current frame are compared with the coordinates
of all the detections on the previous frame. The minimum distance between coordinates is assumed
to be the same detection in both frames." Each person gets a persistent id; "the areas'
difference between bounding boxes Δx, Δy is quantified and stored as a cumulative sum" with a
threshold filter against outrageous jumps.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from groupleader.core.boxes import center_distances
from groupleader.core.types import Detections
from groupleader.track.params import MatchingParams


def match_nearest(previous: np.ndarray, current: np.ndarray, *, max_distance: float = 0.75
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One-to-one nearest-box matching of ``current`` (N, 4) boxes to ``previous`` (M, 4).

    Pairs are taken greedily by increasing centre distance (the paper's "minimum distance"),
    each box used once; a pair further apart than ``max_distance`` times the taller box's height
    is not a match. Ties break by index, so the result is deterministic.

    Returns ``(matches (K, 2) [previous_index, current_index], unmatched_previous,
    unmatched_current)``.
    """
    previous = np.asarray(previous, dtype=float).reshape(-1, 4)
    current = np.asarray(current, dtype=float).reshape(-1, 4)
    if len(previous) == 0 or len(current) == 0:
        return np.empty((0, 2), int), np.arange(len(previous)), np.arange(len(current))
    dist = center_distances(previous, current)
    scale = np.maximum(previous[:, 3][:, None], current[:, 3][None, :])
    allowed = dist <= max_distance * scale
    order = np.lexsort((np.arange(dist.size), dist.ravel()))
    used_prev = np.zeros(len(previous), bool)
    used_cur = np.zeros(len(current), bool)
    matches = []
    for flat in order:
        i, j = divmod(int(flat), len(current))
        if not allowed[i, j] or used_prev[i] or used_cur[j]:
            continue
        used_prev[i] = used_cur[j] = True
        matches.append((i, j))
    matches_arr = np.array(matches, dtype=int).reshape(-1, 2)
    return matches_arr, np.flatnonzero(~used_prev), np.flatnonzero(~used_cur)


@dataclass
class Track:
    """One person across frames: the paper's matched detection with its accumulated differences."""

    track_id: int
    box: np.ndarray  # (4,) last detected xywh
    first_frame: int
    last_frame: int
    score: float = 0.0
    acc_dw: float = 0.0  # cumulative width differences (the paper's Δx sum)
    acc_dh: float = 0.0  # cumulative height differences (the paper's Δy sum)
    last_dw: float = 0.0
    last_dh: float = 0.0
    hits: int = 1
    history: deque = field(default_factory=deque)  # (frame, xywh) of past detections

    @property
    def height(self) -> float:
        return float(self.box[3])


class Matcher:
    """Persistent ids by nearest-box matching; call :meth:`update` every frame (empty allowed)."""

    def __init__(self, *, params: MatchingParams = MatchingParams()):
        self.params = params
        self.tracks: dict[int, Track] = {}
        self._next_id = 1

    def update(self, detections: Detections, frame_index: int, *, image: np.ndarray | None = None) -> Detections:
        """Give each detection a track id; returns the detections with ``track_ids`` set.
        ``image`` (the frame) is not used: the paper matches on box coordinates alone (3.2)."""
        p = self.params
        # Tracks unseen for longer than max_missed are forgotten, matching only the recent past.
        live = [t for t in self.tracks.values() if frame_index - t.last_frame <= p.max_missed + 1]
        for t in list(self.tracks.values()):
            if t not in live:
                del self.tracks[t.track_id]
        prev_boxes = np.array([t.box for t in live]).reshape(-1, 4)
        matches, _, unmatched = match_nearest(prev_boxes, detections.xywh, max_distance=p.max_distance)
        ids = np.full(len(detections), -1, dtype=int)
        for i, j in matches:
            track = live[i]
            self._advance(track, detections.xywh[j], float(detections.scores[j]), frame_index)
            ids[j] = track.track_id
        for j in unmatched:
            track = Track(self._next_id, detections.xywh[j].copy(), frame_index, frame_index,
                          float(detections.scores[j]), history=deque(maxlen=p.history_length))
            track.history.append((frame_index, track.box.copy()))
            self.tracks[track.track_id] = track
            ids[j] = track.track_id
            self._next_id += 1
        out = detections[np.arange(len(detections))]
        out.track_ids = ids
        return out

    def _advance(self, track: Track, box: np.ndarray, score: float, frame_index: int) -> None:
        dw = abs(float(box[2] - track.box[2]))
        dh = abs(float(box[3] - track.box[3]))
        limit = self.params.diff_threshold
        # The threshold filter of 3.2: jumps from mis-grouped or false detections are not summed.
        if dw <= limit * track.box[2]:
            track.acc_dw += dw
        if dh <= limit * track.box[3]:
            track.acc_dh += dh
        track.last_dw, track.last_dh = dw, dh
        track.box = np.asarray(box, dtype=float).copy()
        track.score = score
        track.last_frame = frame_index
        track.hits += 1
        track.history.append((frame_index, track.box.copy()))

    def missing_boxes(self, frame_index: int) -> list[tuple[float, float, float, float]]:
        """Last boxes of people known but not detected on ``frame_index`` (drawn purple)."""
        return [tuple(map(float, t.box)) for t in sorted(self.tracks.values(), key=lambda t: t.track_id)
                if t.last_frame < frame_index]
