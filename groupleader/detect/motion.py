"""Motion box by three-frame differencing (paper 4.1).

``|previous - next| AND |current - next|``, thresholded, eroded, and the bounding rectangle of
all changed pixels; rejected when the changes are spread over the whole image (the
standard-deviation test) and reported only once motion has persisted for more than one frame.
"""

from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np

from groupleader.core.types import MotionBox
from groupleader.detect.params import MotionParams


def to_gray(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) BGR or (H, W) grey uint8 -> (H, W) grey uint8."""
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def difference_mask(previous: np.ndarray, current: np.ndarray, nxt: np.ndarray, *,
                    threshold: int = 35, erode: int = 2) -> np.ndarray:
    """Changed-pixel mask of three grey frames, (H, W) uint8 in {0, 255}.

    Paper Fig. 2: (d) = |previous - next|, (e) = |current - next|, (f) = threshold(d AND e).
    The AND of the two differences keeps what changed at the current frame and drops the
    "ghost" left at the previous position (Collins et al.).
    """
    d1 = cv2.absdiff(previous, nxt)
    d2 = cv2.absdiff(current, nxt)
    both = cv2.bitwise_and(d1, d2)
    _, mask = cv2.threshold(both, threshold, 255, cv2.THRESH_BINARY)
    if erode > 0:
        mask = cv2.erode(mask, np.ones((erode, erode), np.uint8))
    return mask


def motion_box(mask: np.ndarray, *, params: MotionParams = MotionParams()) -> MotionBox | None:
    """Bounding rectangle of the changed pixels of ``mask`` (H, W), or None.

    None when fewer than ``min_changed_pixels`` changed or when the standard-deviation test says
    the changes are spread over the whole image (see :class:`MotionParams`).
    """
    # From the per-column and per-row counts of changed pixels (two C passes over the mask)
    # rather than every changed pixel's coordinates (np.nonzero): the same count, box and
    # variances, in exact integer sums, at a fraction of the cost.
    changed = (np.asarray(mask) > 0).view(np.uint8)
    cols = cv2.reduce(changed, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    n = int(cols.sum())
    if n < params.min_changed_pixels:
        return None
    rows = cv2.reduce(changed, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    if params.deviation_mode == "spatial":
        diagonal = float(np.hypot(*mask.shape))
        spread = math.sqrt((_scatter(cols, n) + _scatter(rows, n)) / (n * n))
        if spread > params.max_deviation_frac * diagonal:
            return None
    elif params.deviation_mode == "intensity":
        if float(mask.std()) > params.max_deviation_intensity:
            return None
    else:
        raise ValueError(f"unknown deviation_mode {params.deviation_mode!r}")
    xs, ys = np.flatnonzero(cols), np.flatnonzero(rows)
    x0, y0 = int(xs[0]), int(ys[0])
    return MotionBox(x0, y0, int(xs[-1]) - x0 + 1, int(ys[-1]) - y0 + 1)


def _scatter(counts: np.ndarray, n: int) -> int:
    """n^2 times the variance of a coordinate that takes value i ``counts[i]`` times (n in all),
    as an exact integer: n * sum(c i^2) - (sum(c i))^2."""
    i = np.arange(len(counts), dtype=np.int64)
    s1, s2 = int(counts @ i), int(counts @ (i * i))
    return n * s2 - s1 * s1


def box_motion(mask: np.ndarray | None, xywh: np.ndarray) -> np.ndarray:
    """(N, 4) boxes -> (N,) share of each box's pixels marked changed in ``mask`` (H, W).

    Motion measured per person box rather than as one global rectangle: it tells who moves
    even when everyone's box lies inside one big motion rectangle (the paper's Video 3).
    """
    out = np.zeros(len(xywh))
    if mask is None:
        return out
    # An integral image makes every box sum O(1).
    integral = cv2.integral((mask > 0).astype(np.uint8))
    h, w = mask.shape
    for k, (x, y, bw, bh) in enumerate(np.asarray(xywh, float)):
        x0, y0 = int(np.clip(round(x), 0, w)), int(np.clip(round(y), 0, h))
        x1, y1 = int(np.clip(round(x + bw), 0, w)), int(np.clip(round(y + bh), 0, h))
        if x1 > x0 and y1 > y0:
            total = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
            out[k] = total / ((x1 - x0) * (y1 - y0))
    return out


class MotionDetector:
    """Stateful three-frame motion detector; call :meth:`update` once per frame, in order.

    The motion box of frame t needs frame t+1 (the paper's *next*), so ``update(frame_t)``
    returns the box of frame t-1, and :meth:`flush` returns the last one (always None: a last
    frame has no next). The pipeline aligns them by frame index.
    """

    def __init__(self, *, params: MotionParams = MotionParams()):
        self.params = params
        self._grays: deque[np.ndarray] = deque(maxlen=3)
        self._run = 0  # consecutive frames with raw motion
        #: The changed-pixel mask behind the last returned box (None before the first triple).
        self.last_mask: np.ndarray | None = None

    def update(self, image: np.ndarray) -> MotionBox | None:
        """Add the next frame (H, W, 3) BGR; return the motion box of the frame before it."""
        gray = to_gray(image)
        if self.params.blur_sigma > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), self.params.blur_sigma)
        if self._grays and self._grays[-1].shape != gray.shape:
            # A size change breaks differencing: start over rather than compare unlike frames.
            self._grays.clear()
            self._run = 0
        self._grays.append(gray)
        if len(self._grays) < 3:
            self.last_mask = None
            return None
        previous, current, nxt = self._grays
        mask = difference_mask(previous, current, nxt, threshold=self.params.threshold,
                               erode=self.params.erode)
        self.last_mask = mask
        box = motion_box(mask, params=self.params)
        self._run = self._run + 1 if box is not None else 0
        return box if self._run >= self.params.min_persistence else None
