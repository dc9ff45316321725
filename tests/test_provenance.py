"""Provenance: the parameter hash, default run folders per role logic and parameters, table
hashes in params.json, refusing runs that are unfinished, altered or made with other settings,
and a re-run that replaces a run folder whole (also when killed half-way)."""

from __future__ import annotations

import hashlib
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

from groupleader.cli.main import cli
from groupleader.core.errors import InputError
from groupleader.core.params import to_dict
from groupleader.io.outputs import RunWriter, seal_run
from groupleader.io.provenance import canonical_json, check_requested, check_run, incoming_dir, params_hash
from groupleader.pipeline.params import AnalyzeParams

ROOT = Path(__file__).resolve().parents[1]
GT = ("frame,id,x,y,w,h,role\n1,1,0,0,50,100,leader\n1,2,100,0,50,100,member\n"
      "2,1,10,0,50,100,leader\n2,2,110,0,50,100,member\n")
DETECTIONS = ("frame,track_id,x,y,w,h,score,role,tag\n1,1,0,0,50,100,1,leader,permanent\n"
              "1,2,100,0,50,100,1,member,permanent\n2,1,10,0,50,100,1,leader,permanent\n")


def one_line(result) -> str:
    lines = [line for line in result.output.strip().splitlines() if line]
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


def hand_run(path: Path, mode: str = "paper", **meta) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    (path / "detections.csv").write_text(DETECTIONS)
    params = to_dict(AnalyzeParams().with_overrides({"roles.mode": mode}))
    seal_run(path, {"source": "x", "params": params, **meta})
    return path


def test_params_hash_is_sha256_of_canonical_json():
    assert canonical_json({"b": [1, 2], "a": {"y": 1.5, "x": True}}) == '{"a":{"x":true,"y":1.5},"b":[1,2]}'
    expected = hashlib.sha256(b'{"a":{"x":true,"y":1.5},"b":[1,2]}').hexdigest()[:8]
    assert params_hash({"b": (1, 2), "a": {"x": True, "y": 1.5}}) == expected  # tuples as lists, keys sorted
    p = AnalyzeParams()
    assert params_hash(p) == params_hash(to_dict(p)) == params_hash(json.loads(json.dumps(to_dict(p))))
    assert params_hash(p.with_overrides({"hog.upscale": 1.51})) != params_hash(p)
    # threads and read-ahead change no table (tests/test_contention.py), so they leave the hash alone
    assert params_hash(p.with_overrides({"pipeline.hog_threads": 0, "pipeline.decode_ahead": 0})) == params_hash(p)
    assert params_hash(p.with_overrides({"pipeline.opencv_threads": 1})) == params_hash(p)
    assert params_hash(p.with_overrides({"roles.mode": "ours"})) != params_hash(p)


def test_run_writer_records_hashes_and_replaces_the_folder_whole(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "annotated.mp4").write_bytes(b"old video")  # an earlier run's
    (out / "scene").mkdir()
    (out / "scene" / "gt.csv").write_text("kept")
    meta = {"params": to_dict(AnalyzeParams())}
    writer = RunWriter(out, meta=meta, keep=("scene",))
    assert writer.work_dir == tmp_path / ".run.incoming" and writer.work_dir.is_dir()
    assert (out / "annotated.mp4").exists()  # the earlier run is whole until the new one closes
    writer.close()
    assert sorted(p.name for p in out.iterdir()) == ["detections.csv", "frames.csv", "groups.csv", "leader.csv",
                                                    "motion.csv", "params.json", "scene"]
    assert (out / "scene" / "gt.csv").read_text() == "kept"
    assert not incoming_dir(out).exists()
    params = json.loads((out / "params.json").read_text())
    assert params["params_hash"] == params_hash(AnalyzeParams())
    assert params["tables"]["detections.csv"] == "sha256:" + hashlib.sha256((out / "detections.csv").read_bytes()).hexdigest()
    assert check_run(out, params).checked


