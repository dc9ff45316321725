"""Run-folder readers: ``detections.csv`` (required), ``leader.csv`` and ``params.json`` (optional).

Predicted roles ``potential-member`` and ``unassigned`` (still undecided when the frame was
written) are scored as ``non-member``: the paper (6.3) wants anything not yet shown to belong to
the group called a non-member, false positives included.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groupleader.core.errors import InputError
from groupleader.core.types import BOXLESS_SOURCES, LEADER_SOURCES, NON_MEMBER, POTENTIAL_MEMBER, ROLES, UNASSIGNED
from groupleader.evaluation.gt import csv_rows, first_line, mot_row, parse_number
from groupleader.io.provenance import _in_run

DETECTION_COLUMNS = ("frame", "track_id", "x", "y", "w", "h", "score", "role", "tag")
LEADER_COLUMNS = ("frame", "source", "track_id", "x", "y", "w", "h", "psr", "lost", "heading_dx", "heading_dy",
                  "magnitude")
#: leader.csv ``source`` values; rows of older run folders (no such column) read as tracker / lost.
#: Predicted roles scored as non-member.
UNDECIDED = (POTENTIAL_MEMBER, UNASSIGNED)


def scored_role(role: str) -> str:
    """The final role a predicted role is scored as."""
    return NON_MEMBER if role in UNDECIDED else role


@dataclass(frozen=True)
class Predictions:
    """Predicted people, sorted by frame. frame: (N,), track_ids: (N,) (-1 = unmatched),
    xywh: (N, 4), roles: (N,) scored final roles, raw_roles: (N,) roles as written."""

    path: Path
    frame: np.ndarray
    track_ids: np.ndarray
    xywh: np.ndarray
    roles: np.ndarray
    raw_roles: np.ndarray
    #: False for tables that carry no roles (a MOTChallenge result, a detections.csv without a
    #: role column): ``roles`` then holds non-member placeholders no table may score.
    roles_known: bool = True

    def __len__(self) -> int:
        return len(self.frame)


@dataclass(frozen=True)
class LeaderTrack:
    """leader.csv rows that report a box: frame (N,), xywh (N, 4), lost (N,) bool, heading (N, 2)
    (NaN when none), source (N,) str. ``frames_without_box``: the frames of ``lost`` / ``none``
    rows (no box); ``lost_frames``: the ``lost`` ones among them."""

    path: Path
    frame: np.ndarray
    xywh: np.ndarray
    lost: np.ndarray
    heading: np.ndarray
    source: np.ndarray = None  # type: ignore[assignment]
    frames_without_box: np.ndarray = None  # type: ignore[assignment]
    lost_frames: np.ndarray = None  # type: ignore[assignment]


def _header(path: Path, rows, expected: tuple[str, ...]) -> dict[str, int]:
    first = next(rows, None)
    if first is None:
        raise InputError(path, f"empty file; expected header {','.join(expected)}")
    line, header = first
    header = [h.lower() for h in header]
    missing = [c for c in expected if c not in header]
    if missing:
        raise InputError(path, f"header lacks {', '.join(missing)}; expected {','.join(expected)}", line=line)
    return {name: i for i, name in enumerate(header)}


def read_detections(path: str | Path) -> Predictions:
    """Read ``detections.csv`` (a file or the run folder holding it)."""
    path = _in_run(path, "detections.csv")
    if not path.is_file():
        raise InputError(path, "detections.csv not found (is this a run folder written by 'groupleader analyze'?)")
    rows = csv_rows(path)
    # Another tool's table may carry boxes and ids only: scored for detection and identity.
    col = _header(path, rows, ("frame", "track_id", "x", "y", "w", "h"))
    has_roles = "role" in col
    width = len(col)
    out = []
    for line, f in rows:
        if len(f) != width:
            raise InputError(path, f"expected {width} fields, got {len(f)}", line=line)
        frame = parse_number(f[col["frame"]], path, line, "frame", integer=True)
        if frame < 1:
            raise InputError(path, f"frame {frame} is before the first frame (frames are 1-based)", line=line)
        tid = parse_number(f[col["track_id"]], path, line, "track_id", integer=True) if f[col["track_id"]] else -1
        box = [parse_number(f[col[c]], path, line, c) for c in "xywh"]
        if box[2] <= 0 or box[3] <= 0:
            raise InputError(path, f"box has non-positive size {box[2]:g}x{box[3]:g}", line=line)
        role = f[col["role"]] if has_roles else NON_MEMBER
        if role not in ROLES:
            raise InputError(path, f"unknown role {role!r}; expected one of {', '.join(ROLES)}", line=line)
        out.append((frame, tid, *box, role))
    frame = np.array([r[0] for r in out], dtype=int)
    order = np.argsort(frame, kind="stable")
    raw = np.array([r[6] for r in out], dtype=object)[order]
    return Predictions(
        path,
        frame[order],
        np.array([r[1] for r in out], dtype=int)[order],
        np.array([r[2:6] for r in out], dtype=float).reshape(-1, 4)[order],
        np.array([scored_role(r) for r in raw], dtype=object),
        raw,
        roles_known=has_roles,
    )


def with_group_roles(pred: Predictions, run_dir: str | Path) -> Predictions:
    """The multi-group reading of a run: each box's role is its person's role inside their own
    group on that frame, from ``groups.csv`` (the leader or a member of some group), or
    non-member for a person in no group; ``detections.csv`` names only the roles of the one
    group the paper's model is about."""
    path = _in_run(run_dir, "groups.csv")
    if not path.is_file():
        raise InputError(path, "not found: the multi-group reading (a roles file with a group column) scores the "
                               "run's groups.csv (re-run analyze)")
    rows = csv_rows(path)
    col = _header(path, rows, ("frame", "track_id", "role"))
    inside: dict[tuple[int, int], str] = {}
    for line, f in rows:
        if len(f) != len(col):
            raise InputError(path, f"expected {len(col)} fields, got {len(f)}", line=line)
        role = f[col["role"]]
        if role not in ROLES:
            raise InputError(path, f"unknown role {role!r}; expected one of {', '.join(ROLES)}", line=line)
        key = (parse_number(f[col["frame"]], path, line, "frame", integer=True),
               parse_number(f[col["track_id"]], path, line, "track_id", integer=True))
        inside[key] = scored_role(role)
    roles = np.array([inside.get((int(fr), int(t)), NON_MEMBER) if t >= 0 else NON_MEMBER
                      for fr, t in zip(pred.frame, pred.track_ids)], dtype=object)
    return dataclasses.replace(pred, roles=roles)


