"""A finished run folder read back into :class:`~groupleader.core.types.FrameResult`s, so frames can
be drawn again (``groupleader render``) without analysing the video again.

The run folder's tables hold everything drawn except the source images, which are read from
the source that ``params.json`` names (or one given instead). The purple previous detections
are rebuilt as the matcher keeps them: the last box of each person seen within
``matching.max_missed`` frames but not on the frame drawn.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from groupleader.core.errors import InputError
from groupleader.core.types import BOXLESS_SOURCES, LEADER_SOURCES, Detections, FrameResult, LeaderState, MotionBox


def _rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _float(text: str | None) -> float | None:
    return None if text in (None, "") else float(text)


def run_meta(run_dir: Path) -> dict:
    """``params.json`` of a run folder (one-line error when it is missing or not JSON)."""
    path = Path(run_dir) / "params.json"
    if not path.is_file():
        raise InputError(run_dir, "not a finished run folder (no params.json)")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"not JSON ({exc.__class__.__name__})") from None


def source_of(run_dir: Path, meta: dict, source: str | Path | None = None) -> tuple[Path, str | None]:
    """The source path and MCAP topic of a run: ``source`` when given, else the one params.json
    names, as written, as resolved when analysed, or relative to the run folder's parent (a run
    moved with its video)."""
    named = meta.get("source")
    topic = named.get("topic") if isinstance(named, dict) else None
    if source is not None:
        return Path(source), topic
    path = named.get("path") if isinstance(named, dict) else named
    if not path:
        raise InputError(run_dir, "params.json names no source; give --source")
    resolved = named.get("resolved") if isinstance(named, dict) else None
    for candidate in (Path(path), *([Path(resolved)] if resolved else []), Path(run_dir).parent / path):
        if candidate.exists():
            return candidate, topic
    raise InputError(path, f"source of {run_dir} not found; give --source")


def frame_results(run_dir: str | Path, frames: list[int], *, source: str | Path | None = None) -> list[FrameResult]:
    """The FrameResults of ``frames`` (1-based numbers, any order) of a finished run, images
    included, in the order asked."""
    from groupleader.io.sources import open_source

    run_dir = Path(run_dir)
    meta = run_meta(run_dir)
    done = int(meta.get("frames_processed") or 0)
    kind = (meta.get("source") or {}).get("kind") if isinstance(meta.get("source"), dict) else None
    if source is None and isinstance(kind, str) and kind.startswith("tracks"):
        raise InputError(run_dir, "a run of analyze-tracks (trajectories, no images); give --source with the "
                                  "video or image folder the trajectories were taken from")
    path, topic = source_of(run_dir, meta, source)
    wanted = sorted(set(frames))
    if not (run_dir / "detections.csv").is_file():
        raise InputError(run_dir, "not a run folder (no detections.csv)")
    dets = _rows(run_dir / "detections.csv")
    seen = {int(r["frame"]) for r in _rows(run_dir / "frames.csv")} or {int(r["frame"]) for r in dets}
    missing = [n for n in wanted if n not in seen and not (done and 1 <= n <= done)]
    if missing:
        span = f"frames {min(seen)}..{max(seen)}" if seen else f"frames 1..{done}"
        raise InputError(run_dir, f"frame {missing[0]} is not in this run ({span})")
    motion = {int(r["frame"]): r for r in _rows(run_dir / "motion.csv")}
    leader = {int(r["frame"]): r for r in _rows(run_dir / "leader.csv")}
    groups: dict[tuple[int, int], dict] = {}  # (frame, track_id) -> groups.csv row
    if (run_dir / "groups.csv").is_file():  # runs from before groups.csv have none
        groups = {(int(r["frame"]), int(r["track_id"])): r for r in _rows(run_dir / "groups.csv")}
    max_missed = int(meta.get("params", {}).get("matching", {}).get("max_missed", 12))
    by_frame: dict[int, list[dict]] = {}
    for r in dets:
        by_frame.setdefault(int(r["frame"]), []).append(r)
    scanned: dict[int, list[dict]] = {}  # regions.csv (``detect_regions = people``): keyframe -> crops
    if (run_dir / "regions.csv").is_file():
        for r in _rows(run_dir / "regions.csv"):
            scanned.setdefault(int(r["frame"]), []).append(r)
    src = open_source(path, start=wanted[0], end=wanted[-1], topic=topic)
    images = {f.index: f for f in src if f.index in wanted}
    out = {}
    for n in wanted:
        if n not in images:
            raise InputError(path, f"frame {n} does not decode from the source")
        out[n] = FrameResult(images[n], _motion(motion.get(n)), _detections(by_frame.get(n, []), groups),
                             _history(by_frame, n, max_missed), _leader(leader.get(n)),
                             regions=_regions(scanned, n))
    return [out[n] for n in frames]


def _regions(scanned: dict[int, list[dict]], n: int) -> tuple | None:
    """The crops of the last keyframe at or before frame ``n`` (() if scanned whole), or None."""
    keys = [k for k in scanned if k <= n]
    if not keys:
        return None
    rows = scanned[max(keys)]
    return tuple((int(r["x"]), int(r["y"]), int(r["x"]) + int(r["w"]), int(r["y"]) + int(r["h"]))
                 for r in rows if r["full"] == "0")


def _detections(rows: list[dict], groups: dict[tuple[int, int], dict] | None = None) -> Detections:
    """One frame's rows of detections.csv, with each person's group from groups.csv."""
    if not rows:
        return Detections.empty()
    groups = groups or {}
    member = [groups.get((int(r["frame"]), int(r["track_id"]))) if int(r["track_id"]) >= 0 else None for r in rows]
    return Detections(np.array([[float(r[k]) for k in "xywh"] for r in rows]),
                      scores=np.array([_float(r.get("score")) or 0.0 for r in rows]),
                      track_ids=np.array([int(r["track_id"]) for r in rows]),
                      roles=np.array([r["role"] for r in rows], dtype=object),
                      tags=np.array([r.get("tag", "") for r in rows], dtype=object),
                      group_ids=np.array([int(g["group_id"]) if g else -1 for g in member]),
                      group_roles=np.array([g["role"] if g and g["role"] != r["role"] else "" for g, r in
                                            zip(member, rows)], dtype=object))


def _motion(row: dict | None) -> MotionBox | None:
    if row is None or row.get("x", "") == "":
        return None
    return MotionBox(*(int(float(row[k])) for k in "xywh"))


def _leader(row: dict | None) -> LeaderState | None:
    """The leader row as the pipeline wrote it; leader.csv files from before the ``source``
    column (box and ``lost`` only) read as ``tracker`` rows."""
    if row is None:
        return None
    source = row.get("source") or ""
    track = int(row["track_id"]) if row.get("track_id", "") not in ("", "-1") else None
    if row.get("x", "") == "":
        if source in BOXLESS_SOURCES:
            return LeaderState(None, None, source == "lost", source=source, track_id=track)
        return None  # the leader tracker was off
    dx, dy = _float(row.get("heading_dx")), _float(row.get("heading_dy"))
    return LeaderState(tuple(float(row[k]) for k in "xywh"), _float(row.get("psr")) or 0.0,
                       row.get("lost") == "1", None if dx is None or dy is None else (dx, dy),
                       _float(row.get("magnitude")), source=source if source in LEADER_SOURCES and source not in BOXLESS_SOURCES else
                       "tracker", track_id=track)


def _history(by_frame: dict[int, list[dict]], n: int, max_missed: int) -> list[tuple[float, float, float, float]]:
    """Last boxes of people seen in the ``max_missed`` frames before ``n`` but not on ``n``."""
    present = {int(r["track_id"]) for r in by_frame.get(n, [])}
    last: dict[int, tuple] = {}
    for k in range(max(1, n - max_missed), n):
        for r in by_frame.get(k, []):
            tid = int(r["track_id"])
            if tid >= 0 and tid not in present:
                last[tid] = tuple(float(r[c]) for c in "xywh")
    return [last[t] for t in sorted(last)]


def strip(images: list[np.ndarray], *, gap: int = 8) -> np.ndarray:
    """Images side by side, full resolution, on white, ``gap`` px apart (heights may differ)."""
    height = max(im.shape[0] for im in images)
    width = sum(im.shape[1] for im in images) + gap * (len(images) - 1)
    out = np.full((height, width, 3), 255, np.uint8)
    x = 0
    for im in images:
        out[:im.shape[0], x:x + im.shape[1]] = im
        x += im.shape[1] + gap
    return out
