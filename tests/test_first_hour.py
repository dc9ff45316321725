"""What a new user meets in the first hour: a folder that holds one recording, a run cut short by
a bad image or Ctrl-C (where its frames went), ground truth that cannot be this video's, a
roles file of another sequence, scoring a partial run, and groups.csv under the table hashes."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from clitools import invoke, one_line

from groupleader.core.errors import InputError
from groupleader.core.params import to_dict
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.metrics import evaluate_run
from groupleader.evaluation.params import EvalParams
from groupleader.io.outputs import seal_run
from groupleader.io.provenance import check_run
from groupleader.pipeline.params import AnalyzeParams

GT = "frame,id,x,y,w,h,role\n" + "".join(
    f"{f},{i},{100 * i},10,50,100,{'leader' if i == 1 else 'member'}\n" for f in range(1, 7) for i in (1, 2))


def _run(path: Path, rows: str, **meta) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    (path / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n" + rows)
    seal_run(path, {"source": {"start": 1}, "params": to_dict(AnalyzeParams()), **meta})
    return path


def _images(folder: Path, n: int, bad: int | None = None) -> Path:
    folder.mkdir()
    for k in range(1, n + 1):
        img = np.full((120, 160, 3), 40, np.uint8)
        img[20:60, 3 * k:3 * k + 15] = 220
        cv2.imwrite(str(folder / f"{k:04d}.png"), img)
    if bad is not None:
        data = bytearray((folder / f"{bad:04d}.png").read_bytes())
        data[60:] = b"\0" * (len(data) - 60)  # header kept, pixel data gone
        (folder / f"{bad:04d}.png").write_bytes(bytes(data))
    return folder


def test_a_folder_holding_one_log_names_the_file_to_pass(tmp_path):
    (tmp_path / "README.txt").write_text("a robot log")
    (tmp_path / "run1.mcap").write_bytes(b"\x89MCAP0\r\n")
    result, lines = invoke("analyze", tmp_path, "-q")
    one_line(result, lines, 2, str(tmp_path), "holds run1.mcap", "pass the file itself",
             str(tmp_path / "run1.mcap"))


def test_an_image_that_does_not_decode_says_where_the_frames_before_it_went(tmp_path):
    folder = _images(tmp_path / "img", 6, bad=4)
    out = tmp_path / "run"
    result, lines = invoke("analyze", folder, "--out", out, "-q", "--no-video")
    one_line(result, lines, 1, "0004.png: image does not decode", f"3 frames kept in {out}", "marked partial")
    meta = json.loads((out / "params.json").read_text())
    assert meta["partial"] is True and meta["frames_processed"] == 3


def test_ctrl_c_says_how_many_frames_were_kept_and_where(tmp_path, monkeypatch):
    import groupleader.io.sources as sources

    folder = _images(tmp_path / "img", 6)
    real = sources._read_image

    def interrupted(file):
        if file.name == "0005.png":
            raise KeyboardInterrupt
        return real(file)

    monkeypatch.setattr(sources, "_read_image", interrupted)
    out = tmp_path / "run"
    result, lines = invoke("analyze", folder, "--out", out, "-q", "--no-video")
    one_line(result, lines, 130, "interrupted", f"4 frames kept in {out}", "marked partial")
    # the same command again is refused (a run is there) until --overwrite, which replaces it whole
    monkeypatch.setattr(sources, "_read_image", real)
    result, lines = invoke("analyze", folder, "--out", out, "-q", "--no-video")
    one_line(result, lines, 2, str(out), "holds a partial run", "4 of 6 frames, stopped: interrupted", "--overwrite")
    result, _ = invoke("analyze", folder, "--out", out, "-q", "--no-video", "--overwrite")
    assert result.exit_code == 0, result.output
    assert json.loads((out / "params.json").read_text())["frames_processed"] == 6


def test_mot_ground_truth_without_roles_names_the_current_option(tmp_path):
    (tmp_path / "gt.txt").write_text("1,1,10,10,50,100,1\n")
    run = _run(tmp_path / "r", "1,1,10,10,50,100,1,leader,\n", frames_processed=1)
    result, lines = invoke("evaluate", run, "--gt", tmp_path / "gt.txt", "--table", "table2")
    one_line(result, lines, 2, "Table 2: scores roles", "pass --roles-file FILE")
    result, lines = invoke("evaluate", run, "--gt", tmp_path / "gt.txt", "-q")  # identity needs no roles
    assert result.exit_code == 0 and "IDF1@0.5" in result.output
    assert "Table 2, roles and confusion not scored:" in result.output and "pass --roles-file FILE" in result.output


def test_a_roles_file_whose_leader_the_ground_truth_never_has_is_warned(tmp_path):
    (tmp_path / "gt.txt").write_text("1,1,10,10,50,100,1\n1,2,80,10,50,100,1\n")
    (tmp_path / "other.csv").write_text("id,role\n*,member\n7,leader\n")
    gt = read_ground_truth(tmp_path / "gt.txt", roles=tmp_path / "other.csv")
    assert gt.warnings == (f"{tmp_path / 'other.csv'}: leader id 7 never appears in {tmp_path / 'gt.txt'}, so no "
                           "labelled leader comes from it (the roles file of another sequence?)",)
    # ground truth cut to fewer frames loses later people, which is no sign of another sequence
    (tmp_path / "mine.csv").write_text("id,role\n1,leader\n2,member\n3,member\n")
    assert read_ground_truth(tmp_path / "gt.txt", roles=tmp_path / "mine.csv").warnings == ()


def test_ground_truth_that_matches_almost_nobody_is_warned(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    gt = read_ground_truth(tmp_path / "gt.csv")
    # the same people at 0.6x the size, as a resized copy of the video would give: IoU 0.36
    rows = "".join(f"{f},{i},{60 * i},6,30,60,1,{'leader' if i == 1 else 'member'},\n"
                   for f in range(1, 7) for i in (1, 2))
    ev = evaluate_run(_run(tmp_path / "small", rows, frames_processed=6), gt)
    assert any("12 of 12 labelled people (100 %) matched no box at IoU 0.5" in w for w in ev.warnings)
    same = "".join(f"{f},{i},{100 * i},10,50,100,1,member,\n" for f in range(1, 7) for i in (1, 2))
    ev = evaluate_run(_run(tmp_path / "same", same, frames_processed=6), gt)
    assert not any("matched no box" in w for w in ev.warnings)
    assert ev.counts["detection_boxes"] == 12


def test_allow_partial_scores_the_frames_a_partial_run_reached(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    gt = read_ground_truth(tmp_path / "gt.csv")
    rows = "".join(f"{f},{i},{100 * i},10,50,100,1,{'leader' if i == 1 else 'member'},\n"
                   for f in range(1, 4) for i in (1, 2))
    run = _run(tmp_path / "r", rows, frames_processed=3, partial=True, error="x.png: image does not decode")
    with pytest.raises(InputError, match="partial run"):
        evaluate_run(run, gt)
    ev = evaluate_run(run, gt, params=EvalParams(), allow_partial=True)
    assert ev.sample_frames == 3 and ev.counts["detection_boxes"] == 6 and ev.accuracy == 100.0
    assert any("ends at frame 3; labelled frames 4..6 (3 of 6) are not scored" in w for w in ev.warnings)
    # a finished run that misses labelled frames is still refused: those labels are of something else
    done = _run(tmp_path / "done", rows, frames_processed=3)
    with pytest.raises(InputError, match=r"labels frames 4\.\.6 outside the run's frames 1\.\.3"):
        evaluate_run(done, gt, allow_partial=True)


def test_an_edited_groups_csv_fails_the_run_check(tmp_path):
    run = tmp_path / "r"
    run.mkdir()
    (run / "groups.csv").write_text("frame,group_id,track_id,role\n1,0,1,leader\n1,0,2,member\n")
    _run(run, "1,1,10,10,50,100,1,leader,\n", frames_processed=1)
    meta = json.loads((run / "params.json").read_text())
    assert "groups.csv" in meta["tables"] and check_run(run, meta).checked
    (run / "groups.csv").write_text("frame,group_id,track_id,role\n1,0,1,leader\n1,0,2,member\n1,0,3,member\n")
    with pytest.raises(InputError, match="groups.csv does not match the hash"):
        check_run(run, meta)


def test_drawn_frames_name_the_role_logic_and_parameters_behind_them():
    from groupleader.core.types import Detections, Frame, FrameResult
    from groupleader.render.annotate import LAYERS, Canvas, draw, legend_rect, run_caption

    assert run_caption("ours", "d0c08f3f") == "role logic ours | parameters d0c08f3f"
    assert run_caption(None, "d0c08f3f") == "parameters d0c08f3f" and run_caption(None, None) is None
    dets = Detections(np.array([[200.0, 120, 40, 100]]), scores=np.ones(1), track_ids=np.array([1]),
                      roles=np.array(["leader"], dtype=object))
    res = FrameResult(Frame(3, 0, np.full((240, 320, 3), 90, np.uint8)), None, dets, [], None)
    plain, captioned = draw(res), draw(res, caption=run_caption("ours", "d0c08f3f"))
    changed = np.argwhere((plain != captioned).any(axis=2))
    canvas = Canvas(res.frame.image.copy())
    for layer in LAYERS:
        layer(canvas, res)
    title = "frame 3 | role logic ours | parameters d0c08f3f"
    x, y, w, h = legend_rect(canvas, title)
    # only the legend differs; a title longer than its entries widens it
    assert len(changed) and changed[:, 1].max() < x + w and changed[:, 0].max() < y + h
    assert legend_rect(canvas, title + " | " + "x" * 40)[2] > w


@pytest.mark.parametrize("text, needles", [
    ("1,1,10,10,50,100\n\n# a comment\n2,1,abc,10,50,100\n", [":4: not numbers: '2,1,abc,10,50,100'"]),
    ("1,1,10,10,50,100\n2,1,10,10,-5,100\n", [":2: box widths and heights must be > 0, got -5x100"]),
    ("1,1,10,10,50,100\n1,2,80,10,50,100\n1,1,12,10,50,100\n", [":3: person 1 appears twice on frame 1 (first on line 1)"]),
    ("1,-1,10,10,50,100,0.9\n1,-1,80,10,50,100,0.8\n", ["every id is negative", "det.txt", "groupleader analyze"]),
    ("1,1,10,10,50,100\n2,1,10,10,50\n", [":2: rows have [5, 6] columns"]),
    ("frame,id,x,y,w,h\n", ["no trajectory rows (only a header)"]),
])
def test_bad_trajectory_files_name_their_line(tmp_path, text, needles):
    (tmp_path / "t.txt").write_text(text)
    result, lines = invoke("analyze-tracks", tmp_path / "t.txt", "--out", tmp_path / "run")
    one_line(result, lines, 2, str(tmp_path / "t.txt"), *needles)
    assert not (tmp_path / "run" / "detections.csv").exists()


def test_render_of_a_trajectory_run_asks_for_the_images_and_names_the_frames_it_has(tmp_path):
    (tmp_path / "t.txt").write_text("".join(f"{f},1,{10 + 2 * f},10,20,40\n" for f in range(1, 6)))
    result, lines = invoke("analyze-tracks", tmp_path / "t.txt", "--out", tmp_path / "run", "-q")
    assert result.exit_code == 0 and lines == [], result.output  # -q as in the other commands
    result, lines = invoke("render", tmp_path / "run", "--frame", 2, "--out", tmp_path / "f.png")
    one_line(result, lines, 2, "a run of analyze-tracks", "give --source")
    folder = _images(tmp_path / "img", 5)
    result, lines = invoke("render", tmp_path / "run", "--frame", 9, "--source", folder, "--out", tmp_path / "f.png")
    one_line(result, lines, 2, "frame 9 is not in this run (frames 1..5)")
    result, _ = invoke("render", tmp_path / "run", "--frame", 2, "--source", folder, "--out", tmp_path / "f.png")
    assert result.exit_code == 0 and cv2.imread(str(tmp_path / "f.png")).shape == (120, 160, 3)


def test_a_run_with_nobody_in_it_says_so(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 5):
        cv2.imwrite(str(folder / f"{k:04d}.png"), np.full((120, 160, 3), 60 + k, np.uint8))
    result, lines = invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")
    assert result.exit_code == 0, result.output
    assert lines[-1] == "note: the run has no person box on any of its 4 frames, so no roles, groups or leader"


def test_evaluate_groups_of_a_missing_folder_says_it_is_missing(tmp_path):
    (tmp_path / "groups.txt").write_text("1 2\n")
    result, lines = invoke("evaluate", tmp_path / "nope", "--groups", tmp_path / "groups.txt")
    one_line(result, lines, 2, str(tmp_path / "nope"), "no such run folder")


def test_csv_and_json_name_fractions_as_fractions(tmp_path):
    import io

    import pandas as pd

    (tmp_path / "gt.csv").write_text(GT)
    # the leader is named on frames 1-3 of 6: found on half the leader frames
    rows = "".join(f"{f},{i},{100 * i},10,50,100,1,{'leader' if i == 1 and f <= 3 else 'member'},\n"
                   for f in range(1, 7) for i in (1, 2))
    run = _run(tmp_path / "r", rows, frames_processed=6)
    base = ["evaluate", run, "--gt", tmp_path / "gt.csv", "--table", "detection", "-q"]
    result, _ = invoke(*base, "--format", "csv")
    df = pd.read_csv(io.StringIO(result.output), index_col=0)
    assert "Leader found (%)" not in df.columns and df.loc["gt", "Leader found (fraction)"] == 0.5
    result, _ = invoke(*base, "--format", "json")
    assert json.loads(result.output)["tables"]["detection"]["rows"][0]["Leader found (fraction)"] == 0.5
    result, lines = invoke(*base)
    header = next(line for line in lines if line.startswith("Test name"))
    row = next(line for line in lines if line.startswith("gt "))
    assert header.endswith("Leader found (%)") and row.split()[-1] == "50.0"  # shown in percent


def test_start_after_the_last_image_is_refused_before_any_run_folder(tmp_path):
    folder = _images(tmp_path / "img", 3)
    result, lines = invoke("analyze", folder, "--start", 5, "--out", tmp_path / "run", "-q")
    one_line(result, lines, 2, "--start 5 is after the last frame: the source has 3 images")
    assert not (tmp_path / "run").exists()


def test_a_single_frame_note_names_the_tracker_rule(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    cv2.imwrite(str(folder / "0001.png"), np.full((120, 160, 3), 60, np.uint8))
    result, lines = invoke("analyze", folder, "--roles", "ours", "--out", tmp_path / "run", "-q", "--no-video")
    assert result.exit_code == 0, result.output
    assert lines[-1] == ("note: the run has no person box on its one frame, so no roles, groups or leader; the person "
                         "tracker shows a person only once seen on 2 frames (tracking.n_init)")


def test_batch_names_why_a_video_failed_even_when_quiet(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    (tmp_path / "m.toml").write_text('name = "m"\n[[video]]\nname = "a"\nsource = "gone.mp4"\ngt = "gt.csv"\n')
    result, lines = invoke("batch", tmp_path / "m.toml", "--runs", tmp_path / "runs", "-q")
    one_line(result, lines, 2, "1 of 1 videos could not be analysed: a", f"{tmp_path / 'gone.mp4'}: no such file")
    assert "partial" not in lines[0] and not (tmp_path / "runs" / "a").exists()


def test_compare_warns_when_its_runs_analysed_other_sources_or_match_nobody(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    good = "".join(f"{f},{i},{100 * i},10,50,100,1,member,\n" for f in range(1, 7) for i in (1, 2))
    far = "".join(f"{f},{i},{300 + 10 * i},300,50,100,1,member,\n" for f in range(1, 7) for i in (1, 2))
    a = _run(tmp_path / "a", good, frames_processed=6)
    b = _run(tmp_path / "b", far, frames_processed=6)
    for run, src in ((a, "one.mp4"), (b, "other.mp4")):  # what analyze records of its source
        meta = json.loads((run / "params.json").read_text())
        meta["source"] = {"path": src, "resolved": f"/videos/{src}", "start": 1}
        (run / "params.json").write_text(json.dumps(meta))
    result, lines = invoke("compare", a, b, "--gt", tmp_path / "gt.csv", "--allow-partial")
    assert result.exit_code == 0, result.output
    warnings = [line for line in lines if line.startswith("warning: ")]
    assert any("2 different sources" in w and "/videos/one.mp4" in w and "/videos/other.mp4" in w for w in warnings)
    assert any(w.startswith("warning: b: ") and "12 of 12 labelled people (100 %) matched no box" in w
               for w in warnings)
    assert not any(w.startswith("warning: a: ") and "matched no box" in w for w in warnings)
