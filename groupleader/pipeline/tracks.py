"""Roles and groups from given trajectories, no video: ``groupleader analyze-tracks``.

Input: MOTChallenge tracker output (``frame,id,x,y,w,h[,score,...]``, boxes in pixels) or an
OpenTraj / BIWI ``obsmat.txt`` (``frame id x z y vx vz vy``, ground plane in metres), with an
optional ``H.txt`` (image -> world homography). The matching-free part of the pipeline runs on
them: the activeness filter and the role logic (:func:`groupleader.pipeline.video.make_role_logic`);
the input's person ids are the ``track_id`` s of the run folder, so it joins the input on
``frame, track_id``.

The logics measure distances in box heights and use each box's motion share; trajectories have
neither, so boxes are synthesised (:class:`groupleader.roles.params.TracksParams`): the feet (bottom
centre) at the position, height = ``body_height`` in the position's unit (metres x
``units_per_metre`` without a homography; with one, the position in image pixels and the height
``body_height`` times the ground plane's local scale in px per metre there), width
``box_aspect`` x height. The motion share is that of a rigid box shifted by the frame's
displacement, ``min(1, 2 d / w)``; the paper's motion box (4.1) is the bounding rectangle of the
boxes whose share reaches ``motion_share``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groupleader.core.errors import InputError
from groupleader.core.params import to_dict
from groupleader.core.types import Detections, Frame, FrameResult, MotionBox
from groupleader.io.outputs import RunWriter
from groupleader.roles.common import per_person
from groupleader.roles.params import RoleParams, TracksParams


@dataclass
class Trajectories:
    """Positions of people over frames, one row per (frame, person), sorted by frame then id.

    frame: (N,) int. ids: (N,) int. xywh: (N, 4) float boxes. kind: ``mot`` or ``obsmat``;
    unit: ``px`` or ``m``.
    """

    frame: np.ndarray
    ids: np.ndarray
    xywh: np.ndarray
    kind: str
    unit: str

    def __len__(self) -> int:
        return len(self.frame)


def _load_table(path: Path) -> tuple[np.ndarray, str, np.ndarray]:
    """(rows, cols) float table, its kind (from the separator and the column count) and each
    row's line number in the file (for one-line errors)."""
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise InputError(path, "not a text trajectory file") from None
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(path, "no trajectory rows")
    comma = "," in lines[0][1]
    rows, numbers = [], []
    for k, (n, line) in enumerate(lines, 1):
        parts = line.split(",") if comma else line.split()
        try:
            rows.append([float(v) for v in parts[:8]])
            numbers.append(n)
        except ValueError:
            if k == 1 and comma:  # a header row
                continue
            raise InputError(path, f"not numbers: {line.strip()[:60]!r}", line=n) from None
    if not rows:
        raise InputError(path, "no trajectory rows (only a header)")
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        first = len(rows[0])
        n = next(m for r, m in zip(rows, numbers) if len(r) != first)
        raise InputError(path, f"rows have {sorted(widths)} columns; expected one count (line {numbers[0]} has "
                               f"{first})", line=n)
    width = widths.pop()
    if comma:
        if width < 6:
            raise InputError(path, f"MOTChallenge rows need frame,id,x,y,w,h; got {width} columns")
        return np.array(rows), "mot", np.array(numbers)
    if width != 8:
        raise InputError(path, f"obsmat rows need 8 columns (frame id x z y vx vz vy); got {width}")
    return np.array(rows), "obsmat", np.array(numbers)


def read_homography(path: str | Path) -> np.ndarray:
    """3x3 image -> world homography (OpenTraj ``H.txt``)."""
    path = Path(path)
    try:
        h = np.loadtxt(path)
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot read a 3x3 homography ({exc})") from None
    if h.shape != (3, 3) or not np.isfinite(h).all() or abs(np.linalg.det(h)) < 1e-15:
        raise InputError(path, f"expected an invertible 3x3 matrix, got shape {h.shape}")
    return h


def world_to_image(world: np.ndarray, homography: np.ndarray) -> np.ndarray:
    """(N, 2) ground-plane x, y (m) -> (N, 2) image u (column), v (row) in px.

    OpenTraj's BIWI/UCY homographies map image (row, column) to world: ``p = inv(H) @ [x, y, 1]``
    gives the row in ``p[0]`` and the column in ``p[1]`` (checked on the reference frames).
    """
    inv = np.linalg.inv(homography)
    p = np.c_[world, np.ones(len(world))] @ inv.T
    p = p[:, :2] / p[:, 2:3]
    return p[:, ::-1].copy()


