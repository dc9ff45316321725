"""Region-limited detection (``pipeline.detect_regions = people``): which crops a keyframe gets,
on scenes where the answer is known, and that the pipeline's tables do not depend on threads."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import write_transitory_clip

from groupleader.core.types import Detections, Frame, FrameResult
from groupleader.detect.params import PipelineParams
from groupleader.detect.strategy_regions import KeyResult, RegionPlanner, Scan, merge_crops
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.video import analyze

W, H = 640, 480
WINDOW = (64 / 1.5, 128 / 1.5)  # HOG's window at the default resize, in image pixels
SECOND = 1_000_000_000


class _Real:  # PeopleDetector.scan_cost's inputs at the defaults
    def __init__(self):
        from groupleader.detect.people import PeopleDetector

        d = PeopleDetector()
        self.params, self.min_level, self._hog, self._window = d.params, d.min_level, d._hog, d._window
        self._factor = d._factor
        self.level_of = d.level_of


REAL = _Real()


class FakePeople:
    """A detector whose window is HOG's at upscale 1.5 and which records what it is asked to scan."""

    def __init__(self, boxes=()):
        self.boxes = np.array(boxes, float).reshape(-1, 4)
        self.calls: list = []

    def window_px(self, width):
        return WINDOW

    def scan_cost(self, width, height, frame_width, levels=None):
        from groupleader.detect.people import PeopleDetector

        return PeopleDetector.scan_cost(REAL, width, height, frame_width, levels)

    def level_of(self, box_height, frame_width):
        from groupleader.detect.people import PeopleDetector

        return PeopleDetector.level_of(REAL, box_height, frame_width)

    def person_crop(self, box, margin, spread, size):
        from groupleader.detect.people import PeopleDetector

        return PeopleDetector.person_crop(REAL, box, margin, spread, size)

    def detect(self, image):
        self.calls.append("full")
        return Detections(self.boxes.copy(), np.ones(len(self.boxes)))

    def detect_crops(self, image, crops, levels=None):
        self.calls.append(tuple(crops))
        inside = [b for b in self.boxes if any(contains(c, b) for c in crops)]
        return Detections(np.array(inside, float).reshape(-1, 4), np.ones(len(inside)))


def contains(crop, box) -> bool:
    x0, y0, x1, y1 = crop[:4]
    x, y, w, h = box
    return x0 <= x and y0 <= y and x + w <= x1 and y + h <= y1


def frame(t_seconds: float, index: int = 1) -> Frame:
    return Frame(index, int(round(t_seconds * SECOND)), np.zeros((H, W, 3), np.uint8))


def previous(boxes, since_full=0) -> KeyResult:
    """A keyframe at frame 1 that found ``boxes``."""
    xywh = np.array(boxes, float).reshape(-1, 4)
    return KeyResult(Detections(xywh, np.ones(len(xywh))), Scan(True, ((0, 0, W, H),), W * H), since_full,
                     ((1, xywh),))


def window_around(box):
    """The detection window HOG needs to find ``box`` (the person is the window's middle part)."""
    x, y, w, h = box
    return (x + w / 2 - WINDOW[0] / 2, y + h / 2 - WINDOW[1] / 2, WINDOW[0], WINDOW[1])


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.4])  # heights a second: slow, walking, brisk
@pytest.mark.parametrize("direction", [(1, 0), (-1, 0), (0, 1), (0.7, -0.7)])
def test_predicted_region_contains_a_box_moving_at_known_speed(speed, direction):
    box = (300.0, 180.0, 40.0, 100.0)
    dt = 6 / 25  # the next keyframe with detect_every 6 at 25 frames/s
    moved = (box[0] + direction[0] * speed * dt * box[3], box[1] + direction[1] * speed * dt * box[3], 40.0, 100.0)
    planner = RegionPlanner(FakePeople(), PipelineParams())
    scan = planner.plan(frame(dt, 7), None, previous([box]))
    assert not scan.full
    x, y, w, h = window_around(moved)
    assert any(contains(c, (x, y, w, h)) for c in scan.crops)
    # and HOG's work is far less than the whole frame's: the point of regions
    assert scan.cost < 0.25 * planner.whole(frame(dt)).cost


def test_region_grows_with_the_frames_between_keyframes_not_the_declared_rate():
    box = (300.0, 180.0, 40.0, 100.0)
    planner = RegionPlanner(FakePeople(), PipelineParams())
    near = planner.plan(frame(0.1, 4), None, previous([box]))
    far = planner.plan(frame(0.5, 14), None, previous([box]))
    middle = [c for c in near.crops if contains(c, box)][0], [c for c in far.crops if contains(c, box)][0]
    width = [c[2] - c[0] for c in middle]
    # 0.06 heights a frame over 10 frames more: 60 px more on each side
    assert width[1] - width[0] == pytest.approx(2 * 0.06 * 10 * 100, abs=2)
    # the same frames at another declared rate: the same crops
    assert planner.plan(frame(0.9, 14), None, previous([box])) == far


