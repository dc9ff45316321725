"""A robot's moving camera for the synthetic scenes: ``still``, ``pan`` and ``walk``.

The scene is drawn as the still camera sees it, on a canvas with a margin of background all
round, and each frame is the canvas seen through a per-frame image transform

    image = s * still + (tx, ty)

(a zoom ``s`` about the image centre plus a shift; no roll, so boxes stay axis-aligned and map
to boxes). ``pan``: the camera turns a few degrees a second with a robot's stops and starts (up
to ``PAN_PX`` px sideways, ~4 deg/s at a 60 deg field of view), with a slight zoom and a small
vertical bob from the base. ``walk``: the robot drives back and forward, a zoom between
``WALK_SCALE`` (people shrink and grow), with a little sideways drift and bob. A zoom is what
driving along the optical axis does to a scene at one depth; the people and the wall behind them
share it (no parallax), which keeps ground truth exact. Profiles come from their own random
stream, so a moving camera never changes the layout of the scene it films.
"""

from __future__ import annotations

import math

import numpy as np

CAMERAS = ("still", "pan", "walk")

#: Background margin drawn round the still frame (px): covers the largest shift and zoom-out.
MARGIN = 96
#: Pan: farthest sideways shift (px) and turning speed (px/frame): 1.5 px/frame at 25 fps is
#: ~3.9 deg/s for a 640 px wide image with a 60 deg field of view (focal length ~554 px).
PAN_PX = 60.0
PAN_SPEED = 1.5
#: Walk: the zoom range (driving back to the lower, forward to the upper) and zoom speed per frame.
WALK_SCALE = (0.92, 1.06)
WALK_SPEED = 0.003
#: Frames to reach full speed from a stop, and back (a robot base's acceleration).
RAMP = 6


def _stop_and_go(rng: np.random.Generator, n: int, *, lo: float, hi: float, speed: float,
                 start: float = 0.0) -> np.ndarray:
    """(n,) position that stops and starts: halts of 8-20 frames, then moves at ``speed`` with
    ramps towards a target drawn in [lo, hi] on the other side of the middle, never leaving it."""
    pos = np.empty(n)
    accel = speed / RAMP
    p, v, mid = start, 0.0, 0.5 * (lo + hi)
    halt = int(rng.integers(8, 21))
    target = p
    for k in range(n):
        if halt > 0:
            halt -= 1
            if halt == 0:
                side = hi if p <= mid else lo
                target = mid + float(rng.uniform(0.6, 1.0)) * (side - mid)
        else:
            remaining = abs(target - p)
            # speed up by ``accel`` a frame, never faster than lets it brake to the target in time
            step = min(abs(v) + accel, speed, math.sqrt(2.0 * accel * remaining))
            if step >= remaining:
                p, v, halt = target, 0.0, int(rng.integers(8, 21))
            else:
                v = step if target > p else -step
                p += v
        pos[k] = p
    return pos


def camera_path(kind: str, n: int, rng: np.random.Generator, *, width: int, height: int) -> np.ndarray:
    """(n, 3) per-frame (s, tx, ty) of ``image = s * still + (tx, ty)``; frame 1 is the identity
    for ``pan``, and ``walk`` starts at s = 1 too."""
    if kind not in CAMERAS:
        raise ValueError(f"camera must be one of {CAMERAS}, got {kind!r}")
    out = np.zeros((n, 3))
    out[:, 0] = 1.0
    if kind == "still" or n == 0:
        return out
    k = np.arange(n)
    cx, cy = width / 2.0, height / 2.0
    if kind == "pan":
        shift = _stop_and_go(rng, n, lo=-PAN_PX, hi=PAN_PX, speed=PAN_SPEED)
        s = 1.0 + 0.02 * np.abs(shift) / PAN_PX
        bob = 1.0 * np.sin(2 * math.pi * k / 37.0)
    else:
        s = 1.0 + _stop_and_go(rng, n, lo=WALK_SCALE[0] - 1.0, hi=WALK_SCALE[1] - 1.0, speed=WALK_SPEED)
        shift = 8.0 * np.sin(2 * math.pi * k / 140.0)
        bob = 1.5 * np.sin(2 * math.pi * k / 23.0)
    out[:, 0] = s
    out[:, 1] = (1.0 - s) * cx + shift
    out[:, 2] = (1.0 - s) * cy + bob
    return out


def frame_to_frame(path: np.ndarray, k: int) -> np.ndarray:
    """2x3 affine taking image points of frame k-1 to frame k (1-based k >= 2): A_k A_{k-1}^-1."""
    s0, tx0, ty0 = path[k - 2]
    s1, tx1, ty1 = path[k - 1]
    r = s1 / s0
    return np.array([[r, 0.0, tx1 - r * tx0], [0.0, r, ty1 - r * ty0]])
