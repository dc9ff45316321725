"""Person tracker of the ``ours`` pipeline: Kalman motion, gated Hungarian matching, appearance.

The paper's matcher (``groupleader.track.matching``, 3.2) pairs each box with the nearest box of the
previous frames: no motion model, so two people crossing swap ids, and a person HOG misses for a
few frames comes back as someone new. This tracker follows the systems built since:

- a constant-velocity Kalman filter per person on (centre x, centre y, aspect w/h, height), as
  Volkhardt, Weinrich and Gross 2013 ("People tracking on a mobile companion robot") run one per
  person, in the image-plane form of Wojke, Bewley and Paulus 2017 ("Simple online and realtime
  tracking with a deep association metric", Deep SORT) with noise proportional to the height;
- Hungarian assignment (Bewley et al. 2016, "Simple online and realtime tracking", SORT) on
  1 - IoU, centre distance and appearance, forbidden where the filter's covariance puts the box
  out of reach (Mahalanobis gate, Deep SORT);
- tentative / confirmed / lost track states (SORT, Deep SORT): a track gets an id only after
  ``n_init`` consecutive hits, so one-frame false positives never reach the role logic;
- observation-centric recovery (Cao et al. 2023, "Observation-centric SORT: rethinking SORT for
  robust multi-object tracking", OC-SORT): a person the prediction has overshot is matched by
  the box they were last seen with;
- every box used (Zhang et al. 2022, "ByteTrack: multi-object tracking by associating every
  detection box"): low-score boxes cannot start a track but keep a confirmed one alive;
- a hue-saturation histogram of the torso (Algabri and Choi 2020, "Deep-learning-based indoor
  human following of mobile robot using color feature") that re-identifies a person who
  reappears within ``reid_frames`` near where their own displacement could have taken them
  (``PersonTracker._gap_distance``), and no one once it has taken them out of view.

Same interface as :class:`groupleader.track.matching.Matcher`. A frame's boxes are taken in one
canonical order (score descending, then position and size), whatever order the detector lists them
in: ties in the assignment, births and ids follow that order, so the same boxes give the same ids.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import Detections
from groupleader.track.params import TrackingParams

TENTATIVE, CONFIRMED, LOST = "tentative", "confirmed", "lost"
_INF = 1e9
# Constant velocity: x' = x + v per frame on each of the 4 measured quantities.
_F = np.eye(8)
_F[:4, 4:] = np.eye(4)
_H = np.eye(4, 8)


def to_measurement(xywh: np.ndarray) -> np.ndarray:
    """(N, 4) xywh -> (N, 4) centre x, centre y, aspect w / h, height."""
    xywh = np.asarray(xywh, dtype=float).reshape(-1, 4)
    h = np.maximum(xywh[:, 3], 1e-6)
    return np.column_stack([xywh[:, 0] + xywh[:, 2] / 2, xywh[:, 1] + h / 2, xywh[:, 2] / h, h])


def to_xywh(z: np.ndarray) -> np.ndarray:
    """(N, >=4) centre x, centre y, aspect, height -> (N, 4) xywh."""
    z = np.asarray(z, dtype=float).reshape(len(z), -1)
    h = np.maximum(z[:, 3], 1.0)
    w = np.maximum(z[:, 2], 0.05) * h
    return np.column_stack([z[:, 0] - w / 2, z[:, 1] - h / 2, w, h])


def torso_histograms(image: np.ndarray, xywh: np.ndarray, *, params: TrackingParams) -> np.ndarray:
    """(H, W, 3) BGR image, (N, 4) boxes -> (N, hue_bins * sat_bins) HS histograms of the torsos,
    each summing to 1 (all zeros when the torso is empty or too dark)."""
    p = params
    out = np.zeros((len(xywh), p.hue_bins * p.sat_bins))
    rows, cols = image.shape[:2]
    for k, (x, y, w, h) in enumerate(np.asarray(xywh, dtype=float).reshape(-1, 4).tolist()):
        x0 = min(max(int(round(x + p.torso_cols[0] * w)), 0), cols)
        x1 = min(max(int(round(x + p.torso_cols[1] * w)), 0), cols)
        y0 = min(max(int(round(y + p.torso_rows[0] * h)), 0), rows)
        y1 = min(max(int(round(y + p.torso_rows[1] * h)), 0), rows)
        if x1 - x0 < 2 or y1 - y0 < 2:
            continue
        hsv = cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
        # One value bin from min_value up: dark pixels fall outside every bin (no mask pass).
        hist = cv2.calcHist([hsv], [0, 1, 2], None, [p.hue_bins, p.sat_bins, 1],
                            [0, 180, 0, 256, p.min_value, 256]).ravel()
        total = hist.sum()
        if total > 0:
            out[k] = hist / total
    return out


def bhattacharyya(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, B), (N, B) histograms summing to 1 -> (M, N) Bhattacharyya distances in [0, 1]
    (sqrt(1 - sum sqrt(p q)), OpenCV's HISTCMP_BHATTACHARYYA); 1 where either is empty."""
    coeff = np.sqrt(np.asarray(a, float)) @ np.sqrt(np.asarray(b, float)).T
    empty = (np.asarray(a).sum(1) <= 0)[:, None] | (np.asarray(b).sum(1) <= 0)[None, :]
    return np.where(empty, 1.0, np.sqrt(np.clip(1.0 - coeff, 0.0, 1.0)))


