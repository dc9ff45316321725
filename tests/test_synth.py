"""Synthetic scenes (groupleader.synth): exact GT boxes, determinism, each scenario's script, CLI."""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.core.errors import InputError
from groupleader.core.types import LEADER, MEMBER, NON_MEMBER
from groupleader.evaluation.gt import read_ground_truth
from groupleader.synth.params import SynthParams
from groupleader.synth.render import (
    GT_COLUMNS,
    build_scene,
    iter_scenario_frames,
    render_frame,
    render_scenario,
    scene_description,
)
from groupleader.synth.scenarios import SCENARIOS


def _solo(scene, actor_id):
    """The same scene with only one actor and no props: its drawn pixels are that figure's."""
    i = [a.id for a in scene.script.actors].index(actor_id)
    script = dataclasses.replace(scene.script, actors=(scene.script.actors[i],), props=())
    return dataclasses.replace(scene, script=script, tracks=(scene.tracks[i],))


def _tight_box(mask):
    ys, xs = np.nonzero(mask)
    return int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)


def _gt_series(name, frames, **kw):
    """{id: [(frame, (x, y, w, h)), ...]} from GT rows, without sensor noise (GT does not use it)."""
    scene = build_scene(name, frames=frames, **kw)
    out = {}
    for k in range(1, frames + 1):
        _, rows, _ = render_frame(scene, k, sensor=False)
        for r in rows:
            out.setdefault(r["id"], []).append((k, (r["x"], r["y"], r["w"], r["h"]), r))
    return scene, out


def _first_change(series):
    """First frame whose box differs from the previous frame's, or None."""
    for (_, a, _), (k, b, _) in zip(series, series[1:]):
        if a != b:
            return k
    return None


@pytest.mark.parametrize(
    ("name", "k", "params"),
    [
        ("transitory", 40, SynthParams()),  # everyone mid-stride
        ("stationary-soft", 50, SynthParams()),  # the guide's arm raised
        ("stationary-hard", 1, SynthParams()),  # occluded visitors, one cut by the frame edge
        ("false-positive", 70, SynthParams(shake_px=3.0)),  # poster, passer-by, camera shake
    ],
)
def test_gt_boxes_are_tight_around_each_figures_pixels(name, k, params):
    scene = build_scene(name, params=params)
    image, rows, _ = render_frame(scene, k, plain=True, sensor=False)
    wall = np.array(scene.room.wall, np.uint8)
    drawn = np.any(image != wall, axis=2)
    union = np.zeros_like(drawn)
    assert rows, "every scenario shows somebody on these frames"
    for r in rows:
        solo, _, _ = render_frame(_solo(scene, r["id"]), k, plain=True, sensor=False)
        mask = np.any(solo != wall, axis=2)
        # the GT box is exactly the tight box of the figure's own pixels inside the image
        assert (r["x"], r["y"], r["w"], r["h"]) == _tight_box(mask)
        union |= mask
    if not scene.script.props:
        # nothing is drawn that is not some person's figure
        np.testing.assert_array_equal(drawn, union)


def test_edge_and_occlusion_in_the_hard_case():
    scene = build_scene("stationary-hard")
    _, rows, owner = render_frame(scene, 1, sensor=False)
    by_name = {a.name: a.id for a in scene.script.actors}
    rows = {r["id"]: r for r in rows}
    cut = rows[by_name["visitor-3"]]
    assert cut["x"] == 0 and cut["visibility"] < 0.8  # clipped at the left edge
    hidden = rows[by_name["visitor-1"]]
    # amodal box: it reaches below the display case top, where none of its pixels are visible
    case = scene.script.props[0]
    assert hidden["y"] + hidden["h"] > case.y + 20
    assert not np.any(owner[case.y + 1 : hidden["y"] + hidden["h"], hidden["x"] : hidden["x"] + hidden["w"]] == hidden["id"])
    assert hidden["visibility"] < 0.7
    assert rows[by_name["guide"]]["visibility"] == 1.0


def test_same_seed_same_frames_and_gt_other_seed_differs():
    a = list(iter_scenario_frames("transitory", seed=3, frames=3))
    b = list(iter_scenario_frames("transitory", seed=3, frames=3))
    c = list(iter_scenario_frames("transitory", seed=4, frames=3))
    for (ka, ia, ra), (kb, ib, rb) in zip(a, b):
        assert ka == kb and ra == rb
        np.testing.assert_array_equal(ia, ib)
    assert not np.array_equal(a[0][1], c[0][1])
    assert [r["h"] for r in a[0][2]] != [r["h"] for r in c[0][2]]


