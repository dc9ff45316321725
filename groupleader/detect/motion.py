"""Motion box by three-frame differencing (paper 4.1).

``|previous - next| AND |current - next|``, thresholded, eroded, and the bounding rectangle of
all changed pixels; rejected when the changes are spread over the whole image (the
standard-deviation test) and reported only once motion has persisted for more than one frame.

From a moving camera (``MotionParams.compensate``; ours) the earlier and later frames are first
warped onto the current one by the camera's estimated motion (:mod:`groupleader.detect.camera`),
and the strip along the border that one of them does not cover is left out of the mask. Under
``auto`` a camera once found moving is compensated on every later frame (a robot that halts
still drifts and bobs by fractions of a pixel, which add up in the first frame's coordinates).
"""

from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np

from groupleader.core.types import MotionBox
from groupleader.detect.camera import CameraEstimator, CameraStep, invert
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
    if mask is None or not len(xywh):
        return out
    # An integral image makes every box sum O(1); all boxes at once (one gather, no Python loop
    # per box). Corners are rounded half to even, as Python's round().
    integral = cv2.integral((np.asarray(mask) > 0).view(np.uint8))
    h, w = mask.shape
    b = np.asarray(xywh, float).reshape(-1, 4)
    x0, y0 = np.clip(np.rint(b[:, 0]), 0, w).astype(np.int64), np.clip(np.rint(b[:, 1]), 0, h).astype(np.int64)
    x1 = np.clip(np.rint(b[:, 0] + b[:, 2]), 0, w).astype(np.int64)
    y1 = np.clip(np.rint(b[:, 1] + b[:, 3]), 0, h).astype(np.int64)
    inside = (x1 > x0) & (y1 > y0)
    corner = [integral[y, x].astype(np.int64) for y, x in ((y1, x1), (y0, x1), (y1, x0), (y0, x0))]
    total = corner[0] - corner[1] - corner[2] + corner[3]
    out[inside] = total[inside] / ((x1 - x0) * (y1 - y0))[inside]
    return out


def effective_compensate(params: MotionParams, role_mode: str) -> str:
    """``motion.compensate`` as a run applies it: ``auto`` under the paper's role logic keeps the
    paper's still-camera differencing (``off``); ``on`` and ``off`` hold in every mode."""
    if params.compensate == "auto" and role_mode == "paper":
        return "off"
    return params.compensate