def test_newcomer_at_the_border_is_inside_the_border_band():
    planner = RegionPlanner(FakePeople(), PipelineParams())
    scan = planner.plan(frame(0.24, 7), None, previous([(300.0, 180.0, 40.0, 100.0)]))
    # a small person just inside each border: the window HOG needs lies inside a band
    for box in [(1.0, 200.0, 28.0, 68.0), (W - 30.0, 150.0, 28.0, 68.0), (300.0, 1.0, 28.0, 68.0),
                (100.0, H - 75.0, 28.0, 68.0)]:
        x, y, w, h = window_around(box)
        # the window as far in as the frame allows
        window = (min(max(0.0, x), W - WINDOW[0]), min(max(0.0, y), H - WINDOW[1]), WINDOW[0], WINDOW[1])
        assert any(contains(c, window) for c in scan.crops), box
    # the middle of the frame, far from anyone, is not scanned
    assert not any(contains(c, (520.0, 250.0, 1.0, 1.0)) for c in scan.crops)


def test_a_newcomer_the_regions_miss_is_found_by_the_next_full_scan():
    known, newcomer = (100.0, 180.0, 40.0, 100.0), (480.0, 200.0, 40.0, 100.0)  # the newcomer stands still
    people = FakePeople([known])
    planner = RegionPlanner(people, PipelineParams(region_full_every=3, region_levels=2))
    result, found = None, []
    for k in range(6):
        if k == 1:  # appears in the middle of the frame, after the first full scan, making no motion
            people.boxes = np.array([known, newcomer])
        result = planner.run(frame(0.24 * k, 1 + 6 * k), None, result)
        found.append(any(np.allclose(b, newcomer) for b in result.detections.xywh))
    assert [c == "full" for c in people.calls] == [True, False, False, True, False, False]
    # missed by the regions of keyframes 1 and 2, found by the full scan of 3 and kept by the regions after
    assert found == [False, False, False, True, True, True]


def test_moving_pixels_outside_the_regions_get_a_crop_of_their_own():
    mask = np.zeros((H, W), np.uint8)
    mask[250:330, 500:530] = 255  # someone the last keyframes did not find, walking
    scan = RegionPlanner(FakePeople(), PipelineParams(region_levels=2)).plan(frame(0.24, 7), mask,
                                                                             previous([(100.0, 100, 40, 100)]))
    assert not scan.full
    assert any(contains(c, (500, 250, 30, 80)) for c in scan.crops)
    # and a speck of noise gets none
    speck = np.zeros((H, W), np.uint8)
    speck[300:303, 400:403] = 255
    quiet = RegionPlanner(FakePeople(), PipelineParams()).plan(frame(0.24, 7), speck, previous([(100.0, 100, 40, 100)]))
    assert not any(contains(c, (400, 300, 3, 3)) for c in quiet.crops)


def test_crowded_regions_become_a_full_scan():
    boxes = [(x, 150.0, 40.0, 100.0) for x in range(40, 600, 70)]  # a row of people across the frame
    planner = RegionPlanner(FakePeople(), PipelineParams(region_levels=2))
    scan = planner.plan(frame(0.24, 7), None, previous(boxes))
    share = scan.cost / planner.whole(frame(0.24, 7)).cost
    assert not scan.full and 0.2 < share < 0.5  # their crops' levels: a third of a full scan's work
    tight = RegionPlanner(FakePeople(), PipelineParams(region_levels=2, region_max_share=share * 0.99))
    assert tight.plan(frame(0.24, 7), None, previous(boxes)).full


def test_first_keyframe_and_every_nth_are_full():
    planner = RegionPlanner(FakePeople(), PipelineParams(region_full_every=4))
    assert planner.plan(frame(0), None, None).full
    assert planner.plan(frame(1), None, previous([], since_full=3)).full
    assert not planner.plan(frame(1), None, previous([], since_full=2)).full


def test_merge_crops_merges_only_when_it_saves_work():
    def area(c):  # a cost that is the pixels times the levels
        return (c[2] - c[0]) * (c[3] - c[1]) * (c[5] - c[4])

    assert merge_crops([(0, 0, 10, 10, 0, 1), (5, 0, 15, 10, 0, 1)], area) == [(0, 0, 15, 10, 0, 1)]
    assert merge_crops([(0, 0, 10, 10, 0, 1), (100, 100, 110, 110, 0, 1)], area) == [(0, 0, 10, 10, 0, 1),
                                                                                    (100, 100, 110, 110, 0, 1)]
    # overlapping but on levels apart: scanning the union on both ranges costs more
    assert len(merge_crops([(0, 0, 10, 10, 0, 1), (5, 0, 15, 10, 5, 6)], area)) == 2
    # order does not matter
    crops = [(0, 0, 10, 10, 0, 2), (8, 8, 20, 20, 0, 2), (100, 0, 120, 30, 1, 3), (19, 19, 30, 30, 0, 2)]
    assert merge_crops(crops, area) == merge_crops(crops[::-1], area)


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    return write_transitory_clip(tmp_path_factory.mktemp("clip"), 24)


