"""Inputs that used to give a traceback or silently wrong frames: parameter ranges, frame rates,
variable-frame-rate video, ambiguous image folders, truncated JPEGs, empty ground truth."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess

import cv2
import numpy as np
import pytest
from clitools import invoke, one_line

from groupleader.core.errors import InputError, ProcessingError
from groupleader.evaluation.params import EvalParams
from groupleader.io.sources import open_source
from groupleader.pipeline.params import AnalyzeParams
from groupleader.synth.params import SynthParams

STAGE_NAMES = {"EvalParams": "eval", "SynthParams": "synth"}


def square(k, size=(120, 160)):
    img = np.full(size + (3,), 30, np.uint8)
    img[40:80, 2 * k:2 * k + 20] = 200
    return img


def write_video(path, n=20, fps=25, fourcc="mp4v"):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (160, 120))
    for k in range(n):
        writer.write(square(k))
    writer.release()
    return path


# --- item 7: every parameter's range ---------------------------------------------------------

def _numeric_fields():
    for cls in (AnalyzeParams, EvalParams, SynthParams):
        stages = [(f.name, type(getattr(cls(), f.name))) for f in dataclasses.fields(cls)] if cls is AnalyzeParams \
            else [(STAGE_NAMES[cls.__name__], cls)]
        for stage, stage_cls in stages:
            for f in dataclasses.fields(stage_cls):
                value = getattr(stage_cls(), f.name)
                items = value if isinstance(value, tuple) else (value,)
                if f.type in ("int | None",) or any(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                    for v in items):
                    yield stage, stage_cls, f.name, value


NUMERIC = list(_numeric_fields())


def test_the_walk_covers_the_fields_the_issue_names():
    names = {f"{s}.{n}" for s, _, n, _ in NUMERIC}
    assert {"hog.upscale", "dsst.n_scales", "dsst.cell_size", "heading.interval", "heading.max_height",
            "hog.box_fraction"} <= names
    assert len(names) > 100


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("stage, cls, name, value", NUMERIC, ids=[f"{s}.{n}" for s, _, n, _ in NUMERIC])
def test_every_numeric_field_refuses_nan_and_infinity(stage, cls, name, value, bad):
    new = tuple(bad for _ in value) if isinstance(value, tuple) else bad
    with pytest.raises(ValueError, match=rf"{stage}\.{name}"):
        params = cls(**{name: new})  # the stage's own check, or else AnalyzeParams':
        if cls not in (EvalParams, SynthParams):
            AnalyzeParams(**{stage: params})


@pytest.mark.parametrize("text", ["nan", "inf", "-inf"])
def test_every_numeric_field_refuses_nan_and_infinity_from_the_command_line(text):
    params = AnalyzeParams()
    for stage, _, name, _ in NUMERIC:
        if stage in ("eval", "synth"):
            continue
        with pytest.raises(ValueError, match=rf"{stage}\.{name}"):
            params.with_overrides({f"{stage}.{name}": text})


@pytest.mark.parametrize("setting", ["hog.upscale=nan", "hog.upscale=inf", "hog.upscale=0", "hog.upscale=-1",
                                     "dsst.n_scales=0", "dsst.cell_size=0", "heading.interval=0",
                                     "roles.ours_latency=nan", "pipeline.interp_iou=2"])
def test_bad_settings_are_one_line_before_any_work(tmp_path, setting):
    video = write_video(tmp_path / "v.mp4")
    result, lines = invoke("analyze", video, "--out", tmp_path / "run", "-q", "--no-video", "--set", setting)
    one_line(result, lines, 2, setting.split("=")[0])
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("rate", ["abc", "nan", "1e-300", "-5", "inf", "0"])
def test_seqinfo_frame_rate_is_checked(tmp_path, rate):
    seq = tmp_path / "SEQ"
    (seq / "img1").mkdir(parents=True)
    for k in range(1, 4):
        cv2.imwrite(str(seq / "img1" / f"{k:06d}.png"), square(k))
    (seq / "seqinfo.ini").write_text(f"[Sequence]\nname=SEQ\nimDir=img1\nframeRate={rate}\nseqLength=3\n")
    result, lines = invoke("analyze", seq, "--out", tmp_path / "run", "-q", "--no-video")
    one_line(result, lines, 2, "seqinfo.ini", "frameRate")


@pytest.mark.parametrize("rate", ["-25", "inf", "nan", "0", "abc"])
def test_fps_option_is_checked(tmp_path, rate):
    video = write_video(tmp_path / "v.mp4")
    result, lines = invoke("analyze", video, "--out", tmp_path / "run", "-q", "--no-video", "--fps", rate)
    one_line(result, lines, 2, "--fps")


def test_evaluate_and_compare_given_a_video_for_a_run_folder(tmp_path):
    video = write_video(tmp_path / "v.mp4", n=5)
    gt = tmp_path / "gt.csv"
    gt.write_text("frame,id,x,y,w,h,role\n1,1,0,0,10,10,leader\n")
    one_line(*invoke("evaluate", video, "--gt", gt), 2, "v.mp4", "not a run folder")
    one_line(*invoke("compare", video, video, "--gt", gt), 2, "v.mp4", "not a run folder")


# --- item 8: variable frame rate --------------------------------------------------------------

class _FakeCapture:
    """A VFR container as OpenCV sees it: the header estimates 56 frames at 30 fps (duration x
    nominal rate), 20 frames decode, their times uneven and ending at the container's end."""

    times_ms = [0, 33, 66, 100, 200, 300, 400, 500, 600, 700, 800, 900, 1000, 1100, 1200, 1300, 1400, 1500, 1600,
                1800]

    def __init__(self, *_):
        self.k = 0

    def isOpened(self):
        return True

    def read(self):
        if self.k >= len(self.times_ms):
            return False, None
        self.k += 1
        return True, square(self.k)

    def get(self, prop):
        return {cv2.CAP_PROP_FRAME_COUNT: 56.0, cv2.CAP_PROP_FPS: 30.0,
                cv2.CAP_PROP_POS_MSEC: float(self.times_ms[self.k - 1]) if self.k else 0.0}[prop]

    def release(self):
        pass


