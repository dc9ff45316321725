"""Does a left-right mirror change anybody's role? Role agreement between a sequence and its mirror.

For every real sequence of a manifest (default ``datasets/real.toml``) a mirrored copy is written
under ``--work`` (default ``/tmp/mirror28``, never into the repository): every frame flipped
left-right (``cv2.flip(image, 1)``) as a lossless PNG (``img1/000001.png``) with a MOT
``seqinfo.ini`` stating the original's frame rate, and the ground truth mirrored
(``x' = W - x - w``; ids and role labels unchanged). Both copies are analysed with the same
parameters and scored with the project's own evaluation (Table 2's accuracy per sequence, its
general average = mean of the sequences' accuracies). The *agreement* of a sequence is the share
of matched boxes whose roles agree: on every frame the mirrored run's boxes are mirrored back
and paired with the original run's boxes one-to-one by IoU (Hungarian, IoU >= ``--iou``,
default 0.5); a pair agrees when both carry the same role.

HOG dominates the cost and does not depend on the role logic: the detector is swapped for
``benchmarks.stability.CachedPeopleDetector`` (looked up by the SHA-1 of a frame's pixels), one
cache per (sequence, copy, HOG parameters) under ``--work``/hog, the original's seeded from
``/tmp/stable/hog`` when that has it. The leader tracker is off (``pipeline.track_leader=false``:
it runs after the role logic and cannot change a role).

Usage::

    PYTHONPATH=. nice python benchmarks/mirror_agreement.py                      # ours, every sequence
    PYTHONPATH=. python benchmarks/mirror_agreement.py --modes ours paper --sequences tud-campus --fast
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import shutil
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.stability import detector_cache, hog_key
from groupleader.core.boxes import iou_matrix
from groupleader.evaluation.manifest import VideoSpec, read_manifest
from groupleader.io.sources import open_source
from groupleader.pipeline.params import FAST
from groupleader.pipeline.runner import build_params, ensure_run, evaluate_video, overrides_for

STABLE = Path("/tmp/stable/hog")


def mirror_copy(video: VideoSpec, work: Path) -> VideoSpec:
    """The mirrored copy of ``video`` under ``work`` (written once; a ``DONE`` marker says whole)."""
    out = work / "copies" / video.name
    if not (out / "DONE").is_file():
        if out.exists():
            shutil.rmtree(out)
        (out / "img1").mkdir(parents=True)
        source = open_source(video.source)
        width = None
        for frame in source:
            width = frame.image.shape[1]
            cv2.imwrite(str(out / "img1" / f"{frame.index:06d}.png"), cv2.flip(frame.image, 1))
        (out / "seqinfo.ini").write_text(
            f"[Sequence]\nname={video.name}-mirror\nimDir=img1\nframeRate={source.fps!r}\n"
            f"seqLength={source.total_frames or ''}\nimExt=.png\n")
        (out / "gt").mkdir()
        if Path(video.gt).read_text().startswith("frame"):  # the native CSV (groupleader synth)
            gt = pd.read_csv(video.gt)
            gt["x"] = width - gt["x"] - gt["w"]
            if "heading_dx" in gt:
                gt["heading_dx"] = -gt["heading_dx"]
            gt.to_csv(out / "gt" / "gt.csv", index=False, float_format="%.4f")
        else:
            gt = pd.read_csv(video.gt, header=None)
            gt[2] = width - gt[2] - gt[4]  # MOT columns: frame, id, x, y, w, h, ...
            gt.to_csv(out / "gt" / "gt.txt", header=False, index=False, float_format="%.3f")
        (out / "width").write_text(str(width))
        (out / "DONE").write_text("")
    gt = out / "gt" / ("gt.csv" if (out / "gt" / "gt.csv").is_file() else "gt.txt")
    return dataclasses.replace(video, source=out, gt=gt)


def agreement(original: Path, mirrored: Path, width: int, iou: float) -> tuple[int, int, float]:
    """(matched boxes, agreeing ones, median IoU) between two run folders' detections.csv."""
    a = pd.read_csv(original / "detections.csv")
    b = pd.read_csv(mirrored / "detections.csv")
    b["x"] = width - b["x"] - b["w"]
    matched = agree = 0
    ious = []
    frames_b = {f: g for f, g in b.groupby("frame")}
    for f, ga in a.groupby("frame"):
        gb = frames_b.get(f)
        if gb is None:
            continue
        m = iou_matrix(ga[["x", "y", "w", "h"]].to_numpy(float), gb[["x", "y", "w", "h"]].to_numpy(float))
        rows, cols = linear_sum_assignment(-m)
        for i, j in zip(rows, cols):
            if m[i, j] >= iou:
                matched += 1
                ious.append(m[i, j])
                agree += int(ga["role"].iloc[i] == gb["role"].iloc[j])
    return matched, agree, float(np.median(ious)) if ious else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", default=str(ROOT / "datasets" / "real.toml"))
    ap.add_argument("--sequences", nargs="*", help="default: every sequence of the manifest")
    ap.add_argument("--modes", nargs="*", default=["ours"])
    ap.add_argument("--fast", action="store_true", help="HOG every 6th frame (the --fast preset)")
    ap.add_argument("--work", default="/tmp/mirror28")
    ap.add_argument("--iou", type=float, default=0.5)
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=V", help="extra override")
    ap.add_argument("--json", help="write the records here")
    args = ap.parse_args(argv)
    work = Path(args.work)
    manifest = read_manifest(args.manifest)
    extra = dict(s.split("=", 1) for s in args.set)
    records = []
    for video in manifest.videos:
        if args.sequences and video.name not in args.sequences:
            continue
        mirror = mirror_copy(video, work)
        width = int((mirror.source / "width").read_text())
        for mode in args.modes:
            over = {**overrides_for(video, roles_mode=mode, preset=FAST if args.fast else None),
                    "pipeline.track_leader": False, **extra}
            params = build_params(over)
            key = hog_key(params.hog)
            runs = {}
            accs = {}
            for copy, spec in (("original", video), ("mirror", mirror)):
                cache = work / "hog" / f"{video.name}-{copy}-{key}.pkl"
                seed = STABLE / f"{video.name}-{key}.pkl"
                if copy == "original" and not cache.is_file() and seed.is_file():
                    cache.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(seed, cache)
                out = work / "runs" / f"{video.name}-{copy}-{mode}{'-fast' if args.fast else ''}"
                began = time.perf_counter()
                with detector_cache(cache):
                    ensure_run(spec, out, params=params, progress=False, force=True)
                accs[copy] = evaluate_video(spec, out).accuracy
                runs[copy] = out
                print(f"  {video.name} {copy} {mode}: {time.perf_counter() - began:.0f} s", file=sys.stderr)
            matched, agree, med = agreement(runs["original"], runs["mirror"], width, args.iou)
            records.append({"sequence": video.name, "mode": mode, "fast": args.fast, "matched": matched,
                            "agree": agree, "agreement": 100.0 * agree / max(1, matched), "median_iou": med,
                            "accuracy_original": accs["original"], "accuracy_mirror": accs["mirror"]})
            r = records[-1]
            print(f"{r['sequence']:15s} {mode:12s} agreement {r['agreement']:5.1f} % ({agree}/{matched}, "
                  f"median IoU {med:.2f})  accuracy original {r['accuracy_original']:5.1f}  "
                  f"mirror {r['accuracy_mirror']:5.1f}", flush=True)
    for mode in args.modes:
        rs = [r for r in records if r["mode"] == mode]
        if rs:
            print(f"{'general':15s} {mode:12s} agreement {np.mean([r['agreement'] for r in rs]):5.1f} %"
                  f"{'':28s}accuracy original {np.mean([r['accuracy_original'] for r in rs]):5.1f}  "
                  f"mirror {np.mean([r['accuracy_mirror'] for r in rs]):5.1f}")
    print(f"machine: {platform.node()} {platform.machine()} python {platform.python_version()}")
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