def ground_scale(world: np.ndarray, homography: np.ndarray, *, step: float = 0.25) -> np.ndarray:
    """(N, 2) world points -> (N,) local image scale in px per metre: the square root of the
    area ratio of a small ground square's image (the Jacobian determinant, by differences)."""
    a = world_to_image(world, homography)
    bx = world_to_image(world + [step, 0.0], homography) - a
    by = world_to_image(world + [0.0, step], homography) - a
    return np.sqrt(np.abs(bx[:, 0] * by[:, 1] - bx[:, 1] * by[:, 0])) / step


def read_trajectories(path: str | Path, *, homography: str | Path | np.ndarray | None = None,
                      params: TracksParams = TracksParams()) -> Trajectories:
    """Read MOTChallenge tracker output or an obsmat file into synthesised boxes (see module)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such trajectory file")
    table, kind, lines = _load_table(path)
    frame = table[:, 0]
    bad = ~((frame == np.round(frame)) & (frame >= 0))
    if bad.any():
        raise InputError(path, f"frame numbers must be whole and >= 0, got {frame[bad][0]:g}",
                         line=int(lines[bad][0]))
    frame = frame.astype(int)
    ids = table[:, 1].astype(int)
    if kind == "mot":
        if homography is not None:
            raise InputError(path, "a homography applies to obsmat ground-plane input, not to pixel boxes")
        if (ids < 0).all():
            raise InputError(path, "every id is negative: detections without identities (a MOTChallenge det.txt), "
                                   "not tracks; analyze-tracks needs tracker output (run groupleader analyze on the video instead)")
        xywh = table[:, 2:6].copy()
        small = (xywh[:, 2:] <= 0).any(axis=1)
        if small.any():
            k = int(np.flatnonzero(small)[0])
            raise InputError(path, f"box widths and heights must be > 0, got {xywh[k, 2]:g}x{xywh[k, 3]:g}",
                             line=int(lines[k]))
        unit = "px"
    else:
        world = table[:, [2, 4]]
        if homography is not None:
            hmat = homography if isinstance(homography, np.ndarray) else read_homography(homography)
            feet = world_to_image(world, hmat)
            height = params.body_height * ground_scale(world, hmat)
            unit = "px"
        else:
            feet = world * params.units_per_metre
            height = np.full(len(world), params.body_height * params.units_per_metre)
            unit = "m"
        width = params.box_aspect * height
        xywh = np.c_[feet[:, 0] - width / 2, feet[:, 1] - height, width, height]
    if frame.min() == 0:  # frames are 1-based in every table here
        frame = frame + 1
    order = np.lexsort((ids, frame))
    frame, ids, xywh, lines = frame[order], ids[order], xywh[order], lines[order]
    dup = (np.diff(frame) == 0) & (np.diff(ids) == 0)
    if dup.any():
        k = int(np.flatnonzero(dup)[0])
        raise InputError(path, f"person {ids[k]} appears twice on frame {frame[k]} (first on line {lines[k]})",
                         line=int(lines[k + 1]))
    return Trajectories(frame, ids, xywh, kind, unit)


def interpolate(traj: Trajectories, *, max_gap: int) -> Trajectories:
    """Fill each person's frames between two samples at most ``max_gap`` frames apart by
    straight lines (boxes too), so every frame of the span has a row."""
    frames, ids, boxes = [], [], []
    for fs, ibs, bs in per_person(traj.frame, traj.ids, traj.xywh):
        frames.append(fs)
        ids.append(ibs)
        boxes.append(bs)
        gaps = np.diff(fs)
        fill = np.flatnonzero((gaps > 1) & (gaps <= max_gap))
        for k in fill:
            n = int(gaps[k])
            t = np.arange(1, n) / n
            frames.append(fs[k] + np.arange(1, n))
            ids.append(np.full(n - 1, ibs[k]))
            boxes.append(bs[k] + t[:, None] * (bs[k + 1] - bs[k]))
    frame, pid, xywh = np.concatenate(frames), np.concatenate(ids), np.concatenate(boxes)
    order = np.lexsort((pid, frame))
    return Trajectories(frame[order], pid[order], xywh[order], traj.kind, traj.unit)


def motion_shares(traj: Trajectories) -> np.ndarray:
    """(N,) per-box motion share substitute: ``min(1, 2 d / w)`` for the box centre's shift d
    since the person's previous row (0 on their first row, or after a gap: ``d`` is per frame)."""
    order = np.lexsort((traj.frame, traj.ids))
    f, i, b = traj.frame[order], traj.ids[order], traj.xywh[order]
    c = b[:, :2] + b[:, 2:] / 2
    d = np.zeros(len(f))
    same = i[1:] == i[:-1]
    step = np.maximum(1, f[1:] - f[:-1])
    d[1:] = np.where(same, np.hypot(*(c[1:] - c[:-1]).T) / step, 0.0)
    share = np.minimum(1.0, 2.0 * d / np.maximum(b[:, 2], 1e-9))
    out = np.empty(len(f))
    out[order] = share
    return out