def test_shorter_render_is_a_prefix_of_the_longer():
    short = list(iter_scenario_frames("all-move", frames=4))
    long_ = list(iter_scenario_frames("all-move", frames=8))[:4]
    for (_, i1, r1), (_, i2, r2) in zip(short, long_):
        assert r1 == r2
        np.testing.assert_array_equal(i1, i2)


def test_render_scenario_is_byte_identical(tmp_path):
    one = render_scenario("cameraman", tmp_path / "a", seed=1, frames=6)
    two = render_scenario("cameraman", tmp_path / "b", seed=1, frames=6)
    for f in ("gt.csv", "scene.json"):
        assert (one / f).read_bytes() == (two / f).read_bytes()
    # OpenCV's mp4v writer is deterministic here, so even the container bytes match
    assert (one / "video.mp4").read_bytes() == (two / "video.mp4").read_bytes()
    cap = cv2.VideoCapture(str(one / "video.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 6
    lines = (one / "gt.csv").read_text().splitlines()
    assert lines[0] == ",".join(GT_COLUMNS)
    assert lines[0].startswith("frame,id,x,y,w,h,role,heading_dx,heading_dy")
    # the project's own GT reader accepts it: 4 people on each of the 6 frames, with the
    # scene's roles (guide leader, two visitors members, the cameraman a non-member) and boxes
    truth = read_ground_truth(one / "gt.csv")
    assert len(truth) == 24 and truth.frames.tolist() == [1, 2, 3, 4, 5, 6] and truth.has_ids
    for k in range(1, 7):
        on = truth.frame == k
        assert sorted(truth.roles[on].tolist()) == sorted([LEADER, MEMBER, MEMBER, NON_MEMBER])
    first = lines[1].split(",")
    assert (int(truth.frame[0]), int(truth.ids[0]), truth.roles[0]) == (int(first[0]), int(first[1]), first[6])
    assert truth.xywh[0].tolist() == [float(v) for v in first[2:6]]
    frames = [int(line.split(",")[0]) for line in lines[1:]]
    assert sorted(set(frames)) == [1, 2, 3, 4, 5, 6] and len(frames) == 24


def test_transitory_leader_moves_first_then_visitors_then_cameraman():
    scene, gt = _gt_series("transitory", 40)
    role = {a.id: a.role for a in scene.script.actors}
    first = {i: _first_change(s) for i, s in gt.items()}
    leader = next(i for i in role if role[i] == LEADER)
    members = [i for i in role if role[i] == MEMBER]
    camera = next(i for i in role if role[i] == NON_MEMBER)
    assert all(first[leader] < first[m] for m in members)
    assert all(first[m] < first[camera] for m in members)
    # heading columns: the leader's true velocity, blank for the others
    lead_rows = [r for _, _, r in gt[leader]]
    assert lead_rows[0]["heading_dx"] == 0.0
    assert lead_rows[-1]["heading_dx"] == pytest.approx(1.8) and lead_rows[-1]["heading_dy"] == 0.0
    assert all(r["heading_dx"] is None for i in members for _, _, r in gt[i])
    # box centres travel at the scripted speed: 1.8 px/frame over frames 25..40
    (_, b0, _), (_, b1, _) = gt[leader][24], gt[leader][39]
    assert (b1[0] + b1[2] / 2 - b0[0] - b0[2] / 2) / 15 == pytest.approx(1.8, abs=0.35)


def test_all_move_everyone_starts_on_the_same_frame():
    scene, gt = _gt_series("all-move", 16)
    firsts = {_first_change(s) for s in gt.values()}
    assert len(gt) == 4 and len(firsts) == 1 and None not in firsts
    starts = {a["starts_moving"] for a in scene_description(scene)["actors"]}
    assert starts == firsts


def test_stationary_soft_only_the_leader_changes_and_only_when_gesturing():
    scene, gt = _gt_series("stationary-soft", 80)
    desc = scene_description(scene)
    leader = next(a for a in desc["actors"] if a["role"] == LEADER)
    for a in desc["actors"]:
        boxes = {b for _, b, _ in gt[a["id"]]}
        if a["role"] != LEADER:
            assert len(boxes) == 1, f"{a['name']} moved"
            assert a["starts_moving"] is None and a["starts_gesturing"] is None
    g = leader["starts_gesturing"]
    assert 30 < g < 60
    assert _first_change(gt[leader["id"]]) == g  # the raised arm is the first change
    assert leader["starts_moving"] is None


def test_stationary_hard_visitors_appear_later():
    scene = build_scene("stationary-hard")
    vis = {}
    for k in (1, scene.frames):
        _, rows, _ = render_frame(scene, k, sensor=False)
        vis[k] = {r["id"]: r["visibility"] for r in rows}
    names = {a.name: a.id for a in scene.script.actors}
    assert [n for n, i in names.items() if vis[1][i] >= 0.9] == ["guide"]
    assert vis[scene.frames][names["visitor-2"]] == 1.0
    assert vis[scene.frames][names["visitor-3"]] == 1.0


def test_cameraman_starts_before_the_leader_and_faster():
    scene = build_scene("cameraman")
    desc = {a["name"]: a for a in scene_description(scene)["actors"]}
    cam, lead = desc["cameraman"], desc["guide"]
    assert cam["role"] == NON_MEMBER and cam["starts_moving"] < lead["starts_moving"]
    assert max(m["vx"] for m in cam["moves"]) > max(m["vx"] for m in lead["moves"])


def test_false_positive_poster_never_moves_and_passer_by_walks_alone():
    scene, gt = _gt_series("false-positive", 150)
    desc = scene_description(scene)
    poster = next(a for a in desc["actors"] if a["static"])
    assert desc["static_ids"] == [poster["id"]] and poster["role"] == NON_MEMBER
    rows = gt[poster["id"]]
    assert len(rows) == 150 and len({b for _, b, _ in rows}) == 1
    assert all(r["static"] == 1 and r["role"] == NON_MEMBER for _, _, r in rows)
    passer = next(a for a in desc["actors"] if a["name"] == "passer-by")
    xs = [b[0] for _, b, _ in gt[passer["id"]]]
    assert passer["role"] == NON_MEMBER and xs[-1] < xs[0] - 150  # walks leftwards across


def test_default_hog_finds_the_standing_people():
    scene = build_scene("stationary-soft", frames=1)
    image, rows, _ = render_frame(scene, 1)
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    rects, _ = hog.detectMultiScale(image, winStride=(8, 8), padding=(8, 8), scale=1.05)
    det = np.asarray(rects, float).reshape(-1, 4)
    # shrink windows to the person inside (HOGParams.box_fraction 0.5 x 0.75) as people.py does
    det = np.column_stack([det[:, 0] + det[:, 2] / 4, det[:, 1] + det[:, 3] / 8, det[:, 2] / 2, det[:, 3] * 0.75])
    found = 0
    for r in rows:
        x, y, w, h = r["x"], r["y"], r["w"], r["h"]
        iw = np.clip(np.minimum(x + w, det[:, 0] + det[:, 2]) - np.maximum(x, det[:, 0]), 0, None)
        ih = np.clip(np.minimum(y + h, det[:, 1] + det[:, 3]) - np.maximum(y, det[:, 1]), 0, None)
        iou = iw * ih / (w * h + det[:, 2] * det[:, 3] - iw * ih)
        found += bool(len(iou) and iou.max() >= 0.5)
    assert found >= 3 and len(rows) == 4


def test_unknown_scenario_and_bad_frames_are_input_errors():
    with pytest.raises(InputError, match="unknown scenario"):
        build_scene("museum")
    with pytest.raises(InputError, match="frames"):
        build_scene("transitory", frames=0)


def test_cli_synth_list_and_render(tmp_path):
    runner = CliRunner()
    res = runner.invoke(cli, ["synth", "--list"])
    assert res.exit_code == 0
    assert all(name in res.output for name in SCENARIOS)
    res = runner.invoke(cli, ["synth", "false-positive", "--out", str(tmp_path / "fp"), "--seed", "2", "--frames", "3"])
    assert res.exit_code == 0, res.output
    scene = json.loads((tmp_path / "fp" / "scene.json").read_text())
    assert scene["scenario"] == "false-positive" and scene["seed"] == 2 and scene["frames"] == 3
    lines = (tmp_path / "fp" / "gt.csv").read_text().splitlines()[1:]
    assert {line.split(",")[0] for line in lines} == {"1", "2", "3"}
    res = runner.invoke(cli, ["synth", "nowhere", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "unknown scenario" in res.output
    res = runner.invoke(cli, ["synth", "transitory"])
    assert res.exit_code == 2 and "--out" in res.output
