"""A run folder is whole or says it is not: outputs that are inputs, two runs on one folder, full
disks, annotated.mp4 that did not come out, absurd playback rates."""

from __future__ import annotations

import errno
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from clitools import invoke, one_line

import groupleader
from groupleader.io.runfolder import lock_path

CODE = Path(groupleader.__file__).resolve().parents[1]  # the code under test, for subprocesses
ENV = dict(os.environ, PYTHONPATH=str(CODE))






def square(k, size=(120, 160)):
    img = np.full(size + (3,), 30, np.uint8)
    img[40:80, 2 * k:2 * k + 20] = 200
    return img


def write_video(path, n=20, fps=25):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (160, 120))
    for k in range(n):
        writer.write(square(k))
    writer.release()
    return path


def write_mcap(path, n=6, step_ns=40_000_000):
    from mcap_ros2.writer import Writer as Ros2Writer
    from test_mcap import ROS_IMAGE, T0

    with open(path, "wb") as f:
        writer = Ros2Writer(f, chunk_size=1024, compression="none")  # one frame per chunk, CRC the only check
        schema = writer.register_msgdef("sensor_msgs/msg/Image", ROS_IMAGE)
        for k in range(n):
            img = square(k, size=(24, 32))
            t = T0 + k * step_ns
            writer.write_message("/cam", schema, {
                "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "cam"},
                "height": 24, "width": 32, "encoding": "bgr8", "is_bigendian": 0, "step": 96,
                "data": img.tobytes()}, log_time=t, publish_time=t)
        writer.finish()
    return path


# --- item 1: an output that is an input -------------------------------------------------------

def test_mcap_out_equal_to_the_input_is_refused(tmp_path):
    log = write_mcap(tmp_path / "log.mcap")
    before = log.read_bytes()
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.mcap").symlink_to(log)
    for target in (log, tmp_path / "sub" / ".." / "log.mcap", tmp_path / "link.mcap",
                   tmp_path / "missing" / ".." / "log.mcap"):  # a folder the writer would create
        result, lines = invoke("analyze", log, "--out", tmp_path / "run", "-q", "--no-video", "--mcap-out", target)
        one_line(result, lines, 2, "--mcap-out", "would overwrite the input")
        assert log.read_bytes() == before
        assert not (tmp_path / "run").exists()


