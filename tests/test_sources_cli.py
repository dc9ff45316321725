"""Frame sources and the analyze command, bad inputs included (click's CliRunner)."""

import json
import re

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.core.errors import InputError
from groupleader.io.sources import open_source


def write_frames(folder, n=6, size=(96, 128), name="frame_{:04d}.png"):
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(1, n + 1):
        img = np.full(size + (3,), 30, np.uint8)
        img[20:60, 10 + 8 * k:30 + 8 * k] = 200
        cv2.imwrite(str(folder / name.format(k)), img)
    return folder


def test_image_folder_sorted_by_number_and_range(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in (1, 2, 10):  # lexical order would put 10 before 2
        cv2.imwrite(str(folder / f"f{k}.png"), np.full((8, 8, 3), k, np.uint8))
    frames = list(open_source(folder))
    assert [f.index for f in frames] == [1, 2, 3]
    assert [int(f.image[0, 0, 0]) for f in frames] == [1, 2, 10]
    assert [f.index for f in open_source(folder, start=2, end=3)] == [2, 3]


def test_mot_sequence_folder_reads_seqinfo(tmp_path):
    seq = tmp_path / "SEQ"
    write_frames(seq / "img1", n=3, name="{:06d}.jpg")
    (seq / "seqinfo.ini").write_text("[Sequence]\nname=SEQ\nimDir=img1\nframeRate=7\nseqLength=3\n")
    src = open_source(seq)
    assert src.fps == 7 and src.total_frames == 3 and src.name == "SEQ"
    assert [f.time_ns for f in src] == [0, 142857143, 285714286]


def test_video_file_frames_numbered_from_one(tmp_path):
    path = tmp_path / "v.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (64, 48))
    for k in range(5):
        writer.write(np.full((48, 64, 3), 40 * k, np.uint8))
    writer.release()
    frames = list(open_source(path))
    assert [f.index for f in frames] == [1, 2, 3, 4, 5]


@pytest.mark.parametrize("make, problem", [
    (lambda p: p / "missing.mp4", "no such file"),
    (lambda p: (p / "empty").mkdir() or p / "empty", "no images"),
    (lambda p: (p / "zero.mp4").write_bytes(b"") or p / "zero.mp4", "empty (0 bytes)"),
    (lambda p: (p / "text.mp4").write_text("not a video\n" * 50) and p / "text.mp4", "not a video"),
])
def test_bad_sources_are_one_line_input_errors(tmp_path, make, problem):
    path = make(tmp_path)
    with pytest.raises(InputError, match=re.escape(problem)):
        open_source(path)
    result = CliRunner().invoke(cli, ["analyze", str(path), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2
    assert "Traceback" not in result.output and problem in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_analyze_writes_run_folder(tmp_path):
    folder = write_frames(tmp_path / "img", n=8)
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["analyze", str(folder), "--out", str(out), "-q",
                                      "--set", "roles.state=transitory"])
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "params.json").read_text())
    assert meta["frames_processed"] == 8 and meta["partial"] is False
    assert meta["params"]["roles"]["state"] == "transitory"
    motion = (out / "motion.csv").read_text().splitlines()
    assert motion[0] == "frame,x,y,w,h" and len(motion) == 9
    # The moving square is found by the motion stage on the middle frames.
    assert any(line.split(",")[1] for line in motion[1:])
    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 8


def test_fast_preset_is_written_and_set_wins(tmp_path):
    folder = write_frames(tmp_path / "img", n=8)
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["analyze", str(folder), "--out", str(out), "-q", "--no-video", "--fast",
                                      "--set", "pipeline.detect_every=4"])
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "params.json").read_text())
    assert meta["frames_processed"] == 8
    assert meta["params"]["pipeline"]["propagate"] == "interpolate"  # from --fast
    assert meta["params"]["heading"]["max_height"] == 128
    assert meta["params"]["pipeline"]["detect_every"] == 4  # --set overrides the preset


def test_bad_parameter_is_usage_error(tmp_path):
    folder = write_frames(tmp_path / "img", n=3)
    result = CliRunner().invoke(cli, ["analyze", str(folder), "--set", "hog.nonsense=1"])
    assert result.exit_code == 2 and "nonsense" in result.output


def test_failure_midway_keeps_results_marked_partial(tmp_path):
    folder = write_frames(tmp_path / "img", n=8)
    (folder / "frame_0005.png").write_bytes(b"garbage")  # decodes as nothing
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["analyze", str(folder), "--out", str(out), "-q", "--no-video"])
    assert result.exit_code == 1 and "frame_0005.png" in result.output
    meta = json.loads((out / "params.json").read_text())
    assert meta["partial"] is True and "frame_0005.png" in meta["error"]
    rows = (out / "motion.csv").read_text().splitlines()[1:]
    # Frames 1-4 decoded before the failure; all are kept (frame 4 without a "next", no motion).
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 3, 4]


def test_same_input_same_bytes(tmp_path):
    folder = write_frames(tmp_path / "img", n=8)
    for name in ("a", "b"):
        assert CliRunner().invoke(cli, ["analyze", str(folder), "--out", str(tmp_path / name), "-q",
                                        "--no-video"]).exit_code == 0
    for table in ("detections.csv", "motion.csv", "leader.csv", "frames.csv", "params.json"):
        assert (tmp_path / "a" / table).read_bytes() == (tmp_path / "b" / table).read_bytes()
