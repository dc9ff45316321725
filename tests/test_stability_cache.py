"""benchmarks/stability.py's cached people detector gives the same run as the real one."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from groupleader.pipeline.params import FAST, AnalyzeParams
from groupleader.pipeline.video import analyze
from groupleader.synth.render import render_scenario

ROOT = Path(__file__).resolve().parents[1]


def _stability():
    spec = importlib.util.spec_from_file_location("stability", ROOT / "benchmarks" / "stability.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("fast", [False, True])
def test_cached_runs_write_the_same_tables_as_uncached(tmp_path, fast):
    stability = _stability()
    scene = render_scenario("transitory", tmp_path / "scene", seed=3, frames=14)
    over = {"hog.upscale": 1.0, "pipeline.track_leader": False, "roles.mode": "ours", "roles.ours_latency": 4}
    if fast:
        over |= dict(FAST, **{"pipeline.detect_every": 3})
    params = AnalyzeParams().with_overrides(over)
    plain = analyze(scene / "video.mp4", out_dir=tmp_path / "plain", params=params, progress=False)
    cache = tmp_path / "hog.pkl"
    with stability.detector_cache(cache) as det:
        filled = analyze(scene / "video.mp4", out_dir=tmp_path / "fill", params=params, progress=False)
        assert det.misses > 0 and det.hits == 0
    assert cache.is_file()
    with stability.detector_cache(cache) as det:
        hit = analyze(scene / "video.mp4", out_dir=tmp_path / "hit", params=params, progress=False)
        assert det.misses == 0 and det.hits > 0
    want = (plain / "detections.csv").read_bytes()
    assert len(want.splitlines()) > 5  # people were found, so the comparison means something
    assert (filled / "detections.csv").read_bytes() == want
    assert (hit / "detections.csv").read_bytes() == want
    # The pipeline's own detector is back once the cache is closed.
    import groupleader.pipeline.video as pipeline

    assert pipeline.PeopleDetector is not stability.CachedPeopleDetector
