"""Report formats, leader-tracker scores, the figure, manifests with run reuse, and the CLI."""

import json
from fractions import Fraction
from io import StringIO

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.core.errors import InputError
from groupleader.evaluation.formats import render
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.leader import leader_scores
from groupleader.evaluation.manifest import read_manifest
from groupleader.evaluation.metrics import evaluate_run
from groupleader.evaluation.report import all_tables, table2
from groupleader.pipeline import runner

GT = ("frame,id,x,y,w,h,role,heading_dx,heading_dy\n"
      "1,1,0,0,50,100,leader,1,0\n1,2,100,0,50,100,member,,\n1,3,300,0,50,100,non-member,,\n"
      "2,1,10,0,50,100,leader,0,1\n2,2,110,0,50,100,member,,\n2,3,300,0,50,100,non-member,,\n"
      "3,1,20,0,50,100,leader,1,1\n3,2,120,0,50,100,member,,\n")
# frame 1: all right; frame 2: member called leader and leader called member, plus a false
# positive called non-member; frame 3: the member missed, the leader right.
DETECTIONS = ("frame,track_id,x,y,w,h,score,role,tag\n"
              "1,1,0,0,50,100,1,leader,permanent\n1,2,100,0,50,100,1,member,permanent\n"
              "1,3,300,0,50,100,1,unassigned,\n"
              "2,1,10,0,50,100,1,member,permanent\n2,2,110,0,50,100,1,leader,permanent\n"
              "2,3,300,0,50,100,1,non-member,\n2,9,600,0,50,100,1,non-member,transient\n"
              "3,1,20,0,50,100,1,leader,permanent\n")
LEADER = ("frame,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
          "2,10,0,50,100,9,0,1,1,1.4\n3,45,0,50,100,2,1,1,1,1.4\n")


def make_run(path, detections=DETECTIONS, leader=LEADER, params=None, seal=True):
    """A run folder by hand; ``seal``: its params.json records the tables' hashes, as analyze's does."""
    from groupleader.io.outputs import seal_run

    path.mkdir(parents=True, exist_ok=True)
    (path / "detections.csv").write_text(detections)
    if leader:
        (path / "leader.csv").write_text(leader)
    if params is None:
        params = {"source": "x"}
    if seal:
        seal_run(path, params)
    else:
        (path / "params.json").write_text(json.dumps(params))
    return path


