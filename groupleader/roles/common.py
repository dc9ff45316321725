"""Geometry and filters shared by the role logics."""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import Detections, MotionBox
from groupleader.roles.params import RoleParams


def box_gaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, 4), (N, 4) xywh -> (M, N) edge-to-edge distance in px (0 when the boxes overlap)."""
    a = np.asarray(a, float).reshape(-1, 4)
    b = np.asarray(b, float).reshape(-1, 4)
    dx = np.maximum(0, np.maximum(a[:, None, 0] - (b[None, :, 0] + b[None, :, 2]),
                                  b[None, :, 0] - (a[:, None, 0] + a[:, None, 2])))
    dy = np.maximum(0, np.maximum(a[:, None, 1] - (b[None, :, 1] + b[None, :, 3]),
                                  b[None, :, 1] - (a[:, None, 1] + a[:, None, 3])))
    return np.hypot(dx, dy)


def overlaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, 4), (N, 4) -> (M, N) bool: the rectangles share area."""
    return iou_matrix(a, b) > 0


def overlaps_motion(xywh: np.ndarray, motion: MotionBox | None) -> np.ndarray:
    """(N, 4) -> (N,) bool: each box overlaps the motion box (all False when there is none)."""
    if motion is None or len(xywh) == 0:
        return np.zeros(len(xywh), bool)
    return overlaps(xywh, motion.as_xywh()[None])[:, 0]


def decide_state(opening: list[Detections], *, params: RoleParams = RoleParams()) -> str:
    """Transitory or Stationary from the opening frames' matched detections (paper 4.2).

    "A Transitory state is initially considered when the video stream starts depicting a leader
    moving with the followers from one place to another, whereas a Stationary state is
    encountered when a video stream starts with the leader already settled on the scene". Our
    rule: among people seen at least 3 times, the share whose box centre moved at least
    ``state_moving`` of their box height between first and last sighting; Transitory when that
    share reaches ``state_moving_share``.
    """
    seen: dict[int, list[np.ndarray]] = defaultdict(list)
    for dets in opening:
        for tid, box in zip(dets.track_ids, dets.xywh):
            seen[int(tid)].append(box)
    moved = []
    for boxes in seen.values():
        if len(boxes) < 3:
            continue
        first, last = boxes[0], boxes[-1]
        shift = np.hypot(*((last[:2] + last[2:] / 2) - (first[:2] + first[2:] / 2)))
        moved.append(shift >= params.state_moving * float(np.median([b[3] for b in boxes])))
    if not moved:
        return "stationary"
    return "transitory" if np.mean(moved) >= params.state_moving_share else "stationary"


class ActivenessFilter:
    """The 25-frame activeness filter (paper 4.2) that removes static false positives.

    "The five detection attributes are the areas' difference between bounding boxes Δx, Δy, the
    coordinates of the bounding boxes x, y and the assigned categorization tag. [...] If any of
    these features have changed within 25 frames then the detection is considered as a true and
    active one; else [...] it is considered as a false positive". Every ``activeness_window``
    frames, each person seen at least twice in the window with no attribute change is
    eliminated: its boxes are dropped until one of them differs (a statue stays gone, a person
    who was only standing still returns when they move).
    """

    def __init__(self, *, params: RoleParams = RoleParams()):
        self.window = params.activeness_window
        self.tolerance = params.activeness_tolerance
        self._obs: dict[int, deque] = defaultdict(lambda: deque(maxlen=max(1, self.window)))
        self._last_box: dict[int, np.ndarray] = {}
        self.eliminated: dict[int, np.ndarray] = {}  # track id -> box when eliminated

    def keep(self, detections: Detections) -> np.ndarray:
        """(N,) bool mask of detections not eliminated; an eliminated box that changed returns."""
        keep = np.ones(len(detections), bool)
        for j, (tid, box) in enumerate(zip(detections.track_ids, detections.xywh)):
            frozen = self.eliminated.get(int(tid))
            if frozen is None:
                continue
            if np.abs(box - frozen).max() > self.tolerance:
                del self.eliminated[int(tid)]
            else:
                keep[j] = False
        return keep

    def observe(self, detections: Detections, frame_index: int) -> None:
        """Record the attributes of the kept, role-assigned detections of ``frame_index``."""
        if self.window <= 0:
            return
        for tid, box, tag, role in zip(detections.track_ids, detections.xywh, detections.tags, detections.roles):
            tid = int(tid)
            prev = self._last_box.get(tid)
            d = np.zeros(2) if prev is None else box[2:] - prev[2:]
            self._obs[tid].append((frame_index, np.array([d[0], d[1], box[0], box[1]]), f"{role}/{tag}"))
            self._last_box[tid] = box.copy()
        if frame_index % self.window == 0:
            self._sweep(frame_index)

    def _sweep(self, frame_index: int) -> None:
        start = frame_index - self.window
        for tid, obs in self._obs.items():
            recent = [o for o in obs if o[0] > start]
            if len(recent) < 2 or tid in self.eliminated:
                continue
            values = np.array([o[1] for o in recent])
            tags = {o[2] for o in recent}
            # The first Δ of a new person is 0 by construction; compare from the second sighting.
            changed = (np.ptp(values, axis=0) > self.tolerance).any() or len(tags) > 1
            if not changed:
                self.eliminated[tid] = self._last_box[tid].copy()


def per_person(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray):
    """Each person's rows: yields (frames (K,), ids (K,), boxes (K, 4)), frames ascending, by id
    (one empty triple for no rows at all)."""
    order = np.lexsort((frame, ids))
    f, i, b = frame[order], ids[order], xywh[order]
    cuts = np.flatnonzero(np.diff(i)) + 1
    yield from zip(np.split(f, cuts), np.split(i, cuts), np.split(b, cuts))


def walks_behind(front: np.ndarray, second: np.ndarray, heading: np.ndarray, ratio: float) -> np.ndarray:
    """Whether the runner-up (foot ``second``) walks behind the front-most person (foot
    ``front``), not beside them: along the two's heading (a vector, any length but not zero) the
    lead is at least ``ratio`` times the sideways offset. A pair abreast whose line is a little
    askew of their heading shows one of them "in front" by a margin as large as the sideways
    gap; that is no leader (annotations/PROTOCOL.md R4). Arrays (..., 2) -> bool (...): the same
    test for one pair on a video frame (``--roles ours``) and for every frame of a trajectory
    file at once (``analyze-tracks --pedestrians``). The sideways offset is taken absolute, so a
    mirror image answers the same."""
    gap = np.asarray(front, float) - np.asarray(second, float)
    d = np.asarray(heading, float)
    lead = gap[..., 0] * d[..., 0] + gap[..., 1] * d[..., 1]
    side = np.abs(gap[..., 1] * d[..., 0] - gap[..., 0] * d[..., 1])
    return lead >= ratio * side
