"""People detection: OpenCV's HOG people detector plus non-maximum suppression (paper 3.2).

"The initial step is to detect all the individuals on the image scene using OpenCV's People
Detector algorithm [6] with a fine tuning of its parameters" (3.2). The detector is Dalal and
Triggs' HOG + linear SVM (``cv2.HOGDescriptor_getDefaultPeopleDetector``, a 64x128 window). Our
tuning on real footage is in ``benchmarks/hog_tuning.py`` and ``docs/notebook/2026-12-17-lab-notebook.md``.

Boxes leave this module as ``x, y, w, h`` floats in the caller's image coordinates, scaled back
from whatever resize the detector ran at.

Thread timing: the pyramid is scored level by level by :class:`~groupleader.detect.pyramid.LevelDetector`
(``hog.detect`` per level, hits concatenated in level order, OpenCV's grouping replicated), not by
``detectMultiScale``. OpenCV 4.14's ``detectMultiScale`` appends each level's rectangles and its
weights to two shared lists under two separate locks, so when its thread pool scores two levels
at once the lists can interleave differently and a rectangle is paired with another window's
weight: a cluster then carries a margin that is not its own (on the synthetic transitory scene,
once in 350 calls with OpenCV on 8 threads under load: 2.0419 instead of 1.5692). Rarely, and
only under load, the same frames gave other scores and boxes from run to run. Level by level the
pairing cannot change, and the result equals a one-thread ``detectMultiScale`` bit for bit
whatever the thread count; only the boxes' order may differ, and :meth:`PeopleDetector._finish`
sorts them. Only OpenCV's mean-shift grouping (``HOGParams.use_meanshift_grouping``, off by
default) still calls ``detectMultiScale``, so it keeps that race, and it also sums weights in hit
order, so its scores can differ in the 7th significant digit with OpenCV's thread count (PETS 2009
S2L1 frame 60: 2.06163 on one thread, 2.061629 on two or eight).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from groupleader.core.types import Detections
from groupleader.detect.noise import blur_for, denoise, video_noise
from groupleader.detect.params import HOGParams
from groupleader.detect.pyramid import LevelDetector


def non_max_suppression(xywh: np.ndarray, scores: np.ndarray, overlap: float) -> np.ndarray:
    """Greedy non-maximum suppression, best score first.

    A box is dropped when the fraction of *its own* area covered by an already kept box exceeds
    ``overlap`` (the Malisiewicz / imutils definition, not IoU), so a small box nested in a
    larger, better one goes even though their IoU is low: HOG's typical double hit on one person.

    xywh: (N, 4) boxes. scores: (N,). Ties in score keep the lower index (stable sort), so the
    result does not depend on anything but the inputs. Returns (K,) int indices into the input,
    in the order kept (score descending).
    """
    xywh = np.asarray(xywh, dtype=float).reshape(-1, 4)
    scores = np.asarray(scores, dtype=float).reshape(-1)
    if len(scores) != len(xywh):
        raise ValueError(f"{len(xywh)} boxes but {len(scores)} scores")
    x1, y1 = xywh[:, 0], xywh[:, 1]
    x2, y2 = x1 + xywh[:, 2], y1 + xywh[:, 3]
    area = xywh[:, 2] * xywh[:, 3]
    iw = np.clip(np.minimum(x2[:, None], x2[None, :]) - np.maximum(x1[:, None], x1[None, :]), 0, None)
    ih = np.clip(np.minimum(y2[:, None], y2[None, :]) - np.maximum(y1[:, None], y1[None, :]), 0, None)
    with np.errstate(divide="ignore", invalid="ignore"):
        # covered[i, j]: share of box j's area inside box i; a zero-area box counts as covered.
        covered = np.where(area[None, :] > 0, iw * ih / area[None, :], 1.0)
    return greedy_suppression(scores, covered, overlap)


def greedy_suppression(scores: np.ndarray, overlap: np.ndarray, threshold: float, limit: int | None = None
                       ) -> np.ndarray:
    """The greedy loop of non-maximum suppression, whatever the overlap measure: best score first
    (ties: lower index), each kept box drops every box ``j`` with ``overlap[kept, j] > threshold``;
    at most ``limit`` kept. scores: (N,); overlap: (N, N). Returns (K,) int indices, in the order
    kept (:func:`non_max_suppression` with HOG's own-area coverage, SSD's NMS with IoU)."""
    order = np.argsort(-scores, kind="stable")
    alive = np.ones(len(scores), dtype=bool)
    kept = []
    for i in order:
        if not alive[i]:
            continue
        kept.append(i)
        if limit is not None and len(kept) == limit:
            break
        alive &= overlap[i] <= threshold
    return np.array(kept, dtype=int)


class PeopleDetector:
    """HOG people detector with the tuned parameters of :class:`~groupleader.detect.params.HOGParams`.

    Stateless between frames, so ``detect`` can be called on any frame in any order.
    """

    def __init__(self, *, params: HOGParams = HOGParams()):
        self.params = params
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
        self._window = tuple(self._hog.winSize)  # (w, h) = (64, 128)
        self.upscale = params.upscale  # the resize in use; :meth:`calibrate` may lower it
        self.min_level = params.min_level  # finest pyramid level scored; :meth:`calibrate_levels` sets it
        self.denoise_sigma = 0.0  # Gaussian blur (px) before HOG; :meth:`calibrate_noise` sets it
        # Every level through our own pyramid (see the module docstring); mean shift has no
        # replica there and is left to detectMultiScale.
        self._levels: LevelDetector | None = None if params.use_meanshift_grouping else self._make_levels()

    def calibrate(self, images: Sequence[np.ndarray]) -> float:
        """Choose the resize from the people on ``images`` (``HOGParams.auto_upscale``).

        The shortest detection window seen at ``upscale`` (in image pixels: the person's box
        over ``box_fraction``) times ``auto_margin`` must still fill the 128 px window:
        factor = 128 / (auto_margin * shortest), clipped to [auto_min, upscale]. With nobody
        found the factor stays ``upscale``. Returns the factor now in use.
        """
        p = self.params
        heights = [d.xywh[:, 3] / p.box_fraction[1] for d in map(self.detect, images) if len(d)]
        if heights:
            shortest = float(np.min(np.concatenate(heights)))
            self.upscale = float(np.clip(self._window[1] / (p.auto_margin * shortest), p.auto_min, p.upscale))
        return self.upscale

    def calibrate_noise(self, images: Sequence[np.ndarray]) -> tuple[float, float]:
        """Measure the sensor noise on ``images`` and set the blur before HOG (``HOGParams.denoise``).

        The estimate is the median of Immerkaer's over ``images`` (``groupleader.detect.noise``);
        above ``denoise_target`` the blur is the Gaussian that brings white noise of that std down
        to ``denoise_target``, else none. Returns (estimate, blur sigma in px; 0 = gate closed).
        """
        estimate = video_noise(images)
        self.denoise_sigma = blur_for(estimate, self.params.denoise_target)
        return estimate, self.denoise_sigma

    def calibrate_levels(self, images: Sequence[np.ndarray]) -> int:
        """Choose ``min_level`` from the people on ``images`` (``HOGParams.auto_levels``).

        Every level is scored on ``images``; each detection's window height ``h`` (its box over
        ``box_fraction``, in px of the resized frame) names its level
        ``round(log(h / 128) / log(scale))``, and ``min_level`` becomes the finest of them less
        ``levels_margin`` (0 when nobody is found, so nothing is skipped). Returns the level now
        in use.
        """
        p = self.params
        self.min_level = 0
        levels = []
        for image in images:
            found = self.detect(image)
            if len(found):
                window = found.xywh[:, 3] / p.box_fraction[1] * self._factor(image.shape[1])
                levels.append(np.rint(np.log(window / self._window[1]) / np.log(p.scale)))
        if levels:
            self.min_level = int(max(0, np.min(np.concatenate(levels)) - p.levels_margin))
        return self.min_level

    def _make_levels(self) -> LevelDetector:
        p = self.params
        # As many threads as OpenCV's own pool would have had, so a batch worker's cap still holds.
        return LevelDetector(self._hog, hit_threshold=p.hit_threshold, win_stride=p.win_stride, padding=p.padding,
                             scale=p.scale, group_threshold=p.group_threshold, threads=max(1, cv2.getNumThreads()))

    def detect(self, image: np.ndarray) -> Detections:
        """People in one frame.

        image: (H, W, 3) uint8 BGR. Returns Detections with xywh (N, 4) in ``image`` pixels and
        scores (N,) the SVM margins from ``detectMultiScale``, best first. Empty when nobody is
        found or the image (after ``upscale``/``max_width``) is smaller than the 64x128 window.
        With a blur set by :meth:`calibrate_noise`, HOG reads the blurred frame.
        """
        _check_image(image)
        xywh, scores = self._raw(denoise(image, self.denoise_sigma))
        return self._finish(xywh, scores)

    def detect_regions(self, image: np.ndarray, regions: Sequence[Sequence[float]]) -> Detections:
        """People inside the given regions only: a speed option (e.g. around the motion box, 4.1).

        regions: (x, y, w, h) boxes in ``image`` pixels. Each is enlarged by one detection window
        (in image pixels) on every side, so a person crossing its border still fits a window,
        then clipped to the image. Results of all crops are merged by the same NMS as
        :meth:`detect`, so overlapping regions do not double-count anyone.
        """
        _check_image(image)
        image = denoise(image, self.denoise_sigma)  # the whole frame, so a crop sees what detect sees
        height, width = image.shape[:2]
        f = self._factor(width)
        boxes, scores = [np.zeros((0, 4))], [np.zeros(0)]
        # each crop an image of its own (its own pyramid), unlike :meth:`detect_crops`
        for x0, y0, x1, y1 in pad_regions(regions, self.window_px(width), (width, height)):
            crop_xywh, crop_scores = self._raw(image[y0:y1, x0:x1], factor=f)
            boxes.append(crop_xywh + np.array([x0, y0, 0.0, 0.0]))
            scores.append(crop_scores)
        return self._finish(np.concatenate(boxes), np.concatenate(scores))

    def window_px(self, width: int) -> tuple[float, float]:
        """The detection window (w, h) in pixels of an image this wide (the window over the resize)."""
        f = self._factor(width)
        return self._window[0] / f, self._window[1] / f

    def scan_cost(self, width: int, height: int, frame_width: int, levels: tuple[int, int] | None = None) -> int:
        """HOG's work on a ``width`` x ``height`` crop of a frame ``frame_width`` wide, over the
        pyramid levels it scans (``levels``: [first, end) of them, or all), in about 0.45 us of
        CPU: 3 a block of each level image where a whole window fits plus 5 a window (HOG computes
        each block once and shares it between the windows over it, so a small crop costs more per
        window than a large one; measured on OpenCV 4.14, one thread: 1.4 us a block and 2.3 a
        window), with the ring of one window stride that :meth:`detect_crops` adds around a crop."""
        p = self.params
        f = self._factor(frame_width)
        w, h = int(round(width * f)), int(round(height * f))
        first, end = (0, int(self._hog.nlevels)) if levels is None else levels
        total, level = 0, 0
        while level < min(end, int(self._hog.nlevels)):
            s = p.scale ** level
            lw, lh = int(round(w / s)), int(round(h / s))
            if lw < self._window[0] or lh < self._window[1]:
                break
            if level >= max(self.min_level, first):
                sx, sy = p.win_stride
                blocks = (lw // sx + 1) * (lh // sy + 1)
                windows = ((lw - self._window[0]) // sx + 3) * ((lh - self._window[1]) // sy + 3)
                total += 3 * blocks + 5 * windows
            level += 1
        return total

    def level_of(self, box_height: float, frame_width: int) -> float:
        """The pyramid level (fractional) at which a person box this tall (image px) fills the window."""
        window = box_height / self.params.box_fraction[1] * self._factor(frame_width)
        return float(np.log(max(window, 1e-6) / self._window[1]) / np.log(self.params.scale))

    def person_crop(self, box: Sequence[float], margin: float, spread: int, size: tuple[int, int]
                    ) -> tuple[int, int, int, int, int, int]:
        """Where to look for the person of ``box`` (x, y, w, h image px) again: the pyramid levels
        within ``spread`` of the one their box fills the window at, and the crop (whole pixels,
        exclusive ends, clipped to the (width, height) image) holding the window of the largest
        of those levels around the box's centre moved by up to ``margin`` px, plus one window
        stride there. Returns (x0, y0, x1, y1, first level, end level)."""
        p = self.params
        x, y, w, h = (float(v) for v in box)
        width, height = size
        level = self.level_of(h, width)
        first, end = max(0, int(np.floor(level)) - spread), int(np.ceil(level)) + spread + 1
        grow = p.scale ** (end - level)  # the window of the largest level scanned, over the box's own
        stride = np.array(p.win_stride, float) * p.scale ** end / self._factor(width)
        half_w = w / p.box_fraction[0] * grow / 2 + margin + stride[0]
        half_h = h / p.box_fraction[1] * grow / 2 + margin + stride[1]
        cx, cy = x + w / 2, y + h / 2
        return (max(0, int(np.floor(cx - half_w))), max(0, int(np.floor(cy - half_h))),
                min(width, int(np.ceil(cx + half_w))), min(height, int(np.ceil(cy + half_h))), first, end)

    def detect_crops(self, image: np.ndarray, crops: Sequence[tuple[int, int, int, int]],
                     levels: Sequence[tuple[int, int] | None] | None = None) -> Detections:
        """People found by the windows of :meth:`detect`'s pyramid that lie inside the given crops
        (x0, y0, x1, y1 in ``image`` pixels, exclusive ends), on the pyramid levels [first, end)
        given for each (``levels``; None = all). Each such window gets the margin it gets in
        :meth:`detect` (``LevelDetector.candidates_in``), so a person whose windows all lie in
        the crops is found as :meth:`detect` finds them; a window in two crops counts once.
        With mean-shift grouping (no level detector) each crop is scanned as an image of its own."""
        _check_image(image)
        image = denoise(image, self.denoise_sigma)  # the whole frame, as :meth:`detect` sees it
        f = self._factor(image.shape[1])
        height, width = image.shape[:2]
        if self._levels is None:
            boxes, scores = [np.zeros((0, 4))], [np.zeros(0)]
            for x0, y0, x1, y1 in crops:
                if x1 > x0 and y1 > y0:
                    crop_xywh, crop_scores = self._raw(image[y0:y1, x0:x1], factor=f)
                    boxes.append(crop_xywh + np.array([x0, y0, 0.0, 0.0]))
                    scores.append(crop_scores)
            return self._finish(np.concatenate(boxes), np.concatenate(scores))
        new_w, new_h = int(round(width * f)), int(round(height * f))
        if new_w < self._window[0] or new_h < self._window[1]:
            return Detections.empty()
        resized = image if f == 1.0 else cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
        rx, ry = new_w / width, new_h / height
        regions = []
        for k, (x0, y0, x1, y1) in enumerate(crops):
            first, end = (0, int(self._hog.nlevels)) if levels is None or levels[k] is None else levels[k]
            # whole pixels of the resized frame, out to the frame's edge where the crop reaches it
            regions.append((int(np.floor(x0 * rx)), int(np.floor(y0 * ry)),
                            new_w if x1 >= width else int(np.ceil(x1 * rx)),
                            new_h if y1 >= height else int(np.ceil(y1 * ry)),
                            max(self.min_level, first), min(end, int(self._hog.nlevels))))
        rects, weights = self._levels.detect_in(resized, regions)
        if len(rects) == 0:
            return self._finish(np.zeros((0, 4)), np.zeros(0))
        ratio = np.array([width / new_w, height / new_h, width / new_w, height / new_h])
        return self._finish(np.asarray(rects, dtype=float).reshape(-1, 4) * ratio, np.asarray(weights, dtype=float))

    def _factor(self, width: int) -> float:
        """Resize factor for a frame this wide: ``upscale``, capped so the result fits ``max_width``."""
        f = self.upscale
        if self.params.max_width is not None and width * f > self.params.max_width:
            f = self.params.max_width / width
        return f

    def _raw(self, image: np.ndarray, *, factor: float | None = None, levels: tuple[int, int] | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """OpenCV's detections (windows after its grouping) in ``image`` pixels, before our NMS."""
        _check_image(image)
        p = self.params
        f = self._factor(image.shape[1]) if factor is None else factor
        height, width = image.shape[:2]
        new_w, new_h = int(round(width * f)), int(round(height * f))
        if new_w < self._window[0] or new_h < self._window[1]:
            return np.zeros((0, 4)), np.zeros(0)
        if f != 1.0:
            image = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
        if self._levels is not None:
            first, end = (0, int(self._hog.nlevels)) if levels is None else levels
            rects, weights = self._levels.detect(image, levels=range(max(self.min_level, first),
                                                                     min(end, int(self._hog.nlevels))))
        else:
            rects, weights = self._hog.detectMultiScale(
                image,
                hitThreshold=p.hit_threshold,
                winStride=p.win_stride,
                padding=p.padding,
                scale=p.scale,
                groupThreshold=p.group_threshold,
                useMeanshiftGrouping=p.use_meanshift_grouping,
            )
        if len(rects) == 0:
            return np.zeros((0, 4)), np.zeros(0)
        # Boxes are scaled by the true per-axis ratio, which differs from f by the rounding above.
        ratio = np.array([width / new_w, height / new_h, width / new_w, height / new_h])
        return np.asarray(rects, dtype=float).reshape(-1, 4) * ratio, np.asarray(weights, dtype=float).reshape(-1)

    def _finish(self, xywh: np.ndarray, scores: np.ndarray) -> Detections:
        """Score filter, NMS, shrink windows to the person inside, in a deterministic order."""
        p = self.params
        keep = scores >= p.min_score
        xywh, scores = xywh[keep], scores[keep]
        # OpenCV collects hits from parallel scale workers; sort so NMS sees one fixed order.
        order = np.lexsort((xywh[:, 3], xywh[:, 2], xywh[:, 1], xywh[:, 0], -scores))
        xywh, scores = xywh[order], scores[order]
        kept = non_max_suppression(xywh, scores, p.nms_overlap)
        xywh, scores = xywh[kept], scores[kept]
        fw, fh = p.box_fraction
        shrunk = np.column_stack(
            [
                xywh[:, 0] + xywh[:, 2] * (1 - fw) / 2,
                xywh[:, 1] + xywh[:, 3] * (1 - fh) / 2,
                xywh[:, 2] * fw,
                xywh[:, 3] * fh,
            ]
        )
        return Detections(shrunk.reshape(-1, 4), scores)


def pad_regions(regions: Sequence[Sequence[float]], window: tuple[float, float], size: tuple[int, int]
                ) -> list[tuple[int, int, int, int]]:
    """Each (x, y, w, h) region grown by one detection window (w, h px) on every side and clipped to
    the (width, height) image, as (x0, y0, x1, y1) whole pixels with exclusive ends; empty ones dropped."""
    width, height = size
    crops = []
    for region in regions:
        x, y, w, h = (float(v) for v in region)
        x0, y0 = max(0, int(np.floor(x - window[0]))), max(0, int(np.floor(y - window[1])))
        x1, y1 = min(width, int(np.ceil(x + w + window[0]))), min(height, int(np.ceil(y + h + window[1])))
        if x1 > x0 and y1 > y0:
            crops.append((x0, y0, x1, y1))
    return crops


def _check_image(image: np.ndarray) -> None:
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        shape = getattr(image, "shape", None)
        dtype = getattr(image, "dtype", type(image).__name__)
        raise ValueError(f"image must be (H, W, 3) uint8 BGR, got {shape} {dtype}")
