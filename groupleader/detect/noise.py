"""Sensor noise before the people detector (ours; the paper's HOG reads the frames as they come).

Noise lowers every HOG window's SVM margin (its gradients add energy to every cell, so after block
normalisation the person's contour carries a smaller share), and people whose windows scored just
above the hit threshold are lost. ``hog.denoise = auto`` measures the noise once per video and,
only when it exceeds what the detector was tuned on, blurs the frames HOG sees just enough to
bring it back there.

The estimate is Immerkaer's (Immerkaer 1996, "Fast noise variance estimation", Computer Vision
and Image Understanding 64(2)): the grey frame convolved with the difference of two Laplacian
masks, ``M = [[1, -2, 1], [-2, 4, -2], [1, -2, 1]]``, which is zero on any locally linear
intensity, so what is left is mostly noise; for white Gaussian noise of std ``sigma`` each
response is normal with std ``6 sigma`` (the coefficients' squares sum to 36), so
``sigma = sqrt(pi / 2) / 6 * mean |I * M|``. Computed in integers over the interior pixels, it is
exactly the same on a mirrored frame (``M`` is symmetric) and costs one 3x3 filter per frame.

Once per video, from the opening frames (the median of their estimates): a camera's noise is a
property of its sensor and settings, not of the scene, and one value for the whole video keeps
every frame's detector the same, so a result cannot hinge on the gate flipping between frames;
the median lets one odd opening frame (a cut, a flash) not decide.

The strength follows from the estimate: a normalised kernel ``k`` leaves white noise with std
``||k||_2`` times its own, so the blur is the Gaussian (OpenCV's discrete kernel, as applied)
whose ``||k||_2`` is ``target / sigma``. At ``sigma = target`` that is no blur at all, so the
strength grows from zero as the estimate passes the gate, with no jump.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

#: Immerkaer's mask: the difference of two discrete Laplacians (Immerkaer 1996, eq. 3).
MASK = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], dtype=np.float32)


def noise_sigma(image: np.ndarray) -> float:
    """Immerkaer's estimate of the std of white noise on ``image`` (BGR or grey uint8), in grey levels.

    The response is computed exactly (16-bit integers: at most 16 x 255 in magnitude) on every
    pixel with all eight neighbours inside the frame and summed as integers, so the value is the
    same for the frame and its mirror image. Frames smaller than 3x3 give 0.
    """
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 and image.shape[2] == 3 else image.reshape(image.shape[:2])
    height, width = grey.shape[:2]
    if height < 3 or width < 3:
        return 0.0
    response = cv2.filter2D(grey, cv2.CV_16S, MASK)[1:-1, 1:-1]
    total = int(np.abs(response.astype(np.int32)).sum(dtype=np.int64))
    return math.sqrt(math.pi / 2) / 6 * total / ((height - 2) * (width - 2))


def video_noise(images: Sequence[np.ndarray]) -> float:
    """One estimate for a video: the median of :func:`noise_sigma` over ``images`` (its opening
    frames), rounded to 1/1000 grey level so it is written and compared as shown."""
    if not images:
        return 0.0
    return round(float(np.median([noise_sigma(im) for im in images])), 3)


def _ksize(sigma: float) -> int:
    """The kernel size OpenCV's ``GaussianBlur`` uses for 8-bit images at ``sigma``."""
    return max(1, int(round(sigma * 3 * 2 + 1)) | 1)


def gaussian_kernel(sigma: float) -> np.ndarray:
    """The 1-D kernel ``cv2.GaussianBlur(image, (0, 0), sigma)`` applies along each axis of a uint8 image."""
    return cv2.getGaussianKernel(_ksize(sigma), sigma).ravel()


def noise_gain(sigma: float) -> float:
    """Share of white noise's std a 2-D Gaussian blur of ``sigma`` leaves: ``||k (x) k||_2 =
    ||k||_2 ** 2`` for OpenCV's separable kernel ``k`` (1 for no blur)."""
    if sigma <= 0:
        return 1.0
    return float(np.sum(gaussian_kernel(sigma) ** 2))


def blur_for(estimate: float, target: float) -> float:
    """The blur sigma (px) that brings noise of std ``estimate`` down to ``target``: 0 when it is
    no higher already, else the smallest sigma whose :func:`noise_gain` is at most
    ``target / estimate`` (bisection: the gain falls with sigma), rounded to 1/1000 px."""
    if estimate <= target or target <= 0:
        return 0.0
    want = target / estimate
    lo, hi = 0.0, 1.0
    while noise_gain(hi) > want:  # the gain of a Gaussian falls about as 1 / (2 sqrt(pi) sigma)
        lo, hi = hi, 2 * hi
    for _ in range(40):
        mid = (lo + hi) / 2
        if noise_gain(mid) > want:
            lo = mid
        else:
            hi = mid
    return math.ceil(hi * 1000) / 1000


def denoise(image: np.ndarray, sigma: float) -> np.ndarray:
    """``image`` blurred by a Gaussian of ``sigma`` px (the same kernel :func:`noise_gain` reads); as
    it is for ``sigma <= 0``."""
    if sigma <= 0:
        return image
    size = _ksize(sigma)
    return cv2.GaussianBlur(image, (size, size), sigma, borderType=cv2.BORDER_REFLECT_101)


def effective_denoise(denoise: str, role_mode: str) -> str:
    """``hog.denoise`` as a run applies it: ``auto`` under the paper's role logic keeps the paper's
    detector (``off``), as ``motion.compensate`` keeps its still camera."""
    return "off" if role_mode == "paper" else denoise