def test_variable_frame_rate_video_is_whole_and_keeps_its_times(tmp_path, monkeypatch):
    path = tmp_path / "vfr.mkv"
    path.write_bytes(b"\x1a\x45\xdf\xa3" + bytes(2000))
    monkeypatch.setattr("groupleader.io.sources.cv2.VideoCapture", _FakeCapture)
    src = open_source(path)
    frames = list(src)  # before: ProcessingError "decoding stopped at frame 20 of 56"
    assert len(frames) == 20
    assert [f.time_ns for f in frames] == [t * 1_000_000 for t in _FakeCapture.times_ms]


def test_a_video_cut_in_half_is_still_a_decode_error(tmp_path, monkeypatch):
    class Cut(_FakeCapture):
        times_ms = [k * 33.3 for k in range(20)]  # 20 of 56 evenly spaced frames: ends at a third

    path = tmp_path / "cut.mkv"
    path.write_bytes(b"\x1a\x45\xdf\xa3" + bytes(2000))
    monkeypatch.setattr("groupleader.io.sources.cv2.VideoCapture", Cut)
    with pytest.raises(ProcessingError, match="decoding stopped at frame 20 of 56"):
        list(open_source(path))


def _ffmpeg() -> str:
    exe = shutil.which("ffmpeg")
    if exe is None:
        pytest.skip("ffmpeg not installed")
    return exe


@pytest.mark.parametrize("suffix", [".mkv", ".mp4"])
def test_real_variable_frame_rate_file(tmp_path, suffix):
    """A VFR file made by ffmpeg: frames 1-10 at 30 fps, then 10 at 5 fps. The MKV's header
    estimates 65 frames (duration x 30 fps); before, the run was partial ("decoding stopped at
    frame 20 of 65") and the mp4's frames came out evenly spaced."""
    exe = _ffmpeg()
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(20):
        cv2.imwrite(str(folder / f"{k:03d}.png"), square(k))
    out = tmp_path / f"vfr{suffix}"
    subprocess.run([exe, "-loglevel", "error", "-framerate", "30", "-i", str(folder / "%03d.png"), "-vf",
                    "setpts='if(lt(N,10),N/30,10/30+(N-10)/5)/TB'", "-fps_mode", "vfr", "-c:v", "mpeg4",
                    "-q:v", "3", str(out)], check=True)
    run = tmp_path / "run"
    result, lines = invoke("analyze", out, "--out", run, "-q", "--no-video")
    assert result.exit_code == 0, result.output
    meta = json.loads((run / "params.json").read_text())
    assert meta["partial"] is False and meta["frames_processed"] == 20
    times = [int(line.split(",")[1]) for line in (run / "frames.csv").read_text().splitlines()[1:]]
    steps = np.diff(times) / 1e6
    assert steps[:9] == pytest.approx(np.full(9, 1000 / 30), abs=1)  # fast ...
    assert steps[10:].mean() == pytest.approx(200, abs=5)  # ... then slow


# --- item 10: image folders -------------------------------------------------------------------

