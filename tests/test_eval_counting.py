"""Box matching and the paper's Table 2 counting (6.3), with hand-computed expected values."""

from fractions import Fraction

import numpy as np
import pytest

from groupleader.core.boxes import associate
from groupleader.evaluation.counting import accuracy, cell_of, confusion, paper_counts, role_scores
from groupleader.evaluation.gt import GroundTruth, sample_frames
from groupleader.evaluation.matching import iou_matrix, pair_video
from groupleader.evaluation.metrics import VideoEvaluation, evaluate
from groupleader.evaluation.report import ACTUAL, GENERAL, table2
from groupleader.evaluation.run import Predictions, scored_role

L, M, N = "leader", "member", "non-member"


def test_iou_matrix_hand_values():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10]], float)
    b = np.array([[5, 0, 10, 10], [20, 20, 5, 5], [0, 0, 10, 10]], float)
    iou = iou_matrix(a, b)
    assert iou.shape == (2, 3)
    assert iou[0, 0] == pytest.approx(float(Fraction(50, 150)))  # 5x10 overlap, union 150
    assert iou[0, 1] == 0
    assert iou[0, 2] == 1
    assert iou_matrix(np.zeros((0, 4)), b).shape == (0, 3)


def test_associate_is_one_to_one_and_optimal():
    gt = np.array([[0, 0, 10, 10], [8, 0, 10, 10]], float)
    # pred0 overlaps gt0 and gt1 each 6x10 of a 140 union (IoU 3/7); pred1 is gt0 exactly (IoU 1)
    pred = np.array([[4, 0, 10, 10], [0, 0, 10, 10], [50, 50, 5, 5]], float)
    matches, up, ug = associate(pred, gt, iou_threshold=0.5)
    # at 0.5 pred0 reaches nobody; pred2 is far from everyone
    assert matches.tolist() == [[1, 0]]
    assert up.tolist() == [0, 2]
    assert ug.tolist() == [1]
    matches, up, ug = associate(pred, gt, iou_threshold=0.4)
    assert matches.tolist() == [[0, 1], [1, 0]]  # 3/7 >= 0.4 now
    assert up.tolist() == [2] and ug.size == 0


def test_associate_maximises_matches_not_greedy_iou():
    # Greedy on best IoU would pair pred0 with gt0 (0.9) and leave gt1 unmatched; two pairs >= 0.5 exist.
    gt = np.array([[0, 0, 10, 10], [2, 0, 10, 10]], float)
    pred = np.array([[1, 0, 10, 10], [-2, 0, 10, 10]], float)
    matches, _, _ = associate(pred, gt, iou_threshold=0.5)
    assert len(matches) == 2


def test_cells_follow_the_paper_rules():
    pred = np.array([L, L, M, N, M, N, L, M, N], object)
    true = np.array([L, M, L, N, M, M, "", "", ""], object)  # last three are false positives
    # L/L correct leader; L/M incorrect leader; M/L incorrect leader; N/N member correct (cameraman);
    # M/M member correct; N/M member incorrect; FP as leader: leader incorrect; FP as member: member
    # incorrect; FP as non-member: member correct.
    assert cell_of(pred, true).tolist() == [0, 1, 1, 2, 2, 3, 1, 3, 2]


def _frame38():
    """Paper 6.3 / Fig. 8: sample frame 38 of Video 2."""
    gt_boxes = np.array([[0, 0, 50, 100], [100, 0, 50, 100], [200, 0, 50, 100], [300, 0, 50, 100]], float)
    gt_roles = np.array([L, M, M, N], object)  # leader, two members, the cameraman
    pred_boxes = np.vstack([gt_boxes + 3, [[500, 0, 50, 100]]])
    pred_roles = np.array([L, M, M, N, M], object)  # ... and a false positive called member
    return gt_boxes, gt_roles, pred_boxes, pred_roles


