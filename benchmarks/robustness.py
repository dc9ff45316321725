"""Perturbation suite: do the roles survive a copy of the footage that changes nobody's role?

From each real sequence of a manifest (default ``datasets/real.toml``) copies are made whose
ground truth is transformed the same way as the pixels, then every copy is analysed with each
role logic (``paper``, ``exponential``, ``ours``), with HOG on every frame and with ``--fast``,
and scored with the project's own evaluation (Table 2's accuracy per sequence and its general
average = mean of the sequences' accuracies). The copies (:data:`COPIES`):

- ``original``: the sequence as the manifest gives it (the baseline of every delta);
- ``mirror``: left-right mirror; ``mirror-0.9x``: mirrored, then resized by 0.9;
- ``mp4v``: re-encoded as MPEG-4 Part 2 with OpenCV's ``mp4v`` writer. OpenCV's FFmpeg writer
  has no bitrate or quality control for ``mp4v`` (``VIDEOWRITER_PROP_QUALITY`` is refused and
  ``OPENCV_FFMPEG_WRITER_OPTIONS`` bitrates leave the file byte-identical), so the second lossy
  copy is ``jpeg30``: every frame re-saved as JPEG at quality 30;
- ``resize-0.9x`` / ``resize-1.1x``: both sides scaled (``cv2.INTER_AREA`` down,
  ``cv2.INTER_LINEAR`` up), boxes scaled by the exact size ratio;
- ``gamma-0.7`` / ``gamma-1.4``: ``out = 255 (in / 255) ** gamma``;
- ``noise-4``: additive Gaussian noise, sigma 4 grey levels, seeded per frame
  (``numpy.random.default_rng([seed, frame])``), rounded and clipped;
- ``crop-left-10``: the left 10 % of the width cut off; boxes shifted, clipped at the new left
  edge, and dropped when less than half of their width is left (:func:`crop_boxes`);
- ``half-rate``: every second frame (1, 3, 5, ...) declared at half the frame rate; ground truth
  frames renumbered (old ``1 + 2 (k - 1)`` -> new ``k``), the sampling rate halved when even, else
  kept (so the sample frames are always a subset of the original's sample times);
- ``fps-0.7x`` / ``fps-1.4x``: the very same frames (symbolic links) declared at 0.7x / 1.4x the
  frame rate, as ``analyze --fps`` would (through the copy's ``seqinfo.ini``).

A second report split, ``--split fresh`` (:data:`FRESH_COPIES`, never run by default), was made
after a day of changes had been steered by the copies above, and models what users change:

- ``resize-0.75x`` / ``resize-1.25x``: another camera or resolution (as the resize copies);
- ``blur-1.5``: focus, a Gaussian blur of sigma 1.5 pixels (``cv2.GaussianBlur``, after a resize);
- ``contrast-0.7`` / ``bright+25``: exposure, ``out = 127.5 + c (in - 127.5) + b`` rounded and
  clipped, with c = 0.7 (b = 0) and b = +25 grey levels (c = 1) (:func:`linear_lut`);
- ``crop-right-top-10``: framing, the right 10 % of the width and the top 10 % of the height cut
  off, boxes clipped at both new edges as ``crop-left-10`` does (:func:`crop_sides`);
- ``mirror-1.1x``: a mirrored camera at another size (mirrored, then resized by 1.1);
- ``drop-5th``: a milder frame-rate change, every fifth frame (5, 10, ...) removed and the rate
  declared 0.8x; ground truth and role labels renumbered (old ``f`` -> ``f - floor(f / 5)``), the
  sampling rate scaled by 0.8 (10 -> 8, 5 -> 4) so about as many frames are scored.

Its tables add a row counting the copies within 3 points of the original (``--within``).
``benchmarks/copy_look.py`` draws one frame of a copy with its ground truth beside the original's.

Copies are written under ``--cache`` (default ``/tmp/robust``), never into the repository, as
lossless PNG folders (``img1/000001.png``) with a MOT ``seqinfo.ini`` stating the frame rate,
except the encoding copies (``video.mp4`` beside ``seqinfo.ini``, ``img1/*.jpg``). Each copy gets
a manifest ``CACHE/copies/<copy>/manifest.toml`` (ground truth and role labels beside it), so
``groupleader evaluate --manifest CACHE/copies/<copy>/manifest.toml`` scores it as well.

HOG dominates the cost and does not depend on the role logic: the detector is swapped for
``benchmarks.stability.CachedPeopleDetector`` (looked up by the SHA-1 of a frame's pixels), one
cache per (sequence, pixel family, HOG parameters) under ``CACHE/hog``; the copies that show
the original's pixels (original, half-rate, fps-*) share one cache, seeded from
``/tmp/stable/hog`` when that has the same HOG parameters. ``--fast`` detects on a subset of the
every-frame frames, so run it first; the every-frame run reuses its cache. The leader tracker is
off (``pipeline.track_leader=false``, as in stability.py: it runs after the role logic and cannot
change a role).

Usage::

    PYTHONPATH=. nice python benchmarks/robustness.py --speeds fast --jobs 2 --json /tmp/robust/fast.json
    PYTHONPATH=. python benchmarks/robustness.py --copies original mirror --sequences tud-campus --modes ours
    PYTHONPATH=. nice python benchmarks/robustness.py --split fresh --speeds fast all --jobs 1 --cache /tmp/me/cache --json /tmp/me/fresh.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MODES = ("ours", "paper", "exponential")
SPEEDS = ("fast", "all")
DEFAULT_CACHE = Path("/tmp/robust")
STABLE_HOG = Path("/tmp/stable/hog")
#: Frame rate the pipeline assumes for a folder that states none (groupleader.io.sources).
ASSUMED_FPS = 25.0
NOISE_SEED = 28


@dataclass(frozen=True)
class Copy:
    """One perturbation. ``mirror``/``scale``/``gamma``/``noise``/``crop_left`` act on pixels (in
    that order); ``step``: keep every step-th frame; ``fps_factor``: declared rate x this;
    ``encode``: "png" (lossless), "mp4v" (a video file) or "jpeg30"; ``family``: the copies with
    the very same pixels share one HOG cache. The fresh split's fields (:data:`FRESH_COPIES`):
    ``blur`` (Gaussian sigma, after the resize), ``contrast`` / ``brightness`` (a linear map about
    mid-grey, after the gamma), ``crop_right`` / ``crop_top`` (beside ``crop_left``), ``drop``:
    every drop-th frame removed (frames 5, 10, ... for 5)."""

    name: str
    mirror: bool = False
    scale: float = 1.0
    gamma: float = 1.0
    noise: float = 0.0
    crop_left: float = 0.0
    step: int = 1
    fps_factor: float = 1.0
    encode: str = "png"
    link: bool = False
    blur: float = 0.0
    contrast: float = 1.0
    brightness: float = 0.0
    crop_right: float = 0.0
    crop_top: float = 0.0
    drop: int = 0

    def __post_init__(self) -> None:
        if self.step > 1 and self.drop:
            raise ValueError("a copy keeps every step-th frame or drops every drop-th, not both")

    @property
    def resampled(self) -> bool:
        """Frames are removed (every step-th kept, or every drop-th dropped): numbers change."""
        return self.step > 1 or self.drop > 0

    @property
    def family(self) -> str:
        same = self.name == "original" or self.link or self.resampled
        return "original" if same else self.name

    @property
    def cropped(self) -> bool:
        return bool(self.crop_left or self.crop_right or self.crop_top)


COPIES = (
    Copy("original", link=True),
    Copy("mirror", mirror=True),
    Copy("mp4v", encode="mp4v"),
    Copy("jpeg30", encode="jpeg30"),
    Copy("resize-0.9x", scale=0.9),
    Copy("resize-1.1x", scale=1.1),
    Copy("gamma-0.7", gamma=0.7),
    Copy("gamma-1.4", gamma=1.4),
    Copy("noise-4", noise=4.0),
    Copy("crop-left-10", crop_left=0.10),
    Copy("half-rate", step=2, fps_factor=0.5),
    Copy("fps-0.7x", link=True, fps_factor=0.7),
    Copy("fps-1.4x", link=True, fps_factor=1.4),
    Copy("mirror-0.9x", mirror=True, scale=0.9),
)
#: A second report split (``--split fresh``), made after a day of changes steered by the suite's
#: copies, modelling what users change: another camera or resolution, focus, exposure, framing,
#: a mirrored camera at another size, a milder frame-rate change. Not run by default; none of
#: its failures may steer a choice (its "before" is docs/notebook/2026-12-24-fresh-report-split.md).
FRESH_COPIES = (
    Copy("resize-0.75x", scale=0.75),
    Copy("resize-1.25x", scale=1.25),
    Copy("blur-1.5", blur=1.5),
    Copy("contrast-0.7", contrast=0.7),
    Copy("bright+25", brightness=25.0),
    Copy("crop-right-top-10", crop_right=0.10, crop_top=0.10),
    Copy("mirror-1.1x", mirror=True, scale=1.1),
    Copy("drop-5th", drop=5, fps_factor=0.8),
)
SPLITS = {"suite": COPIES, "fresh": (COPIES[0],) + FRESH_COPIES}
ALL_COPIES = COPIES + FRESH_COPIES
BY_NAME = {c.name: c for c in ALL_COPIES}


# --- pure transforms of boxes and frame numbers (tests/test_robustness.py) ------------------


def mirror_boxes(xywh: np.ndarray, width: int) -> np.ndarray:
    """Left-right mirror of ``x, y, w, h`` boxes in an image ``width`` pixels wide. Pixel ``i``
    covers ``[i, i + 1)`` and goes to ``width - 1 - i``, so the box ``[x, x + w)`` goes to
    ``[width - x - w, width - x)``; mirroring twice gives the box back."""
    out = np.array(xywh, dtype=float).reshape(-1, 4).copy()
    out[:, 0] = width - out[:, 0] - out[:, 2]
    return out


def scaled_size(width: int, height: int, scale: float) -> tuple[int, int]:
    """The image size after a resize by ``scale`` (rounded to whole pixels, at least 1)."""
    return max(1, int(round(width * scale))), max(1, int(round(height * scale)))


def resize_boxes(xywh: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """Boxes of an image resized by ``sx`` across and ``sy`` down (the exact size ratios: an edge
    at ``x`` goes to ``x * sx``)."""
    out = np.array(xywh, dtype=float).reshape(-1, 4).copy()
    out[:, [0, 2]] *= sx
    out[:, [1, 3]] *= sy
    return out


def crop_boxes(xywh: np.ndarray, cut: int, *, min_visible: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Boxes after the left ``cut`` pixel columns are removed: ``(boxes, kept)``.

    Every box moves left by ``cut``; a box reaching past the new left edge is clipped there and
    dropped when less than ``min_visible`` of its width is left (a person more out of the picture
    than in it is not expected to be found). Only the new edge clips: a box already past the other
    edges of the original stays as the original's ground truth had it. ``kept``: boolean mask over
    the input rows."""
    return crop_sides(xywh, 0, 0, left=cut, min_visible=min_visible)