def _folder(tmp_path, names):
    folder = tmp_path / "img"
    folder.mkdir()
    for k, name in enumerate(names):
        cv2.imwrite(str(folder / name), np.full((16, 16, 3), 10 * k, np.uint8))
    return folder


def test_an_unnumbered_image_is_not_frame_one(tmp_path):
    folder = _folder(tmp_path, ["0001.jpg", "0002.jpg", "0003.jpg", "cover.jpg"])
    src = open_source(folder)
    assert [p.name for p in src.images] == ["0001.jpg", "0002.jpg", "0003.jpg"]
    assert any("cover.jpg" in note for note in src.describe()["notes"])


def test_an_unnumbered_image_is_noted_in_params_json(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 5):
        cv2.imwrite(str(folder / f"{k:04d}.png"), square(k))
    cv2.imwrite(str(folder / "cover.png"), square(9))
    result, _ = invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")
    assert result.exit_code == 0, result.output
    assert "cover.png" in result.output
    meta = json.loads((tmp_path / "run" / "params.json").read_text())
    assert meta["frames_processed"] == 4 and "cover.png" in meta["source"]["notes"][0]


@pytest.mark.parametrize("names, needles", [
    (["0003.jpg", "0004.jpg", "0004.png"], ["0004.jpg", "0004.png"]),
    (["7.png", "007.png", "8.png"], ["007.png", "7.png"]),
])
def test_ambiguous_folders_are_refused_naming_the_files(tmp_path, names, needles):
    folder = _folder(tmp_path, names)
    result, lines = invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")
    one_line(result, lines, 2, *needles)
    assert not (tmp_path / "run").exists()


# --- item 11: smaller ones --------------------------------------------------------------------

def test_image_folder_rate_unknown_is_said_and_fps_accepted(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 4):
        cv2.imwrite(str(folder / f"{k:04d}.png"), square(k))
    assert invoke("analyze", folder, "--out", tmp_path / "a", "-q", "--no-video")[0].exit_code == 0
    meta = json.loads((tmp_path / "a" / "params.json").read_text())
    assert meta["source"]["fps_source"] == "assumed" and "--fps" in meta["source"]["fps_note"]
    result, _ = invoke("analyze", folder, "--out", tmp_path / "b", "-q", "--no-video", "--fps", "4")
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "b" / "params.json").read_text())
    assert meta["source"]["fps"] == 4 and meta["source"]["fps_source"] == "--fps"
    times = [line.split(",")[1] for line in (tmp_path / "b" / "frames.csv").read_text().splitlines()[1:]]
    assert times == ["0", "250000000", "500000000"]


def test_truncated_jpeg_is_reported(tmp_path):
    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(1, 6):
        cv2.imwrite(str(folder / f"{k:04d}.jpg"), square(k * 5))
    whole = (folder / "0004.jpg").read_bytes()
    (folder / "0004.jpg").write_bytes(whole[: len(whole) * 2 // 3])
    assert cv2.imread(str(folder / "0004.jpg")) is not None  # OpenCV alone would take it
    result, lines = invoke("analyze", folder, "--out", tmp_path / "run", "-q", "--no-video")
    one_line(result, lines, 1, "0004.jpg", "truncated")
    meta = json.loads((tmp_path / "run" / "params.json").read_text())
    assert meta["partial"] is True and meta["frames_processed"] == 3


@pytest.mark.parametrize("content", ["", "frame,id,x,y,w,h,role\n"])
def test_empty_ground_truth_is_an_error(tmp_path, content):
    video = write_video(tmp_path / "v.mp4", n=5)
    assert invoke("analyze", video, "--out", tmp_path / "run", "-q", "--no-video")[0].exit_code == 0
    gt = tmp_path / "gt.csv"
    gt.write_text(content)
    one_line(*invoke("evaluate", tmp_path / "run", "--gt", gt), 2, "gt.csv")


def test_a_run_of_no_frames_is_an_error(tmp_path):
    video = write_video(tmp_path / "v.mp4", n=5)
    result, lines = invoke("analyze", video, "--out", tmp_path / "run", "-q", "--no-video", "--start", "50")
    one_line(result, lines, 1, "v.mp4", "no frame")
    assert json.loads((tmp_path / "run" / "params.json").read_text())["partial"] is True


@pytest.mark.parametrize("name", ["../../x", "..", "a/../../x", "..\\x"])
def test_manifest_names_cannot_leave_the_runs_folder(tmp_path, name):
    from groupleader.evaluation.manifest import read_manifest

    (tmp_path / "m.toml").write_text(f'[[video]]\nname = {json.dumps(name)}\nsource = "v.mp4"\ngt = "gt.csv"\n')
    with pytest.raises(InputError, match="name"):
        read_manifest(tmp_path / "m.toml")