def test_run_folder_over_the_input_video_is_refused(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    video = write_video(run / "annotated.mp4")  # analysing a run's own annotated video into that run
    before = video.read_bytes()
    result, lines = invoke("analyze", video, "--out", run, "-q")
    one_line(result, lines, 2, "annotated.mp4", "would overwrite the input")
    assert video.read_bytes() == before and sorted(p.name for p in run.iterdir()) == ["annotated.mp4"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "annotated.mp4").symlink_to(video)
    # Not empty, so refused without --overwrite; with it, the link to the input is still refused.
    one_line(*invoke("analyze", video, "--out", other, "-q"), 2, "--overwrite")
    one_line(*invoke("analyze", video, "--out", other, "-q", "--overwrite"), 2, "would overwrite the input")
    assert video.read_bytes() == before


def test_evaluate_out_over_the_ground_truth_is_refused(tmp_path):
    video = write_video(tmp_path / "v.mp4", n=5)
    assert invoke("analyze", video, "--out", tmp_path / "run", "-q", "--no-video")[0].exit_code == 0
    gt = tmp_path / "gt.csv"
    gt.write_text("frame,id,x,y,w,h,role\n1,1,0,0,10,10,leader\n")
    before = gt.read_bytes()
    one_line(*invoke("evaluate", tmp_path / "run", "--gt", gt, "-o", tmp_path / "." / "gt.csv"), 2,
             "--output", "would overwrite the input")
    one_line(*invoke("compare", tmp_path / "run", "--gt", gt, "-o", tmp_path / "run" / "detections.csv"), 2,
             "--output", "would overwrite the input")
    assert gt.read_bytes() == before


# --- item 2: one run per folder ---------------------------------------------------------------

SLOW_RUN = """
import sys, time
from pathlib import Path
import numpy as np
from groupleader.pipeline.video import analyze
from groupleader.io.sources import Source
from groupleader.core.types import Frame

class Slow(Source):
    def __iter__(self):
        release = Path(sys.argv[2])
        for k in range(1, 61):
            # Holds the run (and its lock) open until the test has tried its second run, however
            # slowly that one starts on a loaded machine; 120 s at most.
            deadline = time.monotonic() + 120
            while k == 2 and not release.exists() and time.monotonic() < deadline:
                time.sleep(0.02)
            img = np.full((120, 160, 3), 30, np.uint8)
            img[40:80, 2 * k:2 * k + 20] = 200
            yield Frame(k, (k - 1) * 40_000_000, img)

analyze(Slow(Path("slow"), "images", 25.0, 60), out_dir=Path(sys.argv[1]), progress=False)
"""


def test_a_second_live_run_on_one_folder_stops_with_one_line(tmp_path):
    run = tmp_path / "run"
    release = tmp_path / "release"
    owner = subprocess.Popen([sys.executable, "-c", SLOW_RUN, str(run), str(release)], env=ENV,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not lock_path(run).exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert lock_path(run).exists(), owner.stderr.read() if owner.poll() is not None else "no lock"
        video = write_video(tmp_path / "v.mp4", n=5)
        second = subprocess.run([sys.executable, "-m", "groupleader", "analyze", str(video), "--out", str(run), "-q",
                                 "--no-video"], env=ENV, capture_output=True, text=True, timeout=120)
        assert owner.poll() is None, "the owner finished before the second run was tried"
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 2 and len(lines) == 1, second.stderr
        assert str(run) in lines[0] and f"pid {owner.pid}" in lines[0] and socket.gethostname() in lines[0]
    finally:
        release.touch()
        _, err = owner.communicate(timeout=120)
    assert owner.returncode == 0, err
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is False and meta["frames_processed"] == 60 and meta["source"]["path"] == "slow"
    assert len((run / "motion.csv").read_text().splitlines()) == 61  # the second run wrote nothing
    assert not lock_path(run).exists()


def test_a_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    run = tmp_path / "run"
    run.mkdir()
    stale = {"pid": dead.pid, "host": socket.gethostname(), "started": "2026-01-01T00:00:00"}
    lock_path(run).write_text(json.dumps(stale))
    video = write_video(tmp_path / "v.mp4", n=5)
    result, _ = invoke("analyze", video, "--out", run, "-q", "--no-video")
    assert result.exit_code == 0, result.output
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is False and meta["frames_processed"] == 5
    assert not lock_path(run).exists()


# --- item 3: full disks -----------------------------------------------------------------------

class _FullDisk(io.TextIOWrapper):
    """A text file whose disk fills after ``room`` bytes (as a write() returning ENOSPC)."""

    room = 200

    def write(self, text):
        if self.buffer.tell() + len(text) > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = super().write(text)
        super().flush()
        return n


def test_a_table_hitting_a_full_disk_is_not_renamed_and_the_run_says_why(tmp_path, monkeypatch):
    import builtins

    real_open = builtins.open

    def fake_open(path, mode="r", *args, **kw):
        if str(path).endswith("motion.csv.partial"):
            return _FullDisk(real_open(path, "wb", buffering=0), newline="", write_through=True)
        return real_open(path, mode, *args, **kw)

    monkeypatch.setattr("groupleader.io.outputs.open", fake_open, raising=False)
    video = write_video(tmp_path / "v.mp4", n=60)
    run = tmp_path / "run"
    result, lines = invoke("analyze", video, "--out", run, "-q", "--no-video")
    one_line(result, lines, 1, "motion.csv", "No space left on device", "partial")
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is True and "motion.csv" in meta["error"] and "No space left" in meta["error"]
    assert not (run / "motion.csv").exists() and not (run / "motion.csv.partial").exists()
    assert len((run / "frames.csv").read_text().splitlines()) == 1 + meta["frames_processed"]


def test_a_failed_sync_renames_nothing_and_leaves_the_folder_marked_unfinished(tmp_path, monkeypatch):
    video = write_video(tmp_path / "v.mp4", n=10)
    run = tmp_path / "run"
    real_fsync = os.fsync
    state = {"calls": 0}

    def fsync(fd):
        state["calls"] += 1
        if state["calls"] > 1:  # the opening params.json goes through; everything at the end fails
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr("groupleader.io.outputs.os.fsync", fsync)
    result, lines = invoke("analyze", video, "--out", run, "-q", "--no-video")
    one_line(result, lines, 1, "No space left on device")
    assert str(run) in lines[0]
    # Nothing was swapped in: no run folder claims the tables; the new run's own folder says
    # it did not finish, and evaluate would refuse it.
    assert not list(run.glob("*.csv")) and not list(run.glob("*.partial"))
    meta = json.loads((run.with_name(f".{run.name}.incoming") / "params.json").read_text())
    assert meta["partial"] is True and meta["error"].startswith("unfinished")


def _mount_tmpfs(where: Path, size: str) -> bool:
    where.mkdir()
    if shutil.which("mount") is None or os.geteuid() != 0:
        return False
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True)
    return done.returncode == 0


def test_a_real_full_disk(tmp_path):
    """A 192 KiB tmpfs: annotated.mp4 fills it. Before, an annotated.mp4 without its index was
    left and claimed in params.json, and the error line named no file."""
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "192k"):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        folder = tmp_path / "img"
        folder.mkdir()
        rng = np.random.default_rng(0)
        for k in range(1, 41):  # noise compresses badly: ~20 KiB a frame in mp4v
            cv2.imwrite(str(folder / f"{k:04d}.png"), rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
        run = disk / "run"
        done = subprocess.run([sys.executable, "-m", "groupleader", "analyze", str(folder), "--out", str(run), "-q",
                               "--set", "pipeline.track_leader=false"], env=ENV, capture_output=True, text=True,
                              timeout=120)
        lines = done.stderr.strip().splitlines()  # OpenCV's own warnings included, had there been any
        assert done.returncode == 1 and len(lines) == 1 and str(run) in lines[0], done.stderr
        assert not (run / "annotated.mp4").exists() and not (run / "annotated.partial.mp4").exists()
        meta = json.loads((run / "params.json").read_text())
        assert meta["partial"] is True
        if "annotated" in meta:  # the final params.json got written
            assert meta["annotated"]["written"] is False and meta["annotated_frames"] == 0
        for table in run.glob("*.csv"):  # whatever was renamed into place is whole
            rows = table.read_text().splitlines()
            assert rows and all(row.count(",") == rows[0].count(",") for row in rows)
    finally:
        subprocess.run(["umount", str(disk)], check=False)


# --- item 9: annotated.mp4 ---------------------------------------------------------------------

def test_absurd_source_rates_still_give_an_annotated_video(tmp_path):
    log = write_mcap(tmp_path / "ns.mcap", n=6, step_ns=1)  # log times a nanosecond apart
    run = tmp_path / "run"
    result, _ = invoke("analyze", log, "--out", run, "-q")
    assert result.exit_code == 0, result.output
    meta = json.loads((run / "params.json").read_text())
    assert meta["annotated"]["written"] is True and meta["annotated"]["playback_fps"] == 120
    assert "outside" in meta["annotated"]["note"] and meta["annotated_frames"] == 6
    cap = cv2.VideoCapture(str(run / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 6
    cap.release()
    video = write_video(tmp_path / "v.mp4", n=5)
    result, _ = invoke("analyze", video, "--out", tmp_path / "fast", "-q", "--fps", "100000")
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "fast" / "params.json").read_text())
    assert meta["annotated"] == {"written": True, "frames": 5, "playback_fps": 120.0, "source_fps": 100000.0,
                                 "note": "source rate 100000 fps is outside 1-120; annotated.mp4 plays at 120 fps"}


def test_a_writer_that_does_not_open_is_not_claimed(tmp_path, monkeypatch):
    class Closed:
        def __init__(self, *args):
            pass

        def isOpened(self):
            return False

        def write(self, image):
            pass

        def release(self):
            pass

    video = write_video(tmp_path / "v.mp4", n=5)
    monkeypatch.setattr("groupleader.render.annotate.cv2.VideoWriter", Closed)
    run = tmp_path / "run"
    result, lines = invoke("analyze", video, "--out", run, "-q")
    one_line(result, lines, 1, "annotated.mp4", "did not open")
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is True and meta["annotated"]["written"] is False and meta["annotated_frames"] == 0
    assert not (run / "annotated.mp4").exists()


def test_an_annotated_video_without_its_index_is_not_claimed(tmp_path, monkeypatch):
    real = cv2.VideoWriter

    class Cut:
        def __init__(self, path, *args):
            self.path = path
            self.w = real(path, *args)

        def isOpened(self):
            return self.w.isOpened()

        def write(self, image):
            self.w.write(image)

        def release(self):
            self.w.release()
            data = Path(self.path).read_bytes()
            Path(self.path).write_bytes(data[: len(data) // 2])  # the moov index never made it

    video = write_video(tmp_path / "v.mp4", n=10)
    monkeypatch.setattr("groupleader.render.annotate.cv2.VideoWriter", Cut)
    run = tmp_path / "run"
    result, lines = invoke("analyze", video, "--out", run, "-q")
    one_line(result, lines, 1, "annotated.mp4", "index")
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is True and meta["annotated"]["written"] is False
    assert not (run / "annotated.mp4").exists() and not (run / "annotated.partial.mp4").exists()


# --- item 5: MCAP chunk CRCs --------------------------------------------------------------------

def _flip_in_chunk(path: Path, chunk: int) -> tuple[int, int]:
    """Flip bytes inside the image data of the ``chunk``-th chunk (1-based, file order)."""
    from mcap.reader import SeekingReader

    with open(path, "rb") as f:
        indexes = sorted(SeekingReader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    ci = indexes[chunk - 1]
    data = bytearray(path.read_bytes())
    middle = ci.chunk_start_offset + ci.chunk_length // 2
    for k in range(middle, middle + 16):
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))
    return ci.chunk_start_offset, len(indexes)


def test_a_damaged_mcap_chunk_is_named_with_the_frames_lost(tmp_path):
    log = write_mcap(tmp_path / "log.mcap", n=8)
    good = tmp_path / "good"
    assert invoke("analyze", log, "--out", good, "-q", "--no-video")[0].exit_code == 0
    start, n_chunks = _flip_in_chunk(log, 3)
    assert n_chunks >= 6
    run = tmp_path / "run"
    result, lines = invoke("analyze", log, "--out", run, "-q", "--no-video")
    one_line(result, lines, 1, "log.mcap", f"chunk 3 of {n_chunks}", "CRC", "frame 3 lost")
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is True and "frame 3 lost" in meta["error"]
    # Every other frame is there, under its own number, with the same motion as the intact log's.
    rows = (run / "frames.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 4, 5, 6, 7, 8]
    intact = dict(r.split(",", 1) for r in (good / "frames.csv").read_text().splitlines()[1:])
    assert all(intact[r.split(",")[0]] == r.split(",", 1)[1] for r in rows)
