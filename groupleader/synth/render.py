"""Render a scenario to frames with exact ground truth, and write ``video.mp4``, ``gt.csv`` and
``scene.json``.

``gt.csv`` is the native ground-truth format of :mod:`groupleader.evaluation.gt`:
``frame,id,x,y,w,h,role,heading_dx,heading_dy,static,visibility`` for every frame (1-based).
Boxes are tight around the figure's own pixels (amodal: a part hidden behind an exhibit or
another person still counts; the part outside the frame does not), clipped to the image. A row
exists while some pixel of the person is visible. ``heading_dx, heading_dy`` are the leader's
true scene velocity in px/frame (position(k) - position(k-1); 0 on frame 1), blank for others.
``static`` is 1 for a picture of a person (poster), whose right answer is ``non-member``;
``visibility`` is the share of the figure's pixels that are visible (occlusion and frame edge).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.errors import InputError, ProcessingError
from groupleader.core.params import to_dict
from groupleader.core.types import LEADER
from groupleader.synth.camera import CAMERAS, MARGIN, camera_path
from groupleader.synth.figure import Pose, draw_labels, paste, patch_box
from groupleader.synth.params import SynthParams
from groupleader.synth.room import Room, add_noise, extend_background, make_room, shake_offsets, shift_image
from groupleader.synth.scenarios import (
    DEFAULT_FRAMES,
    POSTER_BOARDS,
    SCENARIOS,
    Script,
    Track,
    actor_track,
    build_script,
)

GT_COLUMNS = ("frame", "id", "x", "y", "w", "h", "role", "heading_dx", "heading_dy", "static", "visibility")


@dataclass(frozen=True)
class Scene:
    """Everything needed to draw any frame of a scenario: room, script and per-actor tracks."""

    name: str
    seed: int
    frames: int
    params: SynthParams
    room: Room
    script: Script
    tracks: tuple[Track, ...]
    shake: np.ndarray  # (frames, 2) int camera offsets
    camera: str = "still"  # a robot's camera motion (groupleader.synth.camera)
    path: np.ndarray | None = None  # (frames, 3) per-frame (s, tx, ty) of a moving camera
    canvas: np.ndarray | None = None  # the background with a margin all round, for a moving camera


def build_scene(name: str, *, seed: int = 0, frames: int | None = None, params: SynthParams = SynthParams(),
                camera: str = "still") -> Scene:
    """Lay out scenario ``name``: the room and script from ``default_rng(seed)``.

    ``frames`` (default: the scenario's length) only truncates or extends the same script, so a
    shorter render is a prefix of a longer one. ``camera``: ``still`` (the paper's fixed camera),
    ``pan`` or ``walk`` (a robot turning or driving; :mod:`groupleader.synth.camera`), the same
    room and script filmed from a moving camera.
    """
    if camera not in CAMERAS:
        raise InputError(name, f"unknown camera {camera!r}; choose one of {', '.join(CAMERAS)}")
    if name not in SCENARIOS:
        raise InputError(name, f"unknown scenario; choose one of {', '.join(SCENARIOS)}")
    if seed < 0:
        raise InputError(name, f"seed must be >= 0, got {seed}")
    n = DEFAULT_FRAMES[name] if frames is None else int(frames)
    if n < 1:
        raise InputError(name, f"frames must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    room = make_room(rng, width=params.width, height=params.height, poster=POSTER_BOARDS.get(name))
    script = build_script(name, rng, wall=room.wall, floor=room.floor, width=params.width, height=params.height)
    tracks = tuple(actor_track(a, n) for a in script.actors)
    # shake from its own stream so turning it on does not change the layout
    shake = shake_offsets(np.random.default_rng([seed, 1]), n, amplitude=params.shake_px)
    if camera == "still":
        return Scene(name, seed, n, params, room, script, tracks, shake)
    # the camera's path and the margin's paintings from streams of their own: the layout stays
    path = camera_path(camera, n, np.random.default_rng([seed, 3, CAMERAS.index(camera)]),
                       width=params.width, height=params.height)
    canvas = extend_background(room, np.random.default_rng([seed, 4]), margin=MARGIN)
    return Scene(name, seed, n, params, room, script, tracks, shake, camera, path, canvas)


def render_frame(
    scene: Scene, k: int, *, plain: bool = False, sensor: bool = True
) -> tuple[np.ndarray, list[dict], np.ndarray]:
    """Draw frame ``k`` (1-based).

    Returns (image (H, W, 3) uint8 BGR, GT rows as dicts keyed by :data:`GT_COLUMNS`, owner
    (H, W) int32: actor id per pixel, -1-i for prop i, 0 background). ``plain`` draws on a flat
    wall-coloured background; ``sensor=False`` skips lens blur and sensor noise (both for
    tests: then every non-background pixel belongs to a figure or prop). A moving camera
    (``scene.camera``) films the still camera's frame drawn on a larger canvas, through
    :func:`groupleader.synth.camera.camera_path`'s transform of frame ``k``.
    """
    if not 1 <= k <= scene.frames:
        raise ValueError(f"frame {k} outside 1..{scene.frames}")
    p = scene.params
    dx, dy = (int(v) for v in scene.shake[k - 1])
    moving = scene.camera != "still"
    m = MARGIN if moving else 0
    if plain:
        image = np.empty((p.height + 2 * m, p.width + 2 * m, 3), np.uint8)
        image[:] = scene.room.wall
    elif moving:
        image = shift_image(scene.canvas, dx, dy).copy()
    else:
        image = shift_image(scene.room.background, dx, dy).copy()
    figures, owner = _compose(scene, k, image, dx + m, dy + m)
    if moving:
        image, owner, rows = _film(scene, k, image, owner, figures)
    else:
        rows = []
        for actor, tr in zip(scene.script.actors, scene.tracks):
            labels, x0, y0 = figures[actor.id]
            box = patch_box(labels, x0, y0, width=p.width, height=p.height)
            visible = int(np.count_nonzero(owner == actor.id))
            if box is None or visible == 0:
                continue
            total = int(np.count_nonzero(labels))
            rows.append(_gt_row(k, actor, tr, box, visible / total, 1.0))
    if sensor:
        if p.blur_sigma > 0:
            image = cv2.GaussianBlur(image, (0, 0), p.blur_sigma)
        image = add_noise(image, np.random.default_rng([scene.seed, 2, k]), sigma=p.noise_sigma)
    return image, rows, owner


def _compose(scene: Scene, k: int, image: np.ndarray, ox: int, oy: int) -> tuple[dict, np.ndarray]:
    """Paste the people and props of frame ``k`` on ``image`` in depth order, at the still
    camera's positions moved by (ox, oy); returns each actor's (labels, x0, y0) and the owner map."""
    owner = np.zeros(image.shape[:2], np.int32)
    items = []  # (depth, order, kind, payload); the wall poster is drawn first, props by depth
    figures = {}
    for actor, tr in zip(scene.script.actors, scene.tracks):
        i = k - 1
        pose = Pose(
            x=tr.xy[i, 0] + ox,
            y=tr.xy[i, 1] + oy,
            phase=float(tr.phase[i]),
            swing=float(tr.swing[i]),
            facing=int(tr.facing[i]),
            gesture=float(tr.gesture[i]),
            wave=float(tr.wave[i]),
        )
        labels, x0, y0 = draw_labels(actor.style, pose)
        figures[actor.id] = (labels, x0, y0)
        depth = -np.inf if actor.static else float(tr.xy[i, 1])
        items.append((depth, 1, actor.id, ("actor", actor)))
    for j, prop in enumerate(scene.script.props):
        items.append((prop.depth, 0, j, ("prop", prop)))
    for _, _, _, (kind, obj) in sorted(items, key=lambda t: t[:3]):
        if kind == "actor":
            labels, x0, y0 = figures[obj.id]
            paste(image, owner, labels, x0, y0, obj.style.palette(), obj.id)
        else:
            j = scene.script.props.index(obj)
            _paste_prop(image, owner, obj, ox, oy, -1 - j)
    return figures, owner


def _gt_row(k: int, actor, tr: Track, box, visibility: float, scale: float) -> dict:
    lead = actor.role == LEADER
    return {
        "frame": k,
        "id": actor.id,
        "x": box[0],
        "y": box[1],
        "w": box[2],
        "h": box[3],
        "role": actor.role,
        # the leader's own motion in the scene, at this frame's image scale: no camera motion in it
        "heading_dx": float(tr.velocity[k - 1, 0]) * scale if lead else None,
        "heading_dy": float(tr.velocity[k - 1, 1]) * scale if lead else None,
        "static": int(actor.static),
        "visibility": visibility,
    }


def _film(scene: Scene, k: int, canvas: np.ndarray, owner: np.ndarray, figures: dict):
    """The moving camera's view of a drawn canvas: the image, owner map and GT rows of frame k.

    Boxes are the canvas boxes through the frame's transform (pixel edges mapped, then the
    pixels whose centres fall inside), clipped to the image; visibility is the share of the
    figure's pixels seen, as for the still camera.
    """
    p = scene.params
    s, tx, ty = (float(v) for v in scene.path[k - 1])
    affine = np.array([[s, 0.0, tx - s * MARGIN], [0.0, s, ty - s * MARGIN]])
    size = (p.width, p.height)
    image = cv2.warpAffine(canvas, affine, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    seen = cv2.warpAffine(owner, affine, size, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    big_h, big_w = canvas.shape[:2]
    rows = []
    for actor, tr in zip(scene.script.actors, scene.tracks):
        labels, x0, y0 = figures[actor.id]
        box = patch_box(labels, x0, y0, width=big_w, height=big_h)
        visible = int(np.count_nonzero(seen == actor.id))
        if box is None or visible == 0:
            continue
        bx, by, bw, bh = box
        xa = max(0, math.ceil(s * (bx - 0.5) + affine[0, 2]))
        ya = max(0, math.ceil(s * (by - 0.5) + affine[1, 2]))
        xb = min(p.width - 1, math.floor(s * (bx + bw - 0.5) + affine[0, 2]))
        yb = min(p.height - 1, math.floor(s * (by + bh - 0.5) + affine[1, 2]))
        if xb < xa or yb < ya:
            continue
        total = int(np.count_nonzero(labels)) * s * s
        rows.append(_gt_row(k, actor, tr, (xa, ya, xb - xa + 1, yb - ya + 1), min(1.0, visible / total), s))
    return image, seen, rows


def _paste_prop(image: np.ndarray, owner: np.ndarray, prop, dx: int, dy: int, owner_id: int) -> None:
    height, width = image.shape[:2]
    x0, y0 = prop.x + dx, prop.y + dy
    ph, pw = prop.mask.shape
    xa, ya, xb, yb = max(0, x0), max(0, y0), min(width, x0 + pw), min(height, y0 + ph)
    if xa >= xb or ya >= yb:
        return
    m = prop.mask[ya - y0 : yb - y0, xa - x0 : xb - x0]
    image[ya:yb, xa:xb][m] = prop.image[ya - y0 : yb - y0, xa - x0 : xb - x0][m]
    owner[ya:yb, xa:xb][m] = owner_id


def iter_scenario_frames(
    name: str, *, seed: int = 0, frames: int | None = None, params: SynthParams = SynthParams(),
    camera: str = "still",
) -> Iterator[tuple[int, np.ndarray, list[dict]]]:
    """Yield (frame index from 1, image (H, W, 3) uint8 BGR, GT rows) without writing a video."""
    scene = build_scene(name, seed=seed, frames=frames, params=params, camera=camera)
    for k in range(1, scene.frames + 1):
        image, rows, _ = render_frame(scene, k)
        yield k, image, rows


def format_gt_row(row: dict) -> str:
    """One ``gt.csv`` line (no newline); fixed decimals so files are byte-identical."""
    head = "" if row["heading_dx"] is None else f"{row['heading_dx']:.4f}"
    headv = "" if row["heading_dy"] is None else f"{row['heading_dy']:.4f}"
    return (
        f"{row['frame']},{row['id']},{row['x']},{row['y']},{row['w']},{row['h']},{row['role']},"
        f"{head},{headv},{row['static']},{row['visibility']:.3f}"
    )


def scene_description(scene: Scene) -> dict:
    """The ``scene.json`` content: scenario, seed, params, and the script in frames."""
    actors, events = [], []
    for actor, tr in zip(scene.script.actors, scene.tracks):
        moving = np.flatnonzero(np.hypot(tr.velocity[:, 0], tr.velocity[:, 1]) > 0) + 1
        gesturing = np.flatnonzero(tr.gesture > 0) + 1
        s = actor.style
        actors.append(
            {
                "id": actor.id,
                "name": actor.name,
                "role": actor.role,
                "static": actor.static,
                "start_xy": [round(actor.x, 3), round(actor.y, 3)],
                "height_px": round(s.height, 3),
                "clothes_bgr": {"shirt": list(s.shirt), "trousers": list(s.trousers), "skin": list(s.skin)},
                "moves": [{"start": m.start, "stop": m.stop, "vx": m.vx, "vy": m.vy} for m in actor.moves],
                "gestures": [{"start": g.start, "stop": g.stop} for g in actor.gestures],
                "starts_moving": int(moving[0]) if len(moving) else None,
                "starts_gesturing": int(gesturing[0]) if len(gesturing) else None,
            }
        )
        for m in actor.moves:
            events.append({"frame": m.start, "id": actor.id, "event": f"walk {m.vx:+.1f},{m.vy:+.1f} px/frame"})
        for g in actor.gestures:
            events.append({"frame": g.start, "id": actor.id, "event": f"gesture until frame {g.stop}"})
    events.sort(key=lambda e: (e["frame"], e["id"]))
    props = [
        {"kind": "display-case", "x": int(p.x), "y": int(p.y), "w": int(p.mask.shape[1]), "h": int(p.mask.shape[0])}
        for p in scene.script.props
    ]
    out = {
        "scenario": scene.name,
        "description": SCENARIOS[scene.name],
        "seed": scene.seed,
        "frames": scene.frames,
        "params": to_dict(scene.params),
        "roles": {str(a.id): a.role for a in scene.script.actors},
        "static_ids": [a.id for a in scene.script.actors if a.static],
        "actors": actors,
        "props": props,
        "events": [e for e in events if e["frame"] <= scene.frames],
    }
    if scene.camera != "still":  # a still scene's description stays as it always was
        out["camera"] = {"kind": scene.camera, "table": "camera.csv",
                         "model": "image = s * still_image + (tx, ty); s about the image centre"}
    return out


CAMERA_COLUMNS = ("frame", "s", "tx", "ty")


def camera_table(scene: Scene) -> str:
    """``camera.csv``: the true per-frame transform from the still camera's image to this one."""
    lines = [",".join(CAMERA_COLUMNS)]
    for k, (s, tx, ty) in enumerate(scene.path, start=1):
        lines.append(f"{k},{s:.6f},{tx:.4f},{ty:.4f}")
    return "\n".join(lines) + "\n"


def render_scenario(
    name: str,
    out_dir: Path,
    *,
    seed: int = 0,
    frames: int | None = None,
    params: SynthParams = SynthParams(),
    camera: str = "still",
) -> Path:
    """Render scenario ``name`` into ``out_dir``: ``video.mp4`` (mp4v), ``gt.csv``, ``scene.json``,
    and for a moving ``camera`` its true path, ``camera.csv``.

    Returns ``out_dir``. The same name, seed, frames and camera give byte-identical ``gt.csv`` and
    ``scene.json`` and identical frames.
    """
    scene = build_scene(name, seed=seed, frames=frames, params=params, camera=camera)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    partial_video, video = write_video_and_gt(out_dir, scene.frames, params.fps, (params.width, params.height),
                                              lambda k: render_frame(scene, k)[:2])
    _write_atomic(out_dir / "scene.json", json.dumps(scene_description(scene), indent=2) + "\n")
    if scene.camera != "still":
        _write_atomic(out_dir / "camera.csv", camera_table(scene))
    os.replace(partial_video, video)
    return out_dir


def write_video_and_gt(out_dir: Path, frames: int, fps: float, size: tuple[int, int],
                       frame: Callable[[int], tuple[np.ndarray, list]]) -> tuple[Path, Path]:
    """Frames 1..``frames`` of ``frame(k) -> (image, gt rows)`` into ``out_dir``: ``gt.csv`` (whole)
    and the video under ``video.partial.mp4`` (mp4v, ``size`` = (width, height)).

    Returns (partial, final) video paths: the caller renames partial to final once its other
    files are written, so a folder with ``video.mp4`` is whole."""
    video = out_dir / "video.mp4"
    partial_video = out_dir / "video.partial.mp4"  # the suffix tells OpenCV which container to write
    writer = cv2.VideoWriter(str(partial_video), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if not writer.isOpened():
        raise ProcessingError(f"{video}: OpenCV could not open an mp4v video writer")
    lines = [",".join(GT_COLUMNS)]
    try:
        for k in range(1, frames + 1):
            image, rows = frame(k)
            writer.write(image)
            lines.extend(format_gt_row(r) for r in rows)
            if not rows:
                # a row with only the frame number marks a labelled frame with nobody visible
                lines.append(f"{k}" + "," * (len(GT_COLUMNS) - 1))
    finally:
        writer.release()
    # Each file is whole or absent: written under a temporary name, then renamed.
    _write_atomic(out_dir / "gt.csv", "\n".join(lines) + "\n")
    return partial_video, video


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    os.replace(tmp, path)