@pytest.fixture
def run_and_gt(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    return make_run(tmp_path / "run", params={"source": "x", "total_frames": 30}), tmp_path / "gt.csv"


def test_evaluate_run_counts_and_hidden_numbers(run_and_gt):
    run, gt_path = run_and_gt
    ev = evaluate_run(run, read_ground_truth(gt_path), name="v")
    # frame 1: LC, MC, MC(unassigned cameraman); frame 2: LI, LI, MC, MC(FP as non-member); frame 3: LC
    assert ev.counts == {"leader_correct": 2, "leader_incorrect": 2, "member_correct": 4, "member_incorrect": 0,
                         "detection_boxes": 8}
    assert ev.total_frames == 30 and ev.total_frames_known
    assert ev.detection["missed"] == 1 and ev.detection["false_positives"] == 1
    assert ev.detection["leader_found_share"] == pytest.approx(float(Fraction(2, 3)))
    assert ev.confusion.loc["member", "none"] == 1
    assert ev.confusion.loc["none", "non-member"] == 1
    assert ev.mot[0.5]["num_switches"] == 0 and ev.mot[0.5]["num_misses"] == 1
    ev2 = evaluate_run(run, read_ground_truth(gt_path).on_frames(np.array([1, 3])), name="v")
    assert ev2.counts["detection_boxes"] == 4 and ev2.accuracy == 100


def test_leader_tracker_scores_by_hand(run_and_gt):
    run, gt_path = run_and_gt
    ev = evaluate_run(run, read_ground_truth(gt_path))
    # tracker starts on frame 2: frame 2 IoU 1; frame 3 is marked lost -> 0
    assert ev.leader["leader_frames"] == 2
    assert ev.leader["mean_iou"] == pytest.approx(0.5)
    assert ev.leader["success_50"] == pytest.approx(0.5)
    # the other protocol: the lost frame left out instead of scored 0
    assert ev.leader["reported"] == pytest.approx(0.5) and ev.leader["mean_iou_reported"] == pytest.approx(1.0)
    # success curve at t = 0, 0.05, ..., 1 with IoU > t: frame 2 counts for t < 1 (20 of 21)
    assert ev.leader["success_auc"] == pytest.approx(float(Fraction(20, 21)) / 2)
    # heading: GT (0, 1) vs tracked (1, 1) on frame 2 -> 45 deg; frame 3 (1,1) vs (1,1) -> 0 deg
    assert ev.leader["heading_frames"] == 2
    assert ev.leader["heading_error_mean"] == pytest.approx(22.5)
    assert leader_scores(read_ground_truth(gt_path), None)["leader_frames"] == 0


def test_formats(run_and_gt):
    run, gt_path = run_and_gt
    evs = [evaluate_run(run, read_ground_truth(gt_path), name="Video_1")]
    tables = all_tables(evs)
    assert [t.key for t in tables] == ["table2", "detection", "roles", "confusion", "mot", "leader"]
    t2 = table2(evs)
    latex = render([t2], "latex", decimals=0)
    lines = latex.splitlines()
    assert r"\toprule" in lines and r"\bottomrule" in lines
    # beside the paper's cells: 1 missed of 8 labelled (12.5 %), 6 right of 8 labelled + 1 false positive
    row = r"Video\_1 & 30 & 1 & 3 & 8 & 2 & 2 & 4 & 0 & 75 & 1 & 13 & 67 \\"
    assert row in lines
    assert lines[lines.index(row) + 1] == r"\midrule"  # the rule above the averages
    assert r"\shortstack[c]{Accuracy\\(\%)}" in latex  # headers on short lines, to fit the page
    md = render([t2], "md", decimals=1)
    assert "| Video_1 | 30 | 1 | 3 | 8 | 2 | 2 | 4 | 0 | 75.0 | 1 | 12.5 | 66.7 |" in md
    back = pd.read_csv(StringIO(render([t2], "csv")), index_col=0)
    assert list(back.columns) == list(t2.df.columns) + ["Role logic", "Sampling rate", "Parameters"]
    assert back.loc["Actual average", "Detection boxes"] == 8
    assert back.loc["Video_1", "Accuracy (%)"] == pytest.approx(75)
    doc = json.loads(render(tables, "json", evals=evs))
    assert doc["tables"]["table2"]["rows"][0]["Leader correct"] == 2
    assert doc["videos"]["Video_1"]["confusion"]["none"]["non-member"] == 1
    assert doc["videos"]["Video_1"]["mot"]["0.25"]["num_misses"] == 1
    text = render([t2], "table")
    assert "General average" in text and "75.0" in text


def test_figure_is_a_png_of_the_right_shape(run_and_gt, tmp_path):
    from matplotlib.image import imread

    from groupleader.evaluation.figure import draw, write_figure

    run, gt_path = run_and_gt
    truth = read_ground_truth(gt_path)
    # video a: every frame, 75 % (hand count above); video b: frames 1 and 3 only, 100 %
    evs = [evaluate_run(run, truth, name="a"), evaluate_run(run, truth.on_frames(np.array([1, 3])), name="b")]
    assert [ev.accuracy for ev in evs] == [75, 100]
    out = write_figure(tmp_path / "fig.png", {"A": evs, "B": evs})
    img = imread(out)
    fig = draw({"A": evs, "B": evs})
    assert img.shape[:2] == (round(fig.get_figheight() * fig.dpi), round(fig.get_figwidth() * fig.dpi))
    assert img.shape[1] > img.shape[0] > 300  # wide: bars + two confusion panels
    # the bars are the videos' accuracies, a then b, for each variant
    bars = sorted(fig.axes[0].patches, key=lambda b: b.get_x())
    heights = [round(b.get_height(), 9) for b in bars]
    assert sorted(heights) == [75, 75, 100, 100] and heights[0] == 75 and heights[-1] == 100
    # each confusion panel writes the pooled counts (rows true, columns predicted) in its cells
    pooled = (evs[0].confusion + evs[1].confusion).to_numpy()
    expected = {(i, j): str(int(pooled[i, j])) for i in range(4) for j in range(4) if (i, j) != (3, 3)}
    for panel in fig.axes[1:3]:
        cells = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in panel.texts}
        assert cells == expected
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_cli_evaluate_and_errors(run_and_gt, tmp_path):
    run, gt_path = run_and_gt
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(gt_path), "--table", "table2", "--format", "csv"])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(StringIO(res.output), index_col=0)
    assert df.loc["gt", "Member correct"] == 4
    out = tmp_path / "t.tex"
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(gt_path), "--format", "latex", "--output", str(out),
                                   "--sampling-rate", "2", "--figure", str(tmp_path / "f.png")])
    assert res.exit_code == 0, res.output
    # frames 1 and 3: 5 labelled, the member on frame 3 missed: 1/5 never counted, 4/5 over all GT
    assert r"gt & 30 & 2 & 2 & 4 & 2 & 0 & 2 & 0 & 100.0 & 1 & 20.0 & 80.0 \\" in out.read_text()
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,id,x,y,w,h,role\n1,1,0,0,5,10,leader\n1,2,0,0,5,10,boss\n")
    res = CliRunner().invoke(cli, ["evaluate", str(run), "--gt", str(bad)])
    assert res.exit_code == 2
    assert f"{bad}:3: unknown role 'boss'" in res.output
    res = CliRunner().invoke(cli, ["evaluate", str(run)])
    assert res.exit_code == 2 and "--gt" in res.output


