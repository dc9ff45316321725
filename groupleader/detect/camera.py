"""The camera's own frame-to-frame motion, estimated from the background (ours, not in the paper).

The paper films from a fixed camera (4.1); a robot turns and drives while it films. Following the
usual global-motion recipe (the one norfair's ``camera_motion.MotionEstimator`` and OpenCV's
``videostab`` use): corners (Shi and Tomasi 1994, ``goodFeaturesToTrack``) on the earlier frame,
tracked into the later one by pyramidal Lucas-Kanade (Bouguet 2000), and a RANSAC fit (Fischler
and Bolles 1981) of a similarity (shift, zoom, roll: ``estimateAffinePartial2D``), so the people
who move on their own are the outliers. Corners where the last motion mask changed are left out
when enough remain, so a group walking in step cannot outvote the wall. The fit runs on a frame
shrunk by ``camera_scale`` and is mapped back to full-size pixels.

:func:`shift` measures a transform by how far it moves the frame's corners, which decides
whether the camera moved at all (``motion.compensate = auto``).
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
    tracked: int  # corners tracked (the fit's candidates)

    @property
    def scale(self) -> float:
        return float(np.hypot(self.affine[0, 0], self.affine[1, 0]))

    @property
    def rotation_deg(self) -> float:
        return float(np.degrees(np.arctan2(self.affine[1, 0], self.affine[0, 0])))

    def flow_at(self, x: float, y: float) -> np.ndarray:
        """(dx, dy): the camera's image motion at earlier-frame pixel (x, y)."""
        a = self.affine
        return np.array([a[0, 0] * x + a[0, 1] * y + a[0, 2] - x, a[1, 0] * x + a[1, 1] * y + a[1, 2] - y])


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
    """Frame-to-frame camera motion by sparse Lucas-Kanade flow and a RANSAC similarity."""

    def __init__(self, *, params: MotionParams = MotionParams()):
        self.params = params

    def _shrink(self, gray: np.ndarray) -> np.ndarray:
        f = self.params.camera_scale
        if f >= 1.0:
            return gray
        h, w = gray.shape
        return cv2.resize(gray, (max(16, round(w * f)), max(16, round(h * f))), interpolation=cv2.INTER_AREA)

    def estimate(self, earlier: np.ndarray, later: np.ndarray, *, small_earlier: np.ndarray | None = None,
                 small_later: np.ndarray | None = None, exclude: np.ndarray | None = None) -> CameraStep | None:
        """The camera's motion from grey frame ``earlier`` to ``later`` (same (H, W) uint8), or
        None when too few corners agree (a bare wall, a frame filled by people).

        ``small_*``: the frames already shrunk by ``camera_scale`` (reused between calls);
        ``exclude``: an (H, W) mask of ``earlier``, nonzero where things moved on their own.
        """
        p = self.params
        a = self._shrink(earlier) if small_earlier is None else small_earlier
        b = self._shrink(later) if small_later is None else small_later
        corners = cv2.goodFeaturesToTrack(a, maxCorners=p.camera_corners, qualityLevel=0.01,
                                          minDistance=max(3, int(round(a.shape[1] / 40))), blockSize=5)
        if corners is None or len(corners) < p.camera_min_inliers:
            return None
        fy, fx = a.shape[0] / earlier.shape[0], a.shape[1] / earlier.shape[1]
        if exclude is not None:
            pts = corners.reshape(-1, 2)
            cx = np.clip(((pts[:, 0] + 0.5) / fx - 0.5).round().astype(int), 0, exclude.shape[1] - 1)
            cy = np.clip(((pts[:, 1] + 0.5) / fy - 0.5).round().astype(int), 0, exclude.shape[0] - 1)
            keep = exclude[cy, cx] == 0
            if int(keep.sum()) >= 2 * p.camera_min_inliers:
                corners = corners[keep]
        moved, status, _ = cv2.calcOpticalFlowPyrLK(a, b, corners, None, winSize=(15, 15), maxLevel=2,
                                                    criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
        ok = status.ravel() == 1
        if int(ok.sum()) < p.camera_min_inliers:
            return None
        src, dst = corners.reshape(-1, 2)[ok], moved.reshape(-1, 2)[ok]
        fit, inl = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC,
                                               ransacReprojThreshold=p.camera_ransac_px * fx,
                                               maxIters=500, confidence=0.995, refineIters=10)
        if fit is None or inl is None or int(inl.sum()) < p.camera_min_inliers:
            return None
        # Shrunk pixel u = (x + 0.5) f - 0.5: carry the fit back to full-size pixels.
        d = np.array([[fx, 0.0, 0.5 * fx - 0.5], [0.0, fy, 0.5 * fy - 0.5], [0.0, 0.0, 1.0]])
        full = np.linalg.inv(d) @ np.vstack([fit, [0.0, 0.0, 1.0]]) @ d
        return CameraStep(full[:2].copy(), inliers=int(inl.sum()), tracked=int(ok.sum()))