def _motion_box(xywh: np.ndarray) -> MotionBox | None:
    if not len(xywh):
        return None
    x0, y0 = np.floor(xywh[:, :2].min(axis=0))
    x1, y1 = np.ceil((xywh[:, :2] + xywh[:, 2:]).max(axis=0))
    return MotionBox(int(x0), int(y0), int(x1 - x0), int(y1 - y0))


def frames_of(traj: Trajectories, shares: np.ndarray, *, dense: bool):
    """Yield ``(frame, Detections)`` in frame order; with ``dense`` every frame
    from the first to the last, empty ones included (as a video would have them)."""
    starts = np.flatnonzero(np.r_[True, traj.frame[1:] != traj.frame[:-1]])
    ends = np.r_[starts[1:], len(traj)]
    present = {int(traj.frame[s]): (s, e) for s, e in zip(starts, ends)}
    if not len(traj):
        return
    numbers = range(int(traj.frame[0]), int(traj.frame[-1]) + 1) if dense else sorted(present)
    for n in numbers:
        span = present.get(n)
        if span is None:
            yield n, Detections.empty()
            continue
        s, e = span
        dets = Detections(traj.xywh[s:e], np.ones(e - s), traj.ids[s:e], motion=shares[s:e])
        yield n, dets


def frame_rate(traj: Trajectories, params: TracksParams) -> float:
    """Frames per second of the file's frame numbers: ``fps``, or for obsmat input with
    ``sample_seconds`` set, the median frame step between a person's samples over that time."""
    if traj.kind != "obsmat" or params.sample_seconds <= 0 or len(traj) < 2:
        return params.fps
    order = np.lexsort((traj.frame, traj.ids))
    f, i = traj.frame[order], traj.ids[order]
    steps = np.diff(f)[np.diff(i) == 0]
    steps = steps[steps > 0]
    return float(np.median(steps)) / params.sample_seconds if len(steps) else params.fps


def tracks_params(overrides: dict[str, str], *, mode: str | None = None) -> tuple[RoleParams, TracksParams]:
    """RoleParams and TracksParams from ``{"roles.x": v, "tracks.y": v}`` overrides (``--set``)."""
    import dataclasses

    from groupleader.core.params import _coerce
    from groupleader.pipeline.params import AnalyzeParams

    roles = {k: v for k, v in overrides.items() if k.startswith("roles.")}
    if mode:
        roles.setdefault("roles.mode", mode)
    other = sorted(k for k in overrides if not k.startswith(("roles.", "tracks.")))
    if other:
        raise KeyError(f"analyze-tracks takes roles.* and tracks.* parameters, not {', '.join(other)}")
    role_params = AnalyzeParams().with_overrides(roles).roles
    tracks = TracksParams()
    names = {f.name for f in dataclasses.fields(tracks)}
    for key, value in overrides.items():
        if key.startswith("tracks."):
            name = key.partition(".")[2]
            if name not in names:
                raise KeyError(f"unknown parameter {key!r}; tracks has: {', '.join(sorted(names))}")
            tracks = dataclasses.replace(tracks, **{name: _coerce(value, getattr(tracks, name))})
    return role_params, tracks


#: The role logics that name at most one group in a video: the paper's Table 1 knows one group
#: ("a set of people having one leader", 4.2), and its exponential variant (6.6) keeps that.
ONE_GROUP_LOGICS = ("paper", "exponential")


