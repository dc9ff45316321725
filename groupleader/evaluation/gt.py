"""Ground-truth readers: native CSV, MOT ``gt.txt`` + roles file, CVAT "for video 1.1" XML.

All three give a :class:`GroundTruth`: 1-based frames, ``x, y, w, h`` pixel boxes (top-left),
final role names (``leader`` / ``member`` / ``non-member``). The frames present in the file
are the *labelled* frames; the paper's sample frames (6.3) are those, thinned by
:func:`sample_frames`.

Formats (auto-detected by :func:`read_ground_truth`):

1. Native CSV, header required: ``frame,id,x,y,w,h,role`` (``id`` optional; optional
   ``heading_dx,heading_dy`` give the true heading of the leader, any scale). A row with only
   ``frame`` filled marks a labelled frame with nobody in it.
2. MOT ``gt.txt`` (no header; 6 to 10 columns ``frame,id,x,y,w,h[,conf,...]``, MOT15 has 10,
   MOT16/17 has 9). Rows with ``conf == 0`` are MOT16's "ignore" marks and are dropped (their
   frame stays labelled). Roles come from a roles CSV ``id,role[,first_frame,last_frame]`` with
   header, passed explicitly or found as ``roles.csv`` beside ``gt.txt`` or one folder up. An id
   may have several rows with disjoint frame ranges (a visitor who joins later); a row without a
   range covers the whole track. A MOT id the roles file does not cover is an error naming the
   ids, unless the roles file has a default row ``*,<role>`` (e.g. ``*,non-member``): the
   default is opt-in so that a forgotten person is never silently scored as a non-member. With
   no roles file the ids and boxes are read alone, enough for the identity and detection tables;
   the role tables then say they need one. A last column ``group`` (a label, e.g. ``A``) gives
   the multi-group reading: every leader and member row names the group it is the leader or a
   member of, a non-member row names none, and each group has at most one leader on a frame.
3. CVAT "for video 1.1" XML: ``<track id label>`` with ``<box frame xtl ytl xbr ybr outside>``;
   the role is the ``<attribute name="role">`` of the box when present, else the track label.
   CVAT frames are 0-based and become ``frame + 1``. Boxes with ``outside="1"`` are not people,
   but their frame counts as labelled.
"""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from groupleader.core.errors import InputError
from groupleader.core.types import FINAL_ROLES, LEADER, MEMBER, NON_MEMBER

_ALIASES = {"nonmember": NON_MEMBER, "non-group-member": NON_MEMBER, "group-member": MEMBER,
            "group-leader": LEADER}


def normalize_role(text: str) -> str | None:
    """Final role name for a label such as ``"Non member"`` or ``"LEADER"``; None if unknown."""
    key = "-".join(text.strip().lower().replace("_", " ").split())
    key = _ALIASES.get(key, key)
    return key if key in FINAL_ROLES else None


def _role(text: str, path: Path, line: int | None) -> str:
    role = normalize_role(text)
    if role is None:
        raise InputError(path, f"unknown role {text!r}; expected one of {', '.join(FINAL_ROLES)}", line=line)
    return role


