"""Property-based tests (hypothesis, bounded time) of the ground-truth parser and of the
matching and counting rules (issue 9): counts always sum to the number of boxes, accuracy stays
in [0, 100], permuting boxes changes nothing, and the parser answers any text with rows or one
InputError."""

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groupleader.core.boxes import associate
from groupleader.core.errors import InputError
from groupleader.evaluation.counting import CELLS, accuracy, paper_counts
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.metrics import evaluate_run
from groupleader.io.outputs import seal_run

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ROLE = st.sampled_from(["leader", "member", "non-member"])
PRED_ROLE = st.sampled_from(["leader", "member", "non-member", "potential-member", "unassigned"])


@FAST
@given(st.lists(st.tuples(PRED_ROLE, st.sampled_from(["leader", "member", "non-member", ""])), max_size=40))
def test_every_box_lands_in_exactly_one_cell(pairs):
    pred = np.array([p for p, _ in pairs], dtype=object)
    pred = np.where(np.isin(pred, ["potential-member", "unassigned"]), "non-member", pred)
    true = np.array([t for _, t in pairs], dtype=object)
    counts = paper_counts(pred, true)
    assert sum(counts[c] for c in CELLS) == counts["detection_boxes"] == len(pairs)
    if pairs:
        assert 0.0 <= accuracy(counts) <= 100.0


# GT people on a grid 100 px apart (no two overlap), so each prediction overlaps one GT box at
# most and the optimal matching is unique.
people = st.lists(st.tuples(st.integers(0, 5), st.integers(0, 3), ROLE), min_size=0, max_size=12, unique_by=lambda t: t[:2])


@FAST
@given(people, st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6), PRED_ROLE), max_size=12),
       st.lists(st.tuples(st.integers(0, 5), PRED_ROLE), max_size=3), st.randoms(use_true_random=False))
def test_permuting_predicted_boxes_changes_no_count(gt_people, jitters, false_pos, rnd):
    gt_xywh = np.array([[100 * c, 200 * r, 40, 100] for c, r, _ in gt_people], float).reshape(-1, 4)
    gt_roles = [role for *_, role in gt_people]
    preds = [(gt_xywh[k] + [dx, dy, 0, 0], role) for k, (dx, dy, role) in enumerate(jitters[: len(gt_people)])]
    preds += [(np.array([100 * c + 50, 900, 20, 50], float), role) for c, role in false_pos]  # far from all GT
    order = list(range(len(preds)))
    rnd.shuffle(order)

    def counts(sequence):
        xywh = np.array([preds[k][0] for k in sequence]).reshape(-1, 4)
        roles = np.array([preds[k][1] for k in sequence], dtype=object)
        roles = np.where(np.isin(roles, ["potential-member", "unassigned"]), "non-member", roles)
        matches, unmatched, _ = associate(xywh, gt_xywh, iou_threshold=0.5)
        true = np.full(len(xywh), "", dtype=object)
        true[matches[:, 0]] = np.array(gt_roles, dtype=object)[matches[:, 1]] if len(matches) else []
        return paper_counts(roles, true), len(matches), len(unmatched)

    assert counts(range(len(preds))) == counts(order)
    got, matched, unmatched = counts(order)
    # A jitter of at most 6 px on a 40 x 100 box keeps IoU above 0.5; the far boxes never match.
    assert matched == min(len(jitters), len(gt_people)) and unmatched == len(false_pos)


@FAST
@given(st.lists(st.tuples(st.integers(1, 30), st.integers(1, 9), st.integers(0, 600), st.integers(0, 400),
                          st.integers(1, 200), st.integers(1, 300), ROLE), max_size=40,
                unique_by=lambda t: t[:2]))
def test_native_csv_round_trip(rows):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gt.csv"
        path.write_text("frame,id,x,y,w,h,role\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
        if not rows:
            try:
                read_ground_truth(path)
            except InputError:
                return
        gt = read_ground_truth(path)
        got = sorted(zip(gt.frame.tolist(), gt.ids.tolist(), gt.xywh.tolist(), gt.roles.tolist()))
        want = sorted((f, i, [float(x), float(y), float(w), float(h)], role) for f, i, x, y, w, h, role in rows)
        assert got == want


@FAST
@given(st.lists(st.text(alphabet="0123456789,.-abcdefghijklmnopqrstuvwxyz \t\"", max_size=40), max_size=8))
def test_parser_answers_any_text_with_rows_or_one_input_error(lines):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gt.csv"
        path.write_text("frame,id,x,y,w,h,role\n" + "\n".join(lines) + "\n")
        try:
            gt = read_ground_truth(path)
        except InputError as exc:
            assert str(exc).startswith(str(path))
            return
        assert len(gt.frame) == len(gt.roles) == len(gt.xywh)
        assert (gt.xywh[:, 2:] > 0).all()


@FAST
@given(people, st.lists(PRED_ROLE, max_size=12))
def test_evaluate_run_accuracy_in_range_and_cells_sum(gt_people, pred_roles):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "run").mkdir()
        gt_lines = ["frame,id,x,y,w,h,role"] + [f"1,{k + 1},{100 * c},{200 * r},40,100,{role}"
                                                for k, (c, r, role) in enumerate(gt_people)]
        if not gt_people:
            gt_lines.append("1,,,,,,")
        (tmp / "gt.csv").write_text("\n".join(gt_lines) + "\n")
        det = ["frame,track_id,x,y,w,h,score,role,tag"]
        for k, role in enumerate(pred_roles):
            c, r = (gt_people[k][0], gt_people[k][1]) if k < len(gt_people) else (k, 9)
            det.append(f"1,{k + 1},{100 * c + 2},{200 * r + 3},40,100,1.0,{role},")
        (tmp / "run" / "detections.csv").write_text("\n".join(det) + "\n")
        seal_run(tmp / "run", {"source": "x"})  # a finished run's params.json, as evaluate requires
        ev = evaluate_run(tmp / "run", read_ground_truth(tmp / "gt.csv"))
        cells = sum(ev.counts[c] for c in CELLS)
        assert cells == ev.counts["detection_boxes"] == len(pred_roles)
        if pred_roles:
            assert 0.0 <= ev.accuracy <= 100.0
