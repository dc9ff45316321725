"""Annotated frames: labels that neither overlap nor leave the frame, a legend, the layers, and
`groupleader render` from a run folder and its source."""

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from groupleader.cli.main import cli
from groupleader.core.types import Detections, Frame, FrameResult, LeaderState, MotionBox
from groupleader.render import annotate as render
from groupleader.render.annotate import Canvas, draw, intersects, legend_rect, place_labels


def inside(rect, width, height):
    x, y, w, h = rect
    return x >= 0 and y >= 0 and x + w <= width and y + h <= height


def test_intersects_is_interior_overlap():
    assert intersects((0, 0, 10, 10), (5, 5, 10, 10))
    assert not intersects((0, 0, 10, 10), (10, 0, 10, 10))  # touching edges share no area
    assert not intersects((0, 0, 10, 10), (0, 10, 10, 10))


def test_crowded_boxes_get_separate_labels_inside_the_frame():
    # Five people side by side at the top edge, one half out of the frame on the right: every
    # label's first choice (above the box) is outside the frame, the next ones collide.
    anchors = [(20 + 30 * k, 0, 40, 100) for k in range(5)] + [(300, 50, 60, 80)]
    sizes = [(70, 14)] * 6
    spots = place_labels(anchors, sizes, (320, 240))
    assert all(s is not None for s in spots)
    for i, a in enumerate(spots):
        assert inside(a, 320, 240)
        for b in spots[i + 1:]:
            assert not intersects(a, b)
    # Above is outside the frame, inside the top-left corner would hide the neighbour: below.
    assert spots[0] == (20, 100, 70, 14)
    assert spots[5] == (250, 36, 70, 14)  # above the box, shifted left into the frame


def test_a_label_that_cannot_fit_is_left_out_not_overlapped():
    spots = place_labels([(0, 0, 10, 10)] * 3, [(100, 50)] * 3, (100, 100))  # two fit at most
    placed = [r for r in spots if r is not None]
    assert spots[0] is not None and spots[2] is None and 1 <= len(placed) <= 2
    assert all(not intersects(a, b) for i, a in enumerate(placed) for b in placed[i + 1:])
    assert place_labels([(0, 0, 5, 5)], [(200, 10)], (100, 100)) == [None]  # wider than the frame


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-50, 600), st.integers(-50, 440), st.integers(5, 200), st.integers(5, 300)),
                min_size=0, max_size=25),
       st.lists(st.tuples(st.integers(20, 120), st.integers(10, 20)), min_size=25, max_size=25))
def test_placed_labels_never_overlap_and_stay_inside(anchors, sizes):
    avoid = [(4, 4, 150, 80)]
    spots = place_labels(anchors, sizes[:len(anchors)], (640, 480), avoid=avoid)
    placed = [s for s in spots if s is not None]
    for i, a in enumerate(placed):
        assert inside(a, 640, 480) and not intersects(a, avoid[0])
        assert all(not intersects(a, b) for b in placed[i + 1:])
    # With room to spare (few labels), every label is placed.
    if len(anchors) <= 3:
        assert len(placed) == len(anchors)


def result(image=None, *, index=7):
    image = np.full((240, 320, 3), 90, np.uint8) if image is None else image
    dets = Detections(np.array([[10.0, 20, 40, 100], [60, 20, 40, 100], [250, 100, 40, 100]]),
                      scores=np.ones(3), track_ids=np.array([1, 2, 3]),
                      roles=np.array(["leader", "member", "non-member"], dtype=object))
    return FrameResult(Frame(index, 0, image), MotionBox(5, 15, 120, 110), dets, [(200.0, 10.0, 30.0, 60.0)],
                       LeaderState((12.0, 22.0, 38.0, 96.0), 9.0, False, (2.0, 0.5), 2.1))


def test_legend_goes_to_the_emptiest_corner_and_lists_every_mark():
    canvas = Canvas(np.zeros((240, 320, 3), np.uint8))
    for layer in render.LAYERS:
        layer(canvas, result())
    names = [e.text for e in canvas.legend]
    assert {"leader", "member", "non-member", "potential member", "unassigned", "motion", "previous detection",
            "leader tracker", "leader heading"} == set(names)
    x, y, w, h = legend_rect(canvas, "frame 7")
    assert inside((x, y, w, h), 320, 240)
    assert y > 100 and x < 100  # the people stand in the top-left and right: bottom-left is free


def test_draw_labels_with_roles_and_a_layer_is_one_line():
    image = draw(result(), legend=False)
    assert image.shape == (240, 320, 3)
    # The leader's label is a filled blue rectangle (BGR 255, 0, 0) near its box.
    blue = np.all(image == (255, 0, 0), axis=2)
    assert blue[:20, 10:60].sum() > 100
    # No pixel coordinates are written: the old "(x,y)" text is gone, the ids are on the labels.
    calls = []

    def extra_layer(canvas, res):
        calls.append(res.frame.index)
        canvas.declare(render.LegendEntry("group", (255, 0, 255)))

    with_extra = draw(result(), layers=render.LAYERS + [extra_layer])
    assert calls == [7] and not np.array_equal(with_extra, draw(result()))


