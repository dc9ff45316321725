"""The camera's own frame-to-frame motion, estimated from the background (ours, not in the paper).

The paper films from a fixed camera (4.1); a robot turns and drives while it films. Following the
usual global-motion recipe (the one norfair's ``camera_motion.MotionEstimator`` and OpenCV's
``videostab`` use): corners (Shi and Tomasi 1994, ``goodFeaturesToTrack``) on the earlier frame,
tracked into the later one by pyramidal Lucas-Kanade (Bouguet 2000), and a RANSAC fit (Fischler
and Bolles 1981) of a similarity (shift, zoom, roll: ``estimateAffinePartial2D``), so the people
who move on their own are the outliers. Corners inside the latest person boxes (the pipeline
passes them; norfair asks its users for the same mask) and where the last motion mask changed are
left out when enough remain, so a group walking in step cannot outvote the wall, and when the
wall runs short of corners the people's make room for new ones on it. The fit runs on a frame
shrunk by ``camera_scale`` and is mapped back to full-size pixels.

:meth:`CameraEstimator.looks_still` is the cheap first test of ``compensate = auto``: one
Lucas-Kanade step on a few background corners at full size says whether the camera stood still,
and only when it cannot say so is the full estimate made.

:func:`shift` measures a transform by how far it moves the frame's corners, which decides
whether the camera moved at all (``motion.compensate = auto``), together with how many corners
stood still (:meth:`CameraEstimator.moved`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from groupleader.detect.params import MotionParams


@dataclass(frozen=True)
class CameraStep:
    """The camera's motion from one frame to the next: ``affine`` (2x3 float64) takes a pixel of
    the earlier frame to where the same scene point is in the later frame (full-size pixels)."""

    affine: np.ndarray
    inliers: int  # corners that agreed with the fit
    tracked: int  # background corners the fit moves by at least ``camera_min_shift``
    still: int = 0  # of those, the ones that stood still instead: a still camera's support

    @property
    def scale(self) -> float:
        return float(np.hypot(self.affine[0, 0], self.affine[1, 0]))

    @property
    def rotation_deg(self) -> float:
        return float(np.degrees(np.arctan2(self.affine[1, 0], self.affine[0, 0])))


#: Corners sampled by :meth:`CameraEstimator.looks_still` (ours: enough for a share of them to
#: mean something, few enough to cost a few hundredths of a millisecond).
STILL_SAMPLE = 24

#: Frames a corner search that found fewer than ``camera_min_inliers // 4`` new corners waits
#: before the next, half as many after one that found more (ours): the camera moves a few pixels
#: meanwhile, a bare wall shows nothing new, and a search costs about a millisecond. A frame
#: with too few corners to fit searches at once.
SEARCH_WAIT = 8

IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def shift(affine: np.ndarray, shape: tuple[int, int]) -> float:
    """The largest displacement (px) the transform gives a corner of an (H, W) frame."""
    h, w = shape[:2]
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], float)
    moved = corners @ np.asarray(affine, float).T
    return float(np.max(np.hypot(*(moved - corners[:, :2]).T)))


def invert(affine: np.ndarray) -> np.ndarray:
    """The inverse of a 2x3 affine."""
    return cv2.invertAffineTransform(np.asarray(affine, float))


class CameraEstimator:
    """Frame-to-frame camera motion by sparse Lucas-Kanade flow and a RANSAC similarity.

    Call :meth:`estimate` on consecutive frames in order. Corners are tracked on from frame to
    frame (new ones are searched only when fewer than half of ``camera_corners`` remain, as
    norfair keeps its reference corners), and each remembers whether it moved as the camera did
    on the last frame: the *background*. The next fit is made from the background's corners, and
    the camera is said to move (:meth:`moved`) only when they do. A group that starts walking in
    step in front of a bare wall can hold more corners than the wall, but the wall's corners stood
    still before and still do; a camera that starts to turn moves the wall's corners, even when
    it follows someone who then stands still in its image.
    """

    def __init__(self, *, params: MotionParams = MotionParams()):
        self.params = params
        self.reset()

    def reset(self) -> None:
        self._points: np.ndarray | None = None  # (N, 1, 2) float32 corners in the last frame (shrunk)
        self._background: np.ndarray | None = None  # (N,) bool: moved with the camera last frame
        self._last: np.ndarray | None = None  # the last fit (2x3, shrunk pixels)
        self._sample = None  # looks_still's corners and patch indices, while the corners stay
        self._since_search, self._search_wait = 0, 0  # frames since the last corner search; how many it asks

    def shrink(self, gray: np.ndarray) -> np.ndarray:
        f = self.params.camera_scale
        if f >= 1.0:
            return gray
        h, w = gray.shape
        return cv2.resize(gray, (max(16, round(w * f)), max(16, round(h * f))), interpolation=cv2.INTER_AREA)

    def _corners(self, a: np.ndarray, exclude: np.ndarray | None, existing: np.ndarray | None,
                 people: np.ndarray | None = None, full: tuple[int, int] | None = None) -> np.ndarray | None:
        """New corners of shrunk frame ``a``, away from ``existing`` ones and from ``people``'s
        boxes (full-size xywh of a frame of shape ``full``) and, when enough remain, from where
        ``exclude`` (full size) says things moved on their own."""
        p = self.params
        distance = max(3, int(round(a.shape[1] / 40)))
        allowed = None
        if existing is not None and len(existing):
            allowed = np.full(a.shape, 255, np.uint8)
            for x, y in existing.reshape(-1, 2).round().astype(int):
                cv2.circle(allowed, (int(x), int(y)), distance, 0, -1)
        if people is not None and len(people) and full is not None:
            # goodFeaturesToTrack's quality is relative to the best corner allowed: with the
            # people masked out, a bare wall's weaker corners are found too
            allowed = np.full(a.shape, 255, np.uint8) if allowed is None else allowed
            fx, fy = a.shape[1] / full[1], a.shape[0] / full[0]
            for bx, by, bw, bh in np.asarray(people, float):
                m = p.camera_people_margin * bh
                x0, y0 = int(np.floor((bx - m + 0.5) * fx - 0.5)), int(np.floor((by - m + 0.5) * fy - 0.5))
                x1, y1 = int(np.ceil((bx + bw + m + 0.5) * fx - 0.5)), int(np.ceil((by + bh + m + 0.5) * fy - 0.5))
                cv2.rectangle(allowed, (x0, y0), (x1, y1), 0, -1)
        want = p.camera_corners - (0 if existing is None else len(existing))
        corners = cv2.goodFeaturesToTrack(a, maxCorners=max(1, want), qualityLevel=0.01, minDistance=distance,
                                          blockSize=5, mask=allowed)
        if corners is None or exclude is None:
            return corners
        small = cv2.resize(exclude, (a.shape[1], a.shape[0]), interpolation=cv2.INTER_NEAREST)
        # what moved on its own last frame, widened by a few frames of walking
        small = cv2.dilate(small, np.ones((5, 5), np.uint8))
        pts = corners.reshape(-1, 2).round().astype(int)
        keep = small[np.clip(pts[:, 1], 0, a.shape[0] - 1), np.clip(pts[:, 0], 0, a.shape[1] - 1)] == 0
        return corners[keep] if int(keep.sum()) >= 2 * p.camera_min_inliers else corners

    def _searched(self, found: int) -> None:
        self._since_search = 0
        self._search_wait = SEARCH_WAIT // 2 if found >= max(1, self.params.camera_min_inliers // 4) else SEARCH_WAIT

    def _in_people(self, pts: np.ndarray, people: np.ndarray | None, f: tuple[float, float]) -> np.ndarray:
        """(N,) bool: shrunk-pixel points ``pts`` (N, 2) inside a person box of ``people`` (M, 4)
        full-size xywh, widened by ``camera_people_margin`` of its height on every side."""
        if people is None or not len(people) or not len(pts):
            return np.zeros(len(pts), bool)
        fx, fy = f
        x = (pts[:, 0] + 0.5) / fx - 0.5  # back to full-size pixels
        y = (pts[:, 1] + 0.5) / fy - 0.5
        b = np.asarray(people, float).reshape(-1, 4)
        m = self.params.camera_people_margin * b[:, 3]
        x0, y0, x1, y1 = b[:, 0] - m, b[:, 1] - m, b[:, 0] + b[:, 2] + m, b[:, 1] + b[:, 3] + m
        return ((x[:, None] >= x0) & (x[:, None] <= x1) & (y[:, None] >= y0) & (y[:, None] <= y1)).any(axis=1)

    def estimate(self, earlier: np.ndarray, later: np.ndarray, *, small_earlier: np.ndarray | None = None,
                 small_later: np.ndarray | None = None, exclude: np.ndarray | None = None,
                 people: np.ndarray | None = None) -> CameraStep | None:
        """The camera's motion from grey frame ``earlier`` to ``later`` (same (H, W) uint8), or
        None when too few corners agree (a bare wall, a frame filled by people).

        ``small_*``: the frames already shrunk by ``camera_scale`` (reused between calls);
        ``exclude``: an (H, W) mask of ``earlier``, nonzero where things moved on their own
        (consulted when corners are searched anew); ``people``: (M, 4) xywh person boxes of a
        recent frame, whose corners are left out of the fit while enough others remain.
        """
        p = self.params
        a = self.shrink(earlier) if small_earlier is None else small_earlier
        b = self.shrink(later) if small_later is None else small_later
        pts, background, last = self._points, self._background, self._last
        f = (a.shape[1] / earlier.shape[1], a.shape[0] / earlier.shape[0])
        # Searches are spaced out (SEARCH_WAIT), unless too few corners are left to fit.
        self._since_search += 1
        may_search = pts is None or len(pts) < p.camera_min_inliers or self._since_search >= self._search_wait
        if may_search and pts is not None and people is not None and len(pts):
            on_people = self._in_people(pts.reshape(-1, 2), people, f)
            if int((background & ~on_people).sum()) < 2 * p.camera_min_inliers:
                # The wall runs short of corners (it slid out of view, or it was bare and people
                # took the first search): the people's corners make room for new ones on it,
                # when it has enough to fit.
                new = self._corners(a, exclude, pts[~on_people], people, earlier.shape[:2])
                n_new = 0 if new is None else len(new)
                self._searched(n_new)
                may_search = len(pts) < p.camera_min_inliers  # searched on this frame already
                if int((background & ~on_people).sum()) + n_new >= p.camera_min_inliers:
                    pts, background = pts[~on_people], background[~on_people]
                    if n_new:
                        pts = np.concatenate([pts, new]) if len(pts) else new
                        background = np.concatenate([background, np.zeros(n_new, bool)])
        if may_search and (pts is None or len(pts) < max(p.camera_min_inliers, p.camera_corners // 2)):
            new = self._corners(a, exclude, pts, people, earlier.shape[:2])
            self._searched(0 if new is None else len(new))
            if new is not None and len(new):
                # corners of a first search all stand for the background until the fit says;
                # corners added later join it once they have moved with the camera
                first = pts is None or not len(pts)
                pts = new if first else np.concatenate([pts, new])
                background = np.ones(len(new), bool) if first else np.concatenate(
                    [background, np.zeros(len(new), bool)])
        # the last fit is kept through a frame without one: it tells the wall from a group again
        self._points, self._background = None, None
        if pts is None or len(pts) < p.camera_min_inliers:
            return None
        moved, status, _ = cv2.calcOpticalFlowPyrLK(a, b, pts, None, winSize=(15, 15), maxLevel=2,
                                                    criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
        h, w = b.shape
        dst = moved.reshape(-1, 2)
        ok = (status.ravel() == 1) & (dst[:, 0] >= 0) & (dst[:, 0] < w - 1) & (dst[:, 1] >= 0) & (dst[:, 1] < h - 1)
        if int(ok.sum()) < p.camera_min_inliers:
            return None
        src, dst, background = pts.reshape(-1, 2)[ok], dst[ok], background[ok]
        if int(background.sum()) < p.camera_min_inliers:
            background = np.ones(len(src), bool)  # too little background left: start over from all
        fy, fx = a.shape[0] / earlier.shape[0], a.shape[1] / earlier.shape[1]
        tol = p.camera_ransac_px * fx
        # People standing with the wall move as the camera does, and walking ones do not: either
        # way the wall alone is the camera's motion, so their corners sit out while the wall has
        # enough (they stay tracked, and count again once out of every box).
        off_people = background & ~self._in_people(src, people, (fx, fy))
        if int(off_people.sum()) >= p.camera_min_inliers:
            background = off_people
        if last is not None:
            # A camera speeds up over frames, a person starts at walking pace: when the
            # background's corners split into two motions (people who stood with the wall start
            # to walk while the robot turns), the fit follows the one that goes on from the last.
            going_on = background & (np.hypot(*(dst - src - (src @ last[:, :2].T + last[:, 2] - src)).T) < tol)
            if int(going_on.sum()) >= p.camera_min_inliers:
                background = going_on
        fit, inl = cv2.estimateAffinePartial2D(src[background], dst[background], method=cv2.RANSAC,
                                               ransacReprojThreshold=tol, maxIters=500, confidence=0.995,
                                               refineIters=10)
        if fit is None or inl is None or int(inl.sum()) < p.camera_min_inliers:
            return None
        d = dst - src
        pred = src @ fit[:, :2].T + fit[:, 2] - src
        # the background's corners that stood still where the fit says they moved (closer to
        # standing than to the fit): a still camera's support
        moving_here = background & (np.hypot(*pred.T) >= p.camera_min_shift * fx)
        stood = moving_here & (np.hypot(*d.T) < 0.5 * np.hypot(*pred.T))
        d_mat = np.array([[fx, 0.0, 0.5 * fx - 0.5], [0.0, fy, 0.5 * fy - 0.5], [0.0, 0.0, 1.0]])
        # Shrunk pixel u = (x + 0.5) f - 0.5: carry the fit back to full-size pixels.
        full = np.linalg.inv(d_mat) @ np.vstack([fit, [0.0, 0.0, 1.0]]) @ d_mat
        step = CameraStep(full[:2].copy(), inliers=int(inl.sum()), tracked=int(moving_here.sum()),
                          still=int(stood.sum()))
        # Which corners are the background from now on: those that moved as the camera did.
        camera_moved = self.moved(step, earlier.shape)
        agree = np.hypot(*(d - pred).T) < tol if camera_moved else np.hypot(*d.T) < tol
        self._points = dst.reshape(-1, 1, 2).astype(np.float32)
        self._background = agree
        self._last = fit
        return step

    def looks_still(self, earlier: np.ndarray, later: np.ndarray, people: np.ndarray | None = None) -> bool:
        """A cheap first test (``compensate = auto``): True when a sample of the background's
        corners (up to ``STILL_SAMPLE``, off ``people``'s boxes) stood still from grey frame
        ``earlier`` to ``later`` (full size), so the full estimate can be skipped; False when it
        cannot tell (no corners yet, too few off the people, or enough of them moved).

        One Lucas-Kanade step on a 7x7 patch at each corner, at full size (no pyramid, no shrunk
        frame): a still camera's corners move by hundredths of a pixel, and one step measures a
        sub-pixel shift to about a hundredth; ``moved`` asks for ``camera_min_shift`` at a frame
        corner, so a quarter of it at the sampled corners, on all but ``camera_still_share`` of
        them, is still."""
        p = self.params
        if self._points is None or self._background is None or not len(self._points):
            return False
        need = max(3, p.camera_min_inliers // 2)
        f = p.camera_scale if p.camera_scale < 1.0 else 1.0
        cache, use = self._sample, None
        if cache is not None and cache[0] is self._points:
            use = ~self._in_people(cache[1], people, (f, f))
        if use is None or int(use.sum()) < need:  # new corners, or people came over the sample
            cache = self._sample = self._make_sample(earlier.shape, people, f)
            if cache is None:
                return False
            use = ~self._in_people(cache[1], people, (f, f))
            if int(use.sum()) < need:
                return False
        _, _, near, inner = cache
        e = earlier.ravel()[near[use]].astype(np.float32)  # (N, 9, 9): each corner's patch and a ring
        i0 = e[:, 1:-1, 1:-1]
        ix = 0.5 * (e[:, 1:-1, 2:] - e[:, 1:-1, :-2])
        iy = 0.5 * (e[:, 2:, 1:-1] - e[:, :-2, 1:-1])
        it = later.ravel()[inner[use]].astype(np.float32) - i0
        gxx, gxy, gyy = (ix * ix).sum((1, 2)), (ix * iy).sum((1, 2)), (iy * iy).sum((1, 2))
        bx, by = -(ix * it).sum((1, 2)), -(iy * it).sum((1, 2))
        det = gxx * gyy - gxy * gxy
        good = det > 1e-6 * np.maximum(gxx + gyy, 1.0) ** 2
        if int(good.sum()) < need:
            return False
        dx = (gyy * bx - gxy * by)[good] / det[good]
        dy = (gxx * by - gxy * bx)[good] / det[good]
        still = np.hypot(dx, dy) < 0.25 * p.camera_min_shift
        return float(still.mean()) >= 1.0 - p.camera_still_share

    def _make_sample(self, shape: tuple[int, int], people: np.ndarray | None, f: float):
        """(points, (N, 2) shrunk corners, (N, 9, 9) and (N, 7, 7) flat pixel indices of their
        full-size patches) for :meth:`looks_still`, or None when too few background corners."""
        pts = self._points.reshape(-1, 2)
        idx = np.flatnonzero(self._background & ~self._in_people(pts, people, (f, f)))
        h, w = shape
        x = np.rint((pts[idx, 0] + 0.5) / f - 0.5).astype(np.int64)
        y = np.rint((pts[idx, 1] + 0.5) / f - 0.5).astype(np.int64)
        r = 3
        inside = (x >= r + 1) & (x < w - r - 1) & (y >= r + 1) & (y < h - r - 1)
        idx, x, y = idx[inside], x[inside], y[inside]
        if len(idx) < max(3, self.params.camera_min_inliers // 2):
            return None
        keep = np.arange(0, len(idx), max(1, len(idx) // STILL_SAMPLE))[:STILL_SAMPLE]
        idx, x, y = idx[keep], x[keep], y[keep]
        ring = np.arange(-r - 1, r + 2)
        near = (y[:, None, None] + ring[None, :, None]) * w + x[:, None, None] + ring[None, None, :]
        return self._points, pts[idx].copy(), near, near[:, 1:-1, 1:-1].copy()

    def moved(self, step: CameraStep | None, shape: tuple[int, int]) -> bool:
        """Did the camera move (``compensate = auto``)? The fit moves a frame corner by at least
        ``camera_min_shift`` px, at ``camera_min_inliers`` or more of the background's corners
        (a fit of a few corners on one painting can tilt by that much), and fewer than
        ``camera_still_share`` of those stood still instead."""
        p = self.params
        if step is None or shift(step.affine, shape) < p.camera_min_shift or step.tracked < p.camera_min_inliers:
            return False
        return step.still < p.camera_still_share * step.tracked
