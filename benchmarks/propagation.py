"""How boxes between detections hold up, frame by frame after a detection.

Takes the every-frame HOG boxes of finished runs (``detections.csv`` of a speed.py or evaluate
run folder per video), keeps only every k-th frame's, rebuilds the frames between with each
``pipeline.propagate`` mode (the pipeline's own classes) and scores detection recall and
precision at IoU 0.5 against the ground truth, by offset from the last detection. No HOG runs,
so a sweep takes seconds.

    PYTHONPATH=. python benchmarks/propagation.py --runs /tmp/speed/paper --k 6 12 24
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def boxes_by_frame(run: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """frame -> ((N, 4) boxes, (N,) SVM margins) of a run's detections.csv."""
    import pandas as pd

    table = pd.read_csv(run / "detections.csv")
    return {int(frame): (rows[["x", "y", "w", "h"]].to_numpy(float), rows["score"].to_numpy(float))
            for frame, rows in table.groupby("frame")}


def rebuild(frames: list, first: int, hog: dict, k: int, mode: str, params) -> list:
    """Detections for every frame when only every k-th frame (from the first) has HOG boxes:
    the pipeline's own detection strategy (``groupleader.detect.strategy``), with HOG replaced by
    the every-frame run's boxes of that frame."""
    from groupleader.core.types import Detections
    from groupleader.detect.strategy import Interpolate, Propagate

    def key_dets(frame, box) -> Detections:
        xywh, scores = hog.get(frame.index, (np.zeros((0, 4)), np.zeros(0)))
        return Detections(xywh.copy(), scores.copy())

    params = dataclasses.replace(params, hog_threads=0)
    strategy = (Interpolate if mode == "interpolate" else Propagate)(params=params, detect=key_dets)
    out: list = [None] * len(frames)
    for frame in frames:
        for item, dets in strategy.submit(frame, None, None):
            out[item.frame.index - first] = dets
    for item, dets in strategy.flush():
        out[item.frame.index - first] = dets
    return out


def score(dets: list, first: int, gt, k: int) -> dict[int, list[int]]:
    """offset -> [matched, gt boxes, predicted boxes]."""
    from groupleader.core.boxes import associate

    table: dict[int, list[int]] = {}
    for i, d in enumerate(dets):
        sel = gt.frame == first + i
        if not sel.any():
            continue
        matched = len(associate(d.xywh, gt.xywh[sel], iou_threshold=0.5)[0])
        row = table.setdefault(i % k, [0, 0, 0])
        row[0] += matched
        row[1] += int(sel.sum())
        row[2] += len(d)
    return table


def main() -> None:
    from groupleader.detect.params import PipelineParams
    from groupleader.evaluation.gt import read_ground_truth
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.io.sources import open_source

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--runs", type=Path, required=True, help="Every-frame run folders RUNS/<video name>.")
    ap.add_argument("--k", type=int, nargs="+", default=[6, 12])
    ap.add_argument("--confident", type=float, nargs="+", default=[1.0],
                    help="pipeline.interp_confident values to try with interpolate")
    ap.add_argument("--propagate-scale", type=float, nargs="+", default=[1.0],
                    help="pipeline.propagate_scale values (the grey frame boxes are carried on)")
    ap.add_argument("--modes", nargs="+", default=["lk", "interpolate"], help="pipeline.propagate modes")
    args = ap.parse_args()
    manifest = read_manifest(args.manifest)
    videos = [v for v in manifest.videos if Path(v.source).exists() and (args.runs / v.name).is_dir()]
    if not videos:
        raise SystemExit(f"no run of {args.manifest} under {args.runs}")
    data = []
    for video in videos:
        src = open_source(video.source, start=video.start, end=video.end)
        frames = list(src)
        data.append((frames, frames[0].index, boxes_by_frame(args.runs / video.name),
                     read_ground_truth(video.gt, roles=video.roles)))
    print("| k | propagate | interp_confident | propagate_scale | recall by offset from the detection (%) | recall (%) | "
          "precision (%) |")
    print("|---|---|---|---|---|---|---|")
    runs = [(k, mode, c, g) for k in args.k for mode in (["every-frame"] if k == 1 else args.modes)
            for c in (args.confident if mode == "interpolate" else [None]) for g in args.propagate_scale]
    for k, mode, confident, grey_scale in runs:
        params = dataclasses.replace(PipelineParams(), detect_every=k, propagate_scale=grey_scale,
                                     propagate=mode if mode != "every-frame" else "lk",
                                     **({"interp_confident": confident} if confident is not None else {}))
        total: dict[int, list[int]] = {}
        for frames, first, hog, gt in data:
            for offset, row in score(rebuild(frames, first, hog, k, mode, params), first, gt, k).items():
                acc = total.setdefault(offset, [0, 0, 0])
                acc[:] = [a + b for a, b in zip(acc, row)]
        matched = sum(r[0] for r in total.values())
        gt_boxes = sum(r[1] for r in total.values())
        predicted = sum(r[2] for r in total.values())
        by_offset = " / ".join(f"{100 * r[0] / r[1]:.1f}" for _, r in sorted(total.items()))
        shown = "" if confident is None else confident
        print(f"| {k} | {mode} | {shown} | {grey_scale:g} | {by_offset} | {100 * matched / gt_boxes:.1f} | "
              f"{100 * matched / max(predicted, 1):.1f} |", flush=True)


if __name__ == "__main__":
    main()
