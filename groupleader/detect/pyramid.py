"""OpenCV's HOG image pyramid, level by level, so a speed option can skip levels (ours, not in the paper).

``cv2.HOGDescriptor.detectMultiScale`` resizes the image to every level of a pyramid, scores
every window of every level with the SVM, then merges the hits with its own grouping. It offers
no way to run only some levels. This module rebuilds the same computation from its public parts
(``hog.detect`` per level, :func:`group_rectangles` replicating ``HOGDescriptor::groupRectangles``)
so that the levels that matter for a scene can be chosen; with every level it returns exactly
what ``detectMultiScale`` returns (``tests/test_pyramid.py`` checks this on real frames).

Why skipping levels is worth it: level ``k`` has ``scale ** -2k`` of the first level's pixels, so
at scale 1.1 the six finest levels (people shorter than ~1.8 window heights of the resized
frame) are 68 % of the work. Close-up footage has nobody that small.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np


def level_scales(size: tuple[int, int], *, scale: float, window: tuple[int, int] = (64, 128),
                 nlevels: int = 64) -> list[float]:
    """The pyramid's downscale factors, as ``detectMultiScale`` computes them.

    size: (width, height) of the image HOG runs on. Level ``k`` is the image divided by
    ``scale ** k``, rounded; levels go on while the resized image still holds one window. Returns ``[1.0, scale, scale**2, ...]``, at least one level.
    """
    width, height = size
    out: list[float] = []
    s = 1.0
    for _ in range(nlevels):
        if round(width / s) < window[0] or round(height / s) < window[1] or scale <= 1:
            break
        out.append(s)
        s *= scale
    return out or [1.0]


def window_heights(scales: Sequence[float], *, window_height: int = 128) -> np.ndarray:
    """(L,) height in px of the detection window of each level, in the image HOG runs on."""
    return np.rint(window_height * np.asarray(scales, float)).astype(int)


def _components(adjacent: np.ndarray) -> np.ndarray:
    """(N, N) bool symmetric -> (N,) labels 0..C-1 of the connected components, numbered in
    order of their smallest member (what ``cv::partition`` gives, up to the numbering)."""
    n = len(adjacent)
    labels = np.arange(n)
    while True:
        # Each node takes the smallest label among itself and its neighbours, until stable.
        candidate = np.where(adjacent, labels[None, :], n).min(axis=1)
        new = np.minimum(labels, candidate)
        new = new[new]  # pointer jumping: follow labels to their own labels
        if np.array_equal(new, labels):
            break
        labels = new
    _, dense = np.unique(labels, return_inverse=True)
    return dense


def group_rectangles(rects: np.ndarray, weights: np.ndarray, *, threshold: int,
                     eps: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Merge window hits into detections, as OpenCV's ``HOGDescriptor::groupRectangles``.

    Two hits are alike when every edge differs by at most ``eps`` times the mean of their
    smaller width and smaller height; alike-chains form clusters. A cluster of more than
    ``threshold`` hits gives its mean rectangle (rounded half to even, as ``cvRound``) and its best
    weight, unless it lies inside another cluster's rectangle (grown by ``eps``) that has more
    than ``max(3, n)`` hits (or it has fewer than 3 itself).

    rects: (N, 4) int x, y, w, h. weights: (N,) SVM margins. Returns ((K, 4) int, (K,) float);
    ``threshold <= 0`` returns the input unchanged, as OpenCV does.
    """
    rects = np.asarray(rects, dtype=np.int64).reshape(-1, 4)
    weights = np.asarray(weights, dtype=float).reshape(-1)
    if threshold <= 0 or len(rects) == 0:
        return rects, weights
    x, y, w, h = rects.T
    delta = eps * (np.minimum(w[:, None], w[None, :]) + np.minimum(h[:, None], h[None, :])) * 0.5
    x2, y2 = x + w, y + h
    alike = ((np.abs(x[:, None] - x[None, :]) <= delta) & (np.abs(y[:, None] - y[None, :]) <= delta)
             & (np.abs(x2[:, None] - x2[None, :]) <= delta) & (np.abs(y2[:, None] - y2[None, :]) <= delta))
    labels = _components(alike)
    count = np.bincount(labels)
    sums = np.zeros((len(count), 4))
    np.add.at(sums, labels, rects.astype(float))
    mean = np.rint(sums * (1.0 / count)[:, None]).astype(np.int64)  # OpenCV multiplies by 1/n
    best = np.full(len(count), -np.inf)
    np.maximum.at(best, labels, weights)
    big = count > threshold
    # The "small rectangle inside a larger one" filter, all pairs at once.
    dx = np.rint(mean[:, 2] * eps).astype(np.int64)
    dy = np.rint(mean[:, 3] * eps).astype(np.int64)
    mx, my, mw, mh = mean.T
    inside = ((mx[:, None] >= mx[None, :] - dx[None, :]) & (my[:, None] >= my[None, :] - dy[None, :])
              & (mx[:, None] + mw[:, None] <= mx[None, :] + mw[None, :] + dx[None, :])
              & (my[:, None] + mh[:, None] <= my[None, :] + mh[None, :] + dy[None, :])
              & ((count[None, :] > np.maximum(3, count)[:, None]) | (count[:, None] < 3)))
    np.fill_diagonal(inside, False)
    inside &= big[None, :]
    keep = big & ~inside.any(axis=1)
    return mean[keep], best[keep]