@dataclass(frozen=True)
class GroundTruth:
    """Labelled people, one row per (frame, person), sorted by frame.

    frames: (F,) sorted unique labelled frames (1-based), including frames with nobody.
    frame: (N,) int. ids: (N,) int person ids, -1 when the format has none. xywh: (N, 4) float.
    roles: (N,) object final role names. heading: (N, 2) float true heading, NaN when unlabelled.
    """

    path: Path
    format: str
    frames: np.ndarray
    frame: np.ndarray
    ids: np.ndarray
    xywh: np.ndarray
    roles: np.ndarray
    heading: np.ndarray
    warnings: tuple[str, ...] = ()
    #: False for a MOT ``gt.txt`` read without a roles file: ``roles`` then holds non-member
    #: placeholders; identity and detection can be scored, roles cannot (:data:`NO_ROLES_FILE`).
    roles_known: bool = True
    #: (N,) object group labels ("" = in no group) from a roles file with a ``group`` column: the
    #: multi-group reading (:mod:`groupleader.evaluation.metrics`). None: the paper's one group.
    groups: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.frame)

    @property
    def has_ids(self) -> bool:
        return bool(len(self.ids)) and bool(np.all(self.ids >= 0))

    def on_frames(self, frames: np.ndarray) -> GroundTruth:
        """The rows on ``frames`` only (which become the labelled frames)."""
        frames = np.asarray(frames, dtype=int)
        keep = np.isin(self.frame, frames)
        return replace(self, frames=frames, frame=self.frame[keep], ids=self.ids[keep],
                       xywh=self.xywh[keep], roles=self.roles[keep], heading=self.heading[keep],
                       groups=None if self.groups is None else self.groups[keep])


def sample_frames(frames: np.ndarray, sampling_rate: int) -> np.ndarray:
    """The paper's sample frames (6.3) among the labelled ``frames``: the k-th labelled frame
    (k = 1, 2, ... in frame order) is kept when ``(k - 1) % sampling_rate == 0``, so
    ``ceil(F / sampling_rate)`` of F labelled frames remain. On ground truth labelled on every
    frame 1..T this is frames 1, 1 + N, 1 + 2N, ...: Table 2's "Sample frames = Total frames /
    Sampling frame rate"."""
    if sampling_rate < 1:
        raise ValueError(f"sampling rate must be >= 1, got {sampling_rate}")
    return np.asarray(frames, dtype=int)[::sampling_rate]


def _build(path: Path, fmt: str, labelled: set[int], rows: list[tuple], warnings=(), *,
           with_groups: bool = False) -> GroundTruth:
    """rows: (frame, id, x, y, w, h, role, hdx, hdy, line[, group]); ``with_groups``: the rows carry
    the group label (the multi-group reading)."""
    frame = np.array([r[0] for r in rows], dtype=int)
    ids = np.array([r[1] for r in rows], dtype=int)
    xywh = np.array([r[2:6] for r in rows], dtype=float).reshape(-1, 4)
    roles = np.array([r[6] for r in rows], dtype=object)
    heading = np.array([r[7:9] for r in rows], dtype=float).reshape(-1, 2)
    lines = np.array([r[9] for r in rows], dtype=int)
    order = np.argsort(frame, kind="stable")
    frame, ids, xywh, roles, heading, lines = (a[order] for a in (frame, ids, xywh, roles, heading, lines))
    groups = np.array([r[10] for r in rows], dtype=object)[order] if with_groups else None
    if len(frame):
        key = np.stack([frame, ids], axis=1)[ids >= 0]
        klines = lines[ids >= 0]
        _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
        if np.any(counts > 1):
            dup = key[first[counts > 1][0]]
            where = klines[(key[:, 0] == dup[0]) & (key[:, 1] == dup[1])]
            line = int(where.max()) if where.size else None
            raise InputError(path, f"duplicate id {dup[1]} on frame {dup[0]}", line=line if line and line > 0 else None)
    frames = np.array(sorted(labelled | set(frame.tolist())), dtype=int)
    return GroundTruth(path, fmt, frames, frame, ids, xywh, roles, heading, tuple(warnings), groups=groups)


