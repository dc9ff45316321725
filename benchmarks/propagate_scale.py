"""What ``pipeline.propagate_scale`` saves: the propagate stage's time at full and reduced grey
size, as ratios measured in one process (configurations interleaved, best of ``--rounds``).

Single-threaded (HOG in the calling thread, no decode thread) so stage times are where they run;
frames are decoded once into memory. With ``--gt`` style scoring left to evaluate, this reports
speed only, plus how far the carried boxes move against the full-size ones.

    PYTHONPATH=. python benchmarks/propagate_scale.py [--frames 179] [--rounds 2] [--scale 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.resolution import VIDEO
from groupleader.io.sources import open_source
from groupleader.pipeline.params import FAST, AnalyzeParams
from groupleader.pipeline.video import run


def main() -> None:
    from benchmarks.speed import machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=179)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.5)
    args = ap.parse_args()
    frames = list(open_source(VIDEO, end=args.frames))
    one = {"pipeline.hog_threads": 0, "pipeline.decode_ahead": 0}
    configs = {}
    for name, sets in (("--fast (k=6 interpolate)", FAST),
                       ("k=6 lk", {"pipeline.detect_every": 6, "pipeline.propagate": "lk"})):
        for scale in (1.0, args.scale):
            configs[(name, scale)] = AnalyzeParams().with_overrides({**sets, **one, "pipeline.propagate_scale": scale})
    best: dict = {}
    boxes: dict = {}
    for _ in range(args.rounds):
        for key, params in configs.items():
            times: dict[str, float] = {}
            results = list(run(iter(frames), params, stage_times=times))
            boxes[key] = [r.detections.xywh for r in results]
            if key not in best or times["propagate"] < best[key]["propagate"]:
                best[key] = times
    n = len(frames)
    print(f"Machine: {machine()}; TUD-Stadtmitte, {n} frames, one thread, best of {args.rounds} rounds")
    print("| schedule | propagate_scale | propagate ms/frame | ratio | all stages ms/frame | ratio | "
          "median / max box corner shift vs full size (px) |")
    print("|---|---|---|---|---|---|---|")
    for (name, scale), times in best.items():
        ref = best[(name, 1.0)]
        shift = [np.abs(a - b).max() for a, b in zip(boxes[(name, scale)], boxes[(name, 1.0)])
                 if a.shape == b.shape and len(a)]
        same = sum(a.shape == b.shape for a, b in zip(boxes[(name, scale)], boxes[(name, 1.0)]))
        print(f"| {name} | {scale:g} | {1000 * times['propagate'] / n:.2f} | {times['propagate'] / ref['propagate']:.2f} | "
              f"{1000 * sum(times.values()) / n:.1f} | {sum(times.values()) / sum(ref.values()):.2f} | "
              f"{np.median(shift):.2f} / {np.max(shift):.1f} ({same}/{n} frames with the same count) |")


if __name__ == "__main__":
    main()