def test_cli_compare_two_variants(run_and_gt, tmp_path):
    run, gt_path = run_and_gt
    other = make_run(tmp_path / "expo" / "run", detections=DETECTIONS.replace("2,1,10,0,50,100,1,member",
                                                                               "2,1,10,0,50,100,1,leader"))
    res = CliRunner().invoke(cli, ["compare", str(run), str(other), "--gt", str(gt_path), "--format", "csv",
                                   "--label", "paper", "--label", "exponential"])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(StringIO(res.output), index_col=0)
    # the second variant gets the leader right on frame 2: 6/8 -> 7/8 = +12.5 points
    assert df.loc["gt", "paper Acc. (%)"] == pytest.approx(75)
    assert df.loc["gt", "exponential Acc. (%)"] == pytest.approx(87.5)
    assert df.loc["Actual average", "exponential Change (pp)"] == pytest.approx(12.5)


MANIFEST = """name = "toy"
[[video]]
name = "one"
source = "src/one"
gt = "gt.csv"
sampling_rate = 1
state = "transitory"
params = { "hog.upscale" = 2.0 }
[[video]]
name = "two"
source = "src/two"
gt = "gt.csv"
sampling_rate = 2
"""


def test_manifest_parsing_and_errors(tmp_path):
    (tmp_path / "m.toml").write_text(MANIFEST)
    m = read_manifest(tmp_path / "m.toml")
    assert m.name == "toy" and [v.name for v in m.videos] == ["one", "two"]
    assert m.videos[0].source == (tmp_path / "src" / "one").resolve()
    assert m.videos[0].params == {"hog.upscale": 2.0} and m.videos[1].sampling_rate == 2
    assert runner.overrides_for(m.videos[0], roles_mode="paper") == {"hog.upscale": 2.0, "roles.state": "transitory",
                                                                      "roles.mode": "paper"}
    for text, problem in [(MANIFEST.replace("sampling_rate = 2", "sampling_rate = 0"), "sampling_rate"),
                          (MANIFEST.replace('name = "two"', 'name = "one"'), "duplicate video name"),
                          (MANIFEST.replace('gt = "gt.csv"\nsampling_rate = 2', 'sampling_rate = 2'), "'gt'"),
                          (MANIFEST + "colour = 3\n", "unknown key"),
                          ('name = "x"\n[[video]\n', "not valid TOML")]:
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(InputError, match=problem):
            read_manifest(tmp_path / "bad.toml")