def make_run(tmp_path, n=4):
    folder = tmp_path / "seq" / "img1"
    folder.mkdir(parents=True)
    for k in range(1, n + 1):
        cv2.imwrite(str(folder / f"{k:06d}.png"), np.full((240, 320, 3), 20 * k, np.uint8))
    run = tmp_path / "run"
    run.mkdir()
    (run / "detections.csv").write_text(
        "frame,track_id,x,y,w,h,score,role,tag\n"
        "1,1,10,20,40,100,1,leader,permanent\n1,2,200,20,40,100,1,member,permanent\n"
        "2,1,12,20,40,100,1,leader,permanent\n"
        "3,1,14,20,40,100,1,leader,permanent\n3,2,204,20,40,100,1,member,permanent\n")
    (run / "motion.csv").write_text("frame,x,y,w,h\n1,,,,\n2,5,10,60,120\n3,,,,\n4,,,,\n")
    (run / "leader.csv").write_text("frame,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
                                    "1,,,,,,,,,\n2,12,20,40,100,9.0,0,2.0,0.0,2.0\n3,,,,,,,,,\n4,,,,,,,,,\n")
    (run / "params.json").write_text(json.dumps({"source": {"path": str(folder), "kind": "images"},
                                                 "frames_processed": n, "params": {"matching": {"max_missed": 12}}}))
    return run


def test_render_command_one_frame_and_a_strip(tmp_path):
    from groupleader.io.replay import frame_results

    run = make_run(tmp_path)
    got = frame_results(run, [2, 1])
    assert [r.frame.index for r in got] == [2, 1]
    assert got[0].history == [(200.0, 20.0, 40.0, 100.0)]  # member 2, seen on frame 1, missed on 2
    assert got[0].motion == MotionBox(5, 10, 60, 120) and got[1].motion is None
    assert got[0].leader.heading == (2.0, 0.0) and got[1].leader is None
    assert int(got[0].frame.image[0, 0, 0]) == 40  # the source's own frame 2
    res = CliRunner().invoke(cli, ["render", str(run), "--frame", "2", "--out", str(tmp_path / "f.png")])
    assert res.exit_code == 0, res.output
    assert cv2.imread(str(tmp_path / "f.png")).shape == (240, 320, 3)
    res = CliRunner().invoke(cli, ["render", str(run), "--frame", "1", "--frame", "3", "--out", str(tmp_path / "s.png")])
    assert res.exit_code == 0 and "(648x240)" in res.output
    assert cv2.imread(str(tmp_path / "s.png")).shape == (240, 648, 3)  # two frames, 8 px apart


@pytest.mark.parametrize("args, problem", [
    (["--frame", "9"], "frame 9 is not in this run"),
    (["--frame", "1", "--source", "nowhere"], "no such file"),
    (["--frame", "1", "--out", "x.unknownext"], "cannot write an image"),
])
def test_render_bad_input_is_one_line(tmp_path, args, problem):
    run = make_run(tmp_path)
    if "--out" not in args:
        args = args + ["--out", str(tmp_path / "f.png")]
    else:
        args = [str(tmp_path / a) if a.startswith("x.") else a for a in args]
    res = CliRunner().invoke(cli, ["render", str(run)] + args)
    assert res.exit_code == 2 and problem in res.stderr and "Traceback" not in res.output


def test_render_replays_groups_and_the_new_leader_rows(tmp_path):
    from groupleader.io.replay import frame_results

    run = make_run(tmp_path)
    (run / "groups.csv").write_text("frame,group_id,track_id,role\n1,4,1,leader\n1,4,2,member\n3,4,1,member\n")
    (run / "leader.csv").write_text("frame,source,track_id,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
                                    "1,detection,1,10,20,40,100,9.0,0,,,\n2,lost,1,,,,,,1,,,\n"
                                    "3,none,-1,,,,,,0,,,\n4,,,,,,,,,,,\n")
    one, two, three, four = frame_results(run, [1, 2, 3, 4])
    assert one.detections.group_ids.tolist() == [4, 4] and two.detections.group_ids.tolist() == [-1]
    # frame 3: track 1 leads in detections.csv but is a plain member of group 4 in groups.csv
    assert three.detections.group_ids.tolist() == [4, -1]
    assert three.detections.group_roles.tolist() == ["member", ""]
    assert one.leader.source == "detection" and one.leader.track_id == 1 and one.leader.box == (10, 20, 40, 100)
    assert two.leader.source == "lost" and two.leader.box is None and two.leader.lost
    assert three.leader.source == "none" and four.leader is None


def test_render_finds_a_relative_source_from_another_directory(tmp_path, monkeypatch):
    from groupleader.io.replay import frame_results
    from groupleader.io.sources import open_source

    run = make_run(tmp_path)
    monkeypatch.chdir(tmp_path / "seq")
    described = open_source("img1").describe()  # analysed from seq/: the path as given is relative
    assert described["path"] == "img1"
    meta = json.loads((run / "params.json").read_text())
    (run / "params.json").write_text(json.dumps({**meta, "source": described}))
    monkeypatch.chdir(tmp_path)  # rendered from elsewhere: "img1" does not exist here
    assert int(frame_results(run, [3])[0].frame.image[0, 0, 0]) == 60
    (run / "params.json").write_text(json.dumps({**meta, "source": {**described, "resolved": ""}}))
    with pytest.raises(Exception, match="not found"):
        frame_results(run, [3])
