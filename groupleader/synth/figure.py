"""Articulated person figure: head, torso, two two-segment arms and legs, drawn as a label patch.

The figure is drawn into a small uint8 *label* patch (0 = empty, else a body-part label) rather
than straight into the frame, so the exact pixel mask of every person is known: ground-truth
boxes are the tight box of that mask, and occlusion is resolved by compositing patches in depth
order. Proportions follow an upright pedestrian (head ~1/7 of the height, legs ~1/2), the shape
the default HOG people detector (Dalal-Triggs, 64x128 window) was trained on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

# Part labels of the patch; the palette maps them to colours.
SKIN, HAIR, SHIRT, TROUSERS, SHOES, HANDS = 1, 2, 3, 4, 5, 6
N_LABELS = 7

# Sub-pixel precision for cv2 drawing (coordinates are multiplied by 2**_SHIFT), so slow walkers
# move smoothly instead of in whole-pixel jumps.
_SHIFT = 3
_ONE = 1 << _SHIFT

# Gait amplitudes (radians) and hip narrowing while walking (side view: both hips at one x).
# Tuned for default-HOG detectability (benchmarks/synth_detectability.py): wide front-view
# strides, swinging arms and bent forearms each made HOG miss walking figures.
THIGH_SWING = 0.25
KNEE_BEND = 0.25
ARM_SWING = 0.05
FORE_BEND = 0.0
HIP_NARROW = 0.7


@dataclass(frozen=True)
class FigureStyle:
    """Looks of one person. Colours are BGR uint8 triples.

    height: sole to top of head in px. build: width multiplier (1 = average).
    """

    height: float
    build: float
    skin: tuple[int, int, int]
    hair: tuple[int, int, int]
    shirt: tuple[int, int, int]
    trousers: tuple[int, int, int]
    shoes: tuple[int, int, int]
    long_sleeves: bool = True

    def palette(self) -> np.ndarray:
        """(N_LABELS, 3) uint8 colour per part label (row 0 unused)."""
        pal = np.zeros((N_LABELS, 3), np.uint8)
        pal[SKIN] = self.skin
        pal[HAIR] = self.hair
        pal[SHIRT] = self.shirt
        pal[TROUSERS] = self.trousers
        pal[SHOES] = self.shoes
        pal[HANDS] = self.skin
        return pal


@dataclass(frozen=True)
class Pose:
    """Where and how a figure stands on one frame.

    x, y: image position of the midpoint between the soles (px). phase: gait phase in radians,
    advanced with walked distance. swing: gait amplitude 0 (standing) .. 1 (full stride).
    facing: +1 walking/looking to image right, -1 left. gesture: 0 (arm down) .. 1 (forearm
    raised), for the arm on the ``facing`` side. wave: forearm wave angle offset in radians.
    """

    x: float
    y: float
    phase: float = 0.0
    swing: float = 0.0
    facing: int = 1
    gesture: float = 0.0
    wave: float = 0.0


def _pt(x: float, y: float) -> tuple[int, int]:
    return int(round(x * _ONE)), int(round(y * _ONE))


def _end(x: float, y: float, angle: float, length: float) -> tuple[float, float]:
    """End of a segment of ``length`` from (x, y) at ``angle`` from straight down (+ towards +x)."""
    return x + length * math.sin(angle), y + length * math.cos(angle)


def _limb(img: np.ndarray, a: tuple[float, float], b: tuple[float, float], thickness: int, label: int) -> None:
    # cv2's thick lines have round caps, which gives joints without gaps.
    cv2.line(img, _pt(*a), _pt(*b), label, thickness, cv2.LINE_8, _SHIFT)


def draw_labels(style: FigureStyle, pose: Pose) -> tuple[np.ndarray, int, int]:
    """Draw one figure as a label patch.

    Returns (labels, x0, y0): labels is an (h, w) uint8 patch of part labels (0 = empty), and
    (x0, y0) is the image position of its top-left pixel. Pixels may lie outside the image.
    """
    h = float(style.height)
    b = float(style.build)
    half_w = int(math.ceil(0.62 * h)) + 4
    top = int(math.ceil(1.06 * h)) + 4
    x0 = int(math.floor(pose.x)) - half_w
    y0 = int(math.floor(pose.y)) - top
    patch = np.zeros((top + int(math.ceil(0.06 * h)) + 6, 2 * half_w + 1), np.uint8)
    # local coordinates of the sole midpoint
    ox, oy = pose.x - x0, pose.y - y0
    d = 1 if pose.facing >= 0 else -1
    amp = float(np.clip(pose.swing, 0.0, 1.0))

    head_r = 0.068 * h
    y_shoulder = oy - 0.80 * h
    y_hip = oy - 0.49 * h
    sh = 0.118 * h * b
    hip = 0.088 * h * b
    t_arm = max(3, int(round(0.058 * h * b)))
    t_leg = max(4, int(round(0.080 * h * b)))
    l_thigh, l_shin = 0.245 * h, 0.228 * h
    l_upper, l_fore = 0.175 * h, 0.16 * h

    # --- legs: scissor swing from walked distance; the back leg's knee bends.
    leg_ends = []
    for i, side in enumerate((-1, 1)):
        s = math.sin(pose.phase + i * math.pi)
        thigh_a = d * THIGH_SWING * amp * s + side * 0.055 * (1 - HIP_NARROW * amp)
        knee_bend = KNEE_BEND * amp * max(0.0, -math.cos(pose.phase + i * math.pi))
        hx = ox + side * 0.048 * h * b * (1 - HIP_NARROW * amp)
        kx, ky = _end(hx, y_hip, thigh_a, l_thigh)
        ax, ay = _end(kx, ky, thigh_a - d * knee_bend, l_shin)
        leg_ends.append((hx, kx, ky, ax, ay))
    for hx, kx, ky, ax, ay in leg_ends:
        _limb(patch, (hx, y_hip), (kx, ky), t_leg, TROUSERS)
        _limb(patch, (kx, ky), (ax, ay), t_leg, TROUSERS)
        # shoe: a flat ellipse pointing the walking way
        cv2.ellipse(
            patch,
            _pt(ax + d * 0.03 * h, ay + 0.005 * h),
            (int(0.055 * h * _ONE), int(0.028 * h * _ONE)),
            0,
            0,
            360,
            SHOES,
            -1,
            cv2.LINE_8,
            _SHIFT,
        )

    # --- torso: shoulders wider than hips, plus pelvis block joining the legs
    torso = np.array(
        [
            _pt(ox - sh, y_shoulder + 0.02 * h),
            _pt(ox - sh + 0.03 * h, y_shoulder - 0.01 * h),
            _pt(ox + sh - 0.03 * h, y_shoulder - 0.01 * h),
            _pt(ox + sh, y_shoulder + 0.02 * h),
            _pt(ox + hip + 0.01 * h, y_hip + 0.02 * h),
            _pt(ox - hip - 0.01 * h, y_hip + 0.02 * h),
        ],
        np.int32,
    )
    cv2.fillPoly(patch, [torso], SHIRT, cv2.LINE_8, _SHIFT)
    pelvis = np.array(
        [
            _pt(ox - hip - 0.01 * h, y_hip + 0.0 * h),
            _pt(ox + hip + 0.01 * h, y_hip + 0.0 * h),
            _pt(ox + hip, y_hip + 0.07 * h),
            _pt(ox - hip, y_hip + 0.07 * h),
        ],
        np.int32,
    )
    cv2.fillPoly(patch, [pelvis], TROUSERS, cv2.LINE_8, _SHIFT)

    # --- arms: swing opposite to the legs; the facing-side arm can gesture (raise and wave).
    g = float(np.clip(pose.gesture, 0.0, 1.0))
    for i, side in enumerate((-1, 1)):
        sx, sy = ox + side * (sh - 0.03 * h), y_shoulder + 0.035 * h
        swing = -d * ARM_SWING * amp * math.sin(pose.phase + i * math.pi)
        upper_a = swing + side * 0.10
        fore_a = upper_a + d * FORE_BEND * amp + side * 0.02
        if side == d and g > 0:
            raised = side * 1.75
            upper_a = (1 - g) * upper_a + g * raised
            fore_a = (1 - g) * fore_a + g * (side * (math.pi - 0.15) + pose.wave)
        ex, ey = _end(sx, sy, upper_a, l_upper)
        hx_, hy_ = _end(ex, ey, fore_a, l_fore)
        _limb(patch, (sx, sy), (ex, ey), t_arm, SHIRT)
        _limb(patch, (ex, ey), (hx_, hy_), t_arm, SHIRT if style.long_sleeves else SKIN)
        cv2.circle(patch, _pt(hx_, hy_), int(0.032 * h * _ONE), HANDS, -1, cv2.LINE_8, _SHIFT)

    # --- neck, head, hair cap
    _limb(patch, (ox, y_shoulder), (ox, y_shoulder - 0.06 * h), max(3, int(0.05 * h)), SKIN)
    hc = (ox, oy - h + head_r)
    cv2.ellipse(
        patch, _pt(*hc), (int(head_r * 0.86 * _ONE), int(head_r * _ONE)), 0, 0, 360, SKIN, -1, cv2.LINE_8, _SHIFT
    )
    cv2.ellipse(
        patch,
        _pt(hc[0], hc[1] - 0.15 * head_r),
        (int(head_r * 0.9 * _ONE), int(head_r * 0.9 * _ONE)),
        0,
        180,
        360,
        HAIR,
        -1,
        cv2.LINE_8,
        _SHIFT,
    )
    return patch, x0, y0


def patch_box(labels: np.ndarray, x0: int, y0: int, *, width: int, height: int) -> tuple[int, int, int, int] | None:
    """Tight (x, y, w, h) box of the patch's non-empty pixels that lie inside a width x height
    image (so always within the image). None when no pixel of the figure is inside.
    """
    # crop to the image first: a figure cut by the left edge has a shorter visible extent in y too
    ph, pw = labels.shape
    xa, ya = max(0, -x0), max(0, -y0)
    xb, yb = min(pw, width - x0), min(ph, height - y0)
    if xa >= xb or ya >= yb:
        return None
    ys, xs = np.nonzero(labels[ya:yb, xa:xb])
    if len(xs) == 0:
        return None
    left, top = x0 + xa + int(xs.min()), y0 + ya + int(ys.min())
    return left, top, int(xs.max() - xs.min()) + 1, int(ys.max() - ys.min()) + 1


def paste(
    image: np.ndarray,
    owner: np.ndarray,
    labels: np.ndarray,
    x0: int,
    y0: int,
    palette: np.ndarray,
    owner_id: int,
) -> None:
    """Paint a label patch onto ``image`` (H, W, 3) and mark its pixels in ``owner`` (H, W) int.

    Later pastes overwrite earlier ones, so callers paste far-to-near.
    """
    height, width = image.shape[:2]
    ph, pw = labels.shape
    xa, ya = max(0, x0), max(0, y0)
    xb, yb = min(width, x0 + pw), min(height, y0 + ph)
    if xa >= xb or ya >= yb:
        return
    sub = labels[ya - y0 : yb - y0, xa - x0 : xb - x0]
    mask = sub > 0
    image[ya:yb, xa:xb][mask] = palette[sub[mask]]
    owner[ya:yb, xa:xb][mask] = owner_id
