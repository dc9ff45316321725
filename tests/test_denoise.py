"""Sensor noise before HOG (``hog.denoise``): Immerkaer's estimate, the gate and the blur it sets."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from groupleader.detect.noise import blur_for, denoise, noise_gain, noise_sigma, video_noise
from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector
from groupleader.synth.render import build_scene, render_frame

TARGET = HOGParams().denoise_target


@pytest.fixture(scope="module")
def scene():
    return build_scene("transitory", frames=40)


def with_noise(clean: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """``clean`` plus white Gaussian noise of ``sigma`` grey levels, the same on every channel (so
    the grey frame's noise is ``sigma``), rounded and clipped as a camera would."""
    noise = np.random.default_rng(seed).standard_normal(clean.shape[:2]) * sigma
    return np.clip(np.rint(clean.astype(float) + noise[..., None]), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("sigma", [3.0, 5.0, 8.0])
def test_estimate_of_known_noise_is_within_15_percent(scene, sigma):
    # A synthetic frame without its own sensor noise (hard figure edges: structure the estimator
    # must not read as much noise) with noise of known sigma added.
    clean = render_frame(scene, 10, sensor=False)[0]
    estimate = noise_sigma(with_noise(clean, sigma, seed=int(sigma)))
    assert abs(estimate - sigma) / sigma < 0.15
    assert noise_sigma(clean) < 1.0  # the structure alone reads as little


def test_estimate_of_pure_noise_on_a_flat_frame():
    # No structure at all: Immerkaer's constant makes the estimate the noise's std (2 % on 240k pixels).
    flat = np.full((400, 600, 3), 128, np.uint8)
    assert noise_sigma(flat) == 0.0
    assert noise_sigma(with_noise(flat, 6.0, seed=1)) == pytest.approx(6.0, rel=0.02)


def test_estimate_is_exactly_mirror_invariant(scene):
    noisy = with_noise(render_frame(scene, 20, sensor=False)[0], 4.0, seed=3)
    assert noise_sigma(np.ascontiguousarray(noisy[:, ::-1])) == noise_sigma(noisy)
    assert noise_sigma(np.ascontiguousarray(noisy[::-1])) == noise_sigma(noisy)


def test_clean_synthetic_footage_keeps_the_gate_closed(scene):
    # The project's synthetic renders carry a sensor noise of 2 grey levels per channel (1.34 on
    # the grey frame), like clean real footage: below the gate, so no blur and HOG unchanged.
    images = [render_frame(scene, k)[0] for k in range(1, 6)]
    people = PeopleDetector()
    estimate, blur = people.calibrate_noise(images)
    assert 1.0 < estimate < TARGET
    assert blur == 0.0 and people.denoise_sigma == 0.0
    plain = PeopleDetector().detect(images[2])
    found = people.detect(images[2])
    assert np.array_equal(found.xywh, plain.xywh) and np.array_equal(found.scores, plain.scores)


@pytest.mark.parametrize("transform", ["mirror", "resize-0.9", "resize-1.1"])
def test_decision_does_not_depend_on_mirror_or_resize(scene, transform):
    def apply(image):
        if transform == "mirror":
            return np.ascontiguousarray(image[:, ::-1])
        f = 0.9 if transform == "resize-0.9" else 1.1
        size = (int(round(image.shape[1] * f)), int(round(image.shape[0] * f)))
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR)

    clean = [render_frame(scene, k)[0] for k in range(1, 6)]
    # 8 grey levels: a noisy sensor (the project's noise copy of real footage measures about 3).
    noisy = [with_noise(render_frame(scene, k, sensor=False)[0], 8.0, seed=k) for k in range(1, 6)]
    assert blur_for(video_noise([apply(im) for im in clean]), TARGET) == 0.0
    assert blur_for(video_noise(clean), TARGET) == 0.0
    assert blur_for(video_noise([apply(im) for im in noisy]), TARGET) > 0.0
    assert blur_for(video_noise(noisy), TARGET) > 0.0
    if transform == "mirror":  # the same estimate, so the very same blur
        assert video_noise([apply(im) for im in noisy]) == video_noise(noisy)


def test_blur_brings_white_noise_down_to_the_target():
    # Known answer: noise of std 6 on a flat frame, blurred by the sigma chosen for it, is left
    # with std 2 (the gate's level); the gain is that of OpenCV's kernel as applied.
    flat = np.full((400, 600, 3), 128, np.uint8)
    noisy = with_noise(flat, 6.0, seed=2)
    sigma = blur_for(noise_sigma(noisy), 2.0)
    assert 0.7 < sigma < 1.0  # the continuous approximation 1 / (2 sqrt(pi) s) = 1/3 gives 0.85
    assert noise_gain(sigma) <= 2.0 / noise_sigma(noisy) < noise_gain(sigma - 0.002)
    assert float(denoise(noisy, sigma)[..., 0].astype(float).std()) == pytest.approx(2.0, rel=0.05)


@pytest.mark.parametrize("sigma", [0.3, 0.5, 0.85, 1.3])
def test_blur_commutes_with_a_mirror(sigma):
    # A mirrored video's HOG reads the mirror of the blurred frame, bit for bit (symmetric kernel,
    # symmetric border).
    image = np.random.default_rng(0).integers(0, 256, (97, 131, 3), dtype=np.uint8)
    assert np.array_equal(denoise(np.ascontiguousarray(image[:, ::-1]), sigma), denoise(image, sigma)[:, ::-1])


def test_blur_grows_from_zero_at_the_gate():
    assert blur_for(TARGET, TARGET) == 0.0 and blur_for(0.5, TARGET) == 0.0
    strengths = [blur_for(TARGET * f, TARGET) for f in (1.01, 1.2, 1.5, 2.0, 3.0)]
    assert strengths == sorted(strengths) and strengths[0] < 0.3
    assert noise_gain(0.0) == 1.0 and denoise(np.zeros((4, 4, 3), np.uint8), 0.0) is not None


def test_noisy_frames_open_the_gate_and_hog_reads_the_blurred_frame(scene):
    images = [with_noise(render_frame(scene, k, sensor=False)[0], 6.0, seed=k) for k in range(1, 6)]
    people = PeopleDetector()
    estimate, blur = people.calibrate_noise(images)
    assert estimate == pytest.approx(6.0, rel=0.15) and blur > 0
    expected = PeopleDetector().detect(denoise(images[0], blur))
    found = people.detect(images[0])
    assert np.array_equal(found.xywh, expected.xywh) and np.array_equal(found.scores, expected.scores)
    # region scans read the same blurred frame: a crop of the whole frame finds what detect finds
    h, w = images[0].shape[:2]
    cropped = people.detect_crops(images[0], [(0, 0, w, h)])
    assert np.array_equal(cropped.xywh, expected.xywh) and np.array_equal(cropped.scores, expected.scores)


def test_denoise_is_a_frozen_choice():
    with pytest.raises(ValueError, match="hog.denoise"):
        HOGParams(denoise="on")
    with pytest.raises(ValueError, match="hog.denoise_target"):
        HOGParams(denoise_target=0.0)


@pytest.mark.parametrize("mode", ["ours", "paper"])
def test_run_records_the_estimate_and_the_blur(scene, mode):
    from groupleader.core.types import Frame
    from groupleader.pipeline.params import AnalyzeParams
    from groupleader.pipeline.video import run

    frames = [Frame(k, k * 40_000_000, with_noise(render_frame(scene, k, sensor=False)[0], 6.0, seed=k))
              for k in range(1, 7)]
    params = AnalyzeParams().with_overrides({"roles.mode": mode, "pipeline.track_leader": False})
    resolved: dict = {}
    results = list(run(iter(frames), params, resolved=resolved))
    assert len(results) == len(frames)
    if mode == "paper":  # the paper's detector: nothing measured, nothing blurred
        assert "hog.noise" not in resolved and "hog.denoise_sigma" not in resolved
    else:
        assert resolved["hog.noise"] == pytest.approx(6.0, rel=0.15)
        assert resolved["hog.denoise_sigma"] == blur_for(resolved["hog.noise"], TARGET) > 0
    off: dict = {}
    list(run(iter(frames), params.with_overrides({"hog.denoise": "off"}), resolved=off))
    assert "hog.noise" not in off

