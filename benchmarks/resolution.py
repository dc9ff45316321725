"""Per-frame cost of large input with a working resolution (``pipeline.max_side``), as ratios to
640x480 measured in one process (the machine is shared, so absolute times say little).

TUD-Stadtmitte's opening frames (640x480) are resized (bilinear) to each size on the fly; the
time that resizing takes is measured in a separate pass over the same frames and subtracted
("decode aside"). Each configuration runs ``--rounds`` times, interleaved; the fastest round counts.

    PYTHONPATH=. python benchmarks/resolution.py [--frames 60] [--rounds 2] [--max-side 854] [--fast]
        [--write-4k /tmp/x/tud4k.mp4]   # also write the 4K clip (mp4v) for benchmarks/memory.py
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2

from groupleader.core.types import Frame
from groupleader.detect.params import PipelineParams
from groupleader.pipeline.params import FAST, AnalyzeParams
from groupleader.pipeline.video import run

ROOT = Path(__file__).resolve().parents[1]
VIDEO = ROOT.parent / "shared" / "datasets" / "tud-stadtmitte" / "TUD-Stadtmitte.mp4"
SIZES = {"640x480": (640, 480), "1080p": (1920, 1080), "4K": (3840, 2160)}


def opening_frames(n: int) -> list:
    cap = cv2.VideoCapture(str(VIDEO))
    images = []
    while len(images) < n:
        ok, image = cap.read()
        if not ok:
            break
        images.append(image)
    cap.release()
    return images


def frames_at(images, size):
    for k, image in enumerate(images, start=1):
        big = image if (image.shape[1], image.shape[0]) == size else cv2.resize(image, size)
        yield Frame(k, (k - 1) * 40_000_000, big)


def resize_seconds(images, size) -> float:
    began = time.perf_counter()
    for _ in frames_at(images, size):
        pass
    return time.perf_counter() - began


def analyse_seconds(images, size, params) -> tuple[float, dict]:
    times: dict[str, float] = {}
    began = time.perf_counter()
    for _ in run(frames_at(images, size), params, stage_times=times):
        pass
    return time.perf_counter() - began, times


def main() -> None:
    from benchmarks.speed import machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--max-side", type=int, default=PipelineParams().max_side, help="[default: the default's]")
    ap.add_argument("--fast", action="store_true", help="the --fast preset (params.FAST)")
    ap.add_argument("--without", action="append", default=[],
                    help="also run this size (1080p or 4K) with max_side 0, the cost before")
    ap.add_argument("--write-4k", type=Path, help="write the 4K clip here (mp4v) and stop")
    args = ap.parse_args()
    images = opening_frames(args.frames)
    if args.write_4k:
        writer = cv2.VideoWriter(str(args.write_4k), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, SIZES["4K"])
        for frame in frames_at(images, SIZES["4K"]):
            writer.write(frame.image)
        writer.release()
        return
    base = AnalyzeParams().with_overrides({**(FAST if args.fast else {}), "pipeline.track_leader": True})
    configs = [(name, size, base.with_overrides({"pipeline.max_side": args.max_side})) for name, size in SIZES.items()]
    configs += [(f"{name} (max_side 0)", SIZES[name], base.with_overrides({"pipeline.max_side": 0}))
                for name in args.without]
    best: dict[str, tuple[float, float, dict]] = {}
    for _ in range(args.rounds):
        for name, size, params in configs:
            extra = resize_seconds(images, size)
            seconds, stages = analyse_seconds(images, size, params)
            if name not in best or seconds - extra < best[name][0] - best[name][1]:
                best[name] = (seconds, extra, stages)
    print(f"Machine: {machine()}; {len(images)} frames of TUD-Stadtmitte, {'--fast' if args.fast else 'defaults'}, "
          f"max_side {args.max_side}, best of {args.rounds} rounds")
    ref = best["640x480"][0] - best["640x480"][1]
    print("| input | ms/frame (resize to input aside) | ratio to 640x480 | hog ms/frame | resize-to-input ms/frame |")
    print("|---|---|---|---|---|")
    for name, (seconds, extra, stages) in best.items():
        n = len(images)
        print(f"| {name} | {1000 * (seconds - extra) / n:.1f} | {(seconds - extra) / ref:.2f} | "
              f"{1000 * stages.get('hog', 0) / n:.1f} | {1000 * extra / n:.1f} |")


if __name__ == "__main__":
    main()
