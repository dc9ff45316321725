"""The multi-group reading of Table 2 (a roles file with a ``group`` column), on a hand-made run
folder whose every expected cell and fraction is worked out in the comments."""

from __future__ import annotations

import pytest
from clitools import invoke, one_line

from groupleader.core.errors import InputError
from groupleader.evaluation.formats import render
from groupleader.evaluation.gt import read_ground_truth, read_roles
from groupleader.evaluation.metrics import evaluate_run
from groupleader.evaluation.report import all_tables, table2

# Five people side by side on two frames, boxes 40 x 100 px, 100 px apart (IoU 0 between them).
PEOPLE = {1: 0, 2: 100, 3: 200, 4: 300, 5: 400}  # GT id -> x
TRACK = {1: 10, 2: 11, 3: 12, 4: 13, 5: 14}  # GT id -> the run's track id (same box)

ONE_GROUP = "id,role,first_frame,last_frame\n1,leader,,\n2,member,,\n3,non-member,,\n4,non-member,,\n5,non-member,,\n"
# Two groups: A = 1 (leader) + 2; B = 3 (leader) + 4. Person 5 joins B on frame 2.
SEVERAL = ("id,role,first_frame,last_frame,group\n1,leader,,,A\n2,member,,,A\n3,leader,,,B\n4,member,,,B\n"
           "5,non-member,,1,\n5,member,2,,B\n")


def _run(tmp_path):
    (tmp_path / "gt.txt").write_text("".join(f"{f},{i},{x},50,40,100,1,1,1\n" for f in (1, 2)
                                             for i, x in PEOPLE.items()))
    (tmp_path / "one.csv").write_text(ONE_GROUP)
    (tmp_path / "several.csv").write_text(SEVERAL)
    run = tmp_path / "run"
    run.mkdir()
    # detections.csv: the roles of the one group (1 leads 2); everyone else a non-member there.
    det_role = {10: "leader", 11: "member", 12: "non-member", 13: "non-member", 14: "non-member"}
    (run / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n" + "".join(
        f"{f},{TRACK[i]},{x},50,40,100,1.0,{det_role[TRACK[i]]},permanent\n" for f in (1, 2)
        for i, x in PEOPLE.items()))
    # groups.csv: group 0 = 10 (leader) + 11; group 1 = 13 (leader, GT 4) + 12 (GT 3) + 14 (GT 5).
    (run / "groups.csv").write_text("frame,group_id,track_id,role\n" + "".join(
        f"{f},{g},{t},{r}\n" for f in (1, 2) for g, t, r in
        ((0, 10, "leader"), (0, 11, "member"), (1, 12, "member"), (1, 13, "leader"), (1, 14, "member"))))
    return tmp_path / "gt.txt", run


def test_without_a_group_column_the_one_group_reading_is_unchanged(tmp_path):
    gt, run = _run(tmp_path)
    ev = evaluate_run(run, read_ground_truth(gt, roles=tmp_path / "one.csv"))
    # detections.csv roles against 1 leader, 2 member, 3-5 non-members: every box right, 10 / 10.
    assert ev.counts == {"leader_correct": 2, "leader_incorrect": 0, "member_correct": 8, "member_incorrect": 0,
                         "detection_boxes": 10}
    assert not ev.multigroup and ev.groups is None
    text = render(all_tables([ev]), "md")
    assert "Multi-group" not in text and "**Groups**" not in text


def test_multi_group_reading_scores_each_persons_role_inside_their_own_group(tmp_path):
    gt, run = _run(tmp_path)
    ev = evaluate_run(run, read_ground_truth(gt, roles=tmp_path / "several.csv"))
    assert ev.multigroup
    # Per frame (groups.csv roles against the roles inside the labelled groups):
    #   GT 1: leader vs leader          -> Leader correct      (both frames)
    #   GT 2: member vs member          -> Member correct      (both frames)
    #   GT 3: member vs leader (of B)   -> Leader incorrect    (both frames)
    #   GT 4: leader vs member          -> Leader incorrect    (both frames)
    #   GT 5: member vs non-member (f1) -> Member incorrect; member vs member (f2) -> Member correct
    assert ev.counts == {"leader_correct": 2, "leader_incorrect": 4, "member_correct": 3, "member_incorrect": 1,
                         "detection_boxes": 10}
    assert ev.accuracy == pytest.approx(100 * 5 / 10)
    # Who shares a group, over the whole run: truth A = {1, 2}, B = {3, 4, 5} (5 carries B on a
    # frame); predicted (tracks mapped to GT ids) {1, 2}, {3, 4, 5}: every pair right.
    row = ev.groups.row()
    assert (row["Pairwise P"], row["Pairwise R"], row["Groups@1 F1"]) == (1.0, 1.0, 1.0)
    assert (row["True groups"], row["Found groups"]) == (2, 2)
    text = render(all_tables([ev]), "md")
    assert "Multi-group reading" in text and "**Groups**" in text


