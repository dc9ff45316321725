"""Bad input met with one clear line and the right exit status (issue 9), results never lost.

Exit 2: bad usage or input. Exit 1: a failure while processing (partial results marked).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from clitools import invoke, one_line

from groupleader.cli.main import cli

ROOT = Path(__file__).resolve().parents[1]


def moving_square(k, size=(120, 160)):
    img = np.full(size + (3,), 30, np.uint8)
    img[40:80, 2 * k:2 * k + 20] = 200
    return img


def write_video(path, n=60, fourcc="MJPG"):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 25, (160, 120))
    for k in range(n):
        writer.write(moving_square(k))
    writer.release()
    return path






def test_video_cut_short_keeps_decoded_frames_and_says_partial(tmp_path):
    full = write_video(tmp_path / "full.avi")
    cut = tmp_path / "cut.avi"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    result, lines = invoke("analyze", cut, "--out", tmp_path / "run", "-q", "--no-video")
    one_line(result, lines, 1, "cut.avi", "decoding stopped")
    meta = json.loads((tmp_path / "run" / "params.json").read_text())
    assert meta["partial"] is True and 0 < meta["frames_processed"] < 60
    rows = (tmp_path / "run" / "motion.csv").read_text().splitlines()[1:]
    assert len(rows) == meta["frames_processed"]


def test_corrupt_bytes_in_the_middle(tmp_path):
    data = bytearray(write_video(tmp_path / "v.avi").read_bytes())
    middle = len(data) // 2
    data[middle:middle + 3000] = bytes((7 * i) % 256 for i in range(3000))
    bad = tmp_path / "corrupt.avi"
    bad.write_bytes(bytes(data))
    result, lines = invoke("analyze", bad, "--out", tmp_path / "run", "-q", "--no-video")
    one_line(result, lines, 1, "corrupt.avi")
    assert json.loads((tmp_path / "run" / "params.json").read_text())["partial"] is True


def test_mp4_cut_before_its_index_is_an_input_error(tmp_path):
    full = write_video(tmp_path / "full.mp4", fourcc="mp4v")
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    result, lines = invoke("analyze", cut, "--out", tmp_path / "run", "-q")
    one_line(result, lines, 2, "cut.mp4", "not a video")
    assert not (tmp_path / "run").exists()


def test_mixed_sizes_grey_and_16_bit_images(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 9):
        img = moving_square(k)
        if k % 3 == 0:
            img = cv2.resize(img, (200, 150))  # another size
        if k % 3 == 1:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)  # greyscale file
        if k == 5:
            img = img.astype(np.uint16) * 257  # 16-bit PNG
        cv2.imwrite(str(folder / f"{k:04d}.png"), img)
    result, _ = invoke("analyze", folder, "--out", tmp_path / "run", "-q")
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "run" / "params.json").read_text())["frames_processed"] == 8
    cap = cv2.VideoCapture(str(tmp_path / "run" / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 8


def test_frames_smaller_than_the_hog_window(tmp_path):
    folder = tmp_path / "tiny"
    folder.mkdir()
    for k in range(1, 6):
        cv2.imwrite(str(folder / f"{k}.png"), np.full((40, 30, 3), 10 * k, np.uint8))
    result, _ = invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "run" / "detections.csv").read_text().splitlines() == [
        "frame,track_id,x,y,w,h,score,role,tag"]


def test_ground_truth_beyond_the_runs_frames(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 6):
        cv2.imwrite(str(folder / f"{k}.png"), moving_square(k))
    assert invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")[0].exit_code == 0
    gt = tmp_path / "gt.csv"
    gt.write_text("frame,id,x,y,w,h,role\n1,1,10,10,20,40,leader\n9,1,10,10,20,40,leader\n")
    result, lines = invoke("evaluate", tmp_path / "run", "--gt", gt)
    one_line(result, lines, 2, "gt.csv", "9..9", "1..5")


@pytest.mark.parametrize("row, needle", [
    ("1,1,10,10,20,40,boss", "boss"),
    ("1,1,10,10,-20,40,leader", "-20x40"),
    ("1,1,10,10,20,0,leader", "20x0"),
    ("x,1,10,10,20,40,leader", "frame"),
    ("1,1,10,10,20,40", "expected 7 fields, got 6"),
])
def test_malformed_ground_truth_rows_name_the_line(tmp_path, row, needle):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n")
    gt = tmp_path / "gt.csv"
    gt.write_text("frame,id,x,y,w,h,role\n2,1,10,10,20,40,member\n" + row + "\n")
    result, lines = invoke("evaluate", tmp_path / "run", "--gt", gt)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and len(lines) == 1
    assert "gt.csv:3" in lines[0] and needle in lines[0].lower()


def test_duplicated_id_on_a_frame(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n")
    gt = tmp_path / "gt.csv"
    gt.write_text("frame,id,x,y,w,h,role\n1,1,10,10,20,40,member\n1,1,50,10,20,40,member\n")
    result, lines = invoke("evaluate", tmp_path / "run", "--gt", gt)
    assert result.exit_code == 2 and len(lines) == 1 and "gt.csv" in lines[0]


def test_manifest_naming_missing_files(tmp_path):
    manifest = tmp_path / "m.toml"
    manifest.write_text('name = "m"\n[[video]]\nname = "a"\nsource = "nowhere/img"\ngt = "nowhere/gt.csv"\n')
    result, lines = invoke("evaluate", "--manifest", manifest, "--runs", tmp_path / "runs")
    assert result.exit_code == 2 and len(lines) >= 1 and "Traceback" not in result.output
    assert "nowhere" in result.output


def test_unknown_command_option_is_usage_error():
    result = CliRunner().invoke(cli, ["analyze", "--frobnicate"])
    assert result.exit_code == 2


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_analyze_keeps_partial_results(tmp_path, sig):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 401):
        cv2.imwrite(str(folder / f"{k:04d}.png"), moving_square(k % 60, size=(240, 320)))
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # A shell starts a background job with SIGINT ignored and children inherit that (POSIX: a
    # process started with SIGINT ignored keeps it ignored, so Python installs no handler): a
    # suite run with `pytest &` would then see the run finish instead of being interrupted.
    # The child gets the default disposition, as a run started from a terminal has.
    proc = subprocess.Popen([sys.executable, "-m", "groupleader", "analyze", str(folder), "--out", str(out),
                             "-q", "--no-video"], env=env, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Wait until the run is under way (its tables exist in the folder it is written into), then
    # interrupt it. The wait is bounded by time, not by a count of polls: on a loaded machine
    # the interpreter and OpenCV can take tens of seconds to start, and a signal that arrives
    # during start-up tests nothing of the run.
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        if (tmp_path / ".run.incoming" / "detections.csv.partial").exists():
            break
        try:
            proc.wait(timeout=0.05)
            break
        except subprocess.TimeoutExpired:
            pass
    try:
        proc.wait(timeout=3)  # let it process some frames
    except subprocess.TimeoutExpired:
        pass
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in err
    meta = json.loads((out / "params.json").read_text())
    assert meta["partial"] is True
    assert 0 < meta["frames_processed"] < 400
    assert not list(out.glob("*.partial")) and not (tmp_path / ".run.incoming").exists()


def test_unwritable_output_folder_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the run folder should go")
    result, lines = invoke("synth", "transitory", "--out", blocker / "scene", "--frames", "2")
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert len(lines) == 1 and "file" in lines[0]
