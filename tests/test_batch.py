"""``groupleader batch``: parallel, resumable, byte-identical to a serial run, and on Dask.

A tiny manifest of three synthetic image folders (five frames each of the synthetic museum
scene, native CSV ground truth), analysed with a fast HOG setting.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.pipeline.batch import run_batch

TABLES = ("detections.csv", "motion.csv", "leader.csv", "params.json")
FRAMES = 5


@pytest.fixture(scope="module")
def manifest(tmp_path_factory) -> Path:
    from groupleader.synth.render import iter_scenario_frames

    root = tmp_path_factory.mktemp("tiny")
    lines = ['name = "tiny"']
    frames = list(iter_scenario_frames("transitory", frames=3 * FRAMES))
    for v in range(3):
        name = f"clip{v + 1}"
        folder = root / name / "img"
        folder.mkdir(parents=True)
        gt = ["frame,id,x,y,w,h,role"]
        for k, (_, image, rows) in enumerate(frames[v * FRAMES:(v + 1) * FRAMES], start=1):
            cv2.imwrite(str(folder / f"{k:06d}.png"), image)
            gt += [f"{k},{r['id']},{r['x']},{r['y']},{r['w']},{r['h']},{r['role']}" for r in rows]
        (root / name / "gt.csv").write_text("\n".join(gt) + "\n")
        lines += ["[[video]]", f'name = "{name}"', f'source = "{name}/img"', f'gt = "{name}/gt.csv"',
                  'state = "transitory"',
                  'params = { "hog.scale" = 1.2, "hog.max_width" = 480, "pipeline.detect_every" = 2 }']
    path = root / "tiny.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def tables(out: Path) -> dict[str, bytes]:
    return {f"{d.name}/{t}": (d / t).read_bytes() for d in sorted(out.iterdir()) for t in TABLES}


@pytest.fixture(scope="module")
def serial(manifest, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    result = run_batch(manifest, out_dir=out, workers=1)
    return out, result


def test_serial_batch_analyses_every_video(serial):
    out, result = serial
    assert result.analysed == ["clip1", "clip2", "clip3"] and result.skipped == []
    assert [ev.name for ev in result.evaluations] == ["clip1", "clip2", "clip3"]
    for name in result.analysed:
        meta = json.loads((out / name / "params.json").read_text())
        assert meta["frames_processed"] == FRAMES and meta["partial"] is False
    # The synthetic people are found: the comparisons below are about real detections.
    assert sum(len((out / n / "detections.csv").read_text().splitlines()) - 1 for n in result.analysed) > 0


def test_two_workers_give_the_same_bytes(manifest, serial, tmp_path):
    out, _ = serial
    result = run_batch(manifest, out_dir=tmp_path / "par", workers=2)
    assert sorted(result.analysed) == ["clip1", "clip2", "clip3"]
    assert tables(tmp_path / "par") == tables(out)


def test_finished_videos_are_skipped_and_partial_ones_redone(manifest, serial, tmp_path):
    out, _ = serial
    import shutil

    copy = tmp_path / "resume"
    shutil.copytree(out, copy)
    meta_path = copy / "clip2" / "params.json"
    meta = json.loads(meta_path.read_text())
    meta["partial"] = True  # as an interrupted run leaves it
    meta_path.write_text(json.dumps(meta))
    (copy / "clip2" / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n")
    (copy / "clip3" / "params.json").unlink()  # killed before params.json was written
    stamp = (copy / "clip1" / "detections.csv").stat().st_mtime_ns
    result = run_batch(manifest, out_dir=copy, workers=1)
    assert result.skipped == ["clip1"] and result.analysed == ["clip2", "clip3"]
    assert (copy / "clip1" / "detections.csv").stat().st_mtime_ns == stamp
    assert tables(copy) == tables(out)


def test_changed_parameters_are_not_reused(manifest, serial, tmp_path):
    out, _ = serial
    import shutil

    copy = tmp_path / "other"
    shutil.copytree(out, copy)
    result = run_batch(manifest, out_dir=copy, workers=1, roles_mode="exponential")
    assert result.analysed == ["clip1", "clip2", "clip3"]
    assert json.loads((copy / "clip1" / "params.json").read_text())["params"]["roles"]["mode"] == "exponential"


def test_fast_preset_yields_to_the_manifest_and_is_not_reused_as_plain(manifest, serial, tmp_path):
    out, _ = serial
    import shutil

    copy = tmp_path / "fast"
    shutil.copytree(out, copy)
    result = CliRunner().invoke(cli, ["batch", str(manifest), "--runs", str(copy), "--fast", "--table", "table2", "-q"])
    assert result.exit_code == 0, result.output
    pipeline = json.loads((copy / "clip1" / "params.json").read_text())["params"]["pipeline"]
    # --fast brings interpolation; the manifest's own detect_every = 2 wins over the preset's 6.
    assert pipeline["propagate"] == "interpolate" and pipeline["detect_every"] == 2
    assert json.loads((out / "clip1" / "params.json").read_text())["params"]["pipeline"]["propagate"] == "lk"
    # evaluate --manifest --fast reuses those runs (same parameters) instead of analysing again.
    result = CliRunner().invoke(cli, ["evaluate", "--manifest", str(manifest), "--runs", str(copy), "--fast",
                                      "--table", "table2"])
    assert result.exit_code == 0, result.output
    assert "clip1: reused" in result.output and "analyzed" not in result.output


def test_cli_prints_the_report_and_skips_on_rerun(manifest, serial, tmp_path):
    out, _ = serial
    result = CliRunner().invoke(cli, ["batch", str(manifest), "--runs", str(out), "--table", "table2"])
    assert result.exit_code == 0, result.output
    assert "Categorization - Accuracy test" in result.output and "clip3" in result.output
    assert "0 analysed, 3 skipped" in result.output
    bad = CliRunner().invoke(cli, ["batch", str(tmp_path / "missing.toml")])
    assert bad.exit_code == 2 and "missing.toml" in bad.output


def test_dask_local_cluster_equals_serial(manifest, serial, tmp_path):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    out, _ = serial
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        result = run_batch(manifest, out_dir=tmp_path / "dask", dask=cluster.scheduler_address)
    assert sorted(result.analysed) == ["clip1", "clip2", "clip3"]
    assert tables(tmp_path / "dask") == tables(out)
    assert [ev.accuracy for ev in result.evaluations] == [ev.accuracy for ev in serial[1].evaluations]


def _children(pid: int) -> set[int]:
    """Pids of the live child processes of ``pid`` (Linux /proc)."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_interrupted_batch_leaves_no_worker_and_a_rerun_finishes_identically(tmp_path, serial, sig):
    """SIGTERM (and Ctrl-C) on ``batch --workers 2``: no traceback, workers stopped with their
    folders marked partial or finished, and a rerun gives a serial run's bytes. ``kill -9``, which
    no handler sees: the workers notice their parent is gone and stop too (before, they went on
    analysing and then blocked), and the rerun copes with what they left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import groupleader
    from groupleader.synth.render import iter_scenario_frames

    if sig == "SIGKILL" and not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to find the workers")
    frames = list(iter_scenario_frames("transitory", frames=40))
    lines = ['name = "long"']
    for v in range(2):
        folder = tmp_path / f"clip{v + 1}" / "img"
        folder.mkdir(parents=True)
        gt = ["frame,id,x,y,w,h,role"]
        for k, (_, image, rows) in enumerate(frames, start=1):
            cv2.imwrite(str(folder / f"{k:06d}.png"), image)
            gt += [f"{k},{r['id']},{r['x']},{r['y']},{r['w']},{r['h']},{r['role']}" for r in rows]
        (folder.parent / "gt.csv").write_text("\n".join(gt) + "\n")
        lines += ["[[video]]", f'name = "clip{v + 1}"', f'source = "clip{v + 1}/img"',
                  f'gt = "clip{v + 1}/gt.csv"', 'state = "transitory"']
        if sig == "SIGKILL":  # cheaper frames: only the workers' end and the rerun are looked at
            lines.append('params = { "hog.max_width" = 320, "pipeline.detect_every" = 2 }')
    manifest = tmp_path / "long.toml"
    manifest.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    root = Path(groupleader.__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    proc = subprocess.Popen([sys.executable, "-m", "groupleader", "batch", str(manifest), "--workers", "2",
                             "--runs", str(out), "-q"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(out.glob("*/detections.csv.partial"))) < 2:
        time.sleep(0.05)
    time.sleep(1.0 if sig == "SIGTERM" else 0.3)
    workers = _children(proc.pid)
    assert workers, "no worker processes found"
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "Traceback" not in err
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers), "a worker outlived the batch"
    snapshot = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    time.sleep(1.0)
    assert snapshot == {p: p.stat().st_mtime_ns for p in out.rglob("*")}, "something still writes"
    unfinished = 0
    for folder in out.iterdir():
        if folder.name.startswith("."):  # a run's .incoming folder or lock, beside its run folder
            continue
        meta_path = folder / "params.json"
        if not meta_path.exists():  # stopped before its first frame was closed
            unfinished += 1
            continue
        meta = json.loads(meta_path.read_text())
        # Either interrupted (marked partial with the reason, fewer than its 40 frames) or it had
        # finished all 40 before the signal; nothing in between.
        if meta["partial"]:
            unfinished += 1
            assert meta["partial"] is True and meta["error"] and meta["frames_processed"] < 40, meta
        else:
            assert meta["partial"] is False and meta["error"] is None and meta["frames_processed"] == 40, meta
    assert unfinished >= 1, "the workers had finished before the signal: nothing was tested"
    rerun = run_batch(manifest, out_dir=out, workers=2)
    assert len(rerun.evaluations) == 2
    for folder in out.iterdir():
        meta = json.loads((folder / "params.json").read_text())
        assert meta["partial"] is False and meta["frames_processed"] == 40
        assert sorted(p.name for p in folder.iterdir()) == ["detections.csv", "frames.csv", "groups.csv",
                                                            "leader.csv", "motion.csv", "params.json"]
    if sig == "SIGTERM":  # (two workers giving a serial run's bytes is test_two_workers_give_the_same_bytes)
        run_batch(manifest, out_dir=tmp_path / "ref", workers=1)
        assert tables(out) == tables(tmp_path / "ref")
