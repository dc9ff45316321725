"""Same bytes under load: analyze on a busy machine with many threads equals a quiet single-thread run.

Two helper processes spin on the CPU for the whole contended run (on this project's 2-core
machines that leaves the run a fraction of a core), OpenCV gets 8 threads, HOG runs on 3
threads over frames in flight with decoding ahead, and the HOG pyramid is scored level by level
on its own thread pool (``hog.auto_levels``). The reference runs with OpenCV on one thread,
HOG and decoding in the calling thread and the level pool on one thread. Every table of the
run folder must be byte-identical, and ``params.json`` identical except the two thread counts.

Each run covers the threaded stages: HOG, Lucas-Kanade propagation (``detect_every`` 2), the
leader tracker and Farneback heading, and in the second parameter set interpolation and the
``ours`` role logic.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import groupleader.detect.people
from groupleader.detect.pyramid import LevelDetector
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.video import analyze

FRAMES = 16
COMMON = {"hog.scale": 1.1, "hog.max_width": 480, "hog.auto_levels": True, "hog.auto_frames": 2,
          "hog.levels_margin": 1, "pipeline.detect_every": 2}
VARIANTS = {
    "lk": {},
    "interpolate-ours": {"pipeline.propagate": "interpolate", "roles.mode": "ours", "roles.ours_latency": 5},
}
THREADS = ("pipeline.hog_threads", "pipeline.decode_ahead")


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> Path:
    from groupleader.synth.render import iter_scenario_frames

    folder = tmp_path_factory.mktemp("contention") / "img"
    folder.mkdir()
    # Frames 21..36 of the transitory scene: everyone walks, HOG finds 3-4 people a frame.
    for k, (_, image, _) in enumerate(iter_scenario_frames("transitory", frames=FRAMES + 20)):
        if k >= 20:
            cv2.imwrite(str(folder / f"{k - 19:06d}.png"), image)
    return folder


def _run(clip: Path, out: Path, overrides: dict, *, opencv_threads: int, hog_threads: int) -> dict[str, bytes]:
    params = AnalyzeParams().with_overrides({**COMMON, **overrides, "pipeline.hog_threads": hog_threads,
                                             "pipeline.decode_ahead": 4 if hog_threads else 0})
    before = cv2.getNumThreads()
    cv2.setNumThreads(opencv_threads)
    try:
        analyze(clip, out_dir=out, params=params, progress=False)
    finally:
        cv2.setNumThreads(before)
    tables = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.suffix == ".csv"}
    meta = json.loads((out / "params.json").read_text())
    for key in THREADS:
        stage, field = key.split(".")
        del meta["params"][stage][field]
    meta.pop("params_hash")  # a hash of every parameter, the thread counts included
    assert meta["partial"] is False
    return {**tables, "params.json": json.dumps(meta, sort_keys=True).encode()}


def _spinners(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_busy_many_threads_equals_quiet_single_thread(clip, tmp_path, monkeypatch, variant):
    overrides = VARIANTS[variant]

    class OneThreadLevels(LevelDetector):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **{**kwargs, "threads": 1})

    with monkeypatch.context() as m:
        m.setattr(groupleader.detect.people, "LevelDetector", OneThreadLevels)
        quiet = _run(clip, tmp_path / "quiet", overrides, opencv_threads=1, hog_threads=0)
    helpers = _spinners(2)
    try:
        busy = _run(clip, tmp_path / "busy", overrides, opencv_threads=8, hog_threads=3)
        assert all(h.poll() is None for h in helpers), "the helpers stopped before the run ended"
    finally:
        for h in helpers:
            h.kill()
            h.wait()
    meta = json.loads(quiet["params.json"])
    assert meta["frames_processed"] == FRAMES and meta["resolved"]["hog.min_level"] >= 1  # levels skipped
    # The comparison is about real output: people found (3-4 a frame), motion boxes, a leader
    # followed by the tracker with a heading.
    assert len(quiet["detections.csv"].decode().splitlines()) > 3 * FRAMES
    assert sum(line.split(",")[1] != "" for line in quiet["motion.csv"].decode().splitlines()[1:]) > FRAMES // 2
    assert sum(line.split(",")[1] != "" for line in quiet["leader.csv"].decode().splitlines()[1:]) > FRAMES // 2
    assert sorted(busy) == sorted(quiet)
    for name in quiet:
        assert busy[name] == quiet[name], f"{name} differs under load"


def test_hog_windows_do_not_depend_on_the_thread_count(clip):
    """The premise of the above at the detector's level: the pyramid scored level by level on 1, 2
    and 8 threads gives the boxes and weights of a one-thread ``detectMultiScale`` bit for bit;
    only their order may change. (``detectMultiScale`` itself on several threads may pair a box
    with another window's weight; see groupleader.detect.people.)"""
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    images = [cv2.imread(str(p)) for p in sorted(clip.iterdir())[::8]]
    args = dict(hit_threshold=0.0, win_stride=(8, 8), padding=(16, 16), scale=1.1, group_threshold=2)

    def rows(found):
        return sorted(zip(map(tuple, np.asarray(found[0]).reshape(-1, 4).tolist()),
                          np.asarray(found[1]).reshape(-1).tolist()))

    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        reference = [rows(hog.detectMultiScale(image, hitThreshold=0.0, winStride=(8, 8), padding=(16, 16),
                                               scale=1.1, groupThreshold=2)) for image in images]
    finally:
        cv2.setNumThreads(before)
    assert sum(map(len, reference)) >= 2 * len(images)
    helpers = _spinners(2)
    try:
        for threads in (1, 2, 8):
            levels = LevelDetector(hog, **args, threads=threads)
            assert [rows(levels.detect(image)) for image in images] == reference, f"{threads} threads"
    finally:
        for h in helpers:
            h.kill()
            h.wait()
