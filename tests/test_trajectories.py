"""analyze-tracks: trajectories in, run folder (with groups.csv) out; leadership rules."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.core.types import Detections, MotionBox
from groupleader.evaluation.leadership import LeadershipParams, lagged_correlation, leaders
from groupleader.pipeline.tracks import (
    analyze_tracks,
    ground_scale,
    interpolate,
    motion_shares,
    read_trajectories,
    world_to_image,
)
from groupleader.roles.paper import PaperRoles
from groupleader.roles.params import RoleParams, TracksParams


def _obsmat(path, rows):
    path.write_text("".join(f"{f:.7e} {i:.7e} {x:.7e} 0 {y:.7e} 0 0 0\n" for f, i, x, y in rows))
    return path


def test_obsmat_boxes_feet_and_height(tmp_path):
    p = _obsmat(tmp_path / "obsmat.txt", [(10, 3, 1.0, 2.0), (20, 3, 2.0, 2.0)])
    t = read_trajectories(p, params=TracksParams(body_height=1.7, units_per_metre=100, box_aspect=0.5))
    # feet at (100, 200) units; height 170, width 85 -> box (57.5, 30, 85, 170)
    np.testing.assert_allclose(t.xywh[0], [57.5, 30.0, 85.0, 170.0])
    filled = interpolate(t, max_gap=10)
    assert filled.frame.tolist() == list(range(10, 21))
    np.testing.assert_allclose(filled.xywh[5, 0], 57.5 + 50.0)  # half way: 1.5 m
    # shift 10 units/frame on an 85-wide box: share 2 * 10 / 85
    assert motion_shares(filled)[1] == pytest.approx(20 / 85)
    assert interpolate(t, max_gap=9).frame.tolist() == [10, 20]  # a gap of 10 frames is too long


def test_homography_projection_row_column():
    # H maps image (row, col) to world as world = (row / 10, col / 20): inverse gives col, row back.
    h = np.diag([0.1, 0.05, 1.0])
    uv = world_to_image(np.array([[3.0, 2.0]]), h)
    np.testing.assert_allclose(uv, [[40.0, 30.0]])  # u = column = 2 * 20, v = row = 3 * 10
    assert ground_scale(np.array([[3.0, 2.0]]), h)[0] == pytest.approx(np.sqrt(10 * 20))


def test_mot_input_and_errors(tmp_path):
    p = tmp_path / "mot.txt"
    p.write_text("1,5,10,20,30,60,1,-1,-1,-1\n2,5,12,20,30,60,1,-1,-1,-1\n")
    t = read_trajectories(p)
    assert t.ids.tolist() == [5, 5] and t.unit == "px"
    dup = tmp_path / "dup.txt"
    dup.write_text("1,5,10,20,30,60\n1,5,11,20,30,60\n")
    runner = CliRunner()
    res = runner.invoke(cli, ["analyze-tracks", str(dup), "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and "appears twice" in res.output
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--set", "hog.upscale=2", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2


def test_analyze_tracks_pair_walking_together(tmp_path):
    # Two people walk side by side (0.5 m apart) for 100 frames; a third walks the other way far off.
    rows = []
    for f in range(1, 101):
        rows += [(f, 1, 0.02 * f, 0.0), (f, 2, 0.02 * f, 0.5), (f, 3, 10 - 0.02 * f, 8.0)]
    p = _obsmat(tmp_path / "obsmat.txt", rows)
    out = tmp_path / "run"
    analyze_tracks(p, out_dir=out, roles=RoleParams(mode="paper", state="transitory"))
    for table in ("detections.csv", "groups.csv", "frames.csv", "params.json", "leader.csv", "motion.csv"):
        assert (out / table).is_file()
    with open(out / "detections.csv") as fh:
        ids = {int(r["track_id"]) for r in csv.DictReader(fh)}
    assert ids == {1, 2, 3}  # the input's ids are the track ids
    with open(out / "groups.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {r["group_id"] for r in rows} == {"1"}
    # second run: byte-identical tables
    analyze_tracks(p, out_dir=tmp_path / "again", roles=RoleParams(mode="paper", state="transitory"))
    for table in ("detections.csv", "groups.csv"):
        assert (out / table).read_bytes() == (tmp_path / "again" / table).read_bytes()


def test_paper_group_ids_are_leader_and_members():
    logic = PaperRoles(params=RoleParams(state="transitory"))
    dets = Detections(np.array([[0, 0, 50, 100], [55, 0, 50, 100], [400, 0, 50, 100]]), track_ids=np.array([1, 2, 3]))
    (_, out), = logic.update(1, dets, MotionBox(0, 0, 120, 100))
    assert out.roles.tolist() == ["leader", "member", "non-member"]
    assert out.group_ids.tolist() == [1, 1, -1]


def test_lagged_correlation_finds_the_follower():
    t = np.arange(200)
    heading = np.sin(t / 15.0)
    vi = np.c_[np.cos(heading), np.sin(heading)]
    vj = np.roll(vi, 5, axis=0)  # j repeats i's direction 5 frames later
    tau, c = lagged_correlation(vi, vj, max_lag=20)
    assert tau == 5 and c > 0.99


def test_leaders_front_rule_and_pair_abreast():
    frames = range(1, 101)
    ahead = {1: {f: np.array([2.0 * f + 60, 0.0]) for f in frames}, 2: {f: np.array([2.0 * f, 0.0]) for f in frames}}
    got = leaders(ahead, [1, 2], height=170.0, p=LeadershipParams())
    assert got["front"] == (1, True)  # 60 units = 0.35 heights ahead on every frame
    abreast = {1: {f: np.array([2.0 * f, 0.0]) for f in frames}, 2: {f: np.array([2.0 * f, 50.0]) for f in frames}}
    got = leaders(abreast, [1, 2], height=170.0, p=LeadershipParams())
    assert got["front"][0] is None and got["correlation"][0] is None


def test_analyze_tracks_cli_folders_per_logic_and_no_silent_replace(tmp_path, monkeypatch):
    rows = [(f, k, 0.02 * f, 0.5 * k) for f in range(1, 31) for k in (1, 2)]
    p = _obsmat(tmp_path / "obsmat.txt", rows)
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for logic in ("paper", "ours"):
        res = runner.invoke(cli, ["analyze-tracks", str(p), "--roles", logic])
        assert res.exit_code == 0, res.output
    made = sorted(d.name for d in (tmp_path / "runs").iterdir() if not d.name.startswith("."))
    assert len(made) == 2 and made[0].startswith("obsmat-ours-") and made[1].startswith("obsmat-paper-")
    out = tmp_path / "runs" / made[1]
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--roles", "paper", "--out", str(out)])
    assert res.exit_code == 2 and "--overwrite" in res.output  # a run is there: not replaced silently
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--roles", "paper", "--out", str(out), "--overwrite"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--out", str(tmp_path)])  # the input is inside
    assert res.exit_code == 2 and "would overwrite the input" in res.output


def test_pedestrians_preset_sets_ours_links_and_set_wins(tmp_path):
    import json

    from groupleader.pipeline.params import PEDESTRIANS

    rows = [(f, k, 0.02 * f, 0.5 * k) for f in range(1, 31) for k in (1, 2)]
    p = _obsmat(tmp_path / "obsmat.txt", rows)
    runner = CliRunner()
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--pedestrians", "--set", "roles.ours_min_common=12",
                              "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    roles = json.loads((tmp_path / "r" / "params.json").read_text())["params"]["roles"]
    assert roles["mode"] == "ours"
    assert roles["ours_standing_links"] is False and roles["ours_stitch_gap"] == 0
    assert roles["ours_near"] == PEDESTRIANS["roles.ours_near"]
    assert roles["ours_min_common"] == 12  # --set wins over the preset