def is_mot_result(path: str | Path) -> bool:
    """True for a file whose first row is MOTChallenge result numbers (``frame,id,x,y,w,h,...``,
    6 to 10 comma-separated fields, no header): another tracker's output."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        head = first_line(path)
    except InputError:
        return False
    fields = head.split(",")
    try:
        [float(v) for v in fields]
    except ValueError:
        return False
    return 6 <= len(fields) <= 10


def read_mot_result(path: str | Path) -> Predictions:
    """A MOTChallenge result file (``frame,id,x,y,w,h,conf,x,y,z``; Milan et al. 2016, "MOT16: a
    benchmark for multi-object tracking") as predictions without roles: ids and boxes only."""
    path = Path(path)
    out = []
    for line, f in csv_rows(path):
        frame, tid, x, y, w, h = mot_row(f, path, line, kind="MOT result rows")
        out.append((frame, tid if tid >= 0 else -1, x, y, w, h))
    if not out:
        raise InputError(path, "MOT result holds no rows")
    table = np.array(out, dtype=float)
    order = np.argsort(table[:, 0], kind="stable")
    table = table[order]
    n = len(table)
    return Predictions(path, table[:, 0].astype(int), table[:, 1].astype(int), table[:, 2:6],
                       np.full(n, NON_MEMBER, dtype=object), np.full(n, "", dtype=object), roles_known=False)


def _flag(text: str, path: Path, line: int) -> bool:
    t = text.strip().lower()
    if t in ("1", "true", "yes", "1.0"):
        return True
    if t in ("0", "false", "no", "0.0", ""):
        return False
    raise InputError(path, f"lost must be 0/1 or true/false, got {text!r}", line=line)


def read_leader(path: str | Path) -> LeaderTrack | None:
    """Read ``leader.csv`` (file or run folder); None when the run has none."""
    path = _in_run(path, "leader.csv")
    if not path.is_file():
        return None
    rows = csv_rows(path)
    col = _header(path, rows, ("frame", "x", "y", "w", "h"))
    out, empty, lost_rows = [], [], []
    for line, f in rows:
        if len(f) != len(col):
            raise InputError(path, f"expected {len(col)} fields, got {len(f)}", line=line)
        frame = parse_number(f[col["frame"]], path, line, "frame", integer=True)
        lost = _flag(f[col["lost"]], path, line) if "lost" in col else False
        source = f[col["source"]].strip() if "source" in col else ""
        if source and source not in LEADER_SOURCES:
            raise InputError(path, f"unknown source {source!r}; expected one of {', '.join(LEADER_SOURCES)}", line=line)
        if not source:
            source = "lost" if lost else "tracker"
        # Older run folders (no source column) wrote a box on lost frames too: kept, flagged lost.
        if not f[col["x"]] or ("source" in col and source in BOXLESS_SOURCES):
            empty.append(frame)  # no leader box on this frame
            if source == "lost":
                lost_rows.append(frame)
            continue
        box = [parse_number(f[col[c]], path, line, c) for c in "xywh"]
        heading = [math.nan, math.nan]
        if "heading_dx" in col and "heading_dy" in col and f[col["heading_dx"]] and f[col["heading_dy"]]:
            heading = [parse_number(f[col[c]], path, line, c) for c in ("heading_dx", "heading_dy")]
        out.append((frame, *box, lost, *heading, source))
    frame = np.array([r[0] for r in out], dtype=int)
    order = np.argsort(frame, kind="stable")
    return LeaderTrack(
        path,
        frame[order],
        np.array([r[1:5] for r in out], dtype=float).reshape(-1, 4)[order],
        np.array([r[5] for r in out], dtype=bool)[order],
        np.array([r[6:8] for r in out], dtype=float).reshape(-1, 2)[order],
        np.array([r[8] for r in out], dtype=object)[order],
        np.array(sorted(empty), dtype=int),
        np.array(sorted(lost_rows), dtype=int),
    )