def _covered(affine: np.ndarray, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1), exclusive ends: the axis-aligned part of an (H, W) frame that an (H, W)
    frame warped by ``affine`` covers, one pixel in from its edge (bilinear needs both neighbours)."""
    h, w = shape
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], float) @ affine.T
    x0 = math.ceil(max(corners[0, 0], corners[2, 0])) + 1
    x1 = math.floor(min(corners[1, 0], corners[3, 0])) - 1
    y0 = math.ceil(max(corners[0, 1], corners[1, 1])) + 1
    y1 = math.floor(min(corners[2, 1], corners[3, 1])) - 1
    return max(0, x0), max(0, y0), min(w, x1 + 1), min(h, y1 + 1)


class MotionDetector:
    """Stateful three-frame motion detector; call :meth:`update` once per frame, in order.

    The motion box of frame t needs frame t+1 (the paper's *next*), so ``update(frame_t)``
    returns the box of frame t-1, and :meth:`flush` returns the last one (always None: a last
    frame has no next). The pipeline aligns them by frame index.

    ``compensate`` overrides ``params.compensate`` (the pipeline passes
    :func:`effective_compensate`). After each update, :attr:`last_step` is the camera's estimated
    motion from the frame before to this one (None: not estimated, or no fit) and
    :attr:`last_moved` whether it was used (``compensate = on``, or the camera moved on this or an
earlier frame).
    """

    def __init__(self, *, params: MotionParams = MotionParams(), compensate: str | None = None):
        self.params = params
        self.compensate = params.compensate if compensate is None else compensate
        if self.compensate not in ("auto", "on", "off"):
            raise ValueError(f"motion.compensate must be auto, on or off, got {self.compensate!r}")
        self._camera = CameraEstimator(params=params) if self.compensate != "off" else None
        self._grays: deque[np.ndarray] = deque(maxlen=3)
        self._warps: deque[np.ndarray | None] = deque(maxlen=2)  # used motion between consecutive grays
        self._small: np.ndarray | None = None  # the last grey frame, shrunk for the estimator
        self._run = 0  # consecutive frames with raw motion
        #: The changed-pixel mask behind the last returned box (None before the first triple).
        self.last_mask: np.ndarray | None = None
        self.last_step: CameraStep | None = None
        self.last_moved = False
        self._moving = False  # auto: the camera has been found to move

    def _estimate(self, gray: np.ndarray, people: np.ndarray | None = None) -> np.ndarray | None:
        """The camera's motion from the last grey frame to ``gray`` when it is to be used."""
        self.last_step, self.last_moved = None, False
        if self._camera is None:
            return None
        earlier = self._grays[-1] if self._grays else None
        if earlier is None or earlier.shape != gray.shape:
            self._small = None
            return None
        if self.compensate == "auto" and not self._moving and self._camera.looks_still(earlier, gray, people):
            # A cheap test says the camera stood still: no estimate (a still camera costs a
            # few hundredths of a millisecond a frame, not the full estimate's ~1 ms).
            self._small = None
            return None
        small_earlier = self._small if self._small is not None else self._camera.shrink(earlier)
        small = self._camera.shrink(gray)
        self._small = small
        step = self._camera.estimate(earlier, gray, small_earlier=small_earlier, small_later=small,
                                     exclude=self.last_mask, people=people)
        self.last_step = step
        if step is None:
            return None
        if self.compensate == "auto" and not self._moving:
            if not self._camera.moved(step, gray.shape):
                return None
            # A camera found moving is a moving platform: from here on every frame's estimate is
            # used, so its slow drifts, halts and sub-threshold steps are undone too (the boxes'
            # first-frame coordinates add them all up); a still camera never gets here.
            self._moving = True
        self.last_moved = True
        return step.affine

    def update(self, image: np.ndarray, people: np.ndarray | None = None,
               gray: np.ndarray | None = None) -> MotionBox | None:
        """Add the next frame (H, W, 3) BGR; return the motion box of the frame before it.
        ``people``: (M, 4) xywh person boxes of a recent frame, kept out of the camera's estimate;
        ``gray``: ``to_gray(image)`` when the caller has it already (it is not written to)."""
        if gray is None:
            gray = to_gray(image)
        if self.params.blur_sigma > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), self.params.blur_sigma)
        if self._grays and self._grays[-1].shape != gray.shape:
            # A size change breaks differencing: start over rather than compare unlike frames.
            self._grays.clear()
            self._warps.clear()
            self._run = 0
            self._moving = False
            if self._camera is not None:
                self._camera.reset()
        warp = self._estimate(gray, people)
        if self._grays:
            self._warps.append(warp)
        self._grays.append(gray)
        if len(self._grays) < 3:
            self.last_mask = None
            return None
        previous, current, nxt = self._grays
        before, after = self._warps
        if before is None and after is None:
            mask = difference_mask(previous, current, nxt, threshold=self.params.threshold,
                                   erode=self.params.erode)
        else:
            mask = self._compensated(previous, current, nxt, before, after)
        self.last_mask = mask
        box = motion_box(mask, params=self.params)
        self._run = self._run + 1 if box is not None else 0
        return box if self._run >= self.params.min_persistence else None

    def _compensated(self, previous, current, nxt, before, after) -> np.ndarray:
        """The difference mask of ``current`` with ``previous`` warped forward by ``before`` and
        ``nxt`` back by ``after`` (None: the camera did not move there); zero where a warped frame
        does not cover ``current``."""
        h, w = current.shape
        x0, y0, x1, y1 = 0, 0, w, h
        if before is not None:
            previous = cv2.warpAffine(previous, before, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            x0, y0, x1, y1 = _covered(before, (h, w))
        if after is not None:
            back = invert(after)
            nxt = cv2.warpAffine(nxt, back, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            a0, b0, a1, b1 = _covered(back, (h, w))
            x0, y0, x1, y1 = max(x0, a0), max(y0, b0), min(x1, a1), min(y1, b1)
        mask = difference_mask(previous, current, nxt, threshold=self.params.threshold, erode=self.params.erode)
        if x1 <= x0 or y1 <= y0:
            mask[:] = 0
            return mask
        mask[:y0] = 0
        mask[y1:] = 0
        mask[:, :x0] = 0
        mask[:, x1:] = 0
        return mask
