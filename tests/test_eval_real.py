"""Evaluation on the real PETS09 S3-MF1 ground truth (skipped when ../shared is absent)."""

import numpy as np
import pytest

from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.metrics import evaluate
from groupleader.evaluation.params import EvalParams
from groupleader.evaluation.run import Predictions


@pytest.fixture
def pets(shared_datasets, tmp_path):
    gt_path = shared_datasets / "pets09-s3mf1" / "gt" / "gt.txt"
    if not gt_path.is_file():
        pytest.skip(f"{gt_path} not found")
    roles = tmp_path / "roles.csv"
    roles.write_text("id,role\n1,leader\n*,member\n")  # README: id 1 walks in front of the others
    return read_ground_truth(gt_path, roles=roles)


def _as_prediction(gt, roles=None) -> Predictions:
    """The ground truth itself, boxes shifted by one pixel, as a perfect run."""
    return Predictions("gt-as-run", gt.frame.copy(), gt.ids.copy(), gt.xywh + 1.0,
                       gt.roles.copy() if roles is None else roles, gt.roles.copy())


def test_perfect_run_on_real_ground_truth(pets):
    assert len(pets) == 620 and len(pets.frames) == 107
    ev = evaluate(_as_prediction(pets), pets, params=EvalParams(sampling_rate=5))
    sampled = pets.frames[::5]
    assert ev.sample_frames == len(sampled) == 22 and ev.sampling_rate == 5
    on = np.isin(pets.frame, sampled)
    assert ev.counts["detection_boxes"] == on.sum()
    assert ev.counts["leader_correct"] == (on & (pets.ids == 1)).sum() == 22
    assert ev.accuracy == 100
    for thr in (0.5, 0.25):
        assert ev.mot[thr]["mota"] == 1 and ev.mot[thr]["idf1"] == 1 and ev.mot[thr]["num_switches"] == 0


def test_leader_called_member_on_real_ground_truth(pets):
    roles = np.where(pets.roles == "leader", "member", pets.roles).astype(object)
    ev = evaluate(_as_prediction(pets, roles), pets, params=EvalParams(sampling_rate=5))
    boxes = ev.counts["detection_boxes"]
    assert ev.counts["leader_correct"] == 0 and ev.counts["leader_incorrect"] == 22
    assert ev.accuracy == pytest.approx(100 * (boxes - 22) / boxes)
    assert ev.detection["leader_found_share"] == 0