def parse_number(text: str, path: Path, line: int | None, what: str, *, integer: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(path, f"{what} is not a number: {text!r}", line=line) from None
    if not math.isfinite(value):
        raise InputError(path, f"{what} is not finite: {text!r}", line=line)
    if integer:
        if value != int(value):
            raise InputError(path, f"{what} is not an integer: {text!r}", line=line)
        return int(value)
    return value


def _check_box(path: Path, line: int | None, frame: int, w: float, h: float) -> None:
    if frame < 1:
        raise InputError(path, f"frame {frame} is before the first frame (frames are 1-based)", line=line)
    if w <= 0 or h <= 0:
        raise InputError(path, f"box has non-positive size {w:g}x{h:g}", line=line)


def csv_rows(path: Path):
    """(line number, fields) of a CSV file, skipping blank lines and '#' comments."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            for number, fields in enumerate(csv.reader(fh), start=1):
                if not fields or all(not f.strip() for f in fields) or fields[0].lstrip().startswith("#"):
                    continue
                yield number, [f.strip() for f in fields]
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(path, f"not a readable CSV file: {exc}") from None


def csv_header(path: Path, what: str):
    """(rows after the header, header line number, lower-cased header fields) of a CSV file;
    an empty file is an InputError naming ``what`` it should have been."""
    rows_iter = csv_rows(path)
    first = next(rows_iter, None)
    if first is None:
        raise InputError(path, f"empty {what}")
    hline, header = first
    return rows_iter, hline, [h.lower() for h in header]


# --- native CSV --------------------------------------------------------------------------


def read_native(path: str | Path) -> GroundTruth:
    """Native CSV ``frame,[id,]x,y,w,h,role[,heading_dx,heading_dy]`` (header names the columns)."""
    path = Path(path)
    rows_iter, hline, header = csv_header(path, "ground-truth file")
    missing = [c for c in ("frame", "x", "y", "w", "h", "role") if c not in header]
    if missing:
        raise InputError(path, f"header lacks column(s) {', '.join(missing)}; expected frame,id,x,y,w,h,role", line=hline)
    col = {name: header.index(name) for name in header}
    has_heading = "heading_dx" in col and "heading_dy" in col
    labelled: set[int] = set()
    rows = []
    for line, fields in rows_iter:
        if len(fields) != len(header):
            raise InputError(path, f"expected {len(header)} fields, got {len(fields)}", line=line)
        get = lambda name: fields[col[name]] if name in col else ""  # noqa: E731, B023  (called within this iteration)
        frame = parse_number(get("frame"), path, line, "frame", integer=True)
        if all(not get(c) for c in ("x", "y", "w", "h", "role")):
            if frame < 1:
                raise InputError(path, f"frame {frame} is before the first frame (frames are 1-based)", line=line)
            labelled.add(frame)
            continue
        x, y, w, h = (parse_number(get(c), path, line, c) for c in ("x", "y", "w", "h"))
        _check_box(path, line, frame, w, h)
        pid = parse_number(get("id"), path, line, "id", integer=True) if get("id") else -1
        if "id" in col and pid < 0:
            raise InputError(path, f"id must be >= 0, got {pid}", line=line)
        role = _role(get("role"), path, line)
        hdx = hdy = math.nan
        if has_heading and (get("heading_dx") or get("heading_dy")):
            hdx = parse_number(get("heading_dx"), path, line, "heading_dx")
            hdy = parse_number(get("heading_dy"), path, line, "heading_dy")
        rows.append((frame, pid, x, y, w, h, role, hdx, hdy, line))
    return _build(path, "native", labelled, rows)


# --- MOT gt.txt + roles -------------------------------------------------------------------


@dataclass(frozen=True)
class RoleTable:
    """Roles of MOT ids: per id, (first, last, role, line) ranges; ``default`` from a ``*`` row.
    ``groups``: per id, (first, last, group label) ranges beside ``ranges`` when the file has a
    ``group`` column (label "" = in no group), else None."""

    path: Path
    ranges: dict[int, list[tuple[float, float, str, int]]]
    default: str | None
    groups: dict[int, list[tuple[float, float, str]]] | None = None

    def lookup(self, pid: int, frame: int) -> str | None:
        for first, last, role, _ in self.ranges.get(pid, ()):
            if first <= frame <= last:
                return role
        return self.default

    def group(self, pid: int, frame: int) -> str:
        """The group label of ``pid`` on ``frame`` ("" in none, or without a group column)."""
        for first, last, label in (self.groups or {}).get(pid, ()):
            if first <= frame <= last:
                return label
        return ""


_HEADERS = ([], ["first_frame", "last_frame"])


def read_roles(path: str | Path) -> RoleTable:
    """Roles CSV ``id,role[,first_frame,last_frame][,group]`` with header (frames inclusive,
    1-based). With ``group``, a leader or member row names its group and a non-member row none,
    and no group has two leaders on one frame."""
    path = Path(path)
    rows_iter, hline, header = csv_header(path, "roles file")
    with_groups = header[-1:] == ["group"]
    columns = header[:-1] if with_groups else header
    if columns[:2] != ["id", "role"] or columns[2:] not in _HEADERS:
        raise InputError(path, "header must be id,role[,first_frame,last_frame][,group]", line=hline)
    ranges: dict[int, list[tuple[float, float, str, int]]] = {}
    groups: dict[int, list[tuple[float, float, str]]] = {}
    leaders: dict[str, list[tuple[float, float, int]]] = {}
    default = None
    for line, fields in rows_iter:
        if len(fields) != len(header):
            raise InputError(path, f"expected {len(header)} fields, got {len(fields)}", line=line)
        role = _role(fields[1], path, line)
        label = fields[-1] if with_groups else ""
        if with_groups and bool(label) != (role != NON_MEMBER):
            raise InputError(path, f"a {role} row {'names no' if not label else 'names a'} group (the group column "
                             "names the group of each leader and member, and none for a non-member)", line=line)
        if fields[0] == "*":
            if default is not None:
                raise InputError(path, "second default row '*'", line=line)
            if label:
                raise InputError(path, "the default row '*' names a group", line=line)
            default = role
            continue
        pid = parse_number(fields[0], path, line, "id", integer=True)
        lo = parse_number(fields[2], path, line, "first_frame", integer=True) if len(columns) > 2 and fields[2] else -math.inf
        hi = parse_number(fields[3], path, line, "last_frame", integer=True) if len(columns) > 2 and fields[3] else math.inf
        if lo > hi:
            raise InputError(path, f"first_frame {lo} is after last_frame {hi}", line=line)
        for a, b, _, other in ranges.get(pid, ()):
            if lo <= b and a <= hi:
                raise InputError(path, f"id {pid}: frame range overlaps the one on line {other}", line=line)
        if role == LEADER and with_groups:
            for a, b, other in leaders.get(label, ()):
                if lo <= b and a <= hi:
                    raise InputError(path, f"group {label} has a second leader on frames the one on line {other} "
                                     "leads", line=line)
            leaders.setdefault(label, []).append((lo, hi, line))
        ranges.setdefault(pid, []).append((lo, hi, role, line))
        groups.setdefault(pid, []).append((lo, hi, label))
    return RoleTable(path, ranges, default, groups if with_groups else None)


def find_roles(gt_path: Path) -> Path | None:
    """``roles.csv`` beside ``gt.txt``, else one folder up (MOT layout ``seq/gt/gt.txt``)."""
    for candidate in (gt_path.parent / "roles.csv", gt_path.parent.parent / "roles.csv"):
        if candidate.is_file():
            return candidate
    return None


#: Why a MOT ``gt.txt`` without a roles file scores no role table.
NO_ROLES_FILE = ("MOT ground truth needs a roles file (id,role[,first_frame,last_frame]) for the role tables: "
                 "pass --roles-file FILE or put roles.csv beside gt.txt")


def read_mot(path: str | Path, roles: str | Path | RoleTable | None = None) -> GroundTruth:
    """MOT ``gt.txt`` with roles from ``roles`` (a path, a table, or None to look beside it).
    With no roles file anywhere the ids and boxes are read alone (``roles_known`` False): the
    identity and detection tables need nothing more."""
    path = Path(path)
    if roles is None:
        roles = find_roles(path)
    if roles is None:
        return _mot_rows(path, None)
    table = roles if isinstance(roles, RoleTable) else read_roles(roles)
    return _mot_rows(path, table)


def mot_row(fields: list[str], path: Path, line: int | None, *, kind: str = "MOT rows") -> tuple[int, int, float, float, float, float]:
    """``frame, id, x, y, w, h`` of one MOTChallenge row (6 to 10 fields: a ``gt.txt`` or another
    tracker's result), checked: 1-based frame, positive box size."""
    if not 6 <= len(fields) <= 10:
        raise InputError(path, f"{kind} have 6 to 10 fields (frame,id,x,y,w,h,conf,...), got {len(fields)}", line=line)
    frame = parse_number(fields[0], path, line, "frame", integer=True)
    pid = parse_number(fields[1], path, line, "id", integer=True)
    x, y, w, h = (parse_number(fields[i], path, line, c) for i, c in zip(range(2, 6), "xywh"))
    _check_box(path, line, frame, w, h)
    return frame, pid, x, y, w, h


def _mot_rows(path: Path, table: RoleTable | None) -> GroundTruth:
    labelled: set[int] = set()
    seen: set[int] = set()
    rows = []
    uncovered: dict[int, int] = {}
    for line, fields in csv_rows(path):
        frame, pid, x, y, w, h = mot_row(fields, path, line)
        labelled.add(frame)
        seen.add(pid)
        if len(fields) > 6 and fields[6] and parse_number(fields[6], path, line, "conf") == 0:
            continue  # MOT16 "ignore" mark
        role = table.lookup(pid, frame) if table is not None else NON_MEMBER
        if role is None:
            uncovered.setdefault(pid, line)
            continue
        group = table.group(pid, frame) if table is not None else ""
        rows.append((frame, pid, x, y, w, h, role, math.nan, math.nan, line, group))
    if uncovered:
        ids = ", ".join(str(i) for i in sorted(uncovered))
        first_line = min(uncovered.values())
        raise InputError(path, f"ids {ids} have no role in {table.path} on some frames (add rows, or a default "
                         f"row '*,non-member')", line=first_line)
    if table is None:
        return replace(_build(path, "mot", labelled, rows), roles_known=False)
    # A roles file of another sequence can still cover every id (a '*' row); its leader then names
    # an id the ground truth never has, and no leader is scored. Other absent ids are not a sign:
    # ground truth cut to fewer frames loses the people who come later.
    leaders = {pid for pid, spans in table.ranges.items() if any(role == LEADER for *_, role, _ in spans)}
    absent = sorted(leaders - seen)
    warnings = []
    if absent:
        warnings.append(f"{table.path}: leader id{'s' if len(absent) > 1 else ''} {', '.join(map(str, absent))} "
                        f"never appear{'' if len(absent) > 1 else 's'} in {path}, so no labelled leader comes "
                        "from it (the roles file of another sequence?)")
    return _build(path, "mot", labelled, rows, warnings, with_groups=table.groups is not None)


# --- CVAT for video 1.1 -------------------------------------------------------------------


def read_cvat(path: str | Path) -> GroundTruth:
    """CVAT "for video 1.1" XML; frames converted from CVAT's 0-based to our 1-based."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        raise InputError(path, f"not well-formed XML: {exc}", line=exc.position[0]) from None
    if root.tag != "annotations":
        raise InputError(path, f"root element is <{root.tag}>, expected <annotations> (CVAT for video 1.1)")
    tracks = root.findall("track")
    if not tracks and root.findall("image"):
        raise InputError(path, "this is a CVAT for images export; export 'CVAT for video 1.1'")
    labelled: set[int] = set()
    rows = []
    for tnum, track in enumerate(tracks, start=1):
        where = f"<track> #{tnum}"
        try:
            pid = int(track.get("id", ""))
        except ValueError:
            raise InputError(path, f"{where}: id {track.get('id')!r} is not an integer") from None
        label = track.get("label", "")
        for box in track.findall("box"):
            attrs = {a.get("name", "").lower(): (a.text or "") for a in box.findall("attribute")}
            try:
                frame = int(box.get("frame", "")) + 1
                xtl, ytl, xbr, ybr = (float(box.get(k, "")) for k in ("xtl", "ytl", "xbr", "ybr"))
            except ValueError:
                raise InputError(path, f"{where} (id {pid}): box with missing or non-numeric frame/xtl/ytl/xbr/ybr") from None
            bwhere = f"{where} (id {pid}), box at CVAT frame {frame - 1}"
            if not all(math.isfinite(v) for v in (xtl, ytl, xbr, ybr)):
                raise InputError(path, f"{bwhere}: non-finite coordinate")
            if frame < 1:
                raise InputError(path, f"{bwhere}: negative frame")
            labelled.add(frame)
            if box.get("outside", "0") == "1":
                continue
            if xbr <= xtl or ybr <= ytl:
                raise InputError(path, f"{bwhere}: box has non-positive size {xbr - xtl:g}x{ybr - ytl:g}")
            text = attrs.get("role", label)
            role = normalize_role(text)
            if role is None:
                raise InputError(path, f"{bwhere}: unknown role {text!r} (label or role attribute); expected one of "
                                 f"{', '.join(FINAL_ROLES)}")
            rows.append((frame, pid, xtl, ytl, xbr - xtl, ybr - ytl, role, math.nan, math.nan, -tnum))
    try:
        return _build(path, "cvat", labelled, rows)
    except InputError as exc:
        raise InputError(path, exc.problem) from None


# --- detection -----------------------------------------------------------------------------


def first_line(path: Path) -> str:
    """The first line of a text file that is neither blank nor a '#' comment ("" when none)."""
    try:
        with open(path, encoding="utf-8-sig") as fh:
            for raw in fh:
                if raw.strip() and not raw.lstrip().startswith("#"):
                    return raw.strip()
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(path, "not a text file") from None
    return ""


def detect_format(path: Path) -> str:
    """``"cvat"``, ``"native"`` or ``"mot"`` from the file's name and first line."""
    if path.suffix.lower() == ".xml":
        return "cvat"
    head = first_line(path)
    if head.startswith("<"):
        return "cvat"
    fields = [f.strip().lower() for f in head.split(",")]
    if "frame" in fields and "role" in fields:
        return "native"
    try:
        [float(f) for f in fields]
    except ValueError:
        raise InputError(path, "unrecognised ground truth: expected a native CSV (header frame,id,x,y,w,h,role), "
                         "MOT gt.txt or CVAT for video 1.1 XML", line=1) from None
    return "mot"


def read_ground_truth(path: str | Path, *, roles: str | Path | None = None) -> GroundTruth:
    """Read any supported ground truth; ``path`` may be a MOT sequence folder (``gt/gt.txt``)."""
    path = Path(path)
    if path.is_dir():
        for candidate in (path / "gt" / "gt.txt", path / "gt.txt"):
            if candidate.is_file():
                path = candidate
                break
        else:
            raise InputError(path, "folder has no gt/gt.txt")
    if not path.is_file():
        raise InputError(path, "ground-truth file not found")
    fmt = detect_format(path)
    if fmt != "mot" and roles is not None:
        raise InputError(roles, f"a roles file is only used with MOT ground truth; {path} is {fmt}")
    if fmt == "cvat":
        gt = read_cvat(path)
    elif fmt == "native":
        gt = read_native(path)
    else:
        gt = read_mot(path, roles)
    if not len(gt.frames):  # nothing to score: an empty table with exit 0 would look like a result
        raise InputError(path, "ground truth labels no frame (the file holds no rows)")
    return gt