def clip_rectangles(rects: np.ndarray, weights: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Intersect with the image (width, height) and drop empty ones (OpenCV's ``clipObjects``)."""
    width, height = size
    x0, y0 = np.maximum(rects[:, 0], 0), np.maximum(rects[:, 1], 0)
    x1 = np.minimum(rects[:, 0] + rects[:, 2], width)
    y1 = np.minimum(rects[:, 1] + rects[:, 3], height)
    out = np.column_stack([x0, y0, x1 - x0, y1 - y0]).reshape(-1, 4)
    keep = (out[:, 2] > 0) & (out[:, 3] > 0)
    return out[keep], weights[keep]


class LevelDetector:
    """``detectMultiScale`` with a choice of pyramid levels, run on ``threads`` threads.

    ``hog`` must carry the SVM (``setSVMDetector``). Keyword arguments are those of
    ``detectMultiScale`` (its ``scale`` is the pyramid step); mean-shift grouping is not offered.
    """

    def __init__(self, hog: cv2.HOGDescriptor, *, hit_threshold: float, win_stride: tuple[int, int],
                 padding: tuple[int, int], scale: float, group_threshold: int, threads: int = 2):
        self.hog = hog
        self.hit_threshold = hit_threshold
        self.win_stride = tuple(win_stride)
        self.padding = tuple(padding)
        self.scale = scale
        self.group_threshold = group_threshold
        self.window = tuple(hog.winSize)
        self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="groupleader-hog") if threads > 1 else None

    def scales(self, image: np.ndarray) -> list[float]:
        return level_scales((image.shape[1], image.shape[0]), scale=self.scale, window=self.window,
                            nlevels=int(self.hog.nlevels))

    def candidates(self, image: np.ndarray, levels: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Window hits before grouping: ((N, 4) int rects in ``image`` px, (N,) weights, (N,) level)."""
        scales = self.scales(image)
        chosen = range(len(scales)) if levels is None else [k for k in levels if 0 <= k < len(scales)]
        height, width = image.shape[:2]

        def one(k: int):
            s = scales[k]
            size = (int(round(width / s)), int(round(height / s)))
            level = image if size == (width, height) else cv2.resize(image, size, interpolation=cv2.INTER_LINEAR_EXACT)
            found, margins = self.hog.detect(level, hitThreshold=self.hit_threshold, winStride=self.win_stride,
                                             padding=self.padding)
            found = np.asarray(found, dtype=float).reshape(-1, 2)
            rects = np.column_stack([np.rint(found * s), np.full((len(found), 2), np.rint(np.array(self.window) * s))])
            return rects.astype(np.int64).reshape(-1, 4), np.asarray(margins, float).reshape(-1), np.full(len(found), k)

        parts = list(self._pool.map(one, chosen)) if self._pool is not None else [one(k) for k in chosen]
        if not parts:
            return np.zeros((0, 4), np.int64), np.zeros(0), np.zeros(0, int)
        return tuple(np.concatenate(column) for column in zip(*parts))  # type: ignore[return-value]

    def detect(self, image: np.ndarray, levels: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """((K, 4) int rects, (K,) weights) like ``detectMultiScale`` on the chosen ``levels``."""
        rects, weights, _ = self.candidates(image, levels)
        rects, weights = group_rectangles(rects, weights, threshold=self.group_threshold)
        return clip_rectangles(rects, weights, (image.shape[1], image.shape[0]))

    def candidates_in(self, image: np.ndarray, regions: Sequence[tuple[int, int, int, int, int, int]]
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`candidates`, but only the windows that lie inside ``regions``: (x0, y0, x1, y1,
        first level, end level) in ``image`` px, exclusive ends. Each window is one the whole
        image's pyramid scores, on the same pixels, so its margin is the one :meth:`candidates`
        gives it (the level image is built whole, and each region is cut from it on the window
        grid, with the border HOG's padding would add and one window position beyond on every
        side, so the gradients at its edge see their true neighbours); a window in two regions
        is scored once. The hits come level by level, in grid order within each part."""
        scales = self.scales(image)
        height, width = image.shape[:2]
        sx, sy = self.win_stride
        px = -(-self.padding[0] // sx) * sx  # OpenCV aligns the padding to the window stride
        py = -(-self.padding[1] // sy) * sy
        ww, wh = self.window
        parts: dict[int, list[tuple[int, int, int, int]]] = {}  # level -> window index rects (j0, i0, j1, i1)
        for x0, y0, x1, y1, first, end in regions:
            for k in range(max(0, first), min(end, len(scales))):
                s = scales[k]
                lw, lh = int(round(width / s)), int(round(height / s))
                jmax, imax = (lw + 2 * px - ww) // sx, (lh + 2 * py - wh) // sy
                # window j's left edge is at -px + j * sx in the level image; a region at the
                # image's edge takes the windows reaching into HOG's padding there too
                j0 = 0 if x0 <= 0 else max(0, int(np.ceil((x0 / s + px) / sx)))
                j1 = jmax if x1 >= width else min(jmax, int(np.floor((x1 / s - ww + px) / sx)))
                i0 = 0 if y0 <= 0 else max(0, int(np.ceil((y0 / s + py) / sy)))
                i1 = imax if y1 >= height else min(imax, int(np.floor((y1 / s - wh + py) / sy)))
                if j1 >= j0 and i1 >= i0:
                    parts.setdefault(k, []).append((j0, i0, j1, i1))
        jobs = [(k, rect) for k in sorted(parts) for rect in _disjoint(parts[k])]
        levels: dict[int, np.ndarray] = {}

        def padded(k: int) -> np.ndarray:
            # Built once per level (dict assignment is atomic; two threads may build it twice).
            if k not in levels:
                s = scales[k]
                size = (int(round(width / s)), int(round(height / s)))
                level = image if size == (width, height) else cv2.resize(image, size, interpolation=cv2.INTER_LINEAR_EXACT)
                # HOG's own padding reflects the border (101); one stride more for the extra windows
                levels[k] = cv2.copyMakeBorder(level, py + sy, py + sy, px + sx, px + sx, cv2.BORDER_REFLECT_101)
            return levels[k]

        def one(job):
            k, (j0, i0, j1, i1) = job
            s = scales[k]
            # windows j0 - 1 .. j1 + 1: window j's left edge is at j * sx in the padded image
            part = padded(k)[i0 * sy:(i1 + 2) * sy + wh, j0 * sx:(j1 + 2) * sx + ww]
            found, margins = self.hog.detect(part, hitThreshold=self.hit_threshold, winStride=self.win_stride,
                                             padding=(0, 0))
            found = np.asarray(found, dtype=int).reshape(-1, 2)
            margins = np.asarray(margins, float).reshape(-1)
            j, i = found[:, 0] // sx + j0 - 1, found[:, 1] // sy + i0 - 1
            inside = (j >= j0) & (j <= j1) & (i >= i0) & (i <= i1)  # the extra ring is only for gradients
            at = np.column_stack([j[inside] * sx - px, i[inside] * sy - py]).astype(float)
            rects = np.column_stack([np.rint(at * s), np.full((len(at), 2), np.rint(np.array(self.window) * s))])
            return rects.astype(np.int64).reshape(-1, 4), margins[inside], np.full(len(at), k)

        for k in sorted(parts):  # the level images first, in this thread: the jobs only read them
            padded(k)
        out = list(self._pool.map(one, jobs)) if self._pool is not None else [one(job) for job in jobs]
        if not out:
            return np.zeros((0, 4), np.int64), np.zeros(0), np.zeros(0, int)
        return tuple(np.concatenate(column) for column in zip(*out))  # type: ignore[return-value]

    def detect_in(self, image: np.ndarray, regions) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`detect` on the windows inside ``regions`` only (:meth:`candidates_in`)."""
        rects, weights, _ = self.candidates_in(image, regions)
        rects, weights = group_rectangles(rects, weights, threshold=self.group_threshold)
        return clip_rectangles(rects, weights, (image.shape[1], image.shape[0]))


def _disjoint(rects: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Index rects (j0, i0, j1, i1, inclusive) cut into rects that share no window and cover the
    same windows (each rect less the ones before it), so no window is scored twice and no window
    outside them is added; in sorted order, so the result depends on the set only."""
    out: list[tuple[int, int, int, int]] = []
    for rect in sorted(set(rects)):
        pieces = [rect]
        for other in out:
            pieces = [q for p in pieces for q in _less(p, other)]
        out += pieces
    return out


def _less(p: tuple[int, int, int, int], e: tuple[int, int, int, int]) -> list[tuple[int, int, int, int]]:
    """Index rect ``p`` less ``e``: up to four rects (above, below, left, right of ``e``)."""
    j0, i0, j1, i1 = p
    if j1 < e[0] or e[2] < j0 or i1 < e[1] or e[3] < i0:
        return [p]
    out = []
    if i0 < e[1]:
        out.append((j0, i0, j1, e[1] - 1))
    if e[3] < i1:
        out.append((j0, e[3] + 1, j1, i1))
    top, bottom = max(i0, e[1]), min(i1, e[3])
    if j0 < e[0]:
        out.append((j0, top, e[0] - 1, bottom))
    if e[2] < j1:
        out.append((e[2] + 1, top, j1, bottom))
    return out
