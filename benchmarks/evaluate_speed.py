"""Time ``groupleader evaluate`` on 10,000 ground-truth rows (target: under 1 s).

Synthetic scene: 1,000 labelled frames x 10 people (a leader, six members, three non-members),
predictions jittered with 10 % misses, a false positive every other frame and role errors.
Times reading both files, then evaluating (Table 2, confusion, MOT at IoU 0.5 and 0.25).

    python benchmarks/evaluate_speed.py [--rows 10000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np


def write_scene(folder: Path, rows: int, seed: int = 0) -> tuple[Path, Path]:
    rng = np.random.default_rng(seed)
    people = 10
    frames = rows // people
    roles = ["leader"] + ["member"] * 6 + ["non-member"] * 3
    gt_lines = ["frame,id,x,y,w,h,role"]
    det_lines = ["frame,track_id,x,y,w,h,score,role,tag"]
    for f in range(1, frames + 1):
        for k in range(people):
            x, y = 60 * k + (f % 200), 40 + 5 * k
            gt_lines.append(f"{f},{k + 1},{x},{y},40,90,{roles[k]}")
            if rng.random() < 0.1:
                continue
            j = rng.normal(0, 3, 4)
            role = roles[k] if rng.random() > 0.15 else rng.choice(["leader", "member", "unassigned"])
            det_lines.append(f"{f},{k + 1},{x + j[0]:.1f},{y + j[1]:.1f},{40 + j[2]:.1f},{90 + j[3]:.1f},1.0,{role},")
        if f % 2:
            det_lines.append(f"{f},{5000 + f},{rng.uniform(0, 700):.1f},300,40,90,0.3,member,")
    run = folder / "run"
    run.mkdir()
    (folder / "gt.csv").write_text("\n".join(gt_lines) + "\n")
    (run / "detections.csv").write_text("\n".join(det_lines) + "\n")
    return run, folder / "gt.csv"


def main() -> None:
    from groupleader.evaluation.gt import read_ground_truth
    from groupleader.evaluation.metrics import evaluate
    from groupleader.evaluation.run import read_detections

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run, gt_path = write_scene(Path(tmp), args.rows)
        best_read = best_eval = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            gt = read_ground_truth(gt_path)
            pred = read_detections(run)
            t1 = time.perf_counter()
            ev = evaluate(pred, gt, name="bench")
            t2 = time.perf_counter()
            best_read, best_eval = min(best_read, t1 - t0), min(best_eval, t2 - t1)
    print(f"{len(gt)} GT rows, {len(pred)} predicted boxes, {len(gt.frames)} frames; accuracy {ev.accuracy:.1f} %")
    print(f"read {best_read:.3f} s + evaluate {best_eval:.3f} s = {best_read + best_eval:.3f} s (best of {args.repeat})")
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")


if __name__ == "__main__":
    main()
