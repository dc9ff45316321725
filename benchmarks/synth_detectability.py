"""Share of synthetic people that OpenCV's default HOG people detector finds.

Per scenario: every GT person of every frame (or every ``--step``-th frame) counts as found
when a detection matches it one-to-one at IoU >= 0.5. Detections are
``cv2.HOGDescriptor.detectMultiScale(img, winStride=(8,8), padding=(8,8), scale=1.05)`` with
OpenCV's default groupRectangles grouping, nothing else. Raw HOG windows include the 16 px
margin of the 64x128 training window, so they are also scored shrunk about their centre to
``HOGParams.box_fraction`` (what ``groupleader.detect.people`` reports) before comparing with the tight
GT boxes. Static posters count like people (a detection of one is the false positive the
scenario is about).

    python benchmarks/synth_detectability.py [--step N] [--seed S] [--video DIR]

``--video DIR`` reads ``DIR/<scenario>/video.mp4`` + ``gt.csv`` (the decoded, mp4v-compressed
frames) instead of rendering.
"""

from __future__ import annotations

import argparse
import csv
import platform
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groupleader.detect.params import HOGParams
from groupleader.synth.render import iter_scenario_frames
from groupleader.synth.scenarios import SCENARIOS


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) IoU of xywh boxes."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    ax1, ay1 = a[:, 0:1], a[:, 1:2]
    ax2, ay2 = ax1 + a[:, 2:3], ay1 + a[:, 3:4]
    bx1, by1 = b[:, 0], b[:, 1]
    bx2, by2 = bx1 + b[:, 2], by1 + b[:, 3]
    iw = np.clip(np.minimum(ax2, bx2) - np.maximum(ax1, bx1), 0, None)
    ih = np.clip(np.minimum(ay2, by2) - np.maximum(ay1, by1), 0, None)
    inter = iw * ih
    return inter / (a[:, 2:3] * a[:, 3:4] + b[:, 2] * b[:, 3] - inter)


def count_found(gt: np.ndarray, det: np.ndarray, thr: float = 0.5) -> int:
    """Greedy one-to-one matching by descending IoU; number of GT boxes matched at >= thr."""
    m = iou_matrix(gt, det)
    found = 0
    while m.size and m.max() >= thr:
        i, j = np.unravel_index(np.argmax(m), m.shape)
        found += 1
        m[i, :] = -1
        m[:, j] = -1
    return found


def shrink(det: np.ndarray, fraction: tuple[float, float]) -> np.ndarray:
    fw, fh = fraction
    out = det.copy()
    out[:, 0] += det[:, 2] * (1 - fw) / 2
    out[:, 1] += det[:, 3] * (1 - fh) / 2
    out[:, 2] *= fw
    out[:, 3] *= fh
    return out


def _frames_from_video(folder: Path):
    gt: dict[int, list[dict]] = {}
    with open(folder / "gt.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            if row["id"]:
                gt.setdefault(int(row["frame"]), []).append({c: row[c] for c in ("x", "y", "w", "h", "static", "visibility")})
    cap = cv2.VideoCapture(str(folder / "video.mp4"))
    k = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        k += 1
        yield k, img, [{c: float(v) for c, v in r.items()} for r in gt.get(k, [])]
    cap.release()


def measure(args: tuple[str, int, int, str | None]) -> dict:
    name, seed, step, video_dir = args
    cv2.setNumThreads(1)
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    fraction = HOGParams().box_fraction
    totals = {"people": 0, "raw": 0, "shrunk": 0, "visible": 0, "visible_shrunk": 0, "frames": 0, "dets": 0}
    frames = _frames_from_video(Path(video_dir) / name) if video_dir else iter_scenario_frames(name, seed=seed)
    t0 = time.perf_counter()
    for k, image, rows in frames:
        if (k - 1) % step:
            continue
        gt = np.array([[r["x"], r["y"], r["w"], r["h"]] for r in rows], float).reshape(-1, 4)
        vis = np.array([float(r["visibility"]) for r in rows]) >= 0.5
        rects, _ = hog.detectMultiScale(image, winStride=(8, 8), padding=(8, 8), scale=1.05)
        det = np.asarray(rects, float).reshape(-1, 4)
        totals["frames"] += 1
        totals["dets"] += len(det)
        totals["people"] += len(gt)
        totals["raw"] += count_found(gt, det)
        totals["shrunk"] += count_found(gt, shrink(det, fraction))
        totals["visible"] += int(vis.sum())
        totals["visible_shrunk"] += count_found(gt[vis], shrink(det, fraction))
    totals["seconds"] = time.perf_counter() - t0
    totals["name"] = name
    return totals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--step", type=int, default=1, help="score every N-th frame")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--video", help="folder of rendered scenarios to read back (decoded mp4)")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    jobs = [(n, a.seed, a.step, a.video) for n in SCENARIOS]
    with Pool(a.jobs) as pool:
        results = pool.map(measure, jobs)
    src = f"decoded {a.video}/<scenario>/video.mp4" if a.video else f"rendered frames, seed {a.seed}"
    print(f"# {src}, every {a.step} frame(s); {platform.processor() or platform.machine()}, "
          f"OpenCV {cv2.__version__}, {a.jobs} processes")
    print("| scenario | frames | GT people | found, shrunk boxes | found, raw windows | found, visibility >= 0.5 | s/frame |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        pct = lambda n, d: f"{100 * n / d:.1f}% ({n}/{d})" if d else "-"  # noqa: E731
        print(f"| {r['name']} | {r['frames']} | {r['people']} | {pct(r['shrunk'], r['people'])} | "
              f"{pct(r['raw'], r['people'])} | {pct(r['visible_shrunk'], r['visible'])} | "
              f"{r['seconds'] / max(1, r['frames']):.3f} |")


if __name__ == "__main__":
    main()