class _Clean:
    """``clean[j]``: box j overlaps no other box of the frame by more than ``limit`` IoU (its
    torso is its own); the IoU matrix is computed on first use."""

    def __init__(self, boxes: np.ndarray, limit: float):
        self.boxes, self.limit, self.mask = boxes, limit, None

    def __getitem__(self, j: int) -> bool:
        if self.mask is None:
            if len(self.boxes) < 2:
                self.mask = np.ones(len(self.boxes), bool)
            else:
                iou = iou_matrix(self.boxes, self.boxes)
                np.fill_diagonal(iou, 0.0)
                self.mask = iou.max(axis=1) <= self.limit
        return bool(self.mask[j])


class _LazyFeatures:
    """Torso histograms of one frame's boxes, each computed on first use."""

    def __init__(self, image: np.ndarray, boxes: np.ndarray, params: TrackingParams):
        self.image, self.boxes, self.params = image, boxes, params
        self.done: dict[int, np.ndarray] = {}

    def get(self, index: np.ndarray) -> np.ndarray:
        """(K,) box indices -> (K, B) histograms."""
        todo = [int(j) for j in index if int(j) not in self.done]
        if todo:
            for j, h in zip(todo, torso_histograms(self.image, self.boxes[todo], params=self.params)):
                self.done[j] = h
        return np.stack([self.done[int(j)] for j in index]) if len(index) else np.zeros((0, 1))


@dataclass
class PersonTrack:
    """One person: Kalman state (8,) [cx, cy, a, h, vcx, vcy, va, vh] and covariance (8, 8)."""

    key: int  # creation order, for ties; the id users see is ``track_id`` (0 until confirmed)
    mean: np.ndarray
    cov: np.ndarray
    first_frame: int
    last_frame: int  # last frame with a matched box
    state: str = TENTATIVE
    track_id: int = 0
    hits: int = 1
    feature: np.ndarray | None = None  # (B,) appearance memory, None until a clean box
    feature_frame: int = -(10 ** 9)  # frame of the last box added to it
    last_box: np.ndarray = field(default_factory=lambda: np.zeros(4))  # (4,) last matched xywh

    @property
    def box(self) -> np.ndarray:
        """(4,) the filter's current xywh (the prediction when unmatched)."""
        return to_xywh(self.mean[None, :4])[0]


