"""The run folder: ``detections.csv``, ``motion.csv``, ``leader.csv``, ``frames.csv``, ``groups.csv``,
``params.json``.

``groups.csv`` (frame, group_id, track_id, role) has one row for every person the role logic put
in a group on that frame (``Detections.group_ids`` >= 0), sorted by group then track id; group ids
persist across frames, so a group's rows over the whole run are the rows with its id.

``frames.csv`` (frame, time_ns) keeps each frame's time (an MCAP message's log time, a video
frame's own presentation time in its container, so variable frame rates are kept, or
``(frame - 1) / fps`` for image folders and with ``--fps``); the other tables join it on
``frame``, so they stay byte-identical whether the same frames came from a log or from a folder.

Tables are streamed row by row into ``*.partial`` files and renamed into place when the run
closes, only after they were flushed, synced to disk and closed without error, so a table is
whole or absent; a run that stops early keeps what it computed and says so in ``params.json``
(``"partial": true`` with the reason). ``params.json`` is first written as ``"partial": true``
("unfinished") when the run starts, so a folder whose run was killed, or whose final
``params.json`` could not be written (a full disk), still says it is not whole. A write error
(a full disk) drops the table it hit and marks the run partial with a reason naming the file. Numbers are written with fixed
precision so the same input and parameters give byte-identical files.

A run is written into a sibling folder ``.<name>.incoming`` and swapped with the run folder when
it closes (one atomic exchange where the system has it), so the folder holds either the earlier
run or the new one, never a mix: no earlier table or ``annotated.mp4`` survives a re-run, and a
run killed before it closes leaves the earlier run untouched beside the ``.incoming`` folder
(which ``evaluate`` notices). ``params.json`` records the parameter hash and each table's SHA-256
(:mod:`groupleader.io.provenance`).
"""

from __future__ import annotations

import csv
import ctypes
import ctypes.util
import json
import os
import shutil
from pathlib import Path
from typing import Any

from groupleader.core.errors import ProcessingError
from groupleader.core.types import FrameResult
from groupleader.core.version import __version__
from groupleader.io.provenance import incoming_dir, params_hash, table_hashes

DETECTION_COLUMNS = ["frame", "track_id", "x", "y", "w", "h", "score", "role", "tag"]
MOTION_COLUMNS = ["frame", "x", "y", "w", "h"]
FRAME_COLUMNS = ["frame", "time_ns"]
GROUP_COLUMNS = ["frame", "group_id", "track_id", "role"]
#: ``camera.csv``, written only when the camera was found to move (``motion.compensate``): the
#: camera's estimated similarity from the frame before (x' = scale R(rotation) x + (tx, ty)), the
#: corners that agreed with it, and whether the frame was compensated.
CAMERA_COLUMNS = ["frame", "compensated", "scale", "rotation_deg", "tx", "ty", "inliers"]
#: ``regions.csv``, written only when HOG scanned regions (``pipeline.detect_regions = people``):
#: one row per crop of each keyframe, or one row with ``full`` 1 and no box for a keyframe scanned
#: whole; for ``render``'s debug layer.
REGION_COLUMNS = ["frame", "full", "x", "y", "w", "h"]
#: ``source``: tracker / detection (a box) or lost / none (empty box, psr and heading fields).
LEADER_COLUMNS = ["frame", "source", "track_id", "x", "y", "w", "h", "psr", "lost", "heading_dx", "heading_dy",
                  "magnitude"]


def _f(value: float | None, digits: int = 2) -> str:
    return "" if value is None else f"{value:.{digits}f}"


#: params.json while a run is under way (and after it was killed).
UNFINISHED = "unfinished: the run did not finish (still running, or killed)"


class WriteError(ProcessingError):
    """An output could not be written (a full disk, a lost mount): names the file."""

    def __init__(self, path: Path, exc: OSError | str):
        self.path = Path(path)
        why = exc if isinstance(exc, str) else f"cannot write ({exc.strerror or exc})"
        super().__init__(f"{path}: {why}; the run folder is marked partial")


