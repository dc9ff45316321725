"""DSST tracker (paper 5.1, Danelljan 2014) on synthetic scenes with known motion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from groupleader.track.dsst import DSSTTracker, cell_features, psr
from groupleader.track.params import DSSTParams

BACKGROUND = 100  # flat grey: only the target carries texture


def _texture(seed: int = 0, size=(40, 24)) -> np.ndarray:
    """(h, w, 3) smooth random texture: the target at scale 1."""
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur((rng.random((*size, 3)) * 255).astype(np.uint8), (0, 0), 2.0)


def _scene(tex, cx, cy, scale=1.0, size=(240, 320)) -> np.ndarray:
    """(H, W, 3) flat frame with the texture scaled by ``scale`` about its centre, placed at
    (cx, cy) sub-pixel exactly (an affine warp, so no size rounding)."""
    h0, w0 = tex.shape[:2]
    m = np.float32([[scale, 0, cx - scale * w0 / 2], [0, scale, cy - scale * h0 / 2]])
    m[:, 2] += 0.5 * scale - 0.5  # pixel centres: texture pixel u covers [u, u + 1)
    warped = cv2.warpAffine(tex, m, (size[1], size[0]), flags=cv2.INTER_LINEAR)
    inside = cv2.warpAffine(np.full((h0, w0), 255, np.uint8), m, (size[1], size[0]), flags=cv2.INTER_NEAREST)
    img = np.full((*size, 3), BACKGROUND, np.uint8)
    img[inside > 0] = warped[inside > 0]
    return img


def _box(tex, cx, cy, scale=1.0):
    h0, w0 = tex.shape[:2]
    return (cx - scale * w0 / 2, cy - scale * h0 / 2, scale * w0, scale * h0)


def _centre(box):
    return np.array([box[0] + box[2] / 2, box[1] + box[3] / 2])


def test_translation_recovered_within_one_pixel():
    tex = _texture()
    tracker = DSSTTracker()
    tracker.init(_scene(tex, 150, 120), _box(tex, 150, 120))
    for k in range(1, 6):  # 3 px right, 2 px up per frame
        truth = np.array([150 + 3 * k, 120 - 2 * k])
        box, _ = tracker.update(_scene(tex, *truth))
        assert np.abs(_centre(box) - truth).max() < 1.0, (k, box)
        # The scale filter sees a pure translation as at most a 3% size change (half a step either way).
        assert box[2] == pytest.approx(24, rel=0.03) and box[3] == pytest.approx(40, rel=0.03)


@pytest.mark.parametrize("scale", [1.06, 1 / 1.06])
def test_scale_step_recovered_within_two_percent(scale):
    tex = _texture(2, size=(50, 30))
    tracker = DSSTTracker()
    tracker.init(_scene(tex, 160, 120), _box(tex, 160, 120))
    for _ in range(3):  # one 6% jump, then held
        box, _ = tracker.update(_scene(tex, 160, 120, scale))
    assert box[2] / 30 == pytest.approx(scale, rel=0.02)
    assert box[3] / 50 == pytest.approx(scale, rel=0.02)


def test_target_leaving_gives_low_psr():
    tex = _texture(3)
    params = DSSTParams()
    tracker = DSSTTracker(params=params)
    tracker.init(_scene(tex, 150, 120), _box(tex, 150, 120))
    tracked = [tracker.update(_scene(tex, 150 + 2 * k, 120))[1] for k in range(1, 4)]
    assert min(tracked) > 5.0
    _, gone = tracker.update(np.full((240, 320, 3), BACKGROUND, np.uint8))
    # Below 5; whether below psr_threshold (3) or not, LeaderTracker's checks catch a target
    # that left (no person box, no motion in the box: tests/test_leader.py).
    assert gone < 5.0


def test_deterministic_and_border_safe():
    tex = _texture(4)
    frames = [_scene(tex, 8 + 3 * k, 30) for k in range(4)]
    runs = []
    for _ in range(2):
        tracker = DSSTTracker()
        tracker.init(frames[0], _box(tex, 8, 30))  # partly outside the image
        runs.append([tracker.update(f) for f in frames[1:]])
    assert runs[0] == runs[1]
    assert abs(_centre(runs[0][-1][0])[0] - 17) < 2.0


def test_update_before_init_and_bad_box():
    with pytest.raises(RuntimeError):
        DSSTTracker().update(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ValueError):
        DSSTTracker().init(np.zeros((10, 10, 3), np.uint8), (1, 1, 0, 5))


def test_cell_features_orientation_bins():
    # A vertical step edge has a horizontal gradient (0 deg: bin 0 of 9); a horizontal step edge
    # a vertical one (90 deg = 4.5 bins of 20 deg: shared equally by bins 4 and 5).
    vertical = np.zeros((1, 16, 16), np.float32)
    vertical[:, :, 8:] = 1.0
    f = cell_features(vertical, cell_size=4, n_orientations=9)
    assert f.shape == (1, 10, 4, 4)
    hist = f[0, :9].sum(axis=(1, 2))
    assert hist.argmax() == 0 and hist[1:].max() == 0
    horizontal = vertical.transpose(0, 2, 1).copy()
    hist = cell_features(horizontal, cell_size=4, n_orientations=9)[0, :9].sum(axis=(1, 2))
    assert hist[4] == pytest.approx(hist[5], rel=1e-5) and hist[4] > 0
    assert hist[[0, 1, 2, 3, 6, 7, 8]].max() == pytest.approx(0, abs=1e-6)
    # Grey channel: cell mean minus 1/2 (interior cells are all-0 or all-1).
    assert f[0, 9, 0, 0] == pytest.approx(-0.5) and f[0, 9, 0, 3] == pytest.approx(0.5)


def test_psr_known_value():
    # Outside the 3x3 window around the peak: 13 zeros, 13 ones, 13 twos (mean 1, std sqrt(2/3)).
    resp = np.zeros((6, 8))
    outside = np.ones((6, 8), bool)
    outside[1:4, 2:5] = False
    resp[outside] = np.repeat([0.0, 1.0, 2.0], 13)
    resp[2, 3] = 1.0 + 10.0 * np.sqrt(2.0 / 3.0)
    assert psr(resp, (2, 3), exclude=1) == pytest.approx(10.0)


def test_cell_features_extra_channels_are_cell_means():
    # A flat patch (no gradients) with one extra channel: 0.3 left of x = 8, -0.2 right of it.
    # Cell 0 (pixels 0-5 reach it) is all 0.3. Cell 1 (centre 5.5) weighs pixels 2..9 by
    # 1/8, 3/8, 5/8, 7/8, 7/8, 5/8, 3/8, 1/8 (sum 4): (0.3 * 28/8 - 0.2 * 4/8) / 4 = 19/80;
    # cell 2 (centre 9.5, pixels 6..13) mirrors it: (0.3 * 4/8 - 0.2 * 28/8) / 4 = -11/80.
    flat = np.full((1, 16, 16), 0.5, np.float32)
    extra = np.where(np.arange(16) < 8, 0.3, -0.2).astype(np.float32)[None, None, None, :].repeat(16, axis=2)
    f = cell_features(flat, cell_size=4, n_orientations=9, extra=extra)
    assert f.shape == (1, 11, 4, 4)
    assert np.abs(f[0, :10]).max() == pytest.approx(0, abs=1e-6)  # no gradient, grey 0.5 - 0.5
    np.testing.assert_allclose(f[0, 10, 2], [0.3, 19 / 80, -11 / 80, -0.2], atol=1e-6)


def test_chip_area_bounded_not_side():
    # A 20 x 100 box padded to 40 x 200 (8000 px) is shrunk by sqrt(2048 / 8000) = 0.506 to
    # 20.2 x 101.2 px: 5 x 25 cells of 4 px. A side limit of 64 would leave it 3 cells wide.
    tracker = DSSTTracker()
    tracker.init(np.full((240, 320, 3), 100, np.uint8), (100, 50, 20, 100))
    assert tracker._window.shape == (25, 5)


def _isoluminant_texture(seed=5, size=(40, 24), luma=128.0) -> np.ndarray:
    """(h, w, 3) texture whose BGR-to-grey luma is ``luma`` everywhere: only its colour varies."""
    rng = np.random.default_rng(seed)
    rb = cv2.GaussianBlur(rng.random((*size, 2)).astype(np.float32), (0, 0), 2.0)
    rb = (rb - rb.mean()) / rb.std() * 30.0 + luma
    r, b = rb[..., 0], rb[..., 1]
    g = (luma - 0.299 * r - 0.114 * b) / 0.587  # ITU-R 601 luma, as cv2.COLOR_BGR2GRAY
    return np.clip(np.round(np.dstack([b, g, r])), 0, 255).astype(np.uint8)


def test_colour_channels_track_a_target_grey_cannot_see():
    tex = _isoluminant_texture()
    assert cv2.cvtColor(tex, cv2.COLOR_BGR2GRAY).std() == 0  # invisible in grey ...
    frames = []
    for k in range(6):  # ... on a background of the same luma, 3 px right and 2 px up per frame
        img = np.full((240, 320, 3), 128, np.uint8)
        img[100 - 2 * k : 140 - 2 * k, 138 + 3 * k : 162 + 3 * k] = tex
        frames.append(img)
    errors = {}
    for weight in (0.0, DSSTParams().color_weight):
        tracker = DSSTTracker(params=DSSTParams(color_weight=weight))
        tracker.init(frames[0], (138, 100, 24, 40))
        errors[weight] = [np.abs(_centre(tracker.update(f)[0]) - (150 + 3 * k, 120 - 2 * k)).max()
                          for k, f in enumerate(frames[1:], start=1)]
    assert max(errors[DSSTParams().color_weight]) < 1.0
    assert max(errors[0.0]) > 3.0


def test_likeness_leaves_the_padding_out():
    """``likeness`` scores the box's own cells: 1 on the first frame, high on the target moved a
    little, and, once the target has gone and the box is left on the static background it stood
    in front of, lower than ``similarity`` (which still sees the learned background around it)."""
    rng = np.random.default_rng(5)
    background = cv2.GaussianBlur((rng.random((240, 320, 3)) * 255).astype(np.uint8), (0, 0), 3.0)
    person = cv2.GaussianBlur((np.random.default_rng(3).random((56, 26, 3)) * 255).astype(np.uint8), (0, 0), 2.0)
    first = background.copy()
    first[92:148, 152:178] = person
    tracker = DSSTTracker()
    tracker.init(first, (150, 90, 30, 60))
    assert tracker.likeness(first, (150, 90, 30, 60)) == pytest.approx(1.0)
    moved = background.copy()
    moved[92:148, 155:181] = person
    assert tracker.likeness(moved, (153, 90, 30, 60)) > 0.6
    box, _ = tracker.update(background)  # the person has gone; the box stays on the background
    assert tracker.likeness(background, box) < tracker.similarity(background, box) - 0.03


@pytest.mark.parametrize("rate", [1.005, 1 / 1.005])
def test_slow_scale_ramp_followed_without_lag(rate):
    """A person-shaped (150 x 50) texture growing or shrinking by 0.5 % a frame, a quarter of a
    scale step, for 30 frames: a filter that under-reacted to sub-step changes would fall behind
    by up to 15 %; ours stays within 2 % of the true height on every frame."""
    tex = _texture(2, size=(150, 50))
    tracker = DSSTTracker()
    tracker.init(_scene(tex, 200, 200, size=(400, 400)), _box(tex, 200, 200))
    errors = []
    for t in range(1, 31):
        box, _ = tracker.update(_scene(tex, 200, 200, rate**t, size=(400, 400)))
        errors.append(np.log(box[3] / (150 * rate**t)))
    assert np.abs(errors).max() < 0.02, np.round(errors, 3)


def test_stride_does_not_inflate_the_box():
    """A figure walking 5 px a frame at a constant 140 px height, legs scissoring (the stride
    widens and narrows its silhouette twice a gait cycle): the isotropic scale filter must not
    read the wider silhouette as a larger person (the tight box's width swings 43-59 px here). Its
    box height stays within 2 % of the first (dlib's correlation_tracker: 2.3 %)."""
    from groupleader.synth.figure import FigureStyle, Pose, draw_labels, paste, patch_box

    rng = np.random.default_rng(0)
    background = cv2.GaussianBlur((rng.random((300, 400, 3)) * 255).astype(np.uint8), (0, 0), 4.0)
    style = FigureStyle(height=140, build=1.0, skin=(120, 150, 200), hair=(30, 30, 40), shirt=(40, 90, 160),
                        trousers=(60, 50, 45), shoes=(20, 20, 20))

    def frame(t):
        x = 100 + 5.0 * t
        labels, x0, y0 = draw_labels(style, Pose(x=x, y=230, phase=2 * np.pi * 5.0 * t / 70.0, swing=1.0))
        img = background.copy()
        paste(img, np.zeros(img.shape[:2], int), labels, x0, y0, style.palette(), 1)
        return img, patch_box(labels, x0, y0, width=400, height=300)

    first, box0 = frame(0)
    tracker = DSSTTracker()
    tracker.init(first, box0)
    heights = [tracker.update(frame(t)[0])[0][3] for t in range(1, 30)]
    assert np.abs(np.log(np.array(heights) / box0[3])).max() < 0.02, np.round(heights, 1)