class PersonTracker:
    """Kalman + Hungarian + ByteTrack + appearance tracker; call :meth:`update` every frame."""

    def __init__(self, *, params: TrackingParams = TrackingParams()):
        self.params = params
        self.tracks: list[PersonTrack] = []
        self._next_id = 1
        self._next_key = 0
        self._frame: int | None = None

    # --- Kalman filter (Deep SORT's image-plane form), all tracks at once --------------------

    def _initiate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, h = self.params, z[3]
        std = np.array([2 * p.std_position * h, 2 * p.std_position * h, 1e-2, 2 * p.std_position * h,
                        10 * p.std_velocity * h, 10 * p.std_velocity * h, 1e-5, 10 * p.std_velocity * h])
        return np.r_[z, np.zeros(4)], np.diag(std ** 2)

    def _predict(self, mean: np.ndarray, cov: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """(T, 8), (T, 8, 8) -> the same ``steps`` frames later."""
        p = self.params
        for _ in range(steps):
            h = mean[:, 3:4]
            ones = np.ones_like(h)
            std = np.hstack([p.std_position * h, p.std_position * h, 1e-2 * ones, p.std_position * h,
                             p.std_velocity * h, p.std_velocity * h, 1e-5 * ones, p.std_velocity * h])
            mean = mean @ _F.T
            cov = _F @ cov @ _F.T + std[:, :, None] * np.eye(8) * std[:, None, :]
        mean[:, 3] = np.maximum(mean[:, 3], 1.0)
        return mean, cov

    def _innovation_cov(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """(T, 4, 4) innovation covariances S = H P H^T + R."""
        p = self.params
        h = mean[:, 3]
        std = np.column_stack([p.std_position * h, p.std_position * h, np.full_like(h, 1e-1), p.std_position * h])
        return cov[:, :4, :4] + std[:, :, None] * np.eye(4) * std[:, None, :]

    # --- association ---------------------------------------------------------------------

    def _assign(self, cost: np.ndarray, limit: float) -> list[tuple[int, int]]:
        """Hungarian assignment on (T, N) ``cost``; pairs costing more than ``limit`` dropped."""
        if cost.size == 0:
            return []
        rows, cols = linear_sum_assignment(np.where(cost <= limit, cost, _INF))
        return [(int(i), int(j)) for i, j in zip(rows, cols) if cost[i, j] <= limit]

    def update(self, detections: Detections, frame_index: int, *, image: np.ndarray | None = None) -> Detections:
        """Track one frame's boxes; returns the boxes of confirmed people with ``track_ids`` set.

        detections: the frame's boxes (N) with their detector scores. image: the (H, W, 3) BGR
        frame, for the appearance descriptors (without it, no appearance is used). Boxes that
        start or extend a tentative track, and low-score boxes that keep no track alive, are
        left out of the result: they have no id yet.
        """
        p = self.params
        # One canonical order of the boxes (HOG lists them so already): ties (births of two
        # overlapping boxes, equal costs) and new ids must not depend on the order they came in.
        xywh = np.asarray(detections.xywh, float).reshape(-1, 4)
        order = np.lexsort((xywh[:, 3], xywh[:, 2], xywh[:, 1], xywh[:, 0], -np.asarray(detections.scores, float)))
        if len(order) > 1 and (order[1:] < order[:-1]).any():
            detections = detections[order]
        steps = 1 if self._frame is None else frame_index - self._frame
        self._frame = frame_index
        self._forget(frame_index)
        tracks = self.tracks
        n = len(detections)
        boxes = detections.xywh
        scores = detections.scores
        z = to_measurement(boxes)
        # Histograms cost about 0.1 ms a box: computed only for the boxes that need one.
        features = _LazyFeatures(image, boxes, p) if image is not None and n else None
        assigned: dict[int, int] = {}  # detection index -> track index
        if tracks:
            mean, cov = self._predict(np.stack([t.mean for t in tracks]), np.stack([t.cov for t in tracks]),
                                      max(steps, 0))
            s = self._innovation_cov(mean, cov)
        if tracks and n:
            # Every pairwise quantity once per frame; the stages below take submatrices.
            predicted = to_xywh(mean[:, :4])
            iou = iou_matrix(predicted, boxes)
            innov = z[None, :, :] - mean[:, None, :4]
            gate_s = s
            if p.gate_height_noise != 1.0:
                # HOG's box of one person jumps by 20-30 % in height between frames (a partial
                # body found at another pyramid level): the gate allows more height noise.
                gate_s = s.copy()
                gate_s[:, 3, 3] += (p.gate_height_noise ** 2 - 1.0) * (p.std_position * mean[:, 3]) ** 2
            maha = np.einsum("tni,tij,tnj->tn", innov, np.linalg.inv(gate_s), innov)
            inside = maha <= p.gate
            dist = np.linalg.norm(innov[:, :, :2], axis=2)
            height = np.maximum(mean[:, 3][:, None], z[None, :, 3])
            motion = np.where(inside, (1.0 - iou) + p.centre_weight * dist / height, _INF)
            state = np.array([t.state for t in tracks])
            seen = np.array([frame_index - t.last_frame for t in tracks])
            high = np.flatnonzero((scores >= p.low_score) & (scores >= p.high_score))
            low = np.flatnonzero((scores >= p.low_score) & (scores < p.high_score))

            def match(rows: np.ndarray, cols: np.ndarray, cost: np.ndarray, limit: float) -> None:
                for i, j in self._assign(cost, limit):
                    assigned[int(cols[j])] = int(rows[i])

            # 1. Confirmed and recently lost people against the high boxes: motion + appearance.
            rows = np.flatnonzero((state != TENTATIVE) & (seen <= p.max_lost + steps))
            if len(rows) and len(high):
                cost = motion[np.ix_(rows, high)]
                if features is not None and p.appearance_weight > 0:
                    cost = self._with_appearance(cost, [tracks[i] for i in rows], features, high)
                match(rows, high, cost, p.max_cost)
            taken = set(assigned.values())
            # 2. ByteTrack's second association: people matched on the previous frame, still
            # unmatched, against the low boxes, on IoU alone.
            rows = np.array([i for i in rows if i not in taken and seen[i] == steps], dtype=int)
            if len(rows) and len(low):
                sub = iou[np.ix_(rows, low)]
                ok = inside[np.ix_(rows, low)] & (sub >= p.low_iou)
                match(rows, low, np.where(ok, 1.0 - sub, _INF), 1.0 - p.low_iou)
            # 3. Tentative tracks against the high boxes left (ByteTrack's unconfirmed tracks).
            free = np.array([j for j in high if j not in assigned], dtype=int)
            rows = np.flatnonzero(state == TENTATIVE)
            if len(rows) and len(free):
                sub = iou[np.ix_(rows, free)]
                ok = inside[np.ix_(rows, free)] & (sub >= p.tentative_iou)
                match(rows, free, np.where(ok, 1.0 - sub, _INF), 1.0 - p.tentative_iou)
            # 3b. Observation-centric recovery (OC-SORT): people still unmatched against the boxes
            # left, by the IoU of the box they were last seen with, since a velocity estimated
            # before an occlusion carries the prediction past where they stopped or turned.
            if p.recover_iou < 1.0:
                free = np.array([j for j in high if j not in assigned], dtype=int)
                taken = set(assigned.values())
                rows = np.array([i for i in range(len(tracks)) if i not in taken and state[i] != TENTATIVE
                                 and seen[i] <= p.max_lost + steps], dtype=int)
                if len(rows) and len(free):
                    last = np.stack([tracks[i].last_box for i in rows])
                    sub = iou_matrix(last, boxes[free])
                    match(rows, free, np.where(sub >= p.recover_iou, 1.0 - sub, _INF), 1.0 - p.recover_iou)
            # 4. Re-identification: people lost beyond the motion model's reach, by appearance.
            free = np.array([j for j in high if j not in assigned], dtype=int)
            taken = set(assigned.values())
            rows = np.array([i for i, t in enumerate(tracks) if t.state == LOST and i not in taken
                             and t.feature is not None], dtype=int)
            if features is not None and len(rows) and len(free):
                cost = self._reid_cost([tracks[i] for i in rows], z[free], features, free, frame_index)
                match(rows, free, cost, p.reid_distance)

        if tracks:
            # Kalman corrections of the matched tracks, in one batch.
            pairs = sorted(assigned.items())
            if pairs:
                js = np.array([j for j, _ in pairs])
                ts = np.array([i for _, i in pairs])
                gain = np.linalg.solve(s[ts], cov[ts][:, :4, :]).transpose(0, 2, 1)  # (K, 8, 4) = P H^T S^-1
                mean[ts] = mean[ts] + np.einsum("kij,kj->ki", gain, z[js] - mean[ts, :4])
                cov[ts] = cov[ts] - gain @ s[ts] @ gain.transpose(0, 2, 1)
            for t, m, c in zip(tracks, mean, cov):
                t.mean, t.cov = m, c
        clean = _Clean(boxes, self.params.clean_iou)
        for j, i in sorted(assigned.items()):
            track = tracks[i]
            track.hits += 1
            track.last_frame = frame_index
            track.last_box = boxes[j].copy()
            if track.state == TENTATIVE and track.hits >= p.n_init:
                track.state = CONFIRMED
                track.track_id = track.track_id or self._take_id()
            elif track.state == LOST:
                track.state = CONFIRMED
            if features is not None and frame_index - track.feature_frame >= p.feature_every and clean[j]:
                self._remember(track, features.get(np.array([j]))[0], frame_index)
        out_ids = {j: tracks[i].track_id for j, i in assigned.items()
                   if tracks[i].state == CONFIRMED or (p.show_tentative and tracks[i].track_id)}
        for track in tracks:
            if track.last_frame < frame_index and track.state == CONFIRMED:
                track.state = LOST
        # Tentative tracks must be seen on consecutive frames (SORT, ByteTrack).
        self.tracks = [t for t in tracks if t.state != TENTATIVE or t.last_frame == frame_index]
        # 5. New tentative tracks from the confident boxes no one took, unless the box lies on a
        # person already tracked (a second HOG box on one body would become their double).
        floor = max(p.new_score, p.high_score, p.low_score)
        candidates = [j for j in range(n) if j not in assigned and scores[j] >= floor]
        if p.birth_iou < 1.0 and candidates:
            blocked, among = self._birth_blocked(boxes, candidates, assigned, frame_index)
        kept: list[int] = []  # positions in ``candidates`` of the boxes that started a track
        for k, j in enumerate(candidates):
            if p.birth_iou < 1.0 and (blocked[k] or among[k, kept].any()):
                continue
            kept.append(k)
            mean_j, cov_j = self._initiate(z[j])
            track = PersonTrack(self._next_key, mean_j, cov_j, frame_index, frame_index, last_box=boxes[j].copy())
            self._next_key += 1
            if p.n_init <= 1:
                track.state = CONFIRMED
            if p.n_init <= 1 or p.show_tentative:
                track.track_id = self._take_id()
                out_ids[j] = track.track_id
            if features is not None and clean[j]:
                self._remember(track, features.get(np.array([j]))[0], frame_index)
            self.tracks.append(track)

        shown = np.array(sorted(out_ids), dtype=int)
        out = detections[shown]
        out.track_ids = np.array([out_ids[j] for j in shown], dtype=int)
        return out

    def _birth_blocked(self, boxes: np.ndarray, candidates: list[int], assigned: dict[int, int], frame_index: int):
        """((C,) bool, (C, C) bool) for the boxes ``candidates``: each overlaps, by more than
        ``birth_iou`` IoU, a box matched this frame or the prediction of a person lost at most
        ``max_lost`` frames; each overlaps another candidate so."""
        p = self.params
        mine = boxes[candidates]
        others = [boxes[j] for j in assigned]
        others += [t.box for t in self.tracks if t.state != TENTATIVE and t.last_frame < frame_index
                   and frame_index - t.last_frame <= p.max_lost]
        blocked = np.zeros(len(mine), bool)
        if others:
            blocked = (iou_matrix(mine, np.array(others, dtype=float)) > p.birth_iou).any(axis=1)
        return blocked, iou_matrix(mine, mine) > p.birth_iou

    def _with_appearance(self, cost: np.ndarray, tracks: list[PersonTrack], features: _LazyFeatures,
                         dets: np.ndarray) -> np.ndarray:
        """``cost`` (T, N) plus ``appearance_weight`` times the appearance distance (at most 1).

        The assignment is the same as with the distance on every pair, but the histograms of the
        boxes whose match it cannot change (most of them, most frames) are never computed: a pair
        that is alone in reach of each other (no rival person, no rival box) stays matched
        whatever its appearance unless that lifts it over ``max_cost``."""
        p = self.params
        ok = cost <= p.max_cost
        rival = (ok.sum(1) > 1)[:, None] | (ok.sum(0) > 1)[None, :]
        contested = ok & (rival | (cost > p.max_cost - p.appearance_weight))
        cols = np.flatnonzero(contested.any(axis=0))
        if not len(cols):
            return cost
        out = cost.copy()
        extra = p.appearance_weight * self._appearance(tracks, features.get(dets[cols]))
        out[:, cols] += np.where(contested[:, cols], extra, 0.0)
        return out

    def _appearance(self, tracks: list[PersonTrack], features: np.ndarray) -> np.ndarray:
        """(T, N) Bhattacharyya distances; 0 (no opinion) where a track has no memory yet or a
        box no colour."""
        memory = np.stack([t.feature if t.feature is not None else np.zeros(features.shape[1]) for t in tracks])
        dist = bhattacharyya(memory, features)
        unknown = (memory.sum(1) <= 0)[:, None] | (features.sum(1) <= 0)[None, :]
        return np.where(unknown, 0.0, dist)

    def _reid_cost(self, tracks: list[PersonTrack], z: np.ndarray, features: _LazyFeatures, dets: np.ndarray,
                   frame_index: int) -> np.ndarray:
        """(T, N) appearance distance of lost people to the boxes ``dets`` (measurements ``z``)
        in reach of where they could be (:meth:`_gap_distance`); _INF elsewhere."""
        far = self._gap_distance(tracks, z, frame_index, features.image.shape[:2]) > 1.0
        cost = np.full(far.shape, _INF)
        near = np.flatnonzero(~far.all(axis=0))
        if len(near):
            found = features.get(dets[near])
            dist = bhattacharyya(np.stack([t.feature for t in tracks]), found)
            cost[:, near] = np.where(far[:, near] | (found.sum(1) <= 0)[None, :], _INF, dist)
        return cost

    def _gap_distance(self, tracks: list[PersonTrack], z: np.ndarray, frame_index: int,
                      frame_shape: tuple[int, int] | None = None) -> np.ndarray:
        """(T, N) distance of each box centre (measurements ``z``) from where each person could
        be after their gap, as a share of the reach (<= 1: in reach; inf: they left the view).

        Where a person could be is measured on the footage, not in frames of a declared rate: the
        segment from the centre of the box they were last seen with to where their own
        displacement per frame (the filter's velocity at their last box) carries it over the gap,
        widened by ``reid_radius`` of their box height plus ``reid_spread`` of the distance that
        displacement covers over the gap. A person stopping or walking on behind a companion is
        in reach; someone who walked out at one edge is not in reach of someone entering 250 px
        away along it; and the reach is the same in pixels at another frame rate (every second
        frame: twice the displacement per frame, half the frames). With ``frame_shape`` (rows,
        cols), a person whose last box, carried that far, lies wholly outside the frame has left
        the view: whoever enters later, even where they left, is taken for someone else."""
        p = self.params
        last_box = np.stack([t.last_box for t in tracks])
        last = to_measurement(last_box)
        gap = np.array([frame_index - t.last_frame for t in tracks], dtype=float)
        run = np.stack([t.mean[4:6] for t in tracks]) * gap[:, None]  # (T, 2) px over the gap
        length2 = (run ** 2).sum(axis=1)
        rel = z[None, :, :2] - last[:, None, :2]  # (T, N, 2) from the last centre
        along = np.clip(np.einsum("tnk,tk->tn", rel, run) / np.maximum(length2, 1e-12)[:, None], 0.0, 1.0)
        off = np.linalg.norm(rel - along[:, :, None] * run[:, None, :], axis=2)
        reach = last[:, 3] * p.reid_radius + p.reid_spread * np.sqrt(length2)
        out = off / np.maximum(reach, 1e-9)[:, None]
        if frame_shape is not None:
            rows, cols = frame_shape
            x, y = last_box[:, 0] + run[:, 0], last_box[:, 1] + run[:, 1]
            out[(x + last_box[:, 2] < 0) | (x > cols) | (y + last_box[:, 3] < 0) | (y > rows)] = np.inf
        return out

    def _remember(self, track: PersonTrack, feature: np.ndarray, frame_index: int) -> None:
        if feature.sum() <= 0:
            return
        track.feature_frame = frame_index
        m = self.params.momentum
        track.feature = feature.copy() if track.feature is None else m * track.feature + (1 - m) * feature

    def _take_id(self) -> int:
        self._next_id += 1
        return self._next_id - 1

    def _forget(self, frame_index: int) -> None:
        """Lost people unseen for longer than both limits are dropped for good."""
        limit = max(self.params.max_lost, self.params.reid_frames)
        self.tracks = [t for t in self.tracks if t.state != LOST or frame_index - t.last_frame <= limit]

    def missing_boxes(self, frame_index: int) -> list[tuple[float, float, float, float]]:
        """Predicted boxes of people lost for at most ``max_lost`` frames (drawn purple)."""
        lost = [t for t in self.tracks if t.state == LOST and frame_index - t.last_frame <= self.params.max_lost]
        return [tuple(map(float, t.box)) for t in sorted(lost, key=lambda t: t.track_id)]


def tracker_kind(matching, role_mode: str) -> str:
    """``matching.kind`` with ``"auto"`` resolved: the paper's matcher for the paper's role
    logics, ``"kalman"`` (:class:`PersonTracker`) for ``ours``."""
    if matching.kind == "auto":
        return "kalman" if role_mode == "ours" else "paper"
    return matching.kind


def make_tracker(*, matching, tracking: TrackingParams, role_mode: str):
    """The tracker ``matching.kind`` names (:func:`tracker_kind`)."""
    kind = tracker_kind(matching, role_mode)
    if kind == "paper":
        from groupleader.track.matching import Matcher

        return Matcher(params=matching)
    if kind == "kalman":
        return PersonTracker(params=tracking)
    raise ValueError(f"unknown matching.kind {matching.kind!r}; use auto, paper or kalman")
