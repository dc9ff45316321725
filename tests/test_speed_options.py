"""Speed options of the pipeline (issue 8): they must not change what they promise not to change.

Synthetic inputs: a short synthetic museum scene (HOG at scale 1.2 on frames capped at 480 px
wide, so the test stays fast), random smooth textures moved by a known shift or scale, and
counting iterators for the decode thread.
"""

from __future__ import annotations

import json
import threading
import time

import cv2
import numpy as np
import pytest

from groupleader.core.types import LEADER, Detections, Frame
from groupleader.detect.motion import MotionDetector, box_motion
from groupleader.detect.params import PipelineParams
from groupleader.detect.people import PeopleDetector
from groupleader.detect.propagate import BoxPropagator, PointChain, SegmentInterpolator, shift_and_scale
from groupleader.detect.strategy import is_keyframe
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.schedule import prefetch
from groupleader.pipeline.video import analyze, make_role_logic, run
from groupleader.roles.common import ActivenessFilter
from groupleader.track.matching import Matcher

FAST = {"hog.scale": 1.2, "hog.max_width": 480, "roles.state": "transitory"}


@pytest.fixture(scope="module")
def scene():
    from groupleader.synth.render import iter_scenario_frames

    return [Frame(k, (k - 1) * 40_000_000, image) for k, image, _ in iter_scenario_frames("transitory", frames=16)]


def reference_run(frames, params):
    """The pipeline before the speed options, written out plainly: HOG on every frame, one thread."""
    motion, people = MotionDetector(params=params.motion), PeopleDetector(params=params.hog)
    matcher, activeness = Matcher(params=params.matching), ActivenessFilter(params=params.roles)
    roles = make_role_logic(params.roles)
    from groupleader.track.leader import LeaderTracker

    leader = LeaderTracker(dsst=params.dsst, heading=params.heading, check=params.leader)
    out, waiting, boxes, masks = [], {}, {}, {}

    def finish(released):
        for index, dets in released:
            frame = waiting.pop(index)
            activeness.observe(dets, index)
            is_leader = dets.roles == LEADER
            state = leader.update(frame, tuple(map(float, dets.xywh[is_leader][0])) if is_leader.any() else None,
                                  track_id=int(dets.track_ids[is_leader][0]) if is_leader.any() else None,
                                  detections=dets, mask=masks.pop(index))
            out.append((index, boxes.pop(index), dets, state))

    def categorise(frame, dets, box, mask):
        boxes[frame.index] = box
        masks[frame.index] = mask
        dets.motion = box_motion(mask, dets.xywh)
        matched = matcher.update(dets, frame.index)
        matched = matched[activeness.keep(matched)]
        waiting[frame.index] = frame
        finish(roles.update(frame.index, matched, box))

    previous = None
    for frame in frames:
        box = motion.update(frame.image)
        dets = people.detect(frame.image)
        if previous is not None:
            categorise(*previous, box, motion.last_mask)
        previous = (frame, dets)
    categorise(*previous, None, None)
    finish(roles.flush())
    return out


def summarise(results):
    """Comparable rows: (frame, motion box, boxes, ids, roles, tags, leader state) per frame."""
    rows = []
    for r in results:
        if hasattr(r, "frame"):
            index, box, dets, state = r.frame.index, r.motion, r.detections, r.leader
        else:
            index, box, dets, state = r
        rows.append((index, box, np.round(dets.xywh, 6).tolist(), dets.track_ids.tolist(), dets.roles.tolist(),
                     dets.tags.tolist(), state))
    return rows


def params_with(**pipeline):
    return AnalyzeParams().with_overrides({**FAST, **{f"pipeline.{k}": v for k, v in pipeline.items()}})


def test_every_frame_is_the_old_path_with_or_without_threads(scene):
    expected = summarise(reference_run(scene, params_with()))
    assert sum(len(row[2]) for row in expected) > 0  # HOG found people: the comparison means something
    assert summarise(run(iter(scene), params_with(detect_every=1))) == expected
    assert summarise(run(iter(scene), params_with(detect_every=1, hog_threads=2, decode_ahead=3))) == expected