def test_manifest_runs_analyze_once_then_reuses(tmp_path, monkeypatch):
    from groupleader.core.params import to_dict

    (tmp_path / "gt.csv").write_text(GT)
    (tmp_path / "m.toml").write_text(MANIFEST)
    calls = []

    def fake_analyze(source, *, out_dir, params, render_video=False, progress=True, start=1, end=None):
        calls.append((source.name, params))
        make_run(out_dir, params={"source": str(source), "total_frames": 3, "params": to_dict(params)})
        return out_dir

    monkeypatch.setattr(runner, "load_analyze", lambda: fake_analyze)
    runs = tmp_path / "runs"
    args = ["evaluate", "--manifest", str(tmp_path / "m.toml"), "--runs", str(runs), "--roles", "paper",
            "--table", "table2", "--format", "csv", "-q"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    assert [c[0] for c in calls] == ["one", "two"]
    assert calls[0][1].hog.upscale == 2.0 and calls[0][1].roles.state == "transitory"
    assert calls[1][1].roles.mode == "paper"
    df = pd.read_csv(StringIO(res.output), index_col=0)
    assert df.loc["one", "Detection boxes"] == 8 and df.loc["two", "Detection boxes"] == 4  # frames 1, 3
    assert df.loc["General average", "Accuracy (%)"] == pytest.approx((75 + 100) / 2)
    assert df.loc["Actual average", "Accuracy (%)"] == pytest.approx(100 * float(Fraction(6 + 4, 8 + 4)))
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0 and len(calls) == 2  # both reused
    res = CliRunner().invoke(cli, args[:-5] + ["--roles", "exponential", "--format", "csv", "-q"])
    assert res.exit_code == 0, res.output
    assert len(calls) == 4  # the role logic changed: both re-run
    # compare the two variants from their run roots without running anything
    (tmp_path / "m2.toml").write_text(MANIFEST)
    res = CliRunner().invoke(cli, ["compare", "--manifest", str(tmp_path / "m.toml"), "--runs", str(runs),
                                   "--runs", str(runs), "--label", "a", "--label", "b"])
    assert res.exit_code == 0, res.output
    assert "General average" in res.output and len(calls) == 4


def test_manifest_bad_override_is_input_error(tmp_path, monkeypatch):
    (tmp_path / "gt.csv").write_text(GT)
    (tmp_path / "m.toml").write_text(MANIFEST.replace("hog.upscale", "hog.nonsense"))
    monkeypatch.setattr(runner, "load_analyze", lambda: pytest.fail("analyze must not run"))
    res = CliRunner().invoke(cli, ["evaluate", "--manifest", str(tmp_path / "m.toml"), "--runs", str(tmp_path / "r")])
    assert res.exit_code == 2 and "nonsense" in res.output


def test_reuse_needs_same_params_and_a_complete_run(tmp_path):
    from groupleader.core.params import to_dict
    from groupleader.pipeline.params import AnalyzeParams

    params = AnalyzeParams().with_overrides({"hog.upscale": 2.0})
    run = make_run(tmp_path / "r", params={"source": "s", "params": to_dict(params)})
    assert runner.can_reuse(run, params)
    assert not runner.can_reuse(run, AnalyzeParams())
    make_run(run, params={"source": "s", "params": to_dict(params), "partial": True})
    assert not runner.can_reuse(run, params)
    (run / "params.json").unlink()
    assert not runner.can_reuse(run, params)
