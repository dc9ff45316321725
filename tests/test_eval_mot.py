"""Our CLEAR MOT / IDF1 against hand counts and against py-motmetrics on the same input."""

from fractions import Fraction

import numpy as np
import pytest

from groupleader.evaluation.matching import iou_matrix
from groupleader.evaluation.mot import clear_mot


def _run(gt, pred, thr=0.5):
    """gt/pred: lists of (frame, id, x, y, w, h)."""
    g = np.array(sorted(gt), float).reshape(-1, 6)
    p = np.array(sorted(pred), float).reshape(-1, 6)
    frames = np.unique(g[:, 0]).astype(int)
    return clear_mot(g[:, 0].astype(int), g[:, 1].astype(int), g[:, 2:], p[:, 0].astype(int), p[:, 1].astype(int),
                     p[:, 2:], frames, iou_threshold=thr)


def test_hand_counted_switch_miss_and_false_positive():
    gt = [(f, 1, 10 * f, 0, 10, 20) for f in range(1, 5)]
    # track 7 follows person 1 on frames 1-2, track 8 takes over on 3-4 (one switch);
    # frame 4 also has a stray box far away (a false positive); frame 5 labels nobody.
    pred = [(1, 7, 10, 0, 10, 20), (2, 7, 20, 0, 10, 20), (3, 8, 30, 0, 10, 20), (4, 8, 40, 0, 10, 20),
            (4, 9, 500, 500, 10, 20)]
    r = _run(gt, pred)
    assert (r["num_matches"], r["num_switches"], r["num_false_positives"], r["num_misses"]) == (4, 1, 1, 0)
    assert r["mota"] == pytest.approx(1 - float(Fraction(2, 4)))
    assert r["motp"] == pytest.approx(0)
    # IDF1: best single pairing is person 1 <-> track 7 (or 8): 2 frames of 4 GT and 5 predicted boxes
    assert r["idtp"] == 2
    assert r["idf1"] == pytest.approx(float(Fraction(2 * 2, 4 + 5)))


def test_previous_correspondence_is_kept_over_a_better_overlap():
    # Person 1 matched to track 7 on frame 1; on frame 2 track 8 overlaps better, but 7 still
    # reaches the threshold, so CLEAR MOT keeps 7 (no switch) and 8 is a false positive.
    gt = [(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, 10, 10)]
    pred = [(1, 7, 0, 0, 10, 10), (2, 7, 2, 0, 10, 10), (2, 8, 0, 0, 10, 10)]
    r = _run(gt, pred)
    assert r["num_switches"] == 0 and r["num_false_positives"] == 1
    assert r["motp"] == pytest.approx((0 + (1 - 80 / 120)) / 2)


def _scene(seed=0, frames=40):
    """Four people walking, a noisy tracker with dropouts, id swaps and clutter."""
    rng = np.random.default_rng(seed)
    gt, pred = [], []
    next_id = 100
    ids = {k: 10 + k for k in range(4)}
    for f in range(1, frames + 1):
        for k in range(4):
            if k == 3 and f < 10:
                continue  # enters late
            x, y = 40 * k + 3 * f, 10 + 20 * k
            gt.append((f, k + 1, x, y, 30, 60))
            if rng.random() < 0.15:
                continue  # missed
            if rng.random() < 0.05:
                ids[k] = next_id  # the tracker loses and re-creates this person
                next_id += 1
            jitter = rng.normal(0, 6, size=4)
            pred.append((f, ids[k], x + jitter[0], y + jitter[1], 30 + jitter[2], 60 + jitter[3]))
        if f % 6 == 0:
            ids[0], ids[1] = ids[1], ids[0]  # two close people swap identities
        for j in range(rng.poisson(0.5)):
            pred.append((f, 1000 + 10 * f + j, *rng.uniform(0, 300, 2), 30, 60))
    return gt, pred


@pytest.mark.parametrize("thr", [0.5, 0.25])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_equals_py_motmetrics(thr, seed):
    mm = pytest.importorskip("motmetrics")
    gt, pred = _scene(seed)
    ours = _run(gt, pred, thr)
    acc = mm.MOTAccumulator(auto_id=False)
    g = np.array(gt, float)
    p = np.array(pred, float)
    for f in np.unique(g[:, 0]).astype(int):
        gf, pf = g[g[:, 0] == f], p[p[:, 0] == f]
        # distances computed with motmetrics' own box IoU, not ours
        iou = mm.distances.boxiou(gf[:, None, 2:], pf[None, :, 2:]) if len(pf) else np.zeros((len(gf), 0))
        dist = np.where(iou >= thr, 1 - iou, np.nan)
        acc.update(gf[:, 1].astype(int).tolist(), pf[:, 1].astype(int).tolist(), dist, frameid=int(f))
    # our num_matches counts every pair, switches included: motmetrics calls that num_detections
    names = {"num_frames": "num_frames", "num_objects": "num_objects", "num_predictions": "num_predictions",
             "num_matches": "num_detections", "num_misses": "num_misses", "num_false_positives": "num_false_positives",
             "num_switches": "num_switches", "mota": "mota", "motp": "motp", "idtp": "idtp", "idf1": "idf1",
             "idp": "idp", "idr": "idr"}
    theirs = mm.metrics.create().compute(acc, metrics=list(names.values()), name="x").iloc[0]
    assert ours["num_switches"] > 0 and ours["num_false_positives"] > 0 and ours["num_misses"] > 0
    for name, their_name in names.items():
        assert ours[name] == pytest.approx(float(theirs[their_name]), abs=1e-9), name
    # and our IoU is theirs
    np.testing.assert_allclose(iou_matrix(g[:5, 2:], p[:7, 2:]), mm.distances.boxiou(g[:5, None, 2:], p[None, :7, 2:]))
