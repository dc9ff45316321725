"""What ``hog.denoise`` costs: Immerkaer's noise estimate and the blur, per frame, against HOG.

CPU time (``time.process_time``, so other load on the machine does not count) in one process,
as ratios against ``PeopleDetector.detect`` on the same frames (HOG at the default parameters):

- ``estimate``: :func:`groupleader.detect.noise.noise_sigma` on one frame (the run measures only its
  opening ``hog.auto_frames`` frames, so over a video this is paid 5 times, not per frame);
- ``blur``: :func:`groupleader.detect.noise.denoise` at 0.5 px (what the suite's noise copy gets),
  paid on every frame HOG reads once the gate is open.

HOG runs on one OpenCV thread here (``cv2.setNumThreads(1)``) so its CPU time is not a pool's
wait. Frames: the synthetic transitory scene (640x480) unless ``--images DIR`` names a folder.

Usage::

    PYTHONPATH=. nice python benchmarks/denoise_cost.py --frames 10
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2


def _cpu(fn, images, repeat: int) -> float:
    """CPU seconds per call of ``fn`` on each image, the best of ``repeat`` passes."""
    best = float("inf")
    for _ in range(repeat):
        began = time.process_time()
        for im in images:
            fn(im)
        best = min(best, (time.process_time() - began) / len(images))
    return best


def main(argv: list[str] | None = None) -> int:
    from groupleader.detect.noise import denoise, noise_sigma
    from groupleader.detect.people import PeopleDetector

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--images", type=Path, default=None, help="a folder of frames (default: synthetic)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    if args.images is not None:
        files = sorted(p for p in args.images.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
        images = [cv2.imread(str(p)) for p in files[:args.frames]]
    else:
        from groupleader.synth.render import iter_scenario_frames

        images = [im for _, im, _ in iter_scenario_frames("transitory", frames=args.frames)]
    people = PeopleDetector()
    hog = _cpu(people.detect, images, 1)
    estimate = _cpu(noise_sigma, images, args.repeat)
    blur = _cpu(lambda im: denoise(im, 0.5), images, args.repeat)
    h, w = images[0].shape[:2]
    print(f"{len(images)} frames {w}x{h}, CPU ms per frame: HOG {hog * 1e3:.1f}, estimate {estimate * 1e3:.2f} "
          f"({estimate / hog:.4f} of HOG), blur 0.5 px {blur * 1e3:.2f} ({blur / hog:.4f} of HOG)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
