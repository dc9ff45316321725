"""Boxes carried between detections by a Lucas-Kanade tracker (a speed option; not in the paper).

The paper runs HOG (3.2) on every frame. Seed 001 runs its detector every k frames and, between
detections, "the average displacement of all the points" tracked by the OpenCV Lucas-Kanade
tracker on Shi-Tomasi corners inside each box shifts the box, "and it can be rescaled ... using
the distribution of the points in the previous and current frames" (seed 001, Fig. 3). We take
the median shift (robust to corners on the background) and the median ratio of point spreads.
"""

from __future__ import annotations

import cv2
import numpy as np

from groupleader.params import PipelineParams
from groupleader.types import Detections


def shift_and_scale(old: np.ndarray, new: np.ndarray) -> tuple[float, float, float]:
    """Median motion of matched points: ``(dx, dy, scale)``.

    old, new: (P, 2) point positions in two frames. The shift is the per-axis median of
    ``new - old``; the scale is the median, over point pairs, of the ratio of their distances in
    the new and the old frame (1 for fewer than two points or degenerate spreads).
    """
    d = new - old
    dx, dy = float(np.median(d[:, 0])), float(np.median(d[:, 1]))
    scale = 1.0
    if len(old) >= 2:
        i, j = np.triu_indices(len(old), k=1)
        before = np.linalg.norm(old[i] - old[j], axis=1)
        after = np.linalg.norm(new[i] - new[j], axis=1)
        ok = before > 1.0  # pairs closer than a pixel say nothing about scale
        if ok.any():
            scale = float(np.median(after[ok] / before[ok]))
    return dx, dy, scale


class BoxPropagator:
    """Moves the boxes of one frame onto the next; call :meth:`update` on every frame between
    detections (empty detections allowed).

    Boxes whose corners cannot be followed (fewer than ``lk_min_points``) stay where they were,
    so a person standing still on a flat background keeps its box.
    """

    def __init__(self, *, params: PipelineParams = PipelineParams()):
        self.params = params
        p = params
        self._lk = dict(winSize=(p.lk_window, p.lk_window), maxLevel=p.lk_levels,
                        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))

    def _corners(self, gray: np.ndarray, box: np.ndarray) -> np.ndarray:
        """(P, 2) float32 Shi-Tomasi corners inside ``box`` (x, y, w, h) of ``gray`` (H, W)."""
        h, w = gray.shape
        x0, y0 = int(max(0, np.floor(box[0]))), int(max(0, np.floor(box[1])))
        x1, y1 = int(min(w, np.ceil(box[0] + box[2]))), int(min(h, np.ceil(box[1] + box[3])))
        if x1 - x0 < 3 or y1 - y0 < 3:
            return np.zeros((0, 2), np.float32)
        pts = cv2.goodFeaturesToTrack(gray[y0:y1, x0:x1], maxCorners=self.params.lk_max_corners,
                                      qualityLevel=0.01, minDistance=3, blockSize=5)
        if pts is None:
            return np.zeros((0, 2), np.float32)
        return pts.reshape(-1, 2) + np.array([x0, y0], np.float32)

    def update(self, previous: np.ndarray, current: np.ndarray, detections: Detections) -> Detections:
        """The boxes of ``detections`` (on grey frame ``previous``) moved onto ``current``.

        previous, current: (H, W) uint8 grey. Returns new Detections with the same scores (ids,
        roles and tags are left to matching and the role logic), boxes (N, 4) moved by the median
        shift of their corners and scaled about their centre by the median spread ratio.
        """
        out = detections.xywh.copy()
        if len(out) == 0 or previous.shape != current.shape:
            return Detections(out, detections.scores.copy())
        corners = [self._corners(previous, box) for box in out]
        counts = [len(c) for c in corners]
        if sum(counts) == 0:
            return Detections(out, detections.scores.copy())
        old = np.concatenate(corners).reshape(-1, 1, 2)
        # One LK call for every person's corners: the pyramids are built once per frame.
        new, status, _ = cv2.calcOpticalFlowPyrLK(previous, current, old, None, **self._lk)
        good = status.ravel() == 1
        if self.params.lk_fb_error > 0:
            # Forward-backward check (Kalal et al. 2010): a point that does not come back is unreliable.
            back, status_back, _ = cv2.calcOpticalFlowPyrLK(current, previous, new, None, **self._lk)
            fb = np.linalg.norm(back.reshape(-1, 2) - old.reshape(-1, 2), axis=1)
            good &= (status_back.ravel() == 1) & (fb <= self.params.lk_fb_error)
        old, new = old.reshape(-1, 2), new.reshape(-1, 2)
        start = 0
        lo, hi = self.params.lk_scale_range
        for k, n in enumerate(counts):
            sel = slice(start, start + n)
            start += n
            ok = good[sel]
            if ok.sum() < self.params.lk_min_points:
                continue
            dx, dy, scale = shift_and_scale(old[sel][ok], new[sel][ok])
            scale = float(np.clip(scale, lo, hi))
            x, y, w, h = out[k]
            cx, cy = x + w / 2 + dx, y + h / 2 + dy
            out[k] = (cx - w * scale / 2, cy - h * scale / 2, w * scale, h * scale)
        return Detections(out, detections.scores.copy())
