"""HOG people-detector tuning on the shared real sequences (paper 3.2: "more than 30 training tests").

Each trial is one :class:`groupleader.detect.params.HOGParams`; it runs on every 3rd-5th frame of the
four shared MOT sequences and is scored per sequence against ``gt/gt.txt``: detections and
ground-truth boxes are matched one-to-one per frame (Hungarian, IoU >= 0.5, with
:func:`groupleader.core.boxes.associate`, as ``evaluate`` does) and recall,
precision and F1 are counted over the sampled frames. Ground-truth rows with conf 0 (MOT's
"ignore", only in PETS09-S2L1) are neither required nor counted against a detection that hits
them. Time is CPU ms per frame of ``PeopleDetector.detect`` (``time.process_time``) with OpenCV
on one thread per worker process: wall-clock time on a shared 2-core machine swings with
whatever else runs, CPU time does not (much).

Usage (from the project root)::

    PYTHONPATH=. python benchmarks/hog_tuning.py --workers 2 [--only PREFIX] [--cache FILE]

Prints a markdown table of all trials sorted by mean F1, then the per-sequence table of the
current ``HOGParams()`` defaults. Results are cached per trial in ``--cache`` (a JSON file outside
the repository by default) so re-runs only compute new trials.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import time
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.boxes import associate
from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector
from groupleader.evaluation.matching import iou_matrix

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "datasets"
IOU_MIN = 0.5

#: name -> (frames source relative to the sequence folder, sampling step, frame count)
SEQUENCES = {
    "pets09-s3mf1": ("img/frame_{:04d}.jpg", 5, 107),
    "pets09-s2l1": ("img1/{:06d}.jpg", 5, 300),
    "tud-campus": ("img1/{:06d}.jpg", 3, 71),
    "tud-stadtmitte": ("TUD-Stadtmitte.mp4", 5, 179),
}


def sampled_frames(name: str) -> list[int]:
    _, step, count = SEQUENCES[name]
    return list(range(1, count + 1, step))


def load_frames(name: str) -> dict[int, np.ndarray]:
    """The sampled frames of one sequence, 1-based index -> BGR image."""
    source, _, _ = SEQUENCES[name]
    wanted = set(sampled_frames(name))
    root = SHARED / name
    if source.endswith(".mp4"):
        cap = cv2.VideoCapture(str(root / source))
        frames, k = {}, 0
        while True:
            ok, image = cap.read()
            if not ok:
                break
            k += 1  # video frame k is GT frame k, from 1
            if k in wanted:
                frames[k] = image
        cap.release()
        return frames
    return {k: cv2.imread(str(root / source.format(k))) for k in sorted(wanted)}


def load_gt(name: str) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """frame -> (required boxes (N, 4), ignored boxes (M, 4)) from MOT ``gt.txt``."""
    rows = np.loadtxt(SHARED / name / "gt" / "gt.txt", delimiter=",", ndmin=2)
    out = {}
    for k in sampled_frames(name):
        r = rows[rows[:, 0] == k]
        out[k] = (r[r[:, 6] != 0, 2:6], r[r[:, 6] == 0, 2:6])
    return out


def match_counts(det: np.ndarray, gt: np.ndarray, ignored: np.ndarray) -> tuple[int, int, int]:
    """(true positives, false positives, misses) of one frame, one-to-one at IoU >= 0.5."""
    matches, false_pos, misses = associate(det, gt, iou_threshold=IOU_MIN)
    if len(ignored) and len(false_pos):
        false_pos = false_pos[iou_matrix(det[false_pos], ignored).max(axis=1) < IOU_MIN]
    return len(matches), len(false_pos), len(misses)


# Filled in the parent before the pool forks, so workers share the decoded frames.
_DATA: dict[str, tuple[dict, dict]] = {}


def run_one(task: tuple[str, dict, str]) -> tuple[str, str, dict]:
    label, overrides, name = task
    cv2.setNumThreads(1)
    params = _params(overrides)
    detector = PeopleDetector(params=params)
    frames, gt = _DATA[name]
    tp = fp = fn = 0
    elapsed = 0.0
    for k, image in frames.items():
        t0 = time.process_time()
        det = detector.detect(image)
        elapsed += time.process_time() - t0
        a, b, c = match_counts(det.xywh, *gt[k])
        tp, fp, fn = tp + a, fp + b, fn + c
    return label, name, {"tp": tp, "fp": fp, "fn": fn, "ms": 1000 * elapsed / len(frames)}


def _params(overrides: dict) -> HOGParams:
    fields = {f.name: f for f in dataclasses.fields(HOGParams)}
    fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items() if k in fields}
    return HOGParams(**fixed)


def trials() -> dict[str, dict]:
    """The trial grid: label -> HOGParams overrides (everything else at the field default)."""
    base = dict(win_stride=(8, 8), padding=(8, 8), scale=1.05, hit_threshold=0.0, group_threshold=2,
                nms_overlap=0.65, box_fraction=(0.5, 0.75), upscale=1.0)
    grid: dict[str, dict] = {}

    def add(label: str, **kw) -> None:
        grid[label] = {**base, **kw}

    # Stage 1: how much upscale the small PETS people need, and what it costs on TUD.
    for up in (1.0, 1.25, 1.5, 1.75, 2.0):
        add(f"up{up}", upscale=up)
    # Stage 2: one argument at a time around scale 1.1 / upscale 1.5 (half the pyramid levels of
    # 1.05, so the 2 cores can afford the grid; stage 1 has the 1.05 trials).
    base.update(scale=1.1, upscale=1.5)
    add("s1.1-up1.5")
    for sc in (1.15, 1.2):
        add(f"scale{sc}", scale=sc)
    for up in (1.0, 1.25, 1.75, 2.0):
        add(f"s1.1-up{up}", upscale=up)
    add("stride4", win_stride=(4, 4))
    add("pad0", padding=(0, 0))
    add("pad16", padding=(16, 16))
    for hit in (-0.5, -0.25, 0.25, 0.5, 1.0):
        add(f"hit{hit}", hit_threshold=hit)
    for g in (0, 1, 3, 4):
        add(f"group{g}", group_threshold=g)
    add("meanshift", use_meanshift_grouping=True)
    for o in (0.3, 0.5, 0.8, 1.0):
        add(f"nms{o}", nms_overlap=o)
    add("raw-window", box_fraction=(1.0, 1.0))
    add("box0.55x0.8", box_fraction=(0.55, 0.8))
    add("box0.45x0.7", box_fraction=(0.45, 0.7))
    add("scale1.03", scale=1.03)
    # Stage 3: combine the stage-2 winners (box 0.55x0.8, padding 16, group 1), vary upscale.
    base.update(box_fraction=(0.55, 0.8), padding=(16, 16))
    add("c-box0.55x0.8-pad16")
    add("c-pad16-group1", group_threshold=1)
    add("c-pad16-box0.6x0.8", box_fraction=(0.6, 0.8))
    add("c-pad16-box0.55x0.85", box_fraction=(0.55, 0.85))
    add("c-pad16-up1.25", upscale=1.25)
    add("c-pad16-up1.75", upscale=1.75)
    add("c-pad16-scale1.05", scale=1.05)
    return grid


def summarize(result: dict[str, dict]) -> dict:
    per = {}
    for name, r in result.items():
        rec = r["tp"] / max(1, r["tp"] + r["fn"])
        prec = r["tp"] / max(1, r["tp"] + r["fp"])
        f1 = 2 * rec * prec / (rec + prec) if rec + prec else 0.0
        per[name] = {"recall": rec, "precision": prec, "f1": f1, "ms": r["ms"]}
    return per


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", default="", help="run only trials whose label starts with this")
    ap.add_argument("--report-only", action="store_true", help="print tables from the cache, compute nothing")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/groupleader_hog_tuning.json"))
    args = ap.parse_args()
    if not SHARED.is_dir():
        raise SystemExit(f"shared datasets not found at {SHARED}")

    cache = json.loads(args.cache.read_text()) if args.cache.exists() else {}
    grid = {k: v for k, v in trials().items() if k.startswith(args.only)}
    defaults = {f.name: getattr(HOGParams(), f.name) for f in dataclasses.fields(HOGParams)}
    grid["(defaults)"] = defaults

    def key(overrides: dict) -> str:
        return json.dumps(dataclasses.asdict(_params(overrides)), sort_keys=True)

    todo = [(label, ov, name) for label, ov in grid.items() for name in SEQUENCES if name not in cache.get(key(ov), {})]
    if todo and not args.report_only:
        for name in SEQUENCES:
            _DATA[name] = (load_frames(name), load_gt(name))
        with multiprocessing.get_context("fork").Pool(args.workers) as pool:
            for label, name, r in pool.imap_unordered(run_one, todo):
                cache.setdefault(key(grid[label]), {})[name] = r
                args.cache.write_text(json.dumps(cache, indent=1))
                print(f"  {label:28s} {name:15s} tp={r['tp']} fp={r['fp']} fn={r['fn']} {r['ms']:.0f} ms", flush=True)

    rows = []
    for label, ov in grid.items():
        if len(cache.get(key(ov), {})) < len(SEQUENCES):
            continue  # not (fully) computed yet
        per = summarize(cache[key(ov)])
        mean = {m: float(np.mean([p[m] for p in per.values()])) for m in ("recall", "precision", "f1", "ms")}
        rows.append((mean["f1"], label, ov, per, mean))
    rows.sort(key=lambda r: (-r[0], r[4]["ms"]))
    names = list(SEQUENCES)
    print("\n| trial | stride | pad | scale | hit | group | nms | box | upscale | "
          + " | ".join(f"F1 {n}" for n in names) + " | mean R | mean P | mean F1 | ms/frame |")
    print("|" + "---|" * (9 + len(names) + 4))
    for f1, label, ov, per, mean in rows:
        p = _params(ov)
        print(f"| {label} | {p.win_stride[0]} | {p.padding[0]} | {p.scale} | {p.hit_threshold} | {p.group_threshold} | "
              f"{p.nms_overlap} | {p.box_fraction[0]}x{p.box_fraction[1]} | {p.upscale} | "
              + " | ".join(f"{per[n]['f1']:.3f}" for n in names)
              + f" | {mean['recall']:.3f} | {mean['precision']:.3f} | {f1:.3f} | {mean['ms']:.0f} |")
    if len(cache.get(key(defaults), {})) < len(SEQUENCES):
        return
    per = summarize(cache[key(defaults)])
    print("\nDefaults HOGParams():", _params(defaults))
    print("\n| sequence | frames | recall | precision | F1 | ms/frame |\n|---|---|---|---|---|---|")
    for n in names:
        p = per[n]
        print(f"| {n} | {len(sampled_frames(n))} | {p['recall']:.3f} | {p['precision']:.3f} | {p['f1']:.3f} | {p['ms']:.0f} |")


if __name__ == "__main__":
    main()
