"""synth --trajectories on a tiny hand-made obsmat: where people stand, how tall, who hides whom,
roles from the group lines, same bytes for the same input and seed."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.synth.trajectories import Walker, build_path_scene, render_path_frame

# image (row, col) -> world (x, y) = (row, col) / 20: 20 px per metre, a 1.7 m body is 34 px
H = np.diag([1 / 20, 1 / 20, 1.0])


def _files(tmp_path, rows):
    """obsmat rows (frame, id, x, y) -> files; the background is flat grey 200 x 160."""
    obs = tmp_path / "obsmat.txt"
    obs.write_text("".join(f"{f} {i} {x} 0 {y} 0 0 0\n" for f, i, x, y in rows))
    np.savetxt(tmp_path / "H.txt", H)
    cv2.imwrite(str(tmp_path / "bg.png"), np.full((160, 200, 3), 120, np.uint8))
    (tmp_path / "groups.txt").write_text("1 3\n")
    return obs


# person 1 walks down from row 60 to 80 (x 3 -> 4 m) at column 40 over 0.8 s; 3 walks beside at
# column 70; 2 stands at column 160, row 100. Samples every 10 frames: 0.4 s at 25 frames/s.
ROWS = [(f, 1, 3.0 + 0.5 * k, 2.0) for k, f in enumerate((1, 11, 21))] + \
       [(f, 3, 3.0 + 0.5 * k, 3.5) for k, f in enumerate((1, 11, 21))] + \
       [(f, 2, 5.0, 8.0) for f in (1, 11, 21)]


def _synth(tmp_path, out, *extra):
    obs = _files(tmp_path, ROWS)
    args = ["synth", "--trajectories", str(obs), "--background", str(tmp_path / "bg.png"), "--homography",
            str(tmp_path / "H.txt"), "--groups", str(tmp_path / "groups.txt"), "--out", str(out), *extra]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    return list(csv.DictReader(open(out / "gt.csv"))), json.loads((out / "scene.json").read_text())


def test_positions_sizes_roles_and_same_bytes(tmp_path):
    rows, scene = _synth(tmp_path, tmp_path / "a")
    # 0.8 s of samples at 25 frames/s: frames 1..21
    assert scene["frames"] == 21 and max(int(r["frame"]) for r in rows) == 21
    roles = {int(r["id"]): r["role"] for r in rows}
    assert roles == {1: "member", 2: "non-member", 3: "member"}
    size = {p["id"]: p["size_factor"] for p in scene["people"]}
    # frame 6 is 0.2 s in, halfway between person 1's first two samples: soles at row 65, column 40
    r = next(r for r in rows if r["frame"] == "6" and r["id"] == "1")
    x, y, w, h = (int(r[k]) for k in "xywh")
    assert abs(x + w / 2 - 40) <= 3
    # the box bottom is the shoes, a few per cent of the height below the soles
    assert 65 <= y + h <= 65 + 0.08 * 34 * size[1] + 1
    assert 0.95 * 34 * size[1] <= h <= 1.12 * 34 * size[1]
    assert (tmp_path / "a" / "groups.txt").read_text() == "1 3\n"
    _synth(tmp_path, tmp_path / "b")
    for name in ("gt.csv", "scene.json", "groups.txt", "video.mp4"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    # another seed: other looks, the same places
    _, other = _synth(tmp_path, tmp_path / "c", "--seed", "3")
    assert [p["clothes_bgr"] for p in other["people"]] != [p["clothes_bgr"] for p in scene["people"]]


def test_frame_rate_and_frames(tmp_path):
    rows, scene = _synth(tmp_path, tmp_path / "a", "--fps", "50", "--frames", "30")
    assert scene["frames"] == 30 and max(int(r["frame"]) for r in rows) == 30
    # 50 frames/s: frame 11 is 0.2 s in, person 1 halfway between rows 60 and 70
    r = next(r for r in rows if r["frame"] == "11" and r["id"] == "1")
    assert 65 <= int(r["y"]) + int(r["h"]) <= 69


def test_nearer_person_hides_the_farther_one():
    bg = np.full((120, 120, 3), 120, np.uint8)
    t = np.array([0.0, 1.0])
    far = Walker(1, t, np.array([[60.0, 70.0], [60.0, 70.0]]), np.array([40.0, 40.0]))
    near = Walker(2, t, np.array([[62.0, 80.0], [62.0, 80.0]]), np.array([40.0, 40.0]))
    for walkers in ([far, near], [near, far]):  # the order given does not matter
        scene = build_path_scene(walkers, bg, fps=10, frames=5, seed=0, members=set(), max_gap_s=1.0)
        image, rows = render_path_frame(scene, 3, sensor=False)
        vis = {r["id"]: r["visibility"] for r in rows}
        assert vis[2] == 1.0 and vis[1] < 0.8


def test_absent_across_a_long_gap_and_before_the_first_sample():
    bg = np.full((100, 100, 3), 120, np.uint8)
    w = Walker(5, np.array([0.4, 0.8, 3.0, 3.4]), np.tile([[50.0, 80.0]], (4, 1)), np.full(4, 30.0))
    scene = build_path_scene([w], bg, fps=10, frames=40, seed=0, members={5}, max_gap_s=0.8)
    shown = [k for k in range(1, 41) if render_path_frame(scene, k, sensor=False)[1]]
    # times (k - 1) / 10: present 0.4..0.8 s (frames 5..9) and 3.0..3.4 s (frames 31..35)
    assert shown == [5, 6, 7, 8, 9, 31, 32, 33, 34, 35]


def test_background_people_at_the_reference_time_are_inpainted():
    bg = np.full((120, 120, 3), 120, np.uint8)
    bg[40:80, 55:65] = 20  # a dark "person" standing with soles at row 80, column 60
    w = Walker(1, np.array([0.0, 0.4]), np.array([[60.0, 80.0], [90.0, 80.0]]), np.array([40.0, 40.0]))
    plain = build_path_scene([w], bg, fps=25, frames=2, seed=0, members=set(), max_gap_s=1.0)
    clean = build_path_scene([w], bg, fps=25, frames=2, seed=0, members=set(), max_gap_s=1.0, reference_time=0.0)
    assert plain.background[60, 60, 0] == 20
    assert abs(int(clean.background[60, 60, 0]) - 120) < 10
    assert [d["id"] for d in clean.inpainted] == [1]


def test_obsmat_without_homography_is_bad_input(tmp_path):
    obs = _files(tmp_path, ROWS)
    res = CliRunner().invoke(cli, ["synth", "--trajectories", str(obs), "--background", str(tmp_path / "bg.png"),
                                   "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "homography" in res.output
    res = CliRunner().invoke(cli, ["synth", "--trajectories", str(obs), "--homography", str(tmp_path / "H.txt"),
                                   "--background", str(tmp_path / "missing.png"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "background" in res.output


@pytest.mark.parametrize("name", ["ucy_zara01"])
def test_real_zara01_people_stand_where_the_trajectories_put_them(name):
    from pathlib import Path

    root = Path("/work/shared/datasets/opentraj-groups") / name
    if not (root / "obsmat.txt").is_file():
        pytest.skip("OpenTraj groups data not present")
    from groupleader.pipeline.synth_tracks import read_walkers

    walkers, rate, first, kind = read_walkers(root / "obsmat.txt", homography=root / "H.txt")
    assert rate == 25.0 and kind == "obsmat"
    # Zara01's ground plane is 42.2 px per metre: 1.7 m stands 72 px
    assert np.median(np.concatenate([w.height for w in walkers])) == pytest.approx(71.7, abs=0.5)
