"""Group metrics on hand-worked partitions (expected fractions worked out in the comments)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from groupleader.core.errors import InputError
from groupleader.evaluation.groups import (
    RunGroups,
    cut,
    gmitre_counts,
    group_match_counts,
    majority_partition,
    pairwise_counts,
    read_true_groups,
    score_groups,
    stated_note,
)
from groupleader.io.outputs import seal_run


def P(*groups):
    return [frozenset(g) for g in groups]


def test_pairwise_counts_hand_worked():
    # truth {1,2,3},{4,5}: pairs 12 13 23 45 (4). prediction {1,2},{3,4},{5}: pairs 12 34 (2).
    # together in both: 12 -> P = 1/2, R = 1/4.
    c = pairwise_counts(P({1, 2}, {3, 4}, {5}), P({1, 2, 3}, {4, 5}))
    assert c == {"tp": 1, "pred": 2, "true": 4}


def test_group_match_two_thirds_and_exact():
    truth = P({1, 2, 3}, {4, 5}, {6, 7}, {8})
    # {1,2} vs {1,2,3}: shares 2 >= 2/3 * 3 = 2 -> match at 2/3, not exact.
    # {4,5} exact. {6,8}: shares 1 with {6,7}: 1 < 2/3 * 2 -> no match.
    pred = P({1, 2}, {3}, {4, 5}, {6, 8}, {7})
    at23 = group_match_counts(pred, truth, tolerance=Fraction(2, 3))
    exact = group_match_counts(pred, truth, tolerance=Fraction(1))
    assert at23 == {"tp": 2, "pred": 3, "true": 3}  # P = 2/3, R = 2/3
    assert exact == {"tp": 1, "pred": 3, "true": 3}  # P = R = 1/3


def test_group_match_larger_group_counts():
    # {1,2,3,4} vs truth {1,2}: shares 2 < 2/3 * 4 -> no match (the larger group decides).
    assert group_match_counts(P({1, 2, 3, 4}), P({1, 2}, {3}, {4}), tolerance=Fraction(2, 3))["tp"] == 0
    # {1,2,3} vs {1,2,3,4}: 3 >= 8/3 -> match.
    assert group_match_counts(P({1, 2, 3}, {4}), P({1, 2, 3, 4}), tolerance=Fraction(2, 3))["tp"] == 1


def test_gmitre_singletons_hand_worked():
    # truth {1,2},{3}; prediction {1},{2},{3}. With counterparts:
    # truth' {1,2},{1'},{2'},{3,3'}; prediction' {1,1'},{2,2'},{3,3'}.
    # recall: {1,2} split in 2 parts -> 0 of 1 link; {3,3'} whole -> 1 of 1; R = 1/2.
    # precision: {1,1'} split -> 0/1, {2,2'} split -> 0/1, {3,3'} -> 1/1; P = 1/3.
    c = gmitre_counts(P({1}, {2}, {3}), P({1, 2}, {3}))
    assert (c["r_num"], c["r_den"]) == (1, 2)
    assert (c["p_num"], c["p_den"]) == (1, 3)


def test_gmitre_perfect_and_all_in_one():
    truth = P({1, 2, 3}, {4})
    c = gmitre_counts(truth, truth)
    assert c["r_num"] == c["r_den"] == 3 and c["p_num"] == c["p_den"] == 3
    # everyone in one group: truth' {1,2,3},{1'},{2'},{3'},{4,4'}; pred' {1,2,3,4},{1'},..,{4'}.
    # recall: {1,2,3} whole (2/2), {4,4'} split (0/1) -> 2/3.
    # precision: {1,2,3,4} in 2 truth parts -> 2 of 3 links -> 2/3.
    c = gmitre_counts(P({1, 2, 3, 4}), truth)
    assert (c["r_num"], c["r_den"], c["p_num"], c["p_den"]) == (2, 3, 2, 3)


def test_majority_partition_and_cut():
    # person 1 in group 7 on 3 frames and group 9 on 1: group 7. Person 2 in 7 twice. Person 3
    # only seen (never grouped): alone. Person 4 in 9 once and 7 once: tie -> lowest id 7.
    # Person 6 seen on frames 1-3, in group 7 on frame 1 only: no group wins 2:1, alone.
    run = RunGroups(frame=np.array([1, 2, 3, 4, 1, 2, 5, 6, 1]), group=np.array([7, 7, 7, 9, 7, 7, 9, 7, 7]),
                    track=np.array([1, 1, 1, 1, 2, 2, 4, 4, 6]),
                    seen_frame=np.array([1, 1, 2, 1, 2, 3]), seen_track=np.array([1, 3, 3, 6, 6, 6]))
    assert majority_partition(run) == P({1, 2, 4}, {3}, {6})
    # a window [5, 7) sees only person 4's rows: a one-person group
    assert majority_partition(run, start=5, stop=7) == P({4})
    assert cut(P({1, 2}, {5, 6}), {1, 3, 5}) == P({1}, {3}, {5})


def test_score_groups_fractions(tmp_path):
    truth_file = tmp_path / "groups.txt"
    truth_file.write_text(" 1 2\n\n 3 4 5\n")
    truth = read_true_groups(truth_file)
    run = RunGroups(frame=np.array([1, 1, 1, 1]), group=np.array([1, 1, 2, 2]), track=np.array([1, 2, 3, 4]),
                    seen_frame=np.array([1, 1, 1, 1, 1, 1]), seen_track=np.array([1, 2, 3, 4, 5, 6]))
    row = score_groups(run, truth).row()
    # pairs: predicted 12 34, true 12 34 35 45 -> P 1, R 1/2, F1 2/3.
    assert row["Pairwise P"] == 1 and row["Pairwise R"] == 0.5
    assert row["Pairwise F1"] == pytest.approx(2 / 3)
    # groups: {1,2} exact; {3,4} vs {3,4,5}: 2 >= 2 -> match at 2/3 only.
    assert row["Groups@2/3 F1"] == 1 and row["Groups@1 P"] == 0.5


def test_pairs_the_labels_state_apart_from_the_merged_lines(tmp_path):
    # Lines 1 2 3 and 3 4 merge into one group of four (6 pairs); only 4 pairs are on one line:
    # 12 13 23 34. Predicted {1, 2, 3} and 4 alone: merged P 1, R 3/6; as stated P 1, R 3/4.
    truth_file = tmp_path / "groups.txt"
    truth_file.write_text("1 2 3\n3 4\n")
    truth = read_true_groups(truth_file)
    assert truth.groups == P({1, 2, 3, 4}) and truth.stated == {(1, 2), (1, 3), (2, 3), (3, 4)}
    run = RunGroups(frame=np.array([1, 1, 1]), group=np.array([1, 1, 1]), track=np.array([1, 2, 3]),
                    seen_frame=np.array([1, 1, 1, 1]), seen_track=np.array([1, 2, 3, 4]))
    score = score_groups(run, truth, name="s")
    assert score.row()["Pairwise R"] == Fraction(1, 2)
    p, r, f = score.pr("stated_")
    assert (p, r) == (1, Fraction(3, 4)) and f == pytest.approx(2 * Fraction(3, 4) / (1 + Fraction(3, 4)))
    note = stated_note(score)
    assert "made 2 true pair(s)" in note and "R 0.750" in note and "F1 0.857" in note
    # Lines that share no id: nothing to state apart, no note.
    truth_file.write_text("1 2\n3 4\n")
    plain = read_true_groups(truth_file)
    assert plain.stated is None and stated_note(score_groups(run, plain)) is None


def test_read_groups_merges_overlaps_and_csv(tmp_path):
    f = tmp_path / "groups.txt"
    f.write_text("1 2\n2 3 3\n\n7 8\n")
    t = read_true_groups(f)
    assert t.groups == P({1, 2, 3}, {7, 8})
    assert any("merged" in n for n in t.notes) and any("repeats" in n for n in t.notes)
    c = tmp_path / "groups.csv"
    c.write_text("id,group\n1,a\n2,a\n3,\n4,b\n5,b\n")
    assert read_true_groups(c).groups == P({1, 2}, {4, 5})
    bad = tmp_path / "bad.txt"
    bad.write_text("1 two\n")
    with pytest.raises(InputError):
        read_true_groups(bad)


def test_evaluate_cli_groups_roles_maps_tracks_to_gt(tmp_path):
    from click.testing import CliRunner

    from groupleader.cli.main import cli

    run = tmp_path / "run"
    run.mkdir()
    det = ["frame,track_id,x,y,w,h,score,role,tag"]
    gt = ["frame,id,x,y,w,h,role"]
    groups = ["frame,group_id,track_id,role"]
    boxes = {1: (10, 10, 40, 80), 2: (60, 10, 40, 80), 3: (300, 10, 40, 80)}
    roles = {1: "leader", 2: "member", 3: "non-member"}
    for f in (1, 2, 3):
        for pid, (x, y, w, h) in boxes.items():
            det.append(f"{f},{pid + 10},{x},{y},{w},{h},1.0,{roles[pid]},")
            gt.append(f"{f},{pid},{x},{y},{w},{h},{roles[pid]}")
        groups += [f"{f},1,11,leader", f"{f},1,12,member"]
    (run / "detections.csv").write_text("\n".join(det) + "\n")
    (run / "groups.csv").write_text("\n".join(groups) + "\n")
    (tmp_path / "gt.csv").write_text("\n".join(gt) + "\n")
    seal_run(run, {"source": "hand-made", "total_frames": 3})
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(tmp_path / "gt.csv"), "--groups", "roles",
                                   "--table", "table2", "--format", "csv"])
    assert res.exit_code == 0, res.output
    row = res.output.strip().splitlines()[-1].split(",")
    # one true group {1, 2}, found {11 -> 1, 12 -> 2}: pairwise P = R = F1 = 1
    assert [float(v) for v in row[1:4]] == [1.0, 1.0, 1.0]
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--groups", "roles"])
    assert res.exit_code == 2


def test_evaluate_groups_alone_scores_only_whole_runs_of_the_logic_asked_for(tmp_path):
    from click.testing import CliRunner

    from groupleader.cli.main import cli

    run = tmp_path / "run"
    run.mkdir()
    (run / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n1,1,0,0,10,20,1,leader,\n"
                                        "1,2,20,0,10,20,1,member,\n")
    (run / "groups.csv").write_text("frame,group_id,track_id,role\n1,1,1,leader\n1,1,2,member\n")
    truth = tmp_path / "groups.csv"
    truth.write_text("id,group\n1,a\n2,a\n")
    args = ["evaluate", str(run), "--groups", str(truth), "--format", "csv"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output  # another tool's tables: scored as given
    res = CliRunner().invoke(cli, args[:-2])  # the text table states where the groups came from
    assert res.exit_code == 0 and "Scored: external (tables written by another tool" in res.output
    res = CliRunner().invoke(cli, args + ["--roles", "paper"])
    assert res.exit_code == 2 and "role logic unknown" in res.output  # nothing vouches for the logic
    seal_run(run, {"source": "hand-made", "total_frames": 1, "params": {"roles": {"mode": "paper"}}})
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(cli, args + ["--roles", "ours"])
    assert res.exit_code == 2 and "not ours" in res.output


def test_video_groups_count_the_people_the_ground_truth_shows_in_the_span(tmp_path):
    """Hand-built video run, three processed frames. Truth lines 1 2 / 3 4 / 6 7; person 7 is
    only on ground-truth frame 10, after the run's span. Tracks: 11 -> 1 and 12 -> 2 together,
    13 -> 3, 15 -> 5, 16 -> 6 alone, 20 a false positive (no GT box) alone; person 4 never detected.
    People: 1 2 3 4 5 6 and the false positive (7 neither found nor missed).
    Truth cut: {1,2} {3,4} {5} {6} {fp}; predicted {1,2} {3} {4} {5} {6} {fp}.
    Pairwise: predicted 12, true 12 34 -> P 1, R 1/2, F1 2/3 (with 7 counted R would be 1/3,
    with 4 left out R would be 1). Groups@2/3: found {1,2} matches; true {1,2} {3,4} -> P 1, R 1/2.
    G-MITRE (fake counterparts): recall links {1,2} 1/1, {3,4} 0/1, {5,5'} {6,6'} {fp,fp'} 1 each
    -> 4/5; precision {1,2} 1/1, {3,3'} 0/1, {4,4'} 0/1, {5,5'} {6,6'} {fp,fp'} 1 each -> 4/6."""
    import csv
    import io

    from click.testing import CliRunner

    from groupleader.cli.main import cli

    run = tmp_path / "run"
    run.mkdir()
    boxes = {pid: (10 + 60 * pid, 10, 40, 80) for pid in range(1, 8)}
    det = ["frame,track_id,x,y,w,h,score,role,tag"]
    gt = ["frame,id,x,y,w,h,role"]
    groups = ["frame,group_id,track_id,role"]
    for f in (1, 2, 3):
        for pid in (1, 2, 3, 4, 5, 6):
            x, y, w, h = boxes[pid]
            gt.append(f"{f},{pid},{x},{y},{w},{h},member")
            if pid != 4:
                det.append(f"{f},{pid + 10},{x},{y},{w},{h},1.0,member,")
        det.append(f"{f},20,600,300,40,80,1.0,non-member,")
        groups += [f"{f},1,11,leader", f"{f},1,12,member"]
    x, y, w, h = boxes[7]
    gt.append(f"10,7,{x},{y},{w},{h},member")
    (run / "detections.csv").write_text("\n".join(det) + "\n")
    (run / "groups.csv").write_text("\n".join(groups) + "\n")
    (run / "frames.csv").write_text("frame,time_ns\n1,0\n2,40000000\n3,80000000\n")
    (tmp_path / "gt.csv").write_text("\n".join(gt) + "\n")
    (tmp_path / "groups.txt").write_text("1 2\n3 4\n6 7\n")
    seal_run(run, {"source": "hand-made", "total_frames": 3})
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(tmp_path / "gt.csv"), "--groups",
                                   str(tmp_path / "groups.txt"), "--format", "csv", "--decimals", "6"])
    assert res.exit_code == 0, res.output
    row = next(csv.DictReader(io.StringIO(res.output[res.output.index("Sequence,Pairwise P"):])))

    def val(key):
        return Fraction(row[key]).limit_denominator(100)  # the CSV holds the ratios as floats

    assert (val("Pairwise P"), val("Pairwise R"), val("Pairwise F1")) == (1, Fraction(1, 2), Fraction(2, 3))
    assert (val("Groups@2/3 P"), val("Groups@2/3 R")) == (1, Fraction(1, 2))
    assert (val("G-MITRE P"), val("G-MITRE R")) == (Fraction(4, 6), Fraction(4, 5))
    assert int(float(row["True groups"])) == 2 and int(float(row["Found groups"])) == 1
