"""Video from given trajectories: the renderer's figures walk real paths over a real background.

Input (built by :func:`groupleader.pipeline.synth_tracks.synth_from_trajectories` from an OpenTraj
``obsmat.txt`` + ``H.txt`` or a MOTChallenge box file): per person, samples of the sole midpoint
in image pixels and the standing height in pixels at that place, with their times in seconds.
Output frames are at ``fps``; each person's position and height are interpolated linearly
between their two samples around the frame's time (OpenTraj samples every 0.4 s), and a person
is absent across a gap longer than ``max_gap_s`` (someone who left and came back).

Figures are :mod:`groupleader.synth.figure` s with looks and a body-size factor drawn from the
seed (per person, in id order, so a shorter render is a prefix of a longer one); the gait phase
advances with walked distance, the stride opens with speed. People are drawn far to near (sole
row ascending), so a nearer person hides a farther one. Boxes in ``gt.csv`` are tight around
each figure's own pixels, clipped to the image (amodal: a hidden part still counts), a row
existing while any pixel of the person is visible; ``visibility`` is the visible share.

The background is a real frame of the scene and shows the people who stood there when it was
taken. With ``inpaint`` boxes (the places the trajectories put someone at the background's own
time) those pixels are filled from their surroundings (Telea 2004, "An image inpainting
technique based on the fast marching method") before any figure is drawn; people the
trajectories do not place there stay in the background, unlabelled.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.errors import InputError
from groupleader.core.types import MEMBER, NON_MEMBER
from groupleader.synth.figure import FigureStyle, Pose, draw_labels, patch_box
from groupleader.synth.render import _write_atomic, write_video_and_gt
from groupleader.synth.scenarios import random_style

#: Body-size factor per person (x the 1.7 m body the heights assume): 1.53-1.84 m, about the
#: 5th-95th percentile range of adult stature (Pheasant and Haslegrave 2006, "Bodyspace").
SIZE_RANGE = (0.9, 1.08)
#: Sensor noise std (grey levels) and lens blur (px), as :class:`groupleader.synth.params.SynthParams`.
NOISE_SIGMA = 2.0
BLUR_SIGMA = 0.7
#: Noise frames drawn once and cycled (drawing 1.2 M normals per frame would halve the speed);
#: consecutive frames always differ, which is what frame differencing sees of sensor noise.
NOISE_BANK = 16
#: Half size of the blur kernel (OpenCV's own choice for sigma 0.7 is 5 x 5).
_BLUR_RADIUS = 2
#: Stride fully open at this speed in body heights per second (walking ~1.3 m/s is ~0.75 h/s);
#: a person standing still has closed legs.
FULL_STRIDE_HPS = 0.45


@dataclass(frozen=True)
class Walker:
    """One person's samples: ``t`` (K,) seconds, ascending; ``feet`` (K, 2) sole midpoint (u, v)
    px; ``height`` (K,) px standing height there (before the person's size factor)."""

    id: int
    t: np.ndarray
    feet: np.ndarray
    height: np.ndarray


@dataclass
class PathScene:
    """Everything drawn: background (inpainted), per-person per-frame state, looks."""

    background: np.ndarray
    fps: float
    frames: int
    seed: int
    ids: list[int]
    roles: dict[int, str]
    styles: dict[int, FigureStyle]
    sizes: dict[int, float]
    # (P, frames) arrays, row p = ids[p]; present False where the person is absent
    present: np.ndarray
    u: np.ndarray
    v: np.ndarray
    h: np.ndarray
    phase: np.ndarray
    swing: np.ndarray
    facing: np.ndarray
    noise: np.ndarray  # (NOISE_BANK, H, W, 3) int16
    noisy: np.ndarray  # (NOISE_BANK, H, W, 3) uint8: the blurred background plus each noise frame
    inpainted: list[dict]


def frame_states(walker: Walker, times: np.ndarray, *, max_gap_s: float) -> tuple[np.ndarray, ...]:
    """(present, u, v, h) over ``times`` (seconds): linear between the two samples around each
    time; absent before the first sample, after the last and across gaps over ``max_gap_s``."""
    t = walker.t
    present = (times >= t[0] - 1e-9) & (times <= t[-1] + 1e-9)
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    nxt = np.minimum(k + 1, len(t) - 1)
    gap = t[nxt] - t[k]
    present &= (gap <= max_gap_s + 1e-9) | (np.abs(times - t[k]) < 1e-9)
    w = np.where(gap > 0, (times - t[k]) / np.where(gap > 0, gap, 1.0), 0.0)
    w = np.clip(w, 0.0, 1.0)
    u = walker.feet[k, 0] + w * (walker.feet[nxt, 0] - walker.feet[k, 0])
    v = walker.feet[k, 1] + w * (walker.feet[nxt, 1] - walker.feet[k, 1])
    h = walker.height[k] + w * (walker.height[nxt] - walker.height[k])
    return present, u, v, h


def _gait(present: np.ndarray, u: np.ndarray, v: np.ndarray, h: np.ndarray, fps: float):
    """Gait phase (one cycle per half body height walked, as the scripted scenes), stride
    amplitude from the speed, facing from the horizontal motion (kept while still)."""
    du = np.diff(u, prepend=u[:1])
    dv = np.diff(v, prepend=v[:1])
    step = np.hypot(du, dv)
    step[~present | ~np.r_[False, present[:-1]]] = 0.0
    hh = np.maximum(h, 1.0)
    phase = 2 * math.pi * np.cumsum(step / (0.5 * hh))
    swing = np.clip(step * fps / hh / FULL_STRIDE_HPS, 0.0, 1.0)
    facing = np.ones(len(u), int)
    last = 1
    for i in range(len(u)):
        if present[i] and abs(du[i]) > 1e-6 and step[i] > 0:
            last = 1 if du[i] > 0 else -1
        facing[i] = last
    # the first moving frame's direction also holds before it (people enter already walking)
    moving = np.flatnonzero(step > 0)
    if len(moving):
        facing[: moving[0]] = facing[moving[0]]
    return phase, swing, facing


def inpaint_people(image: np.ndarray, boxes: list[tuple[float, float, float, float]]) -> np.ndarray:
    """Fill each (x, y, w, h) box from its surroundings (Telea's method), a new image."""
    mask = np.zeros(image.shape[:2], np.uint8)
    height, width = mask.shape
    for x, y, w, h in boxes:
        x0, y0 = max(0, int(math.floor(x))), max(0, int(math.floor(y)))
        x1, y1 = min(width, int(math.ceil(x + w))), min(height, int(math.ceil(y + h)))
        if x0 < x1 and y0 < y1:
            mask[y0:y1, x0:x1] = 255
    if not mask.any():
        return image.copy()
    return cv2.inpaint(image, mask, 5, cv2.INPAINT_TELEA)


def reference_boxes(walkers: list[Walker], t_ref: float, *, max_gap_s: float) -> list[dict]:
    """Where the trajectories put someone at time ``t_ref`` (the background's own time): a box
    around each such person, generous (the labels are a sample every 0.4 s and a few px off)."""
    out = []
    for wk in walkers:
        present, u, v, h = frame_states(wk, np.array([t_ref]), max_gap_s=max_gap_s)
        if not present[0]:
            continue
        hh = float(h[0])
        out.append({"id": wk.id, "box": [round(float(u[0]) - 0.3 * hh, 1), round(float(v[0]) - 1.15 * hh, 1),
                                          round(0.6 * hh, 1), round(1.3 * hh, 1)]})
    return out


def build_path_scene(walkers: list[Walker], background: np.ndarray, *, fps: float, frames: int, seed: int,
                     members: set[int], max_gap_s: float, reference_time: float | None = None) -> PathScene:
    """Lay out the scene: output frame k (1-based) is at time (k - 1) / fps."""
    if frames < 1:
        raise InputError("--frames", f"must be >= 1, got {frames}")
    walkers = sorted(walkers, key=lambda w: w.id)
    inpainted = [] if reference_time is None else reference_boxes(walkers, reference_time, max_gap_s=max_gap_s)
    bg = inpaint_people(background, [tuple(b["box"]) for b in inpainted]) if inpainted else background.copy()
    # the walkway's own colour, so clothes contrast with it (random_style's wall/floor check)
    floor = tuple(int(c) for c in np.median(bg.reshape(-1, 3), axis=0))
    times = np.arange(frames) / fps
    n = len(walkers)
    present = np.zeros((n, frames), bool)
    u, v, h, phase, swing = (np.zeros((n, frames)) for _ in range(5))
    facing = np.ones((n, frames), int)
    styles, sizes = {}, {}
    for p, wk in enumerate(walkers):
        # one stream per person (seed, id): a person's looks do not depend on who else is in the file
        rng = np.random.default_rng([seed, wk.id & 0x7FFFFFFF])
        sizes[wk.id] = float(rng.uniform(*SIZE_RANGE))
        styles[wk.id] = random_style(rng, feet_y=0.0, wall=floor, floor=floor, height=1.0)
        pr, uu, vv, hh = frame_states(wk, times, max_gap_s=max_gap_s)
        hh = hh * sizes[wk.id]
        present[p], u[p], v[p], h[p] = pr, uu, vv, hh
        phase[p], swing[p], facing[p] = _gait(pr, uu, vv, hh, fps)
    noise_rng = np.random.default_rng([seed, 2])
    noise = np.empty((NOISE_BANK, *bg.shape), np.int16)
    for i in range(NOISE_BANK):
        noise[i] = np.rint(noise_rng.standard_normal(bg.shape, dtype=np.float32) * np.float32(NOISE_SIGMA))
    blurred = cv2.GaussianBlur(bg, (2 * _BLUR_RADIUS + 1, 2 * _BLUR_RADIUS + 1), BLUR_SIGMA,
                               borderType=cv2.BORDER_REFLECT_101)
    noisy = np.stack([cv2.add(blurred, noise[i], dtype=cv2.CV_8U) for i in range(NOISE_BANK)])
    roles = {wk.id: (MEMBER if wk.id in members else NON_MEMBER) for wk in walkers}
    return PathScene(bg, fps, frames, seed, [w.id for w in walkers], roles, styles, sizes, present, u, v, h,
                     phase, swing, facing, noise, noisy, inpainted)


def render_path_frame(scene: PathScene, k: int, *, sensor: bool = True) -> tuple[np.ndarray, list[dict]]:
    """Frame ``k`` (1-based): (image BGR uint8, gt rows as dicts keyed by GT_COLUMNS).

    With ``sensor`` the image is what blurring the whole composed frame and adding the noise
    frame would give, computed only around the figures: elsewhere it is the blurred, noisy
    background drawn once per noise frame."""
    i = k - 1
    comp = scene.background.copy()
    height, width = comp.shape[:2]
    owner = np.zeros((height, width), np.int16)
    here = np.flatnonzero(scene.present[:, i])
    order = sorted(here, key=lambda p: (scene.v[p, i], scene.ids[p]))
    drawn = []
    for slot, p in enumerate(order, 1):
        style = dataclasses.replace(scene.styles[scene.ids[p]], height=float(scene.h[p, i]))
        pose = Pose(x=float(scene.u[p, i]), y=float(scene.v[p, i]), phase=float(scene.phase[p, i]),
                    swing=float(scene.swing[p, i]), facing=int(scene.facing[p, i]))
        labels, x0, y0 = draw_labels(style, pose)
        ph, pw = labels.shape
        xa, ya, xb, yb = max(0, x0), max(0, y0), min(width, x0 + pw), min(height, y0 + ph)
        if xa >= xb or ya >= yb:
            continue
        sub = labels[ya - y0:yb - y0, xa - x0:xb - x0]
        mask = sub > 0
        comp[ya:yb, xa:xb][mask] = style.palette()[sub[mask]]
        owner[ya:yb, xa:xb][mask] = slot
        drawn.append((slot, p, labels, x0, y0, (xa, ya, xb, yb)))
    rows = []
    for slot, p, labels, x0, y0, (xa, ya, xb, yb) in sorted(drawn, key=lambda d: scene.ids[d[1]]):
        box = patch_box(labels, x0, y0, width=width, height=height)
        visible = int(np.count_nonzero(owner[ya:yb, xa:xb] == slot))
        if box is None or visible == 0:
            continue
        pid = scene.ids[p]
        rows.append({"frame": k, "id": pid, "x": box[0], "y": box[1], "w": box[2], "h": box[3],
                     "role": scene.roles[pid], "heading_dx": None, "heading_dy": None, "static": 0,
                     "visibility": visible / int(np.count_nonzero(labels))})
    if not sensor:
        return comp, rows
    # which noise frame: a fixed stride through the bank, so neighbours never repeat one
    j = (7 * i) % NOISE_BANK
    image = scene.noisy[j].copy()
    r = _BLUR_RADIUS
    for _, _, _, _, _, (xa, ya, xb, yb) in drawn:
        # blur a margin of r more pixels than is written back, so the written pixels see the
        # same neighbours as a whole-frame blur would
        bx0, by0 = max(0, xa - 2 * r), max(0, ya - 2 * r)
        bx1, by1 = min(width, xb + 2 * r), min(height, yb + 2 * r)
        blurred = cv2.GaussianBlur(comp[by0:by1, bx0:bx1], (2 * r + 1, 2 * r + 1), BLUR_SIGMA,
                                   borderType=cv2.BORDER_REFLECT_101)
        wx0, wy0 = max(0, xa - r), max(0, ya - r)
        wx1, wy1 = min(width, xb + r), min(height, yb + r)
        inner = blurred[wy0 - by0:wy1 - by0, wx0 - bx0:wx1 - bx0]
        image[wy0:wy1, wx0:wx1] = cv2.add(inner, scene.noise[j][wy0:wy1, wx0:wx1], dtype=cv2.CV_8U)
    return image, rows


def describe(scene: PathScene, source: dict) -> dict:
    """scene.json: the source files and their mapping to frames, per-person looks, inpainting."""
    people = []
    for p, pid in enumerate(scene.ids):
        shown = np.flatnonzero(scene.present[p])
        s = scene.styles[pid]
        people.append({"id": pid, "role": scene.roles[pid], "size_factor": round(scene.sizes[pid], 4),
                       "first_frame": int(shown[0]) + 1 if len(shown) else None,
                       "last_frame": int(shown[-1]) + 1 if len(shown) else None,
                       "clothes_bgr": {"shirt": list(s.shirt), "trousers": list(s.trousers), "skin": list(s.skin)}})
    return {"kind": "trajectories", "seed": scene.seed, "fps": scene.fps, "frames": scene.frames,
            "width": int(scene.background.shape[1]), "height": int(scene.background.shape[0]),
            "source": source, "noise_sigma": NOISE_SIGMA, "blur_sigma": BLUR_SIGMA,
            "inpainted": scene.inpainted,
            "people": [q for q in people if q["first_frame"] is not None]}


def write_path_video(scene: PathScene, out_dir: Path, *, source: dict, groups_text: str | None) -> Path:
    """``video.mp4`` (mp4v), ``gt.csv``, ``groups.txt`` (when given) and ``scene.json`` into ``out_dir``;
    each file whole or absent (written under a temporary name, then renamed)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    height, width = scene.background.shape[:2]
    partial, video = write_video_and_gt(out_dir, scene.frames, scene.fps, (width, height),
                                        lambda k: render_path_frame(scene, k))
    if groups_text is not None:
        _write_atomic(out_dir / "groups.txt", groups_text)
    _write_atomic(out_dir / "scene.json", json.dumps(describe(scene, source), indent=2) + "\n")
    os.replace(partial, video)
    return out_dir