def test_paper_worked_example_frame_38_of_video_2():
    gt_boxes, gt_roles, pred_boxes, pred_roles = _frame38()
    gt = GroundTruth(path="gt", format="native", frames=np.array([38]), frame=np.full(4, 38), ids=np.arange(4),
                     xywh=gt_boxes, roles=gt_roles, heading=np.full((4, 2), np.nan))
    pred = Predictions(path="p", frame=np.full(5, 38), track_ids=np.arange(5), xywh=pred_boxes, roles=pred_roles,
                       raw_roles=pred_roles)
    ev = evaluate(pred, gt, name="Video 2")
    assert ev.counts == {"leader_correct": 1, "leader_incorrect": 0, "member_correct": 3, "member_incorrect": 1,
                         "detection_boxes": 5}
    assert ev.accuracy == pytest.approx(100 * float(Fraction(4, 5)))
    assert ev.detection["false_positives"] == 1 and ev.detection["missed"] == 0
    assert ev.detection["leader_found_share"] == 1
    # the confusion matrix keeps the false positive apart instead of calling it a wrong non-member
    assert ev.confusion.loc["none", M] == 1
    assert ev.confusion.loc[N, N] == 1
    assert ev.roles.loc[M, "precision"] == pytest.approx(float(Fraction(2, 3)))


def test_undecided_roles_are_scored_as_non_member():
    assert scored_role("potential-member") == N
    assert scored_role("unassigned") == N
    assert scored_role("member") == M


def test_missed_people_are_in_no_table2_cell_but_in_confusion():
    gt_boxes, gt_roles, _, _ = _frame38()
    pairing = pair_video(np.full(1, 38), gt_boxes[:1], np.array([L], object), np.full(4, 38), gt_boxes, gt_roles,
                         np.array([38]))
    boxes = pairing.pred >= 0
    counts = paper_counts(pairing.pred_role[boxes], pairing.true_role[boxes])
    assert counts["detection_boxes"] == 1 and accuracy(counts) == 100
    conf = confusion(pairing.pred_role, pairing.true_role)
    assert conf.loc[M, "none"] == 2 and conf.loc[N, "none"] == 1
    scores = role_scores(conf)
    assert scores.loc[M, "recall"] == 0 and scores.loc[L, "recall"] == 1


def _ev(name, lc, li, mc, mi, total=100, rate=10) -> VideoEvaluation:
    import pandas as pd

    counts = {"leader_correct": lc, "leader_incorrect": li, "member_correct": mc, "member_incorrect": mi,
              "detection_boxes": lc + li + mc + mi}
    return VideoEvaluation(name=name, total_frames=total, total_frames_known=True, sampling_rate=rate,
                           sample_frames=total // rate, counts=counts, detection={}, confusion=pd.DataFrame(),
                           roles=pd.DataFrame(), mot={}, leader={})


def test_general_and_actual_average_on_three_videos():
    evs = [_ev("a", 1, 1, 0, 0), _ev("b", 3, 0, 5, 2), _ev("c", 0, 0, 0, 1)]
    df = table2(evs).df
    # per video: 1/2, 8/10, 0/1 -> general = (1/2 + 8/10 + 0) / 3 = 13/30; actual = 9/13 pooled
    assert df.loc["a", "Accuracy (%)"] == pytest.approx(50)
    assert df.loc[GENERAL, "Accuracy (%)"] == pytest.approx(100 * float(Fraction(13, 30)))
    assert df.loc[ACTUAL, "Accuracy (%)"] == pytest.approx(100 * float(Fraction(9, 13)))
    assert df.loc[ACTUAL, "Detection boxes"] == 13
    assert df.loc[ACTUAL, "Member incorrect"] == 3
    assert list(df.columns) == ["Total frames", "Sampling frame rate", "Sample frames", "Detection boxes",
                                "Leader correct", "Leader incorrect", "Member correct", "Member incorrect",
                                "Accuracy (%)", "Missed GT", "Never counted (%)", "Accuracy over all GT (%)"]


