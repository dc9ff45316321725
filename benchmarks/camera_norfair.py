"""Role accuracy with norfair's camera-motion estimate in place of ours (benchmark only).

    python benchmarks/camera_norfair.py --seeds 110 111 112 [--model homography] [--work /tmp/camera_scenes]

norfair's ``camera_motion.MotionEstimator`` (Tryolabs; corners sampled outside a mask, Lucas-Kanade
flow from a reference frame, a RANSAC homography or the mode of the flow as a translation) is put
where :class:`groupleader.detect.camera.CameraEstimator` sits: it gets the same frames and the
same person boxes (as its mask) that the pipeline gives ours, and ``motion.compensate = auto``
decides and latches as for ours (norfair has no still test of its own, so it estimates every
frame). Its frame-to-frame transform M_k M_{k-1}^-1 is reduced to the affine part the pipeline
uses. Everything after the estimate (compensated differencing, first-frame boxes, the leader's
heading) is ours, so the rows compare the estimates by the roles they give. The scenes and the
measures are those of ``benchmarks/camera_scenes.py`` (same --work: the scenes are shared).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from camera_scenes import SCENARIOS, _run, one

from groupleader.detect.camera import CameraEstimator, CameraStep


class NorfairEstimator(CameraEstimator):
    """norfair's MotionEstimator behind ours' interface (``estimate``; ``looks_still`` never
    says still; no shrinking: norfair works on the full frame)."""

    model = "homography"

    def reset(self) -> None:
        super().reset()
        from norfair.camera_motion import (
            HomographyTransformationGetter,
            MotionEstimator,
            TranslationTransformationGetter,
        )
        getter = TranslationTransformationGetter() if self.model == "translation" else HomographyTransformationGetter()
        self._nf = MotionEstimator(transformations_getter=getter)
        self._nf_last: np.ndarray | None = None
        self._nf_fed = False

    def shrink(self, gray: np.ndarray) -> np.ndarray:
        return gray

    def looks_still(self, earlier, later, people=None) -> bool:
        return False

    def _feed(self, gray: np.ndarray, people) -> np.ndarray | None:
        mask = np.ones(gray.shape[:2], np.uint8)
        for x, y, w, h in (np.asarray(people, float) if people is not None else np.zeros((0, 4))):
            mask[max(0, int(y)):max(0, int(y + h)), max(0, int(x)):max(0, int(x + w))] = 0
        import cv2

        tr = self._nf.update(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), mask)
        if tr is None:
            return None
        if hasattr(tr, "homography_matrix"):
            return np.asarray(tr.homography_matrix, float)
        m = np.eye(3)
        m[:2, 2] = np.asarray(tr.movement_vector, float)
        return m

    def estimate(self, earlier, later, *, small_earlier=None, small_later=None, exclude=None, people=None):
        if not self._nf_fed:  # norfair keeps its own reference: it needs the earlier frame once
            self._nf_last = self._feed(earlier, people)
            self._nf_fed = True
        m = self._feed(later, people)
        last, self._nf_last = self._nf_last, m
        if m is None or last is None:
            return None
        step = m @ np.linalg.inv(last)
        step = step / step[2, 2]
        return CameraStep(step[:2].copy(), inliers=self.params.camera_min_inliers, tracked=self.params.camera_min_inliers)

    def moved(self, step, shape) -> bool:
        from groupleader.detect.camera import shift

        return step is not None and shift(step.affine, shape) >= self.params.camera_min_shift


def analyze_with_norfair(video: str, out: str, model: str) -> None:
    import groupleader.detect.motion as motion
    from groupleader.pipeline.params import FAST, AnalyzeParams
    from groupleader.pipeline.video import analyze

    NorfairEstimator.model = model
    motion.CameraEstimator = NorfairEstimator
    params = AnalyzeParams().with_overrides({**FAST, "roles.mode": "ours"})
    analyze(video, out_dir=Path(out), params=params, progress=False)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[110, 111, 112])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--model", choices=("homography", "translation"), default="homography")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--work", type=Path, default=Path("/tmp/camera_scenes"))
    ap.add_argument("--out", type=Path, help="CSV of every run's figures")
    ap.add_argument("--one", nargs=2, metavar=("VIDEO", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        analyze_with_norfair(*args.one, args.model)
        return 0
    label = f"norfair-{args.model}"
    jobs = []
    for scenario in args.scenarios:
        for seed in args.seeds:
            for camera in ("pan", "walk"):
                d = args.work / "scenes" / f"{scenario}-{seed}-{camera}"
                if not (d / "gt.csv").is_file():
                    _run(["groupleader", "synth", scenario, "--seed", str(seed), "--camera", camera, "--out", str(d)])
                jobs.append((scenario, seed, camera))

    def job(j):
        scenario, seed, camera = j
        run = args.work / "runs" / f"{scenario}-{seed}-{camera}-ours-{label}-fast"
        if not (run / "params.json").is_file():
            subprocess.run(["nice", sys.executable, __file__, "--model", args.model, "--one",
                            str(args.work / "scenes" / f"{scenario}-{seed}-{camera}" / "video.mp4"), str(run)],
                           check=True, capture_output=True, text=True)
        return one(args.work, scenario, seed, camera, "ours", label, True)

    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(job, jobs))
    df = pd.DataFrame(rows)
    if args.out:
        df.to_csv(args.out, index=False)
    pd.set_option("display.width", 200)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print()
    print(df.groupby(["camera"])[["accuracy", "motion_iou", "heading_err", "cam_err_mean"]].mean().to_string(
        float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
