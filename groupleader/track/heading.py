"""Leader heading by constrained optical flow (paper 5.2).

Farnebäck dense flow (``cv2.calcOpticalFlowFarneback``) is computed only in a region of interest
around the leader's box, never over the whole frame, and reduced to one vector per frame by one of
the paper's three options:

- ``"body"`` (a): the mean flow over the box;
- ``"axis"`` (b): the mean over the box's central vertical axis (``axis_width`` columns either side);
- ``"centroid"`` (c, the paper's choice and our default): the torso centroid, taken at the box's
  horizontal centre and ``torso_y`` of its height from the top; we average the
  ``(2 centroid_radius + 1)^2`` neighbourhood instead of one pixel, which only damps the flow's
  pixel noise (``centroid_radius = 0`` gives the single pixel).

From a moving camera (``motion.compensate``; ours) the camera's own image motion at the sampled
pixels, known from its estimated frame-to-frame transform, is taken out of each frame's vector,
so the heading is the leader's motion in the scene, not the robot's turn.

The per-frame vectors are averaged over intervals of ``interval`` frames (the paper's 25-frame
sampling, 4.2 / 5.1). :meth:`HeadingEstimator.update` returns the mean of the last completed
interval; before the first interval completes it returns the running mean so far, so a heading is
available from the second frame on.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from groupleader.detect.motion import to_gray
from groupleader.track.params import HeadingParams

MODES = ("body", "axis", "centroid")


class HeadingEstimator:
    """Interval-averaged Farnebäck flow of the leader (paper 5.2). Call once per frame."""

    def __init__(self, *, params: HeadingParams = HeadingParams()):
        if params.mode not in MODES:
            raise ValueError(f"heading mode must be one of {MODES}, got {params.mode!r}")
        if params.interval < 1:
            raise ValueError(f"heading interval must be >= 1, got {params.interval}")
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Forget all intervals (a new leader, or the tracker re-initialised)."""
        self._sum = np.zeros(2)
        self._count = 0
        self._completed: np.ndarray | None = None

    def frame_flow(self, prev_gray: np.ndarray, gray: np.ndarray, box, camera: np.ndarray | None = None
                   ) -> np.ndarray | None:
        """This frame's flow vector (dx, dy) in px/frame at the chosen option, or None if the
        box leaves too little of itself inside the image.

        prev_gray, gray: (H, W) uint8 grey frames (BGR (H, W, 3) is converted). box: (x, y, w, h)
        in ``gray``. camera: the camera's motion from ``prev_gray`` to ``gray`` (2x3 affine), whose
        flow is subtracted; None for a still camera.
        """
        prev_gray, gray = to_gray(prev_gray), to_gray(gray)
        if prev_gray.shape != gray.shape:
            raise ValueError(f"frame sizes differ: {prev_gray.shape} vs {gray.shape}")
        p = self.params
        x, y, w, h = (float(v) for v in box)
        H, W = gray.shape
        mx, my = p.margin * w, p.margin * h
        rx0, ry0 = max(0, int(math.floor(x - mx))), max(0, int(math.floor(y - my)))
        rx1, ry1 = min(W, int(math.ceil(x + w + mx))), min(H, int(math.ceil(y + h + my)))
        # The box in ROI pixel coordinates, clipped to the image.
        bx0, by0 = max(0, int(round(x)) - rx0), max(0, int(round(y)) - ry0)
        bx1, by1 = min(rx1, int(round(x + w))) - rx0, min(ry1, int(round(y + h))) - ry0
        if rx1 - rx0 < 4 or ry1 - ry0 < 4 or bx1 - bx0 < 1 or by1 - by0 < 1:
            return None
        a, b = prev_gray[ry0:ry1, rx0:rx1], gray[ry0:ry1, rx0:rx1]
        f = 1.0
        if p.max_height is not None and ry1 - ry0 > p.max_height:
            f = p.max_height / (ry1 - ry0)
            size = (max(4, int(round((rx1 - rx0) * f))), int(p.max_height))
            a = cv2.resize(a, size, interpolation=cv2.INTER_AREA)
            b = cv2.resize(b, size, interpolation=cv2.INTER_AREA)
        flow = cv2.calcOpticalFlowFarneback(
            a, b, None, p.pyr_scale, p.levels, p.winsize, p.iterations, p.poly_n, p.poly_sigma, 0,
        )  # (h, w, 2): (dx, dy) per pixel of the (possibly shrunk) ROI
        if f != 1.0:
            # Back to full-size ROI pixels: sample positions map through the same resize.
            flow = cv2.resize(flow, (rx1 - rx0, ry1 - ry0), interpolation=cv2.INTER_LINEAR) / np.float32(f)
        if p.mode == "body":
            rows, cols = slice(by0, by1), slice(bx0, bx1)
        else:
            cx = int(math.floor(x + w / 2.0)) - rx0
            if p.mode == "axis":
                half = p.axis_width
                rows, cols = slice(by0, by1), slice(max(bx0, cx - half), min(bx1, cx + half + 1))
            else:
                cy = int(math.floor(y + p.torso_y * h)) - ry0
                r = p.centroid_radius
                rows = slice(max(by0, cy - r), min(by1, cy + r + 1))
                cols = slice(max(bx0, cx - r), min(bx1, cx + r + 1))
        sample = flow[rows, cols]
        if sample.size == 0:
            return None
        v = sample.reshape(-1, 2).mean(axis=0).astype(float)
        if camera is not None:
            # an affine flow's mean over a rectangle of pixels is its value at the mean pixel
            r0, r1, _ = rows.indices(flow.shape[0])
            c0, c1, _ = cols.indices(flow.shape[1])
            px, py = rx0 + (c0 + c1 - 1) / 2.0, ry0 + (r0 + r1 - 1) / 2.0
            a = np.asarray(camera, float)
            v = v - np.array([a[0, 0] * px + a[0, 1] * py + a[0, 2] - px, a[1, 0] * px + a[1, 1] * py + a[1, 2] - py])
        return v

    def update(self, prev_gray: np.ndarray, gray: np.ndarray, box, camera: np.ndarray | None = None
               ) -> tuple[float, float, float] | None:
        """Add this frame's flow to the current interval; return (dx, dy, magnitude) in px/frame.

        The value is the last completed interval's mean, or the running mean before the first
        interval completes; None while no frame has given a flow yet. camera: as for
        :meth:`frame_flow`.
        """
        v = self.frame_flow(prev_gray, gray, box, camera)
        if v is not None:
            self._sum += v
            self._count += 1
            if self._count >= self.params.interval:
                self._completed = self._sum / self._count
                self._sum = np.zeros(2)
                self._count = 0
        return self.value

    @property
    def value(self) -> tuple[float, float, float] | None:
        if self._completed is not None:
            mean = self._completed
        elif self._count:
            mean = self._sum / self._count
        else:
            return None
        return float(mean[0]), float(mean[1]), float(math.hypot(mean[0], mean[1]))