def commit(handle, tmp: Path, final: Path) -> None:
    """Flush, fsync and close ``handle`` (open on ``tmp``), then rename ``tmp`` to ``final``; on
    any error nothing is renamed, ``tmp`` is removed and the OSError goes on."""
    try:
        try:
            handle.flush()
            os.fsync(handle.fileno())
        finally:
            handle.close()  # also when flushing failed: releases the descriptor
        os.replace(tmp, final)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to a temporary name, sync it, then rename: the file is whole or absent."""
    tmp = path.with_name(path.name + ".partial")
    handle = open(tmp, "w")
    try:
        handle.write(json.dumps(data, indent=2, sort_keys=True) + "\n")
    except OSError:
        try:
            handle.close()
        except OSError:
            pass
        tmp.unlink(missing_ok=True)
        raise
    commit(handle, tmp, path)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError, TypeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    return renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


def replace_folder(new: Path, out: Path) -> None:
    """Put folder ``new`` in the place of ``out`` (which may not exist) and delete the old one."""
    if not out.exists():
        os.replace(new, out)
        return
    if _exchange(new, out):
        shutil.rmtree(new)
        return
    # No atomic exchange: two renames; a kill between them leaves the new run at .incoming and the
    # old one at .old, never a mix in ``out``.
    old = out.with_name(f".{out.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    os.replace(out, old)
    os.replace(new, out)
    shutil.rmtree(old)


class RunWriter:
    """Streams FrameResults into a new run folder that replaces ``out_dir`` when it closes.

    ``work_dir`` is where the run is written meanwhile (other writers, such as the annotated
    video, put their files there too). ``keep``: names of entries of an existing ``out_dir``
    carried into the new run (the demo's rendered scene, an input, not an output).
    """

    TABLES = ("detections", "motion", "leader", "frames", "groups")

    def __init__(self, out_dir: Path, *, meta: dict[str, Any], keep: tuple[str, ...] = ()):
        self.out_dir = Path(out_dir)
        self.work_dir = incoming_dir(self.out_dir)
        self.keep = tuple(keep)
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise NotADirectoryError(20, "not a folder", str(self.out_dir))
        # Left by a run that was killed before it closed: never part of this one.
        shutil.rmtree(self.work_dir, ignore_errors=True)
        self.work_dir.mkdir()
        self.meta = dict(meta)
        if isinstance(self.meta.get("params"), dict):
            self.meta["params_hash"] = params_hash(self.meta["params"])
        self.frames = 0
        self._camera_rows: list[str] = []  # camera.csv, kept until close: written only if it moved
        self._camera_used = 0
        self._region_rows: list[str] = []  # regions.csv, kept until close: written only if regions ran
        self._files = {}
        self._writers = {}
        self.failed: dict[str, str] = {}  # table -> "path: reason" of a write error
        # Until close() the new run's own params.json says it is unfinished.
        params = self.work_dir / "params.json"
        try:
            write_json_atomic(params, dict(self.meta, groupleader_version=__version__, frames_processed=0,
                                           partial=True, error=UNFINISHED))
        except OSError as exc:
            raise WriteError(params, exc) from None
        for name, columns in zip(self.TABLES, (DETECTION_COLUMNS, MOTION_COLUMNS, LEADER_COLUMNS, FRAME_COLUMNS,
                                                   GROUP_COLUMNS)):
            path = self.work_dir / f"{name}.csv.partial"
            try:
                handle = open(path, "w", newline="")
                self._files[name] = handle
                self._writers[name] = csv.writer(handle, lineterminator="\n")
                self._writers[name].writerow(columns)
            except OSError as exc:
                self._fail(name, exc)

    def _fail(self, name: str, exc: OSError) -> None:
        """A write error on table ``name``: stop writing it and raise WriteError naming it."""
        path = self.work_dir / f"{name}.csv.partial"
        self.failed.setdefault(name, f"{path}: {exc.strerror or exc}")
        self._writers.pop(name, None)
        raise WriteError(path, exc) from None

    def _rows(self, name: str, rows: list[list]) -> None:
        writer = self._writers.get(name)
        if writer is None:
            return
        try:
            writer.writerows(rows)
        except OSError as exc:
            self._fail(name, exc)

    def write(self, result: FrameResult) -> None:
        i = result.frame.index
        dets = result.detections
        m = result.motion
        lead = result.leader
        if lead is None:  # the leader tracker is off
            leader_row = [i] + [""] * (len(LEADER_COLUMNS) - 1)
        else:
            hx, hy = lead.heading if lead.heading is not None else (None, None)
            box = lead.box if lead.box is not None else (None,) * 4
            leader_row = [i, lead.source, -1 if lead.track_id is None else lead.track_id, *(_f(v) for v in box),
                          _f(lead.psr), int(lead.lost), _f(hx, 3), _f(hy, 3), _f(lead.magnitude, 3)]
        rows = {
            "frames": [[i, result.frame.time_ns]],
            "detections": [[i, int(tid), _f(box[0]), _f(box[1]), _f(box[2]), _f(box[3]), _f(score, 4), role, tag]
                           for box, score, tid, role, tag in zip(dets.xywh, dets.scores, dets.track_ids,
                                                                 dets.roles, dets.tags)],
            "motion": [[i] + (["", "", "", ""] if m is None else [m.x, m.y, m.w, m.h])],
            "leader": [leader_row],
            "groups": [[i, gid, tid, role] for gid, tid, role in
                       sorted((int(g), int(t), str(gr or r)) for g, t, r, gr in
                              zip(dets.group_ids, dets.track_ids, dets.roles, dets.group_roles) if g >= 0)],
        }
        if result.camera is not None:
            used, scale, rot, tx, ty, inliers = result.camera
            self._camera_rows.append(f"{i},{int(used)},{scale:.5f},{rot:.4f},{tx:.3f},{ty:.3f},{int(inliers)}")
            self._camera_used += int(used)
        if result.regions is not None:
            self._region_rows += ([f"{i},0,{x0},{y0},{x1 - x0},{y1 - y0}" for x0, y0, x1, y1 in result.regions]
                                  or [f"{i},1,,,,"])
        failure = None
        # Every table that still works gets this frame, so they all end on the same frame.
        for name in self.TABLES:
            try:
                self._rows(name, rows[name])
            except WriteError as exc:
                failure = failure or exc
        self.frames += 1
        if failure is not None:
            raise failure

    def _small_table(self, name: str, columns: list[str], rows: list[str]) -> None:
        """A table kept in memory until close (written only when it has something to say)."""
        path = self.work_dir / f"{name}.csv"
        try:
            tmp = path.with_name(path.name + ".partial")
            handle = open(tmp, "w")
            handle.write("\n".join([",".join(columns), *rows]) + "\n")
            commit(handle, tmp, path)
        except OSError as exc:
            self.failed[name] = f"{path}: {exc.strerror or exc}"

    def close(self, *, partial: bool = False, error: str | None = None, extra: dict | None = None) -> None:
        """Move the tables into place, write params.json (last, so its presence means done) with
        each table's hash, then let the new run replace the run folder.

        A table is renamed into place only after a successful flush, fsync and close; one that
        failed is removed (with any older table of that name, which would describe another run)
        and the run is marked partial with the failure as its reason. Raises WriteError naming
        the first file that failed, after writing what it could.
        """
        for name, handle in self._files.items():
            tmp, final = self.work_dir / f"{name}.csv.partial", self.work_dir / f"{name}.csv"
            if name in self.failed:
                try:
                    handle.close()
                except OSError:
                    pass
                tmp.unlink(missing_ok=True)
                final.unlink(missing_ok=True)
                continue
            try:
                commit(handle, tmp, final)
            except OSError as exc:
                self.failed[name] = f"{tmp}: {exc.strerror or exc}"
                final.unlink(missing_ok=True)
        self._files = {}
        if self._camera_used:
            self._small_table("camera", CAMERA_COLUMNS, self._camera_rows)
        if any(row.split(",")[1] == "0" for row in self._region_rows):
            self._small_table("regions", REGION_COLUMNS, self._region_rows)
        if self.failed:
            partial = True
            first = next(iter(self.failed.values()))
            error = error or f"cannot write {first}"
        meta = dict(self.meta, groupleader_version=__version__, frames_processed=self.frames,
                    partial=partial, error=error)
        if self.failed:
            meta["tables_not_written"] = sorted(self.failed)
        if extra:
            meta.update(extra)
        if self._camera_used:
            meta["camera_compensated_frames"] = self._camera_used
        meta["tables"] = table_hashes(self.work_dir)
        params = self.work_dir / "params.json"
        try:
            write_json_atomic(params, meta)
        except OSError as exc:
            # The new run stays at .incoming with its params.json of the start (partial,
            # unfinished), and the earlier run is left as it was: nothing says a half run is whole.
            raise WriteError(params, f"cannot write ({exc.strerror or exc}); the run into {self.out_dir} did not "
                                     "finish") from None
        for name in self.keep:
            if (self.out_dir / name).exists() and not (self.work_dir / name).exists():
                os.replace(self.out_dir / name, self.work_dir / name)
        replace_folder(self.work_dir, self.out_dir)
        if self.failed:
            name = next(iter(self.failed))
            raise WriteError(self.out_dir / f"{name}.csv", f"cannot write ({self.failed[name].split(': ', 1)[-1]})")


def seal_run(folder: Path, meta: dict[str, Any]) -> Path:
    """Write ``params.json`` for tables already in ``folder`` (made by another tool, or by hand in
    a test) with their hashes, as a finished run would: ``evaluate`` then scores it unchecked
    by ``--allow-partial``. Returns the params.json path."""
    folder = Path(folder)
    meta = dict(meta)
    meta.setdefault("partial", False)
    if isinstance(meta.get("params"), dict):
        meta.setdefault("params_hash", params_hash(meta["params"]))
    meta["tables"] = table_hashes(folder)
    write_json_atomic(folder / "params.json", meta)
    return folder / "params.json"
