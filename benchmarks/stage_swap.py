"""Which stage loses the roles on a perturbed copy? Swap one stage's input back to the original's.

For a copy of ``benchmarks/robustness.py`` whose frames correspond one to one with the
original's (noise, gamma, JPEG, mp4v), `ours` is run on the copy with one stage fed the
original's pixels or detections, and scored with the project's evaluation:

- ``none``: the copy as it is (reproduces the suite's cell);
- ``motion``: the motion stage (three-frame differencing, per-box motion shares) sees the
  original's frames, everything else the copy's;
- ``hog``: the people detector returns the original frame's HOG boxes and scores (from the
  suite's HOG cache), everything else (motion, the tracker's appearance) sees the copy;
- ``both``: motion and HOG from the original;
- ``tracker``: the person tracker's appearance (its torso colour histograms) reads the original's
  frame, everything else the copy's; ``hog+tracker``: HOG and the tracker from the original;
- ``hog:F`` / ``none:F``: as ``hog`` / ``none`` with every HOG score multiplied by F (is it a
  score threshold downstream, or the boxes HOG finds?);
- ``blur:S``: HOG (uncached, slow) on the copy's frame blurred by a Gaussian of sigma S;
  ``blur-original:S``: motion and HOG on the original's frames, HOG's blurred (does the blur
  cost the clean footage anything?).

Needs the suite's copies and HOG caches under ``--cache`` (default /tmp/robust). Runs go to
CACHE/stage_swap/.

Usage::

    PYTHONPATH=. python benchmarks/stage_swap.py hog --speed all --copy noise-4
    PYTHONPATH=. python benchmarks/stage_swap.py none --set tracking.new_score=0.5
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import groupleader.pipeline.video as pipeline
from benchmarks.stability import CachedPeopleDetector, detector_cache, hog_key, image_key, parse_set
from groupleader.core.types import Detections
from groupleader.detect.motion import MotionDetector
from groupleader.detect.people import PeopleDetector
from groupleader.evaluation.manifest import read_manifest
from groupleader.io.sources import open_source
from groupleader.pipeline.params import FAST
from groupleader.pipeline.runner import build_params, ensure_run, evaluate_video, overrides_for


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("swap", help="none, motion, hog, both, tracker, hog+tracker, hog:F, none:F, blur:S")
    ap.add_argument("--speed", choices=("fast", "all"), default="all")
    ap.add_argument("--copy", default="noise-4")
    ap.add_argument("--sequences", nargs="+", default=None)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/robust"))
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE")
    args = ap.parse_args(argv)
    swap, factor = (args.swap.split(":") + ["1"])[:2]
    factor = float(factor)
    extra = parse_set(args.set)
    original = read_manifest(ROOT / "datasets" / "real.toml")
    copy = read_manifest(args.cache / "copies" / args.copy / "manifest.toml")
    tag = hashlib.sha1(repr((args.swap, args.speed, sorted(extra.items()))).encode()).hexdigest()[:8]
    scores = {}
    for v in copy.videos:
        if args.sequences and v.name not in args.sequences:
            continue
        ov = next(o for o in original.videos if o.name == v.name)
        theirs = [f.image for f in open_source(ov.source, start=ov.start, end=ov.end)]
        ours = [f.image for f in open_source(args.cache / "copies" / args.copy / v.name / "img1",
                                             start=v.start, end=v.end)]
        if len(theirs) != len(ours):
            raise SystemExit(f"error: {v.name}: {len(ours)} frames in the copy, {len(theirs)} in the original")
        to_original = {image_key(b): a for a, b in zip(theirs, ours)}
        over = {**overrides_for(v, roles_mode="ours", preset=dict(FAST) if args.speed == "fast" else None),
                "pipeline.track_leader": False, **extra}
        params = build_params(over)
        hk = hog_key(params.hog)
        with (args.cache / "hog" / f"{v.name}-original-{hk}.pkl").open("rb") as fh:
            original_hog = pickle.load(fh)

        class SwapMotion(MotionDetector):
            frames = to_original

            def update(self, image):
                if swap in ("motion", "both", "blur-original"):
                    image = self.frames[image_key(image)]
                return super().update(image)

        cached = CachedPeopleDetector.detect

        def detect(self, image, cached=cached, to_original=to_original, original_hog=original_hog):
            if swap == "blur-original":
                image = to_original[image_key(image)]
            if swap in ("blur", "blur-original"):
                return PeopleDetector.detect(self, cv2.GaussianBlur(image, (0, 0), factor))
            key = image_key(image)
            if swap in ("hog", "both", "hog+tracker") and key in to_original:
                xywh, s = original_hog[image_key(to_original[key])]
                return Detections(xywh.copy(), s.copy() * factor)
            d = cached(self, image)
            d.scores = d.scores * factor
            return d

        make_tracker = pipeline.make_tracker

        def swap_tracker(*a, to_original=to_original, make_tracker=make_tracker, **k):
            tracker = make_tracker(*a, **k)
            if swap in ("tracker", "hog+tracker"):
                update = tracker.update

                def update_on_original(dets, index, *, image=None):
                    return update(dets, index, image=None if image is None else to_original[image_key(image)])

                tracker.update = update_on_original
            return tracker

        out = args.cache / "stage_swap" / f"{args.copy}-{tag}" / v.name
        pipeline.MotionDetector, CachedPeopleDetector.detect = SwapMotion, detect
        pipeline.make_tracker = swap_tracker
        try:
            with detector_cache(args.cache / "hog" / f"{v.name}-{args.copy}-{hk}.pkl"):
                ensure_run(v, out, params=params, progress=False, force=True)
        finally:
            pipeline.MotionDetector, CachedPeopleDetector.detect = MotionDetector, cached
            pipeline.make_tracker = make_tracker
        scores[v.name] = evaluate_video(v, out).accuracy
        print(f"  {v.name}: {scores[v.name]:.1f}  ({out})", file=sys.stderr, flush=True)
    print(f"{args.copy} swap={args.swap} {args.speed} {' '.join(args.set)}: "
          + ", ".join(f"{k} {x:.1f}" for k, x in scores.items()) + f"; general {np.mean(list(scores.values())):.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