def test_check_run_refuses_unfinished_partial_and_altered_runs(tmp_path):
    run = hand_run(tmp_path / "r")
    meta = json.loads((run / "params.json").read_text())
    assert check_run(run, meta).checked
    outside = check_run(run, None)  # tables nobody of ours wrote: another tool's, scored as given
    assert outside.external and outside.mode == "external" and not outside.checked and outside.problem is None
    incoming_dir(run).mkdir()  # ... but beside a run of ours under way, an unfinished run
    with pytest.raises(InputError, match="no params.json"):
        check_run(run, None)
    incoming_dir(run).rmdir()
    with pytest.raises(InputError, match="partial run"):
        check_run(run, {**meta, "partial": True})
    with open(run / "detections.csv", "a") as fh:
        fh.write("2,2,110,0,50,100,1,member,permanent\n")
    with pytest.raises(InputError, match="detections.csv does not match"):
        check_run(run, meta)
    loose = check_run(run, meta, allow_partial=True)
    assert not loose.checked and "does not match" in loose.problem and loose.mode == "paper"


def test_check_requested_names_the_mode_and_parameters_held(tmp_path):
    run = hand_run(tmp_path / "r", mode="paper")
    meta = json.loads((run / "params.json").read_text())
    check_requested(run, meta, mode="paper", params=AnalyzeParams())
    with pytest.raises(InputError, match=r"role logic paper \(parameters [0-9a-f]{8}\), not ours"):
        check_requested(run, meta, mode="ours")
    other = AnalyzeParams().with_overrides({"hog.upscale": 1.52})
    with pytest.raises(InputError, match=f"not {params_hash(other)} as requested"):
        check_requested(run, meta, params=other)


