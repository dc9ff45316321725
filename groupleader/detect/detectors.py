"""The people detector a run uses (``detector.kind``): HOG (paper 3.2), SSD, their union, or a
choice per video (ours). Every kind has HOG's interface: ``detect(image)`` and
``detect_regions(image, regions)`` return :class:`~groupleader.core.types.Detections` in image pixels.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import Detections
from groupleader.detect.params import DetectorParams


def union(hog: Detections, ssd: Detections, iou: float) -> Detections:
    """Every SSD box, then the HOG boxes overlapping no SSD box at ``iou`` or more (the same
    person: SSD's box is kept, it is the tighter one), best score first within each."""
    if len(ssd) and len(hog):
        alone = iou_matrix(hog.xywh, ssd.xywh).max(axis=1) < iou
    else:
        alone = np.ones(len(hog), dtype=bool)
    return Detections(np.concatenate([ssd.xywh, hog.xywh[alone]]).reshape(-1, 4),
                      np.concatenate([ssd.scores, hog.scores[alone]]))


class SSDRegions:
    """SSD with HOG's ``detect_regions``: the network always sees the whole frame (a crop would
    change the scale its anchors were trained at), so regions only speed up HOG."""

    def __init__(self, ssd):
        self.ssd = ssd

    def detect(self, image: np.ndarray) -> Detections:
        return self.ssd.detect(image)

    def detect_regions(self, image: np.ndarray, regions) -> Detections:
        return self.ssd.detect(image)


class UnionDetector:
    """HOG and SSD on every frame, merged by :func:`union`; HOG's calibrations stay available."""

    def __init__(self, hog, ssd, *, params: DetectorParams):
        self.hog, self.ssd, self.params = hog, ssd, params

    def detect(self, image: np.ndarray) -> Detections:
        return union(self.hog.detect(image), self.ssd.detect(image), self.params.union_iou)

    def detect_regions(self, image: np.ndarray, regions) -> Detections:
        return union(self.hog.detect_regions(image, regions), self.ssd.detect(image), self.params.union_iou)

    def calibrate(self, images):
        return self.hog.calibrate(images)

    def calibrate_levels(self, images):
        return self.hog.calibrate_levels(images)

    def calibrate_noise(self, images):
        return self.hog.calibrate_noise(images)


def choose(ssd, images: Sequence[np.ndarray], params: DetectorParams) -> str:
    """``auto``: ``auto_close`` when the median SSD box on ``images`` is at least ``auto_height``
    of the frame tall (people near the camera), else ``auto_far`` (also when SSD finds nobody)."""
    shares = [d.xywh[:, 3] / im.shape[0] for im in images if len(d := ssd.detect(im))]
    if shares and float(np.median(np.concatenate(shares))) >= params.auto_height:
        return params.auto_close
    return params.auto_far


def build(kind: str, params: DetectorParams, make_hog: Callable[[], object], ssd=None):
    """The detector of ``kind`` (not ``auto``); ``make_hog`` builds the HOG detector and ``ssd``
    may be an already loaded SSD network (loaded here when needed and not given)."""
    if kind == "hog":
        return make_hog()
    if ssd is None:
        from groupleader.detect.ssd import SSDDetector

        ssd = SSDDetector(params=params)
    if kind == "ssd":
        return SSDRegions(ssd)
    return UnionDetector(make_hog(), ssd, params=params)
