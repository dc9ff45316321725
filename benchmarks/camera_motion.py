"""Cost and accuracy of the camera-motion estimate (``motion.compensate``), beside norfair's
``camera_motion.MotionEstimator`` when it is installed.

    python benchmarks/camera_motion.py [--scenario stationary-soft] [--seed 101] [--frames 150] [--repeat 3]

Cost: the motion stage (``MotionDetector.update``, given each frame's person boxes as the pipeline
gives them) per 640x480 frame, ``compensate`` = on / auto against off in the same process, on the panning scene and on the same scene from a still camera;
a ratio against ``off`` and the milliseconds it adds. Accuracy: the largest corner displacement
error (px) of each frame-to-frame estimate against the renderer's true camera motion, for ours
and for norfair (a translation model and a homography model, its defaults otherwise, fed with
the ground-truth person boxes as the mask it asks for, which favours it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from groupleader.detect.camera import CameraEstimator
from groupleader.detect.motion import MotionDetector
from groupleader.detect.params import MotionParams
from groupleader.synth.camera import frame_to_frame
from groupleader.synth.render import build_scene, render_frame


def frames_of(scenario: str, seed: int, n: int, camera: str):
    scene = build_scene(scenario, seed=seed, frames=n, camera=camera)
    out = [render_frame(scene, k) for k in range(1, n + 1)]
    return scene, [f for f, _, _ in out], [rows for _, rows, _ in out]


def people_of(gt_rows, lag: int = 3) -> list[np.ndarray | None]:
    """Each frame's person boxes as the pipeline hands them to the motion stage: a few frames
    old (the ground-truth boxes ``lag`` frames back, standing in for the latest detections)."""
    out = []
    for k in range(len(gt_rows)):
        rows = gt_rows[max(0, k - lag)]
        out.append(np.array([[r["x"], r["y"], r["w"], r["h"]] for r in rows], float) if rows else None)
    return out


def time_motion(frames, compensate: str, repeat: int, scale: float, people=None) -> float:
    """Best-of-``repeat`` CPU seconds per frame of MotionDetector.update over ``frames``
    (``people``: each frame's person boxes, as :func:`people_of`).

    CPU time of this process on one OpenCV thread, not wall time: on a shared, loaded machine
    the wall time of a millisecond call is mostly waiting for a core."""
    best = np.inf
    people = people or [None] * len(frames)
    for _ in range(repeat):
        det = MotionDetector(params=MotionParams(compensate=compensate, camera_scale=scale))
        t0 = time.process_time()
        for f, p in zip(frames, people):
            det.update(f, p)
        best = min(best, (time.process_time() - t0) / len(frames))
    return best


CORNERS = np.array([[0, 0, 1], [639, 0, 1], [0, 479, 1], [639, 479, 1]], float)


def corner_error(a: np.ndarray, b: np.ndarray) -> float:
    a3 = np.vstack([a, [0, 0, 1]]) if a.shape == (2, 3) else a
    b3 = np.vstack([b, [0, 0, 1]]) if b.shape == (2, 3) else b
    pa, pb = CORNERS @ a3.T, CORNERS @ b3.T
    pa, pb = pa[:, :2] / pa[:, 2:], pb[:, :2] / pb[:, 2:]
    return float(np.max(np.hypot(*(pa - pb).T)))


def ours_errors(scene, frames, scale: float, people=None) -> list[float]:
    import cv2

    est = CameraEstimator(params=MotionParams(camera_scale=scale))
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    errs = []
    for k in range(2, len(frames) + 1):
        step = est.estimate(grays[k - 2], grays[k - 1], people=None if people is None else people[k - 1])
        if step is not None:
            errs.append(corner_error(step.affine, frame_to_frame(scene.path, k)))
    return errs


def norfair_errors(scene, frames, gt_rows, model: str) -> tuple[list[float], float] | None:
    """norfair's MotionEstimator: it tracks corners from a reference frame (kept while 90 % of
    them still fit) and returns the transform between frame 1's and this frame's coordinates;
    frame-to-frame = its change between two frames."""
    try:
        from norfair.camera_motion import (
            HomographyTransformationGetter,
            MotionEstimator,
            TranslationTransformationGetter,
        )
    except Exception as exc:  # not installed, or its numpy pin
        print(f"norfair: not available ({exc.__class__.__name__}: {exc})")
        return None
    getter = TranslationTransformationGetter() if model == "translation" else HomographyTransformationGetter()
    est = MotionEstimator(transformations_getter=getter)
    mats, seconds = [], 0.0
    for f, rows in zip(frames, gt_rows):
        mask = np.ones(f.shape[:2], np.uint8)
        for r in rows:
            mask[r["y"]:r["y"] + r["h"], r["x"]:r["x"] + r["w"]] = 0
        t0 = time.process_time()
        tr = est.update(f, mask)
        seconds += time.process_time() - t0
        mats.append(_norfair_matrix(tr))
    errs = []
    for k in range(2, len(frames) + 1):
        a, b = mats[k - 2], mats[k - 1]
        if a is None or b is None:
            continue
        # M_k takes the first frame's ("absolute") points to frame k's: frame k-1 -> k = M_k M_{k-1}^-1
        step = b @ np.linalg.inv(a)
        errs.append(corner_error(step, frame_to_frame(scene.path, k)))
    return errs, seconds / len(frames)


def _norfair_matrix(tr) -> np.ndarray | None:
    if tr is None:
        return None
    if hasattr(tr, "homography_matrix"):
        return np.asarray(tr.homography_matrix, float)
    m = np.eye(3)
    m[:2, 2] = np.asarray(tr.movement_vector, float)  # abs_to_rel(p) = p + movement_vector
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="stationary-soft")
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scale", type=float, default=MotionParams().camera_scale, help="motion.camera_scale")
    args = ap.parse_args()
    import cv2

    cv2.setNumThreads(1)
    print(f"OpenCV {cv2.__version__}, 1 thread, CPU time; {args.scenario} seed {args.seed}, "
          f"{args.frames} frames 640x480, camera_scale {args.scale}")
    for camera in ("pan", "walk", "still"):
        scene, frames, rows = frames_of(args.scenario, args.seed, args.frames, camera)
        people = people_of(rows)
        off = time_motion(frames, "off", args.repeat, args.scale, people)
        line = [f"{camera:5s} off {off * 1e3:6.2f} ms/frame"]
        for mode in ("auto", "on"):
            t = time_motion(frames, mode, args.repeat, args.scale, people)
            line.append(f"{mode} {t * 1e3:6.2f} ms ({t / off:4.2f}x, +{(t - off) * 1e3:5.2f} ms)")
        print("; ".join(line))
        if camera == "still":
            continue
        errs = ours_errors(scene, frames, args.scale, people)
        print(f"  ours: {len(errs)}/{len(frames) - 1} frames estimated, corner error mean {np.mean(errs):.3f} px, "
              f"p95 {np.percentile(errs, 95):.3f}, max {np.max(errs):.3f}")
        for model in ("translation", "homography"):
            got = norfair_errors(scene, frames, rows, model)
            if got is None:
                break
            nerrs, sec = got
            print(f"  norfair {model}: {len(nerrs)} frames, corner error mean {np.mean(nerrs):.3f} px, "
                  f"p95 {np.percentile(nerrs, 95):.3f}, max {np.max(nerrs):.3f}; {sec * 1e3:.2f} ms/frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