def crop_sides(xywh: np.ndarray, width: int, height: int, *, left: int = 0, right: int = 0, top: int = 0,
               bottom: int = 0, min_visible: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Boxes of a ``width`` x ``height`` image after ``left`` / ``right`` / ``top`` / ``bottom``
    pixel rows or columns are cut off: ``(boxes, kept)``, as :func:`crop_boxes` for each side.

    Boxes move by ``(-left, -top)``; only a side that is cut clips (a box already past an uncut
    edge stays as the original's ground truth had it), and a box is dropped when less than
    ``min_visible`` of its width or of its height is left."""
    box = np.array(xywh, dtype=float).reshape(-1, 4).copy()
    box[:, 0] -= left
    box[:, 1] -= top
    lo, hi = box[:, :2].copy(), box[:, :2] + box[:, 2:]
    for axis, (cut_lo, cut_hi, edge) in enumerate(((left, right, width - left - right),
                                                   (top, bottom, height - top - bottom))):
        if cut_lo:
            lo[:, axis] = np.maximum(lo[:, axis], 0.0)
        if cut_hi:
            hi[:, axis] = np.minimum(hi[:, axis], edge)
    visible = hi - lo
    kept = np.all(visible >= min_visible * box[:, 2:], axis=1)
    out = box[kept]
    out[:, :2] = lo[kept]
    out[:, 2:] = visible[kept]
    return out, kept


def kept_frames(frames: np.ndarray, step: int) -> np.ndarray:
    """Mask of the frames kept when every ``step``-th frame is kept, starting with frame 1."""
    frames = np.asarray(frames, dtype=int)
    return (frames - 1) % step == 0


def renumber_frames(frames: np.ndarray, step: int) -> np.ndarray:
    """New numbers of kept frames: old ``1 + step (k - 1)`` becomes ``k``."""
    frames = np.asarray(frames, dtype=int)
    return (frames - 1) // step + 1


def renumber_range(first: int | None, last: int | None, step: int) -> tuple[int | None, int | None]:
    """An inclusive frame range ``first..last`` (None: open) in new numbers: the kept frames in it.
    Kept old frame ``1 + step (k - 1)`` >= first  <=>  k >= ceil((first - 1) / step) + 1."""
    lo = None if first is None else -(-(first - 1) // step) + 1
    hi = None if last is None else (last - 1) // step + 1
    return lo, hi


def dropped_kept(frames: np.ndarray, drop: int) -> np.ndarray:
    """Mask of the frames kept when every ``drop``-th frame (drop, 2 drop, ...) is removed."""
    return np.asarray(frames, dtype=int) % drop != 0


def dropped_renumber(frames: np.ndarray, drop: int) -> np.ndarray:
    """New numbers of kept frames when every ``drop``-th is removed: old ``f`` becomes
    ``f - floor(f / drop)`` (the removed frames before it no longer count)."""
    frames = np.asarray(frames, dtype=int)
    return frames - frames // drop


def dropped_range(first: int | None, last: int | None, drop: int) -> tuple[int | None, int | None]:
    """An inclusive range ``first..last`` (None: open) in new numbers when every ``drop``-th frame
    is removed: the kept frames in it (a removed end moves inwards by one)."""
    lo = None if first is None else int(dropped_renumber(first + (first % drop == 0), drop))
    hi = None if last is None else int(dropped_renumber(last - (last % drop == 0), drop))
    return lo, hi


def frame_map(frames: np.ndarray, copy: Copy) -> tuple[np.ndarray, np.ndarray]:
    """``(kept, new)``: which of ``frames`` the copy keeps and their new numbers (for all rows)."""
    frames = np.asarray(frames, dtype=int)
    if copy.drop:
        return dropped_kept(frames, copy.drop), dropped_renumber(frames, copy.drop)
    return kept_frames(frames, copy.step), renumber_frames(frames, copy.step)


def copy_range(first: int | None, last: int | None, copy: Copy) -> tuple[int | None, int | None]:
    """An inclusive frame range in the copy's numbers (:func:`dropped_range` or :func:`renumber_range`)."""
    if copy.drop:
        return dropped_range(first, last, copy.drop)
    return renumber_range(first, last, copy.step)


def dropped_sampling_rate(rate: int, drop: int) -> int:
    """Sampling rate of a copy with every ``drop``-th frame removed: ``rate (drop - 1) / drop``
    rounded (at least 1), so about as many frames are scored as on the original."""
    return max(1, int(round(rate * (drop - 1) / drop)))


def copy_sampling_rate(rate: int, step: int) -> int:
    """Sampling rate of a copy keeping every ``step``-th frame: ``rate / step`` when that is whole
    (the same sample times), else ``rate`` (every step-th of the original's sample times)."""
    return rate // step if rate % step == 0 else rate


def copy_rate(rate: int, copy: Copy) -> int:
    """The copy's sampling rate (:func:`dropped_sampling_rate` or :func:`copy_sampling_rate`)."""
    return dropped_sampling_rate(rate, copy.drop) if copy.drop else copy_sampling_rate(rate, copy.step)


def gamma_lut(gamma: float) -> np.ndarray:
    x = np.arange(256, dtype=float) / 255.0
    return np.clip(np.round(255.0 * x ** gamma), 0, 255).astype(np.uint8)


def linear_lut(contrast: float, brightness: float) -> np.ndarray:
    """``out = 127.5 + contrast (in - 127.5) + brightness``, rounded and clipped (a contrast about
    mid-grey and an exposure offset)."""
    x = np.arange(256, dtype=float)
    return np.clip(np.round(127.5 + contrast * (x - 127.5) + brightness), 0, 255).astype(np.uint8)


def crop_pixels(width: int, height: int, copy: Copy) -> tuple[int, int, int]:
    """The ``(left, right, top)`` pixels a copy cuts from a ``width`` x ``height`` image."""
    return (int(round(width * copy.crop_left)), int(round(width * copy.crop_right)),
            int(round(height * copy.crop_top)))


def transform_image(image: np.ndarray, copy: Copy, frame: int) -> np.ndarray:
    import cv2

    out = image
    if copy.mirror:
        out = out[:, ::-1]
    if copy.scale != 1.0:
        h, w = out.shape[:2]
        size = scaled_size(w, h, copy.scale)
        out = cv2.resize(out, size, interpolation=cv2.INTER_AREA if copy.scale < 1 else cv2.INTER_LINEAR)
    if copy.blur:
        out = cv2.GaussianBlur(np.ascontiguousarray(out), (0, 0), copy.blur)
    if copy.gamma != 1.0:
        out = cv2.LUT(np.ascontiguousarray(out), gamma_lut(copy.gamma))
    if copy.contrast != 1.0 or copy.brightness:
        out = cv2.LUT(np.ascontiguousarray(out), linear_lut(copy.contrast, copy.brightness))
    if copy.noise:
        rng = np.random.default_rng([NOISE_SEED, frame])
        out = np.clip(np.round(out + rng.normal(0.0, copy.noise, out.shape)), 0, 255).astype(np.uint8)
    if copy.cropped:
        left, right, top = crop_pixels(out.shape[1], out.shape[0], copy)
        out = out[top:, left:out.shape[1] - right]
    return np.ascontiguousarray(out)


def transform_gt_rows(rows: np.ndarray, copy: Copy, width: int, height: int, end: int | None) -> np.ndarray:
    """MOT gt rows (frame, id, x, y, w, h, ...) of the copy: boxes as the pixels, frames
    renumbered, rows past ``end`` dropped (the copy has no image there)."""
    rows = np.array(rows, dtype=float)
    if end is not None:
        rows = rows[rows[:, 0] <= end]
    box = rows[:, 2:6]
    if copy.mirror:
        box = mirror_boxes(box, width)
    w, h = width, height
    if copy.scale != 1.0:
        nw, nh = scaled_size(width, height, copy.scale)
        box = resize_boxes(box, nw / w, nh / h)
        w, h = nw, nh
    if copy.cropped:
        left, right, top = crop_pixels(w, h, copy)
        box, kept = crop_sides(box, w, h, left=left, right=right, top=top)
        rows = rows[kept]
    rows = rows.copy()
    rows[:, 2:6] = box
    if copy.resampled:
        kept, new = frame_map(rows[:, 0].astype(int), copy)
        rows = rows[kept]
        rows[:, 0] = new[kept]
    return rows


# --- making the copies ----------------------------------------------------------------------


def source_fps(video) -> float:
    from groupleader.io.sources import open_source

    src = open_source(video.source, start=video.start, end=video.end)
    return ASSUMED_FPS if src.fps_source == "assumed" else float(src.fps)


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.4f}".rstrip("0").rstrip(".")


def copy_dir(cache: Path, copy: Copy, seq: str) -> Path:
    return cache / "copies" / copy.name / seq


def make_copy(job: dict) -> dict:
    """Write one (sequence, copy): frames, seqinfo.ini, gt/gt.txt, roles.csv. Returns its facts
    (frames, size, fps, sampling rate). Done once: a ``done.json`` marks a finished copy."""
    import cv2

    from groupleader.evaluation.manifest import read_manifest
    from groupleader.io.sources import open_source

    copy = BY_NAME[job["copy"]]
    video = next(v for v in read_manifest(job["manifest"]).videos if v.name == job["sequence"])
    out = copy_dir(Path(job["cache"]), copy, video.name)
    done = out / "done.json"
    if done.is_file():
        return json.loads(done.read_text())
    if out.exists():
        shutil.rmtree(out)
    (out / "gt").mkdir(parents=True)
    src = open_source(video.source, start=video.start, end=video.end)
    fps = (ASSUMED_FPS if src.fps_source == "assumed" else float(src.fps)) * copy.fps_factor
    count, size, width, height = 0, None, None, None
    writer = None
    if copy.link:
        # The very same frames: link the source's files (images, or the video beside seqinfo.ini).
        if src.kind == "images":
            (out / "img1").mkdir()
            for k, path in enumerate(src.images[video.start - 1:video.end], start=1):
                (out / "img1" / path.name).symlink_to(path.resolve())
                count = k
        else:
            (out / f"video{src.path.suffix}").symlink_to(src.path.resolve())
            count = src.frames_to_read
        first = next(iter(src)).image
        height, width = first.shape[:2]
        size = (width, height)
    else:
        if copy.encode != "mp4v":
            (out / "img1").mkdir()
        for frame in src:
            if width is None:
                height, width = frame.image.shape[:2]
            if not frame_map([frame.index], copy)[0][0]:
                continue
            image = transform_image(frame.image, copy, frame.index)
            count += 1
            size = (image.shape[1], image.shape[0])
            if copy.encode == "mp4v":
                if writer is None:
                    writer = cv2.VideoWriter(str(out / "video.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
                    if not writer.isOpened():
                        raise RuntimeError("OpenCV cannot write mp4v here")
                writer.write(image)
            elif copy.encode == "jpeg30":
                cv2.imwrite(str(out / "img1" / f"{count:06d}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 30])
            else:
                cv2.imwrite(str(out / "img1" / f"{count:06d}.png"), image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if writer is not None:
            writer.release()
    im_dir = "img1" if (out / "img1").is_dir() else "none"
    (out / "seqinfo.ini").write_text(
        f"[Sequence]\nname={video.name}\nimDir={im_dir}\nframeRate={_fmt(fps)}\nseqLength={count}\n"
        f"imWidth={size[0]}\nimHeight={size[1]}\n", encoding="utf-8")
    rows = np.loadtxt(video.gt, delimiter=",", ndmin=2)
    end = video.end if video.end is not None else None
    rows = transform_gt_rows(rows, copy, width, height, end)
    with (out / "gt" / "gt.txt").open("w", encoding="utf-8") as fh:
        for r in rows:
            fh.write(",".join([str(int(r[0])), str(int(r[1]))] + [_fmt(round(v, 4)) for v in r[2:]]) + "\n")
    _write_roles(video.roles, out / "roles.csv", copy)
    rate = copy_rate(video.sampling_rate, copy)
    facts = {"sequence": video.name, "copy": copy.name, "frames": count, "size": list(size), "fps": fps,
             "sampling_rate": rate,
             "end": None if video.end is None else copy_range(None, video.end, copy)[1],
             "state": video.state, "params": video.params, "gt_rows": int(len(rows))}
    done.write_text(json.dumps(facts, indent=1))
    return facts


def _write_roles(src: Path | None, dst: Path, copy: Copy) -> None:
    """Roles stay; only a row's frame range is renumbered (half-rate and drop-5th copies)."""
    import csv

    if src is None:
        return
    with open(src, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.reader(fh))
    with open(dst, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        for k, row in enumerate(rows):
            if k and len(row) >= 4 and copy.resampled and not row[0].startswith("#"):
                lo, hi = copy_range(int(row[2]) if row[2] else None, int(row[3]) if row[3] else None, copy)
                if lo is not None and hi is not None and lo > hi:
                    continue  # no kept frame in the range: the id has no box there either
                row = row[:2] + ["" if lo is None else str(lo), "" if hi is None else str(hi)] + row[4:]
            w.writerow(row)


def write_manifest(cache: Path, copy: Copy, facts: list[dict], manifest_path: Path) -> Path:
    """CACHE/copies/<copy>/manifest.toml over the copy's sequences (the original's is the real one)."""
    path = cache / "copies" / copy.name / "manifest.toml"
    lines = [f"# Generated by benchmarks/robustness.py from {manifest_path}: copy {copy.name!r}.",
             f'name = "real-{copy.name}"', ""]
    for f in facts:
        lines += ["[[video]]", f'name = "{f["sequence"]}"', f'source = "{f["sequence"]}"',
                  f'gt = "{f["sequence"]}/gt/gt.txt"', f'roles = "{f["sequence"]}/roles.csv"',
                  f'sampling_rate = {f["sampling_rate"]}']
        if f["end"] is not None:
            lines.append(f'end = {f["end"]}')
        if f["state"] is not None:
            lines.append(f'state = "{f["state"]}"')
        if f["params"]:
            lines.append("params = { " + ", ".join(f'"{k}" = {json.dumps(v)}' for k, v in f["params"].items()) + " }")
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


# --- running and scoring --------------------------------------------------------------------


def run_job(job: dict) -> list[dict]:
    """Every (copy of the family, speed, mode) of one (sequence, pixel family)."""
    from benchmarks.stability import detector_cache, hog_key
    from groupleader.core.params import to_dict
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.pipeline.params import FAST
    from groupleader.pipeline.runner import build_params, ensure_run, evaluate_video, overrides_for

    cache = Path(job["cache"])
    records = []
    for speed in job["speeds"]:
        for copy_name in job["copies"]:
            manifest = read_manifest(job["manifests"][copy_name])
            video = next(v for v in manifest.videos if v.name == job["sequence"])
            for mode in job["modes"]:
                over = {**overrides_for(video, roles_mode=mode, preset=dict(FAST) if speed == "fast" else None),
                        "pipeline.track_leader": False, **job["extra"]}
                params = build_params(over)
                hk = hog_key(params.hog)
                cache_path = cache / "hog" / f"{video.name}-{job['family']}-{hk}.pkl"
                seed = STABLE_HOG / f"{video.name}-{hk}.pkl"
                if job["family"] == "original" and not cache_path.is_file() and seed.is_file():
                    cache_path.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(seed, cache_path)
                tag = hashlib.sha1(json.dumps(to_dict(params), sort_keys=True, default=str).encode()).hexdigest()[:10]
                out_dir = cache / "runs" / copy_name / f"{video.name}-{mode}-{speed}-{tag}"
                began = time.perf_counter()
                with detector_cache(cache_path) as det:
                    ensure_run(video, out_dir, params=params, progress=False, force=True)
                    hits, misses = det.hits, det.misses
                ev = evaluate_video(video, out_dir)
                records.append({"sequence": video.name, "copy": copy_name, "mode": mode, "speed": speed,
                                "accuracy": ev.accuracy, "counts": ev.counts,
                                "recall": ev.detection["matched"] / max(1, ev.detection["gt_boxes"]),
                                "run": str(out_dir), "seconds": time.perf_counter() - began,
                                "hog_hits": hits, "hog_misses": misses})
                print(f"  {speed} {copy_name} {video.name} {mode}: {ev.accuracy:.1f} "
                      f"({time.perf_counter() - began:.0f} s, HOG {misses} new)", file=sys.stderr, flush=True)
    return records


# --- tables ---------------------------------------------------------------------------------


def _f(x: float | None) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1f}"


def table(records: list[dict], mode: str, speed: str, copies: list[str], sequences: list[str],
          within: float | None = None) -> str:
    """Rows = copies, columns = sequences + general average (mean of the sequences' accuracies),
    its delta vs the original, and the copy's worst sequence delta vs that sequence's original;
    then the mean over the copies other than the original, and the worst: the lowest cell (with
    its copy), the lowest general average, and the largest drop of any sequence-copy. With
    ``within`` (points), one more row: how many copies are no more than ``within`` below the
    original, per sequence and on the general average (the issue's goal: every copy within 3)."""
    acc = {(r["copy"], r["sequence"]): r["accuracy"] for r in records if r["mode"] == mode and r["speed"] == speed}
    out = [f"| {mode}, {'--fast' if speed == 'fast' else 'every frame'} | " + " | ".join(sequences)
           + " | general | Δ general | worst Δ seq |", "|---" * (len(sequences) + 4) + "|"]
    base = {s: acc.get(("original", s), float("nan")) for s in sequences}
    base_g = float(np.nanmean(list(base.values()))) if any(not math.isnan(v) for v in base.values()) else float("nan")
    generals, cells = [], []
    for c in copies:
        vals = [acc.get((c, s), float("nan")) for s in sequences]
        if all(math.isnan(v) for v in vals):
            continue
        g = float(np.nanmean(vals))
        deltas = [v - base[s] for v, s in zip(vals, sequences) if not math.isnan(v) and not math.isnan(base[s])]
        worst = min(deltas) if deltas and c != "original" else float("nan")
        if c != "original":
            generals.append(g)
            cells += [(v, c, s) for v, s in zip(vals, sequences) if not math.isnan(v)]
        dg = g - base_g if c != "original" else float("nan")
        out.append(f"| {c} | " + " | ".join(_f(v) for v in vals) + f" | {_f(g)} | "
                   + ("" if math.isnan(dg) else f"{dg:+.1f}") + f" | {'' if math.isnan(worst) else f'{worst:+.1f}'} |")
    if generals:
        mean_cols = [np.nanmean([acc.get((c, s), float("nan")) for c in copies if c != "original"]) for s in sequences]
        m = float(np.mean(generals))
        out.append("| **mean of the copies** | " + " | ".join(_f(float(v)) for v in mean_cols)
                   + f" | **{_f(m)}** | {m - base_g:+.1f} | |")
        v, c, s = min(cells)
        drops = [v2 - base[s2] for v2, _, s2 in cells if not math.isnan(base[s2])]
        out.append("| **worst cell** | " + " | ".join(f"{v:.1f} ({c})" if s2 == s else "" for s2 in sequences)
                   + f" | {_f(min(generals))} | {min(generals) - base_g:+.1f} | "
                   + (f"{min(drops):+.1f}" if drops else "") + " |")
        if within is not None:
            # counted over the cells that were run; "-" where the original was not (nothing to be within)
            ran = {s: [acc[(c, s)] for c in copies if c != "original" and (c, s) in acc] for s in sequences
                   if not math.isnan(base[s])}
            near = {s: sum(v >= base[s] - within for v in vals) for s, vals in ran.items()}
            general = "-" if math.isnan(base_g) else f"{sum(g >= base_g - within for g in generals)}/{len(generals)}"
            out.append(f"| **within {within:g} of the original** | "
                       + " | ".join(f"{near[s]}/{len(ran[s])}" if s in near else "-" for s in sequences)
                       + f" | {general} | | {sum(near.values())}/{sum(len(v) for v in ran.values())} cells |")
    return "\n".join(out) + "\n"


def render(records: list[dict], copies: list[str], sequences: list[str], modes: list[str], speeds: list[str],
           within: float | None = None) -> str:
    parts = []
    for speed in speeds:
        for mode in modes:
            if any(r["mode"] == mode and r["speed"] == speed for r in records):
                parts.append(table(records, mode, speed, copies, sequences, within))
    return "\n".join(parts)


def family_jobs(sequences: list[str], copies: list[str], **common) -> list[dict]:
    """One job per (sequence, pixel family of ``copies``), each carrying ``common``: the copies of
    one family share their pixels, so one job runs them all on one HOG cache."""
    jobs = []
    for s in sequences:
        families: dict[str, list[str]] = {}
        for c in copies:
            families.setdefault(BY_NAME[c].family, []).append(c)
        jobs += [{"sequence": s, "family": fam, "copies": members, **common} for fam, members in families.items()]
    return jobs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--split", choices=list(SPLITS), default="suite",
                    help="suite = the 13 copies and the original (default); fresh = the original and the "
                         "second report split (FRESH_COPIES), run only when asked")
    ap.add_argument("--copies", nargs="+", default=None, choices=[c.name for c in ALL_COPIES],
                    help="default: the --split's copies")
    ap.add_argument("--sequences", nargs="+", default=None, help="manifest video names (default: all)")
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    ap.add_argument("--speeds", nargs="+", default=list(SPEEDS), choices=SPEEDS,
                    help="fast = analyze --fast; all = HOG on every frame")
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE",
                    help="analyze parameter applied to every run (repeatable)")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="copies, HOG caches and run folders")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write every record here")
    ap.add_argument("--markdown", type=Path, help="write the tables here")
    ap.add_argument("--within", type=float, default=None, metavar="POINTS",
                    help="add a row counting the copies within POINTS of the original (default 3 with "
                         "--split fresh, none otherwise)")
    ap.add_argument("--tables-from", nargs="+", type=Path, metavar="JSON",
                    help="print the tables of earlier --json records (merged) and run nothing")
    args = ap.parse_args(argv)
    if args.within is None and args.split == "fresh":
        args.within = 3.0
    if args.copies is None:
        args.copies = [c.name for c in SPLITS[args.split]]
    if args.tables_from:
        records = [r for p in args.tables_from for r in json.loads(p.read_text())]
        from groupleader.evaluation.manifest import read_manifest

        seen = {r["sequence"] for r in records}
        seqs = args.sequences or [v.name for v in read_manifest(args.manifest).videos if v.name in seen]
        text = render(records, [c.name for c in ALL_COPIES if c.name in args.copies], seqs, args.modes, args.speeds,
                      args.within)
        print(text)
        if args.markdown:
            args.markdown.write_text(text, encoding="utf-8")
        return 0

    from benchmarks.speed import machine
    from benchmarks.stability import checked_arguments, map_jobs

    extra, manifest, sequences = checked_arguments(args)
    names = [v.name for v in manifest.videos]
    copies = [c.name for c in ALL_COPIES if c.name in args.copies]
    began = time.perf_counter()
    load_before = machine()

    # 1. the copies and their manifests (the original is the manifest's own entry)
    made = [{"manifest": str(args.manifest), "sequence": s, "copy": c, "cache": str(args.cache)}
            for c in copies if c != "original" for s in names]
    facts = list(map_jobs(make_copy, made, args.jobs))
    manifests = {"original": str(args.manifest)}
    for c in copies:
        if c != "original":
            manifests[c] = str(write_manifest(args.cache, BY_NAME[c], [f for f in facts if f["copy"] == c],
                                              args.manifest))
    print(f"copies ready ({time.perf_counter() - began:.0f} s)", file=sys.stderr, flush=True)

    # 2. runs: one job per (sequence, pixel family); copies in the order --copies gives them (so
    # an interrupted suite has whole copies), the costliest sequence first within a copy
    jobs = family_jobs(sequences, copies, manifests=manifests, modes=args.modes, speeds=args.speeds, extra=extra,
                       cache=str(args.cache))
    pixels = {(f["copy"], f["sequence"]): f["frames"] * f["size"][0] * f["size"][1] for f in facts}
    asked = list(dict.fromkeys(args.copies))
    jobs.sort(key=lambda j: (j["family"] == "original", min(asked.index(c) for c in j["copies"]),
                             -pixels.get((j["copies"][0], j["sequence"]), 0)))
    records: list[dict] = []

    def keep(recs: list[dict]) -> None:
        # saved after every job, so an interrupted suite still leaves its finished cells
        records.extend(recs)
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(records, indent=1, default=float))

    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            for future in as_completed([pool.submit(run_job, job) for job in jobs]):
                keep(future.result())
    else:
        for job in jobs:
            keep(run_job(job))
    text = render(records, copies, sequences, args.modes, args.speeds, args.within)
    head = (f"Command: `PYTHONPATH=. python benchmarks/robustness.py {' '.join(argv if argv is not None else sys.argv[1:])}`"
            f"\n\nMachine: {load_before}; {time.perf_counter() - began:.0f} s wall"
            + (f"; --set {' '.join(args.set)}" if args.set else "") + "\n")
    print(head)
    print(text)
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(head + "\n" + text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