def test_threads_do_not_change_propagated_results(scene):
    plain = summarise(run(iter(scene), params_with(detect_every=3)))
    threaded = summarise(run(iter(scene), params_with(detect_every=3, hog_threads=2, decode_ahead=2)))
    assert [row[0] for row in plain] == list(range(1, 17))  # one result per frame, in order
    assert threaded == plain


def test_hog_runs_on_every_kth_frame_only(scene, monkeypatch):
    seen = []
    original = PeopleDetector.detect

    def spy(self, image):
        seen.append(next(f.index for f in scene if f.image is image))
        return original(self, image)

    monkeypatch.setattr(PeopleDetector, "detect", spy)
    list(run(iter(scene[:10]), params_with(detect_every=3, hog_threads=2)))
    assert sorted(seen) == [1, 4, 7, 10]
    assert [is_keyframe(p, 4) for p in range(6)] == [True, False, False, False, True, False]


def test_hold_repeats_the_last_detections(scene):
    params = params_with(detect_every=4, propagate="hold").with_overrides({"roles.activeness_window": 0})
    results = list(run(iter(scene[:8]), params))
    hog = PeopleDetector(params=params.hog)
    first, fifth = hog.detect(scene[0].image).xywh, hog.detect(scene[4].image).xywh

    def boxes(k):
        return sorted(map(tuple, results[k - 1].detections.xywh.round(6)))

    assert boxes(1) == boxes(2) == boxes(4) == sorted(map(tuple, first.round(6)))
    assert boxes(5) == boxes(8) == sorted(map(tuple, fifth.round(6)))
    none = list(run(iter(scene[:4]), params_with(detect_every=4, propagate="none")))
    assert [len(r.detections) for r in none[1:]] == [0, 0, 0]