def test_what_table2_leaves_out_by_hand():
    """Missed GT people are in no cell of Table 2: their share, and an accuracy counting them wrong."""
    def ev(name, lc, li, mc, mi, gt_boxes, missed):
        e = _ev(name, lc, li, mc, mi)
        return VideoEvaluation(**{**e.__dict__, "detection": {"gt_boxes": gt_boxes, "missed": missed}})

    # a: 2 boxes (1 right), 4 labelled people, 3 missed (so 1 matched, 1 false positive)
    # b: 10 boxes (8 right), 9 labelled, 1 missed (8 matched, 2 false positives)
    evs = [ev("a", 1, 1, 0, 0, gt_boxes=4, missed=3), ev("b", 3, 0, 5, 2, gt_boxes=9, missed=1)]
    df = table2(evs).df
    assert df.loc["a", "Missed GT"] == 3
    assert df.loc["a", "Never counted (%)"] == pytest.approx(100 * float(Fraction(3, 4)))
    # right / (labelled + false positives) = right / (boxes + missed): a 1/5, b 8/11
    assert df.loc["a", "Accuracy over all GT (%)"] == pytest.approx(100 * float(Fraction(1, 5)))
    assert df.loc["b", "Accuracy over all GT (%)"] == pytest.approx(100 * float(Fraction(8, 11)))
    # general: means of the videos' values; actual: pooled (4 missed of 13 labelled, 9 right of 16)
    assert df.loc[GENERAL, "Never counted (%)"] == pytest.approx(100 * float((Fraction(3, 4) + Fraction(1, 9)) / 2))
    assert df.loc[GENERAL, "Accuracy over all GT (%)"] == pytest.approx(100 * float((Fraction(1, 5) + Fraction(8, 11)) / 2))
    assert df.loc[ACTUAL, "Missed GT"] == 4
    assert df.loc[ACTUAL, "Never counted (%)"] == pytest.approx(100 * float(Fraction(4, 13)))
    assert df.loc[ACTUAL, "Accuracy over all GT (%)"] == pytest.approx(100 * float(Fraction(9, 16)))
    # the paper's own accuracy is unchanged beside them: 1/2, 8/10, pooled 9/12
    assert df.loc[ACTUAL, "Accuracy (%)"] == pytest.approx(100 * float(Fraction(9, 12)))


# Table 2 of the paper: name, total, rate, sample frames, boxes, LC, LI, MC, MI, printed accuracy
TABLE2 = [
    ("Video 1", 910, 10, 91, 139, 3, 33, 47, 56, 36),
    ("Video 2", 450, 10, 45, 100, 41, 0, 57, 2, 98),
    ("Video 3", 200, 10, 20, 35, 0, 13, 17, 5, 46),
    ("Video 4", 500, 10, 50, 65, 50, 0, 15, 0, 100),
    ("Video 5", 230, 10, 23, 48, 20, 0, 27, 1, 98),
    ("Video 6", 115, 5, 23, 20, 3, 6, 11, 0, 70),
]


def test_table2_of_the_paper_from_its_counts():
    from groupleader.evaluation.formats import format_cell

    evs = [_ev(n, lc, li, mc, mi, total, rate) for n, total, rate, _, _, lc, li, mc, mi, _ in TABLE2]
    df = table2(evs).df
    for name, total, rate, samples, boxes, lc, li, mc, mi, printed in TABLE2:
        assert lc + li + mc + mi == boxes
        assert total // rate == samples
        shown = int(format_cell(df.loc[name, "Accuracy (%)"], "pct", 0))
        if name == "Video 3":
            # The paper prints 46 %, but its own counts give (0 + 17) / 35 = 48.6 %: a misprint there.
            assert df.loc[name, "Accuracy (%)"] == pytest.approx(100 * float(Fraction(17, 35)))
            assert shown == 49
        else:
            assert shown == printed
    # "a general average accuracy of 75%, while the actual average accuracy ... is about 71%"
    assert format_cell(df.loc[GENERAL, "Accuracy (%)"], "pct", 0) == "75"
    assert df.loc[ACTUAL, "Accuracy (%)"] == pytest.approx(100 * float(Fraction(291, 407)))
    assert format_cell(df.loc[ACTUAL, "Accuracy (%)"], "pct", 0) == "71"


def test_half_up_rounding_matches_table3_video6():
    from groupleader.evaluation.formats import format_cell

    # Table 3, Video 6: (9 + 6) / 24 = 62.5 %, printed 63 (Python's round() would give 62)
    assert format_cell(100 * 15 / 24, "pct", 0) == "63"


def test_sample_frames_thin_the_labelled_frames():
    labelled = np.array([1, 2, 3, 4, 5, 6, 7])
    assert sample_frames(labelled, 3).tolist() == [1, 4, 7]
    # counted among labelled frames, not by frame number: labels every 10th frame, keep every 2nd label
    assert sample_frames(np.array([1, 11, 21, 31, 41]), 2).tolist() == [1, 21, 41]
    with pytest.raises(ValueError):
        sample_frames(labelled, 0)
