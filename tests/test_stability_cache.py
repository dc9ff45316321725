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


def test_a_blurred_frame_has_its_own_cache_entry_and_the_hog_key_ignores_denoise():
    # hog.denoise: the cache keys the blur with the frame, so an open gate never reads the
    # unblurred frame's boxes, and the caches of frames left alone are keyed as before.
    import dataclasses

    import numpy as np

    from groupleader.detect.noise import denoise
    from groupleader.detect.params import HOGParams
    from groupleader.detect.people import PeopleDetector

    stability = _stability()
    assert stability.hog_key(HOGParams()) == stability.hog_key(dataclasses.replace(HOGParams(), denoise="off",
                                                                                   denoise_target=3.0))
    assert stability.hog_key(HOGParams()) != stability.hog_key(HOGParams(upscale=1.0))
    image = np.random.default_rng(0).integers(0, 256, (160, 120, 3), dtype=np.uint8)
    with stability.detector_cache(None) as det:
        plain = det(params=HOGParams(upscale=1.0))
        blurred = det(params=HOGParams(upscale=1.0))
        blurred.denoise_sigma = 0.8
        plain.detect(image)
        blurred.detect(image)
        assert det.misses == 2 and det.hits == 0
        again = blurred.detect(image)
        assert det.hits == 1
    expected = PeopleDetector(params=HOGParams(upscale=1.0)).detect(denoise(image, 0.8))
    assert np.array_equal(again.xywh, expected.xywh) and np.array_equal(again.scores, expected.scores)