def test_multi_group_pairs_and_groups_hand_worked(tmp_path):
    gt, run = _run(tmp_path)
    # Take 5 out of group B (a non-member throughout): truth A = {1, 2}, B = {3, 4}, {5} alone.
    (tmp_path / "several.csv").write_text(SEVERAL.replace("5,non-member,,1,\n5,member,2,,B\n", "5,non-member,,,\n"))
    ev = evaluate_run(run, read_ground_truth(gt, roles=tmp_path / "several.csv"))
    # Roles: GT 5 is now member vs non-member on both frames -> Member incorrect x 2.
    assert ev.counts == {"leader_correct": 2, "leader_incorrect": 4, "member_correct": 2, "member_incorrect": 2,
                         "detection_boxes": 10}
    # Predicted pairs 12, 34, 35, 45 (4); true pairs 12, 34 (2); both: 12, 34 -> P 2/4, R 2/2.
    # Groups at 2/3: {1,2} = {1,2}; {3,4,5} shares 2 >= 2/3 x 3 with {3,4} -> 2 of 2 found, 2 of 2 true.
    # Exact: only {1,2} -> P 1/2, R 1/2.
    row = ev.groups.row()
    assert (row["Pairwise P"], row["Pairwise R"]) == (0.5, 1.0)
    assert row["Pairwise F1"] == pytest.approx(2 / 3)
    assert (row["Groups@2/3 P"], row["Groups@2/3 R"]) == (1.0, 1.0)
    assert (row["Groups@1 P"], row["Groups@1 R"]) == (0.5, 0.5)


def test_multi_group_table2_says_which_reading_it_is(tmp_path):
    gt, run = _run(tmp_path)
    ev = evaluate_run(run, read_ground_truth(gt, roles=tmp_path / "several.csv"))
    assert any("Multi-group reading" in n for n in table2([ev]).notes)


def test_multi_group_reading_needs_the_runs_groups_csv(tmp_path):
    gt, run = _run(tmp_path)
    (run / "groups.csv").unlink()
    with pytest.raises(InputError, match="groups.csv"):
        evaluate_run(run, read_ground_truth(gt, roles=tmp_path / "several.csv"))


def test_group_column_labels_follow_the_frame_spans(tmp_path):
    (tmp_path / "r.csv").write_text(SEVERAL)
    table = read_roles(tmp_path / "r.csv")
    assert (table.lookup(5, 1), table.group(5, 1)) == ("non-member", "")
    assert (table.lookup(5, 2), table.group(5, 2)) == ("member", "B")
    assert table.group(1, 7) == "A"


@pytest.mark.parametrize("text, message", [
    ("id,role,group\n1,member,\n", "names no group"),
    ("id,role,group\n1,non-member,A\n", "names a group"),
    ("id,role,group\n1,leader,A\n2,leader,A\n", "second leader"),
    ("id,role,first_frame,last_frame,group\n1,leader,1,5,A\n2,leader,6,9,A\n*,non-member,,,\n", None),
    ("id,role,group,first_frame,last_frame\n1,leader,A,,\n", "header must be"),
])
def test_group_column_is_checked(tmp_path, text, message):
    (tmp_path / "r.csv").write_text(text)
    if message is None:  # two leaders of one group on frames that do not overlap are fine
        assert read_roles(tmp_path / "r.csv").group(2, 7) == "A"
        return
    with pytest.raises(InputError, match=message):
        read_roles(tmp_path / "r.csv")


def test_evaluate_command_line_both_readings(tmp_path):
    gt, run = _run(tmp_path)
    result, _ = invoke("evaluate", run, "--gt", gt, "--roles-file", tmp_path / "several.csv", "--format", "md")
    assert result.exit_code == 0, result.output
    assert "| 50.0 |" in result.output and "**Groups**" in result.output  # accuracy 5 / 10
    result, _ = invoke("evaluate", run, "--gt", gt, "--roles-file", tmp_path / "one.csv", "--format", "md")
    assert result.exit_code == 0 and "| 100.0 |" in result.output and "**Groups**" not in result.output
    (tmp_path / "bad.csv").write_text("id,role,group\n1,member,\n2,member,A\n")
    one_line(*invoke("evaluate", run, "--gt", gt, "--roles-file", tmp_path / "bad.csv"), 2, "names no group")
