"""Museum room: wall with paintings, floor, exhibits that can stand in front of people, sensor
noise and camera shake.

The background is drawn once per scene (static, as from the paper's fixed camera); exhibits are
:class:`Prop` patches composited in depth order with the people, so an exhibit can hide a
visitor's lower body (the Hard case of paper 4.2, occlusion of 6.4 "Distance from the camera").
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: The wall meets the floor at this share of the frame height: torsos are seen against the wall,
#: legs against the floor, so clothing contrast is checked against both.
HORIZON = 0.72

_WALLS = ((196, 206, 214), (188, 200, 190), (205, 200, 185), (180, 188, 200))
_FLOORS = ((92, 112, 140), (105, 105, 110), (80, 95, 120), (120, 125, 128))


def luminance(bgr) -> float:
    """Rec. 601 luma of a BGR triple (0..255)."""
    b, g, r = (float(v) for v in bgr)
    return 0.114 * b + 0.587 * g + 0.299 * r


@dataclass(frozen=True)
class Prop:
    """An exhibit drawn over people standing behind it.

    image: (h, w, 3) uint8; mask: (h, w) bool of its pixels; (x, y): image position of the
    top-left pixel; depth: the image row of its base, compared with people's sole rows (larger
    = nearer the camera).
    """

    image: np.ndarray
    mask: np.ndarray
    x: int
    y: int
    depth: float


@dataclass(frozen=True)
class Room:
    """Static background (H, W, 3) uint8 plus the props, the wall and floor colours."""

    background: np.ndarray
    props: tuple[Prop, ...]
    wall: tuple[int, int, int]
    floor: tuple[int, int, int]


def _painting(img: np.ndarray, rng: np.random.Generator, x: int, y: int, w: int, h: int) -> None:
    frame_col = tuple(int(v) for v in rng.choice([[40, 90, 140], [30, 30, 30], [60, 150, 190]]))
    cv2.rectangle(img, (x, y), (x + w, y + h), frame_col, -1)
    inner = img[y + 6 : y + h - 5, x + 6 : x + w - 5]
    c0, c1 = rng.integers(30, 230, size=(2, 3))
    t = np.linspace(0.0, 1.0, inner.shape[0])[:, None, None]
    inner[:] = (c0 * (1 - t) + c1 * t).astype(np.uint8)
    # a few blobs so the picture has texture like a real painting
    for _ in range(3):
        cx, cy = int(rng.integers(0, inner.shape[1])), int(rng.integers(0, inner.shape[0]))
        r = int(rng.integers(5, max(6, min(inner.shape[:2]) // 3)))
        cv2.circle(inner, (cx, cy), r, tuple(int(v) for v in rng.integers(20, 235, 3)), -1)


def display_case(*, x: int, top: int, width: int, base: int, rng: np.random.Generator) -> Prop:
    """A plinth-and-vitrine exhibit from row ``top`` to row ``base`` (its depth)."""
    h = base - top
    img = np.zeros((h, width, 3), np.uint8)
    wood = np.array(rng.choice([[40, 70, 110], [60, 60, 70], [35, 55, 80]]), np.uint8)
    img[:] = wood
    glass_h = h // 3
    img[:glass_h] = (170, 175, 160)
    cv2.rectangle(img, (0, 0), (width - 1, glass_h), (90, 90, 90), 3)
    cv2.rectangle(img, (0, glass_h), (width - 1, h - 1), (25, 25, 25), 2)
    cv2.circle(img, (width // 2, glass_h // 2 + 4), max(4, glass_h // 3), (30, 120, 170), -1)
    return Prop(image=img, mask=np.ones((h, width), bool), x=x, y=top, depth=float(base))


def make_room(
    rng: np.random.Generator,
    *,
    width: int,
    height: int,
    n_paintings: int = 3,
    poster: tuple[int, int, int, int] | None = None,
) -> Room:
    """Draw a room: wall, skirting, floor with plank seams, ``n_paintings`` framed paintings
    above head height, and optionally a light ``poster`` board (x, y, w, h) on the wall.

    Paintings are kept above row 0.45*height so they do not cut through people's outlines.
    """
    wall = tuple(int(v) for v in _WALLS[int(rng.integers(len(_WALLS)))])
    floor = tuple(int(v) for v in _FLOORS[int(rng.integers(len(_FLOORS)))])
    img = np.empty((height, width, 3), np.uint8)
    horizon = int(HORIZON * height)
    # wall shading: a gentle vertical gradient like ceiling light fall-off
    t = np.linspace(-8.0, 8.0, horizon)[:, None, None]
    img[:horizon] = np.clip(np.array(wall, float) + t, 0, 255).astype(np.uint8)
    img[horizon:] = floor
    cv2.rectangle(img, (0, horizon - 6), (width - 1, horizon), (60, 60, 60), -1)
    # floor seams converging to a vanishing point above the frame centre
    vx, vy = width // 2, horizon - 2 * height
    seam = tuple(max(0, int(c) - 18) for c in floor)
    for xb in range(-width, 2 * width, 80):
        x_top = int(vx + (xb - vx) * (horizon - vy) / (height - vy))
        cv2.line(img, (x_top, horizon), (xb, height), seam, 1)
    slots = np.linspace(0, width, n_paintings + 1)
    for i in range(n_paintings):
        w = int(rng.integers(70, 120))
        h = int(rng.integers(50, 80))
        lo, hi = int(slots[i]) + 10, int(slots[i + 1]) - w - 10
        x = int(rng.integers(lo, max(lo + 1, hi)))
        y = int(rng.integers(30, int(0.45 * height) - h - 40))
        _painting(img, rng, x, y, w, h)
    if poster is not None:
        px, py, pw, ph = poster
        cv2.rectangle(img, (px - 4, py - 4), (px + pw + 4, py + ph + 4), (40, 40, 40), -1)
        cv2.rectangle(img, (px, py), (px + pw, py + ph), (236, 240, 242), -1)
    return Room(background=img, props=(), wall=wall, floor=floor)


def add_noise(image: np.ndarray, rng: np.random.Generator, *, sigma: float) -> np.ndarray:
    """Additive Gaussian sensor noise, std ``sigma`` grey levels per channel; new uint8 array."""
    if sigma <= 0:
        return image.copy()
    # float32 draws: half the time of float64, and noise needs no more precision
    noise = rng.standard_normal(image.shape, dtype=np.float32) * np.float32(sigma)
    noisy = image.astype(np.int16) + np.rint(noise).astype(np.int16)
    return np.clip(noisy, 0, 255).astype(np.uint8)


def shake_offsets(rng: np.random.Generator, n: int, *, amplitude: float) -> np.ndarray:
    """(n, 2) int per-frame camera offsets (dx, dy) in px: a smoothed random walk within
    +-``amplitude``; zeros when ``amplitude`` <= 0. Integer so ground-truth boxes stay exact."""
    if amplitude <= 0 or n == 0:
        return np.zeros((n, 2), int)
    steps = rng.normal(0.0, 0.5, (n, 2))
    walk = np.zeros((n, 2))
    for k in range(1, n):
        # pull back towards the tripod position so the shake stays small
        walk[k] = np.clip(0.8 * walk[k - 1] + steps[k], -amplitude, amplitude)
    return np.rint(walk).astype(int)


def shift_image(image: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """Translate by whole pixels, replicating the border (what a slightly moved camera sees)."""
    if dx == 0 and dy == 0:
        return image
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(image, m, (image.shape[1], image.shape[0]), flags=cv2.INTER_NEAREST,
                          borderMode=cv2.BORDER_REPLICATE)


def extend_background(room: Room, rng: np.random.Generator, *, margin: int) -> np.ndarray:
    """The room's background with ``margin`` px more of the same room all round, for a camera
    that turns or drives back: wall shading, skirting and floor seams continued, and a painting
    in each side margin. The middle is the still camera's background, pixel for pixel."""
    bg = room.background
    height, width = bg.shape[:2]
    H, W = height + 2 * margin, width + 2 * margin
    img = np.empty((H, W, 3), np.uint8)
    horizon = int(HORIZON * height)
    # the wall gradient of make_room, continued above the frame with the same slope
    rows = np.arange(margin + horizon) - margin
    t = (-8.0 + 16.0 * rows / max(1, horizon - 1))[:, None, None]
    img[: margin + horizon] = np.clip(np.array(room.wall, float) + t, 0, 255).astype(np.uint8)
    img[margin + horizon :] = room.floor
    cv2.rectangle(img, (0, margin + horizon - 6), (W - 1, margin + horizon), (60, 60, 60), -1)
    vx, vy = width // 2, horizon - 2 * height
    seam = tuple(max(0, int(c) - 18) for c in room.floor)
    for xb in range(-2 * width, 3 * width, 80):
        x_top = vx + (xb - vx) * (horizon - vy) / (height - vy)
        x_bottom = vx + (xb - vx) * (height + margin - vy) / (height - vy)
        cv2.line(img, (int(x_top) + margin, margin + horizon), (int(x_bottom) + margin, H - 1), seam, 1)
    for x in (4, W - margin + 4):
        w = int(rng.integers(50, margin - 12))
        h = int(rng.integers(50, 80))
        y = margin + int(rng.integers(30, int(0.45 * height) - h - 40))
        _painting(img, rng, x, y, w, h)
    img[margin : margin + height, margin : margin + width] = bg
    return img