def trajectory_overrides(sets: dict[str, str], *, roles: str | None = None,
                         pedestrians: bool | None = None) -> dict[str, str]:
    """The ``--set`` overrides of ``analyze-tracks`` with its defaults for trajectories added:
    the ``ours`` logic with the passers-by preset (``params.PEDESTRIANS``: each pair judged on
    its whole common time), which finds every group in a file, unless ``roles`` names another
    logic (the paper's, frame by frame, as on video). ``pedestrians``: force the preset on (True)
    or off (False); None = on exactly when the logic is ``ours``. Explicit ``sets`` win, and a
    frame rate given (``tracks.fps``) wins over the one the preset derives from the samples."""
    from groupleader.pipeline.params import PEDESTRIANS

    mode = sets.get("roles.mode", roles or "ours")
    flat = dict(sets)
    if pedestrians if pedestrians is not None else mode == "ours":
        preset = {k: str(v) for k, v in PEDESTRIANS.items()}
        if "tracks.fps" in flat:
            preset.pop("tracks.sample_seconds")
        flat = {**preset, **flat}
    flat.setdefault("roles.mode", mode)
    return flat


def group_limit_note(roles: RoleParams, tracks: TracksParams) -> str | None:
    """One line when the logic in use cannot report more than one group (None otherwise):
    groups.csv will then hold at most one group however many walk in the file."""
    if tracks.groups != "logic":  # the whole-file pair decision names every group it links
        return None
    if roles.mode in ONE_GROUP_LOGICS:
        return (f"note: the {roles.mode} role logic reports at most one group per video (the paper's one guided "
                f"group, 4.2); for every group in the file run without --roles (ours, --pedestrians)")
    return None


def analyze_tracks(path: str | Path, *, out_dir: Path, roles: RoleParams = RoleParams(),
                   tracks: TracksParams = TracksParams(), homography: str | Path | None = None,
                   motion_share: float | None = None, logic=None) -> dict:
    """Run the activeness filter and the role logic over a trajectory file into ``out_dir``
    (detections.csv, groups.csv, motion.csv, leader.csv (empty: no tracker without video),
    frames.csv, params.json). Returns a summary: frames, rows, seconds. ``logic``: a role logic
    object to use instead of the one ``roles.mode`` names (benchmarks wrap one); with
    ``tracks.groups=pairs`` or ``learned`` the groups and roles are decided on the whole file
    first (:mod:`groupleader.roles.ours_groups`)."""
    from groupleader.roles.common import ActivenessFilter

    began = time.perf_counter()
    traj = read_trajectories(path, homography=homography, params=tracks)
    fps = frame_rate(traj, tracks)
    if tracks.interpolate:
        traj = interpolate(traj, max_gap=tracks.max_gap)
    shares = motion_shares(traj)
    threshold = tracks.motion_share if motion_share is None else motion_share
    meta = {"source": {"path": str(path), "kind": f"tracks-{traj.kind}", "unit": traj.unit,
                       "homography": None if homography is None else str(homography), "fps": fps,
                       "start": int(traj.frame[0]) if len(traj) else 1},
            "params": {"roles": to_dict(roles), "tracks": to_dict(tracks)},
            "total_frames": int(traj.frame[-1] - traj.frame[0] + 1) if len(traj) else 0}
    writer = RunWriter(Path(out_dir), meta=meta)
    activeness = ActivenessFilter(params=roles)
    if logic is None and tracks.groups in ("pairs", "learned"):
        from groupleader.roles.ours_groups import decide

        logic = decide(traj.frame, traj.ids, traj.xywh, fps=fps, tracks=tracks, roles=roles)
    if logic is None:
        from groupleader.pipeline.video import make_role_logic  # imports the video stages: only when needed

        logic = make_role_logic(roles)
    blank = np.zeros((1, 1, 3), np.uint8)
    frame0 = int(traj.frame[0]) if len(traj) else 1
    boxes: dict[int, MotionBox | None] = {}
    rows = 0
    error = None

    def emit(released) -> None:
        nonlocal rows
        for index, dets in released:
            activeness.observe(dets, index)
            t = int(round((index - frame0) * 1e9 / fps))
            writer.write(FrameResult(Frame(index, t, blank), boxes.pop(index, None), dets))
            rows += len(dets)

    try:
        for n, dets in frames_of(traj, shares, dense=tracks.interpolate):
            dets = dets[activeness.keep(dets)]
            box = _motion_box(dets.xywh[dets.motion >= threshold])
            boxes[n] = box
            emit(logic.update(n, dets, box))
        emit(logic.flush())
    except (Exception, KeyboardInterrupt) as exc:
        error = exc
        raise
    finally:
        writer.close(partial=error is not None, error=None if error is None else str(error) or type(error).__name__,
                     extra={"annotated_frames": None, "resolved": {}})
    return {"frames": writer.frames, "rows": rows, "people": int(len(np.unique(traj.ids))),
            "seconds": time.perf_counter() - began}