def texture(seed=0, size=(240, 320)):
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, size).astype(np.float32)
    return cv2.normalize(cv2.GaussianBlur(noise, (0, 0), 2.0), None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def test_lk_moves_a_box_by_a_known_shift():
    big = texture(1, (300, 400))
    previous = big[30:270, 40:360]
    current = big[30 + 2:270 + 2, 40 - 3:360 - 3]  # content moves right 3 px and up 2 px
    dets = Detections(np.array([[100.0, 60.0, 60.0, 120.0], [200.0, 40.0, 40.0, 80.0]]), np.array([1.5, 0.7]))
    moved = BoxPropagator().update(previous, current, dets)
    np.testing.assert_allclose(moved.xywh, dets.xywh + [3, -2, 0, 0], atol=1.0)
    np.testing.assert_array_equal(moved.scores, [1.5, 0.7])


def test_lk_scales_a_box_about_its_centre():
    previous = texture(2)
    box = np.array([130.0, 60.0, 60.0, 120.0])
    cx, cy = box[0] + 30, box[1] + 60
    matrix = cv2.getRotationMatrix2D((cx, cy), 0.0, 1.04)  # zoom 4 % about the box centre
    current = cv2.warpAffine(previous, matrix, previous.shape[::-1], flags=cv2.INTER_LINEAR)
    moved = BoxPropagator().update(previous, current, Detections(box[None]))
    x, y, w, h = moved.xywh[0]
    assert w == pytest.approx(60 * 1.04, abs=1.0) and h == pytest.approx(120 * 1.04, abs=1.0)
    assert x + w / 2 == pytest.approx(cx, abs=1.0) and y + h / 2 == pytest.approx(cy, abs=1.0)


def test_lk_keeps_boxes_it_cannot_follow():
    flat = np.full((120, 160), 90, np.uint8)  # no corners at all
    dets = Detections(np.array([[10.0, 10.0, 30.0, 60.0]]))
    np.testing.assert_array_equal(BoxPropagator().update(flat, flat, dets).xywh, dets.xywh)
    assert len(BoxPropagator().update(flat, flat, Detections.empty())) == 0


def _sliding(n, step=(2, 1)):
    """n grey frames of one texture moving ``step`` px per frame (frame t shifted by t * step)."""
    big = texture(3, (320, 440))
    return [big[40 - t * step[1]:280 - t * step[1], 60 - t * step[0]:380 - t * step[0]] for t in range(n)]


def test_point_chain_follows_corners_found_once():
    frames = _sliding(9, step=(2, 1))
    dets = Detections(np.array([[100.0, 60.0, 40.0, 100.0], [220.0, 90.0, 30.0, 60.0]]), np.array([1.0, 2.0]))
    chain = PointChain(frames[0], dets, propagator=BoxPropagator())
    for t in range(1, 9):
        moved = chain.step(frames[t - 1], frames[t])
        # The shift is measured from frame 0's corners, so it does not drift: t * (2, 1) px.
        np.testing.assert_allclose(moved.xywh, dets.xywh + [2 * t, t, 0, 0], atol=0.5)
        np.testing.assert_array_equal(moved.scores, dets.scores)
    # On a flat frame nothing can be followed: the box keeps its last shift.
    flat = np.full_like(frames[0], 90)
    stuck = chain.step(frames[8], flat).xywh
    np.testing.assert_allclose(chain.step(flat, flat).xywh, stuck)
    assert len(PointChain(flat, Detections.empty(), propagator=BoxPropagator()).step(flat, flat)) == 0


def test_interpolate_blends_boxes_found_at_both_ends():
    frames = _sliding(7)
    interp = SegmentInterpolator(params=PipelineParams(detect_every=6, propagate="interpolate"))
    start = Detections(np.array([[100.0, 60.0, 40.0, 100.0]]), np.array([2.0]))
    # The next detection (frame 6) is off the texture's motion by (+3, -2) px and 10 % taller:
    # HOG's own error, which the blend spreads linearly instead of LK's drift.
    end = Detections(np.array([[100.0 + 12 + 3, 60.0 + 6 - 2, 40.0, 110.0]]), np.array([3.0]))
    assert interp.close("f0", frames[0], start) == [("f0", start)]
    for t in range(1, 6):
        assert interp.add(f"f{t}", frames[t]) == []  # held until frame 6's detections
    done = interp.close("f6", frames[6], end)
    assert [name for name, _ in done] == ["f1", "f2", "f3", "f4", "f5", "f6"]
    for t, (_, dets) in enumerate(done[:-1], start=1):
        w = t / 6
        np.testing.assert_allclose(dets.xywh, (1 - w) * start.xywh + w * end.xywh)
        np.testing.assert_allclose(dets.scores, [(1 - w) * 2.0 + w * 3.0])
    assert done[-1][1] is end


def test_interpolate_carries_unpaired_boxes_from_their_own_end():
    frames = _sliding(7)
    params = PipelineParams(detect_every=6, propagate="interpolate", interp_confident=1.0)
    interp = SegmentInterpolator(params=params)
    # Frame 0: a strong box (margin 1.5) and a weak one (0.5), both on the moving texture; frame 6
    # finds neither, but a weak box (0.4) and a strong one (2.5) elsewhere.
    start = Detections(np.array([[60.0, 40.0, 40.0, 100.0], [200.0, 40.0, 40.0, 100.0]]), np.array([1.5, 0.5]))
    end = Detections(np.array([[140.0, 120.0, 30.0, 80.0], [240.0, 130.0, 30.0, 80.0]]), np.array([0.4, 2.5]))
    interp.close(0, frames[0], start)
    for t in range(1, 6):
        interp.add(t, frames[t])
    done = dict(interp.close(6, frames[6], end))
    for t in range(1, 6):
        boxes = done[t].xywh
        # Strong ones over the whole interval; weak ones only on their half (2t < 6 for frame
        # 0's, 2t >= 6 for frame 6's).
        expected = {(0, 0)} | ({(0, 1)} if 2 * t < 6 else set()) | ({(1, 0)} if 2 * t >= 6 else set()) | {(1, 1)}
        assert len(boxes) == len(expected)
        # Frame 0's strong box moves with the texture: (+2, +1) px a frame.
        np.testing.assert_allclose(boxes[0], start.xywh[0] + [2 * t, t, 0, 0], atol=1.0)
        # Frame 6's strong box, carried backward, sits where the texture was: (6 - t) frames back.
        np.testing.assert_allclose(boxes[-1], end.xywh[1] - [2 * (6 - t), 6 - t, 0, 0], atol=1.0)
    # At the end of a video, held frames keep their forward boxes; before any keyframe, none.
    tail = SegmentInterpolator(params=params)
    assert len(tail.add("early", frames[0])[0][1]) == 0
    tail.close(0, frames[0], start)
    tail.add(1, frames[1])
    (name, dets), = tail.flush()
    assert name == 1 and len(dets) == 2 and tail.flush() == []


def test_interpolate_in_the_pipeline_keeps_hog_frames_and_order(scene):
    plain = summarise(run(iter(scene[:13]), params_with(detect_every=6, propagate="interpolate")))
    assert [row[0] for row in plain] == list(range(1, 14))
    hog = PeopleDetector(params=params_with().hog)
    for k in (1, 7, 13):  # keyframes carry HOG's own boxes
        assert sorted(map(tuple, np.round(hog.detect(scene[k - 1].image).xywh, 6).tolist())) == sorted(
            map(tuple, plain[k - 1][2]))
    threaded = summarise(run(iter(scene[:13]), params_with(detect_every=6, propagate="interpolate",
                                                           hog_threads=2, decode_ahead=2)))
    assert threaded == plain


def test_shift_and_scale_by_hand():
    old = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    new = 2 * old + 5  # displacements (5, 5), (15, 5), (5, 15): medians 5, 5; every distance doubles
    assert shift_and_scale(old, new) == pytest.approx((5.0, 5.0, 2.0))
    assert shift_and_scale(old[:1], new[:1]) == pytest.approx((5.0, 5.0, 1.0))


def test_prefetch_keeps_order_and_raises_in_place():
    assert list(prefetch(iter(range(50)), ahead=3)) == list(range(50))

    def failing():
        yield from (1, 2, 3)
        raise ValueError("frame 4 does not decode")

    got = []
    with pytest.raises(ValueError, match="frame 4"):
        for item in prefetch(failing(), ahead=2):
            got.append(item)
    assert got == [1, 2, 3]


def test_prefetch_is_bounded_and_stops_when_closed():
    produced, closed = [], threading.Event()

    def source():
        try:
            for k in range(1000):
                produced.append(k)
                yield k
        finally:
            closed.set()

    stream = prefetch(source(), ahead=2)
    assert next(stream) == 0
    time.sleep(0.3)
    # One handed out, two queued, one waiting to be put: never the whole source.
    assert len(produced) <= 4
    stream.close()
    assert closed.wait(2.0)


def test_speed_options_are_validated():
    for bad in ({"pipeline.detect_every": 0}, {"pipeline.propagate": "magic"},
                {"pipeline.detect_regions": "roi"}, {"pipeline.hog_threads": -1}):
        with pytest.raises(ValueError):
            AnalyzeParams().with_overrides(bad)
    assert PipelineParams().detect_every >= 1


@pytest.mark.parametrize("propagate", ["lk", "interpolate"])
def test_failure_midway_with_threads_keeps_partial_results(tmp_path, scene, propagate):
    folder = tmp_path / "img"
    folder.mkdir()
    for frame in scene[:8]:
        cv2.imwrite(str(folder / f"frame_{frame.index:04d}.png"), frame.image)
    (folder / "frame_0005.png").write_bytes(b"garbage")
    # With interpolate and k = 4, frames 2-4 wait for keyframe 5, which never comes: they must
    # still be written, with the boxes carried forward from frame 1.
    k = 2 if propagate == "lk" else 4
    params = params_with(detect_every=k, propagate=propagate, hog_threads=2, decode_ahead=2)
    with pytest.raises(Exception, match="frame_0005.png"):
        analyze(folder, out_dir=tmp_path / "run", params=params, progress=False)
    meta = json.loads((tmp_path / "run" / "params.json").read_text())
    assert meta["partial"] is True and meta["params"]["pipeline"]["detect_every"] == k
    rows = (tmp_path / "run" / "motion.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 3, 4]
    if propagate == "interpolate":
        lines = (tmp_path / "run" / "detections.csv").read_text().splitlines()[1:]
        per_frame = [sum(1 for r in lines if int(r.split(",")[0]) == f) for f in (1, 2, 3, 4)]
        assert per_frame[0] > 0 and per_frame[1:] == [per_frame[0]] * 3  # frame 1's people, carried
