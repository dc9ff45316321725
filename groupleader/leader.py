"""Leader tracker and direction estimator (paper 5): DSST on the leader plus Farnebäck heading.

Paper 5.1: the tracker is initialised from the leader's box on the first frame the leader role is
assigned and then predicts the box on every following frame. We add what the paper leaves to
dlib's defaults: the tracker is declared *lost* when the peak-to-sidelobe ratio (PSR) of its
translation response falls below ``DSSTParams.psr_threshold``; lost is sticky (the tracker keeps
running but reports ``lost=True``) until a leader box is given again, which re-initialises it.
While tracking, given leader boxes are ignored unless the tracked box overlaps them with IoU below
``reinit_iou`` on ``reinit_frames`` consecutive frames that had a box (drift onto someone else);
then it is re-initialised from the box too (``reinit_frames = 0`` disables this). Every
re-initialisation also restarts the heading intervals, as flow sampled on a lost box is noise.
"""

from __future__ import annotations

import cv2
import numpy as np

from groupleader.dsst import DSSTTracker
from groupleader.heading import HeadingEstimator
from groupleader.params import DSSTParams, HeadingParams
from groupleader.types import Frame, LeaderState

Box = tuple[float, float, float, float]


def box_iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


class LeaderTracker:
    """Per-frame leader tracking (paper 5.1) and heading (paper 5.2)."""

    def __init__(self, *, dsst: DSSTParams = DSSTParams(), heading: HeadingParams = HeadingParams()):
        self.dsst_params = dsst
        self.heading_params = heading
        self._tracker: DSSTTracker | None = None
        self._heading = HeadingEstimator(params=heading)
        self._prev_gray: np.ndarray | None = None
        self._lost = False
        self._disagree = 0
        #: How many times the tracker was (re-)initialised, the first included.
        self.inits = 0

    def _init(self, image: np.ndarray, box: Box) -> float:
        self._tracker = DSSTTracker(params=self.dsst_params)
        self._tracker.init(image, box)
        self._heading.reset()
        self._lost = False
        self._disagree = 0
        self.inits += 1
        return self._tracker.psr

    def update(self, frame: Frame, leader_box: Box | None) -> LeaderState | None:
        """Advance one frame. ``leader_box``: the leader's (x, y, w, h) on this frame when the
        role logic knows it, else None. Returns None until a leader box has been given."""
        gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        prev, self._prev_gray = self._prev_gray, gray
        if leader_box is not None:
            leader_box = tuple(float(v) for v in leader_box)
            if not (leader_box[2] > 0 and leader_box[3] > 0):
                raise ValueError(f"leader box must have positive size, got {leader_box}")
        if self._tracker is None or (self._lost and leader_box is not None):
            if leader_box is None:
                return None
            psr = self._init(frame.image, leader_box)
            box = leader_box
        else:
            box, psr = self._tracker.update(frame.image)
            if psr < self.dsst_params.psr_threshold:
                self._lost = True
            if leader_box is not None and not self._lost and self.dsst_params.reinit_frames > 0:
                if box_iou(box, leader_box) < self.dsst_params.reinit_iou:
                    self._disagree += 1
                    if self._disagree >= self.dsst_params.reinit_frames:
                        psr = self._init(frame.image, leader_box)
                        box = leader_box
                else:
                    self._disagree = 0
        heading = None
        if prev is not None and prev.shape == gray.shape and not self._lost:
            heading = self._heading.update(prev, gray, box)
        elif not self._lost:
            heading = self._heading.value
        return LeaderState(
            box=tuple(float(v) for v in box),
            psr=float(psr),
            lost=self._lost,
            heading=None if heading is None else (heading[0], heading[1]),
            magnitude=None if heading is None else heading[2],
        )