FAST_REGIONS = {"pipeline.detect_every": 4, "pipeline.propagate": "interpolate", "pipeline.detect_regions": "people",
                "pipeline.region_full_every": 3, "roles.mode": "ours", "pipeline.track_leader": False}


def test_region_tables_do_not_depend_on_threads_and_are_counted(tmp_path, clip):
    outs = []
    for threads in (0, 2):
        params = AnalyzeParams().with_overrides({**FAST_REGIONS, "pipeline.hog_threads": threads})
        outs.append(analyze(clip, out_dir=tmp_path / f"run{threads}", params=params, progress=False))
    for name in ("detections", "motion", "frames", "groups", "regions"):
        assert (outs[0] / f"{name}.csv").read_bytes() == (outs[1] / f"{name}.csv").read_bytes(), name
    meta = json.loads((outs[0] / "params.json").read_text())
    scans = meta["resolved"]["detection_scans"]
    assert scans["full_scans"] + scans["region_scans"] == 6  # 24 frames, a keyframe every 4th
    assert scans["full_scans"] == 2  # keyframes 1 and 4 of 6
    rows = (outs[0] / "regions.csv").read_text().splitlines()
    assert rows[0] == "frame,full,x,y,w,h"
    assert {r.split(",")[0] for r in rows[1:] if r.split(",")[1] == "1"} == {"1", "13"}
    assert 0 < scans["pixels_share"] < 1 and 0 < scans["work_share"] < 1


def test_regions_find_the_people_full_scans_find(tmp_path, clip):
    """On the synthetic clip every person HOG finds on a keyframe scanned whole is also found
    when the keyframe is scanned in regions (the regions do not lose anyone who was there)."""
    from groupleader.core.boxes import iou_matrix

    def keyframe_boxes(regions):
        params = AnalyzeParams().with_overrides({**FAST_REGIONS, "pipeline.detect_regions": regions,
                                                 "pipeline.region_full_every": 100, "pipeline.hog_threads": 0})
        out = analyze(clip, out_dir=tmp_path / regions, params=params, progress=False)
        rows = [r.split(",") for r in (out / "detections.csv").read_text().splitlines()[1:]]
        return {f: np.array([list(map(float, r[2:6])) for r in rows if int(r[0]) == f]).reshape(-1, 4)
                for f in (5, 9, 13, 17, 21)}

    full, regions = keyframe_boxes("frame"), keyframe_boxes("people")
    total = sum(len(b) for b in full.values())
    assert total >= 5
    kept = sum(int((iou_matrix(full[f], regions[f]).max(axis=1) > 0.5).sum()) for f in full if len(full[f]) and
               len(regions[f]))
    assert kept >= total - 1


def test_paper_mode_scans_whole_frames(tmp_path, clip):
    params = AnalyzeParams().with_overrides({**FAST_REGIONS, "roles.mode": "paper"})
    out = analyze(clip, out_dir=tmp_path / "paper", params=params, progress=False)
    assert not (out / "regions.csv").exists()
    assert "detection_scans" not in json.loads((out / "params.json").read_text())["resolved"]


def test_render_draws_the_regions_of_the_last_keyframe(tmp_path, clip):
    from groupleader.io.replay import frame_results
    from groupleader.render.annotate import REGION_COLOUR, draw, regions_layer

    params = AnalyzeParams().with_overrides({**FAST_REGIONS, "pipeline.hog_threads": 0})
    out = analyze(clip, out_dir=tmp_path / "run", params=params, progress=False)
    rows = [r.split(",") for r in (out / "regions.csv").read_text().splitlines()[1:]]
    region_frame = next(int(r[0]) for r in rows if r[1] == "0")
    first = [tuple(map(int, r[2:])) for r in rows if int(r[0]) == region_frame]
    result = frame_results(out, [region_frame + 1])[0]  # a frame after the keyframe shows its regions
    assert result.regions == tuple((x, y, x + w, y + h) for x, y, w, h in first)
    image = draw(result, layers=[regions_layer], legend=False)
    x, y, w, h = first[0]
    assert tuple(image[y, x + w // 2]) == REGION_COLOUR
    # a full scan keyframe draws none
    blank = FrameResult(result.frame, None, Detections.empty(), regions=())
    assert np.array_equal(draw(blank, layers=[regions_layer], legend=False), result.frame.image)
