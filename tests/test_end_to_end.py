"""The whole tool on a synthetic scene with known roles: ``synth``, ``analyze``, ``evaluate``.

The transitory scene (paper 4.2): the guide sets off first, two visitors follow a few frames
later and a cameraman trails behind; 60 frames, HOG at pyramid step 1.2 on frames resized to
480 px wide so the test stays short. Measured when this test was written (paper role logic):
the guide is the leader on 50 of the 60 frames (before he sets off nobody leads), nobody else
is ever called leader, accuracy 68.6 % (the cameraman, who walks with the group, is called a
member, the paper's own failure in 6.4). The stated range leaves
room for small changes of the detector or tracker, not for losing the leader.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli

FRAMES = 60


@pytest.fixture(scope="module")
def scene_and_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    runner = CliRunner()
    scene, run = root / "scene", root / "run"
    res = runner.invoke(cli, ["synth", "transitory", "--out", str(scene), "--frames", str(FRAMES)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(cli, ["analyze", str(scene / "video.mp4"), "--out", str(run), "--no-video", "-q",
                              "--set", "hog.scale=1.2", "--set", "hog.max_width=480"])
    assert res.exit_code == 0, res.output
    return scene, run


def evaluate(scene_and_run, *extra: str) -> dict:
    scene, run = scene_and_run
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(scene / "gt.csv"), "--name", "transitory",
                                   "--format", "json", "-q", *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)["videos"]["transitory"]


def test_leader_found_and_accuracy_in_range(scene_and_run):
    ev = evaluate(scene_and_run)
    assert ev["sample_frames"] == FRAMES and ev["detection"]["leader_frames"] == FRAMES
    # The guide is the leader once he has set off (frame 8-12 of 60): at least 3 frames in 4.
    assert ev["detection"]["leader_found_share"] >= 0.75
    # Nobody else is ever called leader: the leader column of the confusion matrix (rows true,
    # columns predicted) holds only the guide.
    confusion = ev["confusion"]
    assert [confusion[true]["leader"] for true in ("member", "non-member", "none")] == [0, 0, 0]
    assert confusion["leader"]["leader"] == ev["counts"]["leader_correct"] >= 0.75 * FRAMES
    # Detection is nearly complete on this scene (4 people a frame), so the accuracy is about roles.
    assert ev["detection"]["matched"] >= 0.85 * 4 * FRAMES
    assert 60.0 <= ev["accuracy"] <= 80.0


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 4), (M, 4) x, y, w, h -> (N, M), written out again here so the check is independent."""
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 0] + a[:, None, 2], b[None, :, 0] + b[None, :, 2])
    y1 = np.minimum(a[:, None, 1] + a[:, None, 3], b[None, :, 1] + b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    return inter / (a[:, None, 2] * a[:, None, 3] + b[None, :, 2] * b[None, :, 3] - inter)


def test_iou_option_sets_the_pairing_of_roles(scene_and_run):
    scene, run = scene_and_run
    # Above 0.5 a box can overlap that much only one labelled person here (they never overlap
    # each other by that much), so the pairs at 0.8 are simply the (box, person) pairs with
    # IoU >= 0.8, counted from the two files.
    pred = pd.read_csv(run / "detections.csv")
    gt = pd.read_csv(scene / "gt.csv")
    strict = 0
    for frame, boxes in pred.groupby("frame"):
        people = gt[gt["frame"] == frame][["x", "y", "w", "h"]].to_numpy(float)
        iou = _iou(boxes[["x", "y", "w", "h"]].to_numpy(float), people)
        assert ((iou >= 0.8).sum(axis=0) <= 1).all() and ((iou >= 0.8).sum(axis=1) <= 1).all()
        strict += int((iou >= 0.8).sum())
    default, loose, tight = evaluate(scene_and_run), evaluate(scene_and_run, "--iou", "0.3"), \
        evaluate(scene_and_run, "--iou", "0.8")
    assert tight["detection"]["matched"] == strict
    assert 0 < strict < default["detection"]["matched"] <= loose["detection"]["matched"]
    # Table 2 counts every predicted box; one left unpaired is a false positive whose right
    # answer is non-member, so the guide's box stops counting as a correct leader.
    assert tight["counts"]["detection_boxes"] == default["counts"]["detection_boxes"] == len(pred)
    assert tight["counts"]["leader_correct"] < default["counts"]["leader_correct"]
    assert tight["detection"]["false_positives"] == len(pred) - strict
