"""Every per-frame detection strategy gives the tables main's code gave before the strategies were
moved behind ``groupleader.detect.strategy`` (byte-identical), on a short synthetic clip.

The hashes below were written by the pipeline of commit 8594594 (before the move) with the
``paper`` role logic. A deliberate change to a stage changes them: regenerate with
``GROUPLEADER_PRINT_HASHES=1 pytest -q tests/test_detect_strategy.py -s`` and say why in the commit.
"""

from __future__ import annotations

import hashlib
import os

import cv2
import pytest
from conftest import write_transitory_clip

from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.video import analyze

SETS = {"hog.scale": 1.1, "roles.mode": "paper", "roles.state": "transitory"}
TABLES = ("detections", "motion", "leader", "frames", "groups")

# (pipeline options, sha256 of the five tables concatenated, first 16 hex digits)
CASES = [
    (dict(detect_every=1, detect_regions="frame", hog_threads=0), 'a3015df36782fe25'),
    (dict(detect_every=1, detect_regions="frame", hog_threads=2), 'a3015df36782fe25'),
    (dict(detect_every=1, detect_regions="motion", hog_threads=2), '4605177ab6735a97'),
    (dict(detect_every=3, propagate="lk", hog_threads=0), 'f04d0021731e736f'),
    (dict(detect_every=3, propagate="lk", hog_threads=2, detect_regions="motion"), 'b3e3c41f5c99de16'),
    (dict(detect_every=4, propagate="interpolate", hog_threads=0), '71da04066577cf33'),
    (dict(detect_every=4, propagate="interpolate", hog_threads=2, detect_regions="motion"), 'b720303c3562abd7'),
    (dict(detect_every=3, propagate="hold", hog_threads=2), '649cb77d48c1dacc'),
    (dict(detect_every=3, propagate="none", hog_threads=0, decode_ahead=0), '7b67040de340d781'),
    # OpenCV on one thread per caller: the same tables as with its own threads.
    (dict(detect_every=1, detect_regions="frame", hog_threads=2, opencv_threads=1), 'a3015df36782fe25'),
    (dict(detect_every=4, propagate="interpolate", hog_threads=2, opencv_threads=1), '71da04066577cf33'),
]


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    return write_transitory_clip(tmp_path_factory.mktemp("clip"), 12)


def tables_hash(out) -> str:
    digest = hashlib.sha256()
    for name in TABLES:
        digest.update((out / f"{name}.csv").read_bytes())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize("options,expected", CASES, ids=[",".join(f"{k}={v}" for k, v in o.items()) for o, _ in CASES])
def test_strategy_tables_match_main_before_the_move(tmp_path, clip, options, expected):
    params = AnalyzeParams().with_overrides({**SETS, **{f"pipeline.{k}": v for k, v in options.items()}})
    out = analyze(clip, out_dir=tmp_path / "run", params=params, progress=False)
    got = tables_hash(out)
    if os.environ.get("GROUPLEADER_PRINT_HASHES"):
        print(f"\n{options!r}: {got!r}")
        return
    rows = (out / "detections.csv").read_text().splitlines()
    assert len(rows) > 10  # the clip has people to carry, or the comparison says little
    assert got == expected


def _boxes_by_frame(out) -> dict[int, list[tuple[float, ...]]]:
    frames: dict[int, list] = {}
    for line in (out / "detections.csv").read_text().splitlines()[1:]:
        cells = line.split(",")
        frames.setdefault(int(cells[0]), []).append(tuple(map(float, cells[2:7])))
    return {k: sorted(v) for k, v in frames.items()}


@pytest.mark.parametrize("propagate", ["lk", "interpolate"])
def test_half_size_grey_keeps_hog_boxes_and_moves_carried_ones_little(tmp_path, clip, propagate):
    runs = {}
    for scale in (1.0, 0.5):
        params = AnalyzeParams().with_overrides({**SETS, "pipeline.detect_every": 3, "pipeline.propagate": propagate,
                                                 "pipeline.propagate_scale": scale, "pipeline.hog_threads": 0})
        runs[scale] = _boxes_by_frame(analyze(clip, out_dir=tmp_path / str(scale), params=params, progress=False))
    full, half = runs[1.0], runs[0.5]
    assert sorted(full) == sorted(half)
    carried, moved = 0, 0
    for frame in full:
        if (frame - 1) % 3 == 0:  # a keyframe: HOG's boxes, mapped to half size and back exactly
            assert full[frame] == half[frame]
        else:
            assert len(full[frame]) == len(half[frame])
            for a, b in zip(full[frame], half[frame]):
                assert max(abs(p - q) for p, q in zip(a[:4], b[:4])) < 4.0
                carried += 1
                moved += a != b
    assert carried > 5 and moved > 0  # the half-size grey frame was used


def test_opencv_threads_are_restored_after_the_run(tmp_path, clip):
    original = cv2.getNumThreads()
    cv2.setNumThreads(3)  # not what the run asks for, so restoring it is seen
    before = cv2.getNumThreads()
    seen = []
    params = AnalyzeParams().with_overrides({**SETS, "pipeline.opencv_threads": 1, "pipeline.detect_every": 4,
                                             "pipeline.propagate": "interpolate"})
    from groupleader.io.sources import open_source
    from groupleader.pipeline.video import run

    try:
        for _ in run(iter(open_source(clip)), params):
            seen.append(cv2.getNumThreads())
        after = cv2.getNumThreads()
    finally:
        cv2.setNumThreads(original)
    assert seen and set(seen) == {1}
    assert after == before == 3


def test_opencv_threads_cap_the_detector_built_for_the_run(monkeypatch, clip):
    # The HOG pyramid sizes its own thread pool from OpenCV's count when it is built, so the cap
    # must be in place by then, not only once frames flow.
    import groupleader.pipeline.video as pipeline

    sized = []

    class Recording(pipeline.PeopleDetector):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            sized.append(cv2.getNumThreads())

    monkeypatch.setattr(pipeline, "PeopleDetector", Recording)
    original = cv2.getNumThreads()
    cv2.setNumThreads(3)
    params = AnalyzeParams().with_overrides({**SETS, "pipeline.opencv_threads": 1})
    from groupleader.io.sources import open_source

    try:
        for _ in pipeline.run(iter(open_source(clip)), params):
            pass
    finally:
        cv2.setNumThreads(original)
    assert sized == [1]