def test_evaluate_refuses_another_role_logic_and_unchecked_runs(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    run = hand_run(tmp_path / "r", mode="paper")
    base = ["evaluate", str(run), "--gt", str(tmp_path / "gt.csv"), "--table", "table2"]
    assert CliRunner().invoke(cli, base + ["--roles", "paper"]).exit_code == 0
    res = CliRunner().invoke(cli, base + ["--roles", "ours"])
    assert res.exit_code == 2
    line = one_line(res)
    assert str(run) in line and "role logic paper" in line and "not ours" in line
    (run / "params.json").unlink()  # tables with no params.json: another tool's, no --allow-partial needed
    res = CliRunner().invoke(cli, base + ["-q"])
    assert res.exit_code == 0, res.output
    assert "Scored: external (tables written by another tool, no params.json" in res.output
    assert "--allow-partial" not in res.output
    res = CliRunner().invoke(cli, base + ["--roles", "paper"])  # nothing says which logic made them
    assert res.exit_code == 2 and "role logic unknown" in one_line(res)


def test_evaluate_no_run_refuses_runs_of_another_mode(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    (tmp_path / "m.toml").write_text('name = "toy"\n[[video]]\nname = "one"\nsource = "src"\ngt = "gt.csv"\n')
    hand_run(tmp_path / "runs" / "one", mode="paper")
    args = ["evaluate", "--manifest", str(tmp_path / "m.toml"), "--runs", str(tmp_path / "runs"), "--no-run",
            "--table", "table2"]
    res = CliRunner().invoke(cli, args + ["--roles", "ours"])
    assert res.exit_code == 2
    line = one_line(res)
    assert str(tmp_path / "runs" / "one") in line and "role logic paper" in line
    # paper: the parameters of the hand-made run are the defaults with roles.mode paper
    res = CliRunner().invoke(cli, args + ["--roles", "paper", "-q"])
    assert res.exit_code == 0, res.output
    assert "role logic paper; sampling rate 1" in res.output and params_hash(AnalyzeParams()) in res.output


def test_default_run_folders_differ_by_role_logic_and_parameters(tmp_path):
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.io.runfolder import default_run_dir
    from groupleader.pipeline.runner import default_runs_dir, manifest_params

    paper, ours = AnalyzeParams(), AnalyzeParams().with_overrides({"roles.mode": "ours"})
    assert default_run_dir("clip", paper) == Path("runs") / f"clip-paper-{params_hash(paper)}"
    assert default_run_dir("clip", ours) != default_run_dir("clip", paper)
    (tmp_path / "m.toml").write_text('name = "toy"\n[[video]]\nname = "one"\nsource = "s"\ngt = "g"\n')
    m = read_manifest(tmp_path / "m.toml")
    dirs = {default_runs_dir(m, manifest_params(m, roles_mode=mode)) for mode in ("paper", "exponential", "ours")}
    assert len(dirs) == 3 and all(d.name.startswith("toy-") for d in dirs)
    fast = default_runs_dir(m, manifest_params(m, preset={"pipeline.detect_every": 6}))
    assert fast not in dirs and fast.name.startswith("toy-paper-")


def _frames(folder: Path, n: int) -> Path:
    folder.mkdir()
    for k in range(1, n + 1):
        img = np.full((240, 320, 3), 30, np.uint8)
        img[40:80, 2 * (k % 60):2 * (k % 60) + 20] = 200
        cv2.imwrite(str(folder / f"{k:04d}.png"), img)
    return folder


def test_analyze_refuses_an_existing_run_without_overwrite(tmp_path):
    folder = _frames(tmp_path / "img", 4)
    out = tmp_path / "run"
    args = ["analyze", str(folder), "--out", str(out), "-q", "--no-video", "--set", "hog.max_width=160"]
    assert CliRunner().invoke(cli, args).exit_code == 0
    (out / "annotated.mp4").write_bytes(b"stale")
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2
    line = one_line(res)
    assert str(out) in line and "role logic paper" in line and "--overwrite" in line
    assert CliRunner().invoke(cli, args + ["--overwrite"]).exit_code == 0
    assert not (out / "annotated.mp4").exists()  # no stale file survives a re-run


def test_kill_9_during_a_rerun_never_scores_the_earlier_run_silently(tmp_path):
    folder = _frames(tmp_path / "img", 400)
    (tmp_path / "gt.csv").write_text(GT)
    out = tmp_path / "run"
    hand_run(out, mode="paper")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "groupleader", "analyze", str(folder), "--out", str(out),
                             "--overwrite", "-q", "--no-video"], env=env, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (incoming_dir(out) / "detections.csv.partial").exists() and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert (out / "detections.csv").read_text() == DETECTIONS  # the earlier run, untouched
    res = CliRunner().invoke(cli, ["evaluate", str(out), "--gt", str(tmp_path / "gt.csv")])
    assert res.exit_code == 2
    line = one_line(res)
    assert str(out) in line and "has not finished" in line and ".run.incoming" in line
    res = CliRunner().invoke(cli, ["evaluate", str(out), "--gt", str(tmp_path / "gt.csv"), "--allow-partial", "-q",
                                   "--table", "table2"])
    assert res.exit_code == 0 and "Scored unchecked (--allow-partial)" in res.output


def test_one_default_sampling_rate_for_demo_evaluate_compare_and_batch():
    import inspect

    from groupleader.evaluation.params import EvalParams
    from groupleader.pipeline.demo import run_demo
    from groupleader.pipeline.evaluate import DEFAULT_SAMPLING_RATE

    assert DEFAULT_SAMPLING_RATE == EvalParams().sampling_rate == 1
    for name in ("demo", "evaluate", "compare", "batch"):
        option = next(p for p in cli.commands[name].params if p.name == "sampling_rate")
        assert not isinstance(option.default, int), name  # no default of its own: the one default applies
    assert inspect.signature(run_demo).parameters["sampling_rate"].default is None


def test_replace_without_an_atomic_exchange_leaves_no_mix(tmp_path, monkeypatch):
    from groupleader.io import outputs

    monkeypatch.setattr(outputs, "_exchange", lambda a, b: False)  # a system without renameat2
    out = tmp_path / "run"
    out.mkdir()
    (out / "annotated.mp4").write_bytes(b"old")
    RunWriter(out, meta={}).close()
    assert not (out / "annotated.mp4").exists() and (out / "params.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no .incoming, no .old left
