"""Working resolution (``pipeline.max_side``): results of a reduced frame come back in input pixels.

A synthetic clip enlarged 3x by pixel repetition reduces back (area interpolation) to exactly the
original frames, so every box, motion box and heading of the enlarged run must be 3x those of the
original run (within the tables' rounding).
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from groupleader.core.types import Frame
from groupleader.detect.resolution import ReducedFrame, input_image, reduced_size
from groupleader.pipeline.params import AnalyzeParams

SETS = {"hog.scale": 1.1, "roles.mode": "paper", "roles.state": "transitory"}


def rows(path, first_numeric: int, count: int) -> np.ndarray:
    """The numeric columns [first_numeric, first_numeric + count) of a table (empty fields: NaN)."""
    out = []
    for line in path.read_text().splitlines()[1:]:
        cells = line.split(",")[first_numeric:first_numeric + count]
        out.append([float(c) if c else np.nan for c in cells])
    return np.array(out)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from groupleader.pipeline.video import analyze
    from groupleader.synth.render import iter_scenario_frames

    base = tmp_path_factory.mktemp("res")
    small, large = base / "small", base / "large"
    small.mkdir(), large.mkdir()
    for k, image, _ in iter_scenario_frames("transitory", frames=12):
        cv2.imwrite(str(small / f"frame_{k:04d}.png"), image)
        big = cv2.resize(image, (image.shape[1] * 3, image.shape[0] * 3), interpolation=cv2.INTER_NEAREST)
        cv2.imwrite(str(large / f"frame_{k:04d}.png"), big)
    params = AnalyzeParams().with_overrides(SETS)
    a = analyze(small, out_dir=base / "a", params=params, progress=False)
    b = analyze(large, out_dir=base / "b", params=params.with_overrides({"pipeline.max_side": 640}),
                progress=False)
    return a, b


def test_boxes_of_a_3x_clip_are_3x(runs):
    a, b = runs
    det_a, det_b = rows(a / "detections.csv", 2, 4), rows(b / "detections.csv", 2, 4)
    assert len(det_a) > 10 and det_a.shape == det_b.shape
    np.testing.assert_allclose(det_b, 3 * det_a, atol=0.02)
    # ids, scores and roles are those of the original run
    strip = [line.split(",")[:2] + line.split(",")[6:] for line in (a / "detections.csv").read_text().splitlines()]
    assert strip == [line.split(",")[:2] + line.split(",")[6:] for line in (b / "detections.csv").read_text().splitlines()]
    mot_a, mot_b = rows(a / "motion.csv", 1, 4), rows(b / "motion.csv", 1, 4)
    assert np.isfinite(mot_a).any()
    np.testing.assert_allclose(mot_b, 3 * mot_a, atol=0)  # ints, scaled exactly
    lead_a, lead_b = rows(a / "leader.csv", 3, 4), rows(b / "leader.csv", 3, 4)
    assert np.isfinite(lead_a).any()
    np.testing.assert_allclose(lead_b, 3 * lead_a, atol=0.02)
    head_a, head_b = rows(a / "leader.csv", 9, 3), rows(b / "leader.csv", 9, 3)
    np.testing.assert_allclose(head_b, 3 * head_a, atol=0.002)
    meta = json.loads((b / "params.json").read_text())
    assert meta["resolved"]["pipeline.scale"] == 3.0 and meta["resolved"]["pipeline.analysed_size"] == [640, 480]
    small = json.loads((a / "params.json").read_text())
    assert small["params"]["pipeline"]["max_side"] == 854  # the default: a 640x480 frame is analysed as it is
    assert small["resolved"]["pipeline.scale"] == 1.0 and small["resolved"]["pipeline.analysed_size"] == [640, 480]


def test_reduced_size_keeps_aspect_and_small_frames():
    assert reduced_size(3840, 2160, 960) == (960, 540)
    assert reduced_size(1080, 1920, 960) == (540, 960)
    assert reduced_size(640, 480, 960) == (640, 480)
    assert reduced_size(3840, 2160, 0) == (3840, 2160)


def test_input_image_is_the_input_size():
    frame = ReducedFrame(1, 0, np.zeros((54, 96, 3), np.uint8), input_size=(384, 216))
    assert input_image(frame).shape == (216, 384, 3) and frame.scale == (4.0, 4.0)
    plain = Frame(1, 0, np.zeros((5, 7, 3), np.uint8))
    assert input_image(plain) is plain.image


def test_max_side_is_validated():
    with pytest.raises(ValueError, match="max_side"):
        AnalyzeParams().with_overrides({"pipeline.max_side": -1})


def test_reduce_image_averages_fine_stripes_instead_of_aliasing():
    from groupleader.detect.resolution import reduce_image

    stripes = np.zeros((2160, 3840, 3), np.uint8)
    stripes[:, ::2] = 255  # one-pixel stripes: a sampling resize would keep 0s or 255s
    for size in ((854, 480), (960, 540), (1280, 720)):
        out = reduce_image(stripes, size)
        assert out.shape == (size[1], size[0], 3)
        assert 80 <= out.min() and out.max() <= 175  # 1 or 2 white pixels of 3 at factor 3
