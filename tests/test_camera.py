"""A robot's moving camera: scenes filmed while panning / driving (synth --camera), the camera's
frame-to-frame motion estimated from the background, compensated differencing and heading."""

import cv2
import numpy as np
import pandas as pd
import pytest
from clitools import invoke

from groupleader.detect.camera import CameraEstimator, shift
from groupleader.detect.motion import MotionDetector, effective_compensate
from groupleader.detect.params import MotionParams
from groupleader.synth.camera import camera_path, frame_to_frame
from groupleader.synth.render import build_scene, render_frame
from groupleader.track.heading import HeadingEstimator
from groupleader.track.params import HeadingParams


def textured(shape=(240, 320), seed=0):
    """A blurred random texture: corners everywhere, like a painted wall."""
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (shape[0] // 8, shape[1] // 8)).astype(np.uint8)
    img = cv2.resize(img, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    return cv2.GaussianBlur(img, (0, 0), 1.0)


def similarity(s, tx, ty):
    return np.array([[s, 0.0, tx], [0.0, s, ty]])


# --- synth --camera -------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["pan", "walk"])
def test_camera_path_starts_at_the_still_camera_and_stays_in_range(kind):
    path = camera_path(kind, 300, np.random.default_rng(7), width=640, height=480)
    assert np.allclose(path[0], [1.0, 0.0, 0.0])
    steps = np.array([shift(frame_to_frame(path, k), (480, 640)) for k in range(2, 301)])
    assert steps.max() < 3.0  # a few px a frame at most: a robot, not a whip pan
    # it stops, too (the base's bob and drift go on): no turn (pan) or no zoom (walk) for a while
    if kind == "pan":
        still = np.array([abs(frame_to_frame(path, k) @ [320, 240, 1] - [320, 240])[0] for k in range(2, 301)])
    else:
        still = np.abs(np.diff(path[:, 0]))
    assert (still < 1e-9).sum() >= 8
    if kind == "pan":
        assert np.ptp(path[:, 1]) > 40 and path[:, 0].max() <= 1.021
    else:
        assert path[:, 0].min() < 0.95 and path[:, 0].max() > 1.02  # people shrink and grow


def test_still_camera_scene_is_todays_scene():
    a, b = build_scene("transitory", seed=5, frames=3), build_scene("transitory", seed=5, frames=3, camera="still")
    ia, ra, _ = render_frame(a, 2)
    ib, rb, _ = render_frame(b, 2)
    assert np.array_equal(ia, ib) and ra == rb


@pytest.mark.parametrize("kind,k", [("pan", 40), ("walk", 60), ("walk", 120)])
def test_moving_camera_boxes_are_the_still_boxes_through_the_camera(kind, k):
    still = build_scene("stationary-soft", seed=3, frames=k)
    moving = build_scene("stationary-soft", seed=3, frames=k, camera=kind)
    _, rows_still, _ = render_frame(still, k, sensor=False)
    image, rows, owner = render_frame(moving, k, sensor=False)
    s, tx, ty = moving.path[k - 1]
    assert abs(s - 1) + abs(tx) > 0.5  # the camera has moved by frame k
    by_id = {r["id"]: r for r in rows}
    for r in rows_still:
        m = by_id[r["id"]]
        x0, y0 = s * r["x"] + tx, s * r["y"] + ty
        assert abs(m["x"] - x0) <= 1.0 and abs(m["y"] - y0) <= 1.0
        assert abs(m["w"] - s * r["w"]) <= 1.5 and abs(m["h"] - s * r["h"]) <= 1.5
        # the box is tight around the person's pixels in the camera's image
        ys, xs = np.nonzero(owner == r["id"])
        assert xs.min() >= m["x"] and xs.max() <= m["x"] + m["w"] - 1
        assert ys.min() >= m["y"] and ys.max() <= m["y"] + m["h"] - 1


def test_synth_camera_writes_the_true_camera_path(tmp_path):
    out = tmp_path / "pan"
    result, _ = invoke("synth", "stationary-soft", "--camera", "pan", "--frames", "40", "--seed", "2", "--out", str(out))
    assert result.exit_code == 0, result.output
    cam = pd.read_csv(out / "camera.csv")
    assert list(cam.columns) == ["frame", "s", "tx", "ty"] and len(cam) == 40
    assert np.allclose(cam.iloc[:, 1:].to_numpy(), build_scene("stationary-soft", seed=2, frames=40,
                                                                camera="pan").path, atol=1e-4)
    still = tmp_path / "still"
    assert invoke("synth", "stationary-soft", "--frames", "3", "--out", str(still))[0].exit_code == 0
    assert not (still / "camera.csv").exists()


# --- the camera's motion -------------------------------------------------------------------

@pytest.mark.parametrize("truth", [similarity(1.0, 1.3, -0.4), similarity(1.004, -2.2, 0.7), similarity(0.997, 0.0, 1.5)])
def test_estimate_recovers_a_known_similarity(truth):
    a = textured()
    b = cv2.warpAffine(a, truth, (a.shape[1], a.shape[0]), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    step = CameraEstimator().estimate(a, b)
    assert step is not None
    corners = np.array([[0, 0, 1], [319, 0, 1], [0, 239, 1], [319, 239, 1]], float)
    err = np.hypot(*(corners @ step.affine.T - corners @ truth.T).T)
    assert err.max() < 0.1


def test_people_walking_in_step_do_not_outvote_the_wall():
    # a third of the frame moves 3 px right on its own; the camera is still
    a = textured()
    b = a.copy()
    b[60:200, 103:213] = a[60:200, 100:210]
    step = CameraEstimator().estimate(a, b)
    assert step is not None and shift(step.affine, a.shape) < 0.1


def test_a_bare_wall_gives_no_estimate():
    a = np.full((240, 320), 128, np.uint8)
    assert CameraEstimator().estimate(a, a.copy()) is None


# --- compensated differencing --------------------------------------------------------------

def panning(n=8, speed=1.5, square=True):
    """Frames of a textured wall panning ``speed`` px/frame with a bright square walking 4 px/frame
    the other way (scene coordinates), and the square's box on each frame."""
    wall = textured((240, 400), seed=1)
    frames, boxes = [], []
    for k in range(n):
        img = cv2.warpAffine(wall, similarity(1.0, -40 - speed * k, 0.0), (320, 240), flags=cv2.INTER_LINEAR)
        x = 200 - 4 * k - int(round(speed * k))
        if square:
            img[100:140, x:x + 30] = 250
        frames.append(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        boxes.append((x, 100, 30, 40))
    return frames, boxes


def boxes_of(detector, frames):
    return [detector.update(f) for f in frames]


def test_compensation_finds_the_walker_on_a_panning_wall():
    frames, truth = panning()
    off = boxes_of(MotionDetector(params=MotionParams(compensate="off")), frames)
    on = boxes_of(MotionDetector(params=MotionParams(compensate="auto")), frames)
    # uncompensated, the whole wall changes: no box, or one far larger than the walker
    assert all(b is None or b.w * b.h > 4 * 30 * 40 for b in off[3:])
    for k, b in enumerate(on[3:], start=3):
        x, y, w, h = truth[k - 1]  # update(frame k) gives the box of frame k-1
        assert b is not None
        assert x - 6 <= b.x and b.x + b.w <= x + w + 6 and y - 2 <= b.y and b.y + b.h <= y + h + 2


def test_still_camera_with_auto_is_the_uncompensated_result():
    frames, _ = panning(n=10, speed=0.0)
    rng = np.random.default_rng(3)
    frames = [np.clip(f.astype(int) + rng.normal(0, 2, f.shape).round().astype(int), 0, 255).astype(np.uint8)
              for f in frames]
    a, b = MotionDetector(params=MotionParams(compensate="off")), MotionDetector(params=MotionParams())
    for f in frames:
        assert a.update(f) == b.update(f)
        assert (a.last_mask is None and b.last_mask is None) or np.array_equal(a.last_mask, b.last_mask)
        assert not b.last_moved


def test_paper_keeps_still_camera_differencing_unless_asked():
    assert effective_compensate(MotionParams(), "paper") == "off"
    assert effective_compensate(MotionParams(compensate="on"), "paper") == "on"
    assert effective_compensate(MotionParams(), "ours") == "auto"
    with pytest.raises(ValueError):
        MotionParams(compensate="sometimes")


# --- heading -------------------------------------------------------------------------------

def test_heading_has_the_cameras_flow_taken_out():
    a = textured()
    camera = similarity(1.0, 2.0, -1.0)
    b = cv2.warpAffine(a, camera, (320, 240), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    est = HeadingEstimator(params=HeadingParams())
    box = (120, 60, 60, 120)
    raw = est.frame_flow(a, b, box)
    assert np.allclose(raw, [2.0, -1.0], atol=0.3)  # the scene stands still; only the camera moved
    assert np.allclose(est.frame_flow(a, b, box, camera), [0.0, 0.0], atol=0.3)


# --- robot logs ----------------------------------------------------------------------------

def test_inspect_names_the_robots_odometry_and_tf_topics(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "robot.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        for topic, schema in (("/odom", "nav_msgs/msg/Odometry"), ("/tf", "tf2_msgs/msg/TFMessage"),
                              ("/scan", "sensor_msgs/msg/LaserScan")):
            sid = w.register_schema(schema, "ros2msg", b"# not decoded by inspect")
            cid = w.register_channel(topic, "cdr", sid)
            for k in range(3):
                w.add_message(cid, log_time=k * 10**8, data=b"\x00\x01\x00\x00", publish_time=k * 10**8)
        w.finish()
    result, lines = invoke("inspect", path)
    assert result.exit_code == 0, result.output
    assert "  /odom  nav_msgs/msg/Odometry  cdr  3  [odometry]" in lines
    assert "  /tf  tf2_msgs/msg/TFMessage  cdr  3  [tf]" in lines
    assert "  /scan  sensor_msgs/msg/LaserScan  cdr  3" in lines
    assert any(line.startswith("  robot motion: /odom, /tf") for line in lines)


def test_boxes_go_to_the_first_frames_coordinates_and_back():
    from groupleader.core.types import Detections, MotionBox
    from groupleader.pipeline.video import _mapped, _mapped_box

    dets = Detections(xywh=np.array([[100.0, 50.0, 40.0, 120.0], [300.0, 80.0, 30.0, 90.0]]))
    m = np.array([[1.05, 0.0, -12.0], [0.0, 1.05, 3.0], [0.0, 0.0, 1.0]])  # a zoom and a turn
    there = _mapped(dets, m)
    assert np.allclose(there.xywh[0], [1.05 * 100 - 12, 1.05 * 50 + 3, 1.05 * 40, 1.05 * 120])
    assert np.allclose(_mapped(there, np.linalg.inv(m)).xywh, dets.xywh)
    assert _mapped_box(MotionBox(100, 50, 40, 120), m) == MotionBox(93, 56, 42, 126)
    assert _mapped_box(None, m) is None


# --- person boxes, latching, the cheap still test -------------------------------------------

def group_on_panning_wall():
    """Grey frames (240x320) of a textured wall and a "group" in front of it (another texture,
    180x250 px: more corners than the wall around it), and the group's box on each frame. As in
    the cameraman scene filmed from a turning robot: everyone stands, the camera starts to turn
    (1.5 px/frame) with the group standing, then the group walks (3 px/frame against the wall)."""
    rng = np.random.default_rng(4)
    wall = np.full((240, 520), 110, np.uint8)  # a bare wall with a few small paintings
    for px, py in zip(rng.integers(10, 500, 40), np.r_[rng.integers(2, 16, 20), rng.integers(212, 226, 20)]):
        wall[py:py + 12, px:px + 12] = 30 if px % 2 else 200
    wall = cv2.GaussianBlur(wall, (0, 0), 1.0)
    crowd = textured((180, 250), seed=2)
    frames, boxes = [], []
    cam, walk = 0.0, 0.0
    for k in range(16):
        cam += 1.5 if k >= 3 else 0.0
        walk += 3.0 if k >= 7 else 0.0
        img = cv2.warpAffine(wall, similarity(1.0, -40 - cam, 0.0), (320, 240), flags=cv2.INTER_LINEAR)
        x = int(round(20 - cam + walk + 40))
        img[30:210, x:x + 250] = crowd
        frames.append(img)
        boxes.append((x, 30, 250, 180))
    return frames, boxes


def test_person_boxes_keep_a_walking_group_out_of_the_fit():
    frames, boxes = group_on_panning_wall()
    errors = {}
    for with_boxes in (True, False):
        est = CameraEstimator(params=MotionParams(camera_people_margin=0.0))
        est.estimate(frames[0], frames[1])  # no boxes yet: the first corners are mostly the group's
        errors[with_boxes] = []
        for k in range(2, len(frames)):
            people = np.array([boxes[k - 1]], float) if with_boxes else None
            step = est.estimate(frames[k - 1], frames[k], people=people)
            truth = similarity(1.0, -1.5 if k >= 3 else 0.0, 0.0)
            errors[with_boxes].append(np.inf if step is None else step_error(step.affine, truth))
            if with_boxes and k == 6:  # the wall was short of corners: the group's made room (searches wait 4 frames)
                x, y, w, h = boxes[k]
                pts = est._points.reshape(-1, 2) / 0.5
                on = (pts[:, 0] >= x) & (pts[:, 0] <= x + w) & (pts[:, 1] >= y) & (pts[:, 1] <= y + h)
                assert on.sum() <= 2 and len(pts) >= 20  # was 140 of 150 (a corner at its edge may stay)
    assert max(errors[True]) < 0.75
    # without the boxes the fit follows the group once it walks (3 px against the wall)
    assert max(errors[False][5:]) > 2.0


def step_error(a, b, w=320, h=240):
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], float)
    return float(np.max(np.hypot(*(corners @ a.T - corners @ b.T).T)))


def test_auto_keeps_compensating_once_the_camera_moved():
    # the camera pans for 5 frames, then stands: every later frame's estimate is used too
    moving, _ = panning(n=6, speed=1.5, square=False)
    still = [moving[-1].copy() for _ in range(4)]
    det = MotionDetector(params=MotionParams(compensate="auto"))
    used = []
    for f in moving + still:
        det.update(f)
        used.append(det.last_moved)
    assert used[1] and all(used[1:])
    assert shift(det.last_step.affine, (240, 320)) < 0.1


@pytest.mark.parametrize("dx, still", [(0.0, True), (0.6, False), (3.0, False)])
def test_the_cheap_still_test_tells_a_still_camera(dx, still):
    rng = np.random.default_rng(5)
    a = textured()
    noisy = np.clip(a.astype(int) + rng.normal(0, 2, a.shape).round().astype(int), 0, 255).astype(np.uint8)
    est = CameraEstimator()
    assert not est.looks_still(a, noisy)  # no corners yet: it cannot tell
    est.estimate(a, noisy)
    b = cv2.warpAffine(noisy, similarity(1.0, dx, 0.0), (320, 240), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    assert est.looks_still(noisy, b) is still


def test_a_still_camera_skips_the_full_estimate(monkeypatch):
    frames, _ = panning(n=10, speed=0.0)
    calls = []
    estimate = CameraEstimator.estimate
    monkeypatch.setattr(CameraEstimator, "estimate", lambda self, *a, **k: calls.append(1) or estimate(self, *a, **k))
    det = MotionDetector(params=MotionParams(compensate="auto"))
    for f in frames:
        det.update(f)
    assert len(calls) == 1  # the second frame's, which finds the corners; the still test after it
