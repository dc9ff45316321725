"""evaluate and compare score other tools' results: a MOTChallenge result file, or tables with no
params.json; identity tables need no roles file, role tables say they need roles."""

from __future__ import annotations

import json

from click.testing import CliRunner

from groupleader.cli.main import cli

# Three people over 20 frames, each moving its own way; boxes overlap nobody else's.
ROWS = [(f, i, 60.0 * i + 1.5 * f, 40.0 + 3 * i - 0.5 * f, 30.0, 80.0) for f in range(1, 21) for i in (1, 2, 3)]
RENAMED = {1: 17, 2: 5, 3: 101}


def _write(tmp_path):
    (tmp_path / "gt.txt").write_text("".join(f"{f},{i},{x},{y},{w},{h},1,1,1\n" for f, i, x, y, w, h in ROWS))
    other = tmp_path / "tracker.txt"  # MOTChallenge result: frame,id,x,y,w,h,conf,-1,-1,-1
    other.write_text("".join(f"{f},{RENAMED[i]},{x},{y},{w},{h},0.9,-1,-1,-1\n" for f, i, x, y, w, h in ROWS))
    return tmp_path / "gt.txt", other


def test_the_ground_truth_as_another_tools_mot_result_scores_100(tmp_path):
    gt, other = _write(tmp_path)
    res = CliRunner().invoke(cli, ["evaluate", str(other), "--gt", str(gt), "--table", "mot", "--format", "json"])
    assert res.exit_code == 0, res.output  # no roles file, no params.json, no --allow-partial
    doc = json.loads(res.output)
    row = doc["tables"]["mot"]["rows"][0]
    assert row["IDF1@0.5"] == 1.0 and row["MOTA@0.5"] == 1.0
    assert row["IDSW@0.5"] == 0 and row["FP@0.5"] == 0 and row["FN@0.5"] == 0
    assert doc["tables"]["mot"]["provenance"].startswith("Scored: external (tables written by another tool")


def test_a_swapped_identity_in_the_other_tools_result_costs_what_it_should(tmp_path):
    gt, other = _write(tmp_path)
    # from frame 11 on, tracker ids 17 and 5 are swapped: one switch each at frame 11 (CLEAR MOT),
    # and IDF1 = 2 IDTP / (GT + predicted boxes): the best one-to-one map keeps 17->1 and 5->2 on
    # frames 1-10 only (10 + 10) and 101->3 on all 20: IDTP 40 of 60 boxes each side.
    swap = {17: 5, 5: 17, 101: 101}
    lines = other.read_text().splitlines()
    out = []
    for line in lines:
        f, tid, *rest = line.split(",")
        tid = swap[int(tid)] if int(f) > 10 else int(tid)
        out.append(",".join([f, str(tid), *rest]))
    other.write_text("\n".join(out) + "\n")
    res = CliRunner().invoke(cli, ["evaluate", str(other), "--gt", str(gt), "--table", "mot", "--format", "json"])
    assert res.exit_code == 0, res.output
    row = json.loads(res.output)["tables"]["mot"]["rows"][0]
    assert row["IDSW@0.5"] == 2
    assert abs(row["MOTA@0.5"] - (1 - 2 / 60)) < 1e-9
    assert abs(row["IDF1@0.5"] - 2 * 40 / 120) < 1e-9


def test_role_tables_say_they_need_roles_and_all_leaves_them_out(tmp_path):
    gt, other = _write(tmp_path)
    runner = CliRunner()
    res = runner.invoke(cli, ["evaluate", str(other), "--gt", str(gt), "--table", "table2"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "scores roles" in res.output and "carries no roles" in res.output and "--table mot" in res.output
    res = runner.invoke(cli, ["evaluate", str(other), "--gt", str(gt)])  # all: detection and identity
    assert res.exit_code == 0, res.output
    assert "Detection beyond Table 2" in res.output and "Person tracking (MOT metrics)" in res.output
    assert "Categorization - Accuracy test" not in res.output
    assert "Table 2, roles and confusion not scored" in res.output
    res = runner.invoke(cli, ["evaluate", str(other), "--gt", str(gt), "--roles", "ours"])
    assert res.exit_code == 2 and "MOTChallenge result of another tool" in res.output


def test_another_tools_detections_csv_is_scored_as_external_with_roles(tmp_path):
    gt, _ = _write(tmp_path)
    (tmp_path / "roles.csv").write_text("id,role\n1,leader\n2,member\n3,non-member\n")
    tool = tmp_path / "tool"
    tool.mkdir()
    (tool / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n" + "".join(
        f"{f},{RENAMED[i]},{x},{y},{w},{h},1,{('leader', 'member', 'non-member')[i - 1]},\n"
        for f, i, x, y, w, h in ROWS))
    runner = CliRunner()
    res = runner.invoke(cli, ["evaluate", str(tool), "--gt", str(gt), "--table", "table2", "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    video = next(iter(doc["videos"].values()))
    assert video["external"] is True and video["role_logic"] == "external"
    assert doc["tables"]["table2"]["rows"][0]["Accuracy (%)"] == 100.0
    assert "--allow-partial" not in doc["tables"]["table2"]["provenance"]
    # compare: ours (external here) beside a MOT result, identity side by side
    res = runner.invoke(cli, ["compare", str(tool), str(tmp_path / "tracker.txt"), "--gt", str(gt), "--table", "mot"])
    assert res.exit_code == 0, res.output
    assert res.output.count("Scored") == 2 and "external" in res.output
    res = runner.invoke(cli, ["compare", str(tool), str(tmp_path / "tracker.txt"), "--gt", str(gt)])
    assert res.exit_code == 2 and "carries no roles" in res.output
