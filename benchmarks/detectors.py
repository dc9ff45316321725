"""HOG, SSD and their union on the real sequences: detector recall / precision, time, role accuracy.

For every video of a manifest (default ``datasets/real.toml``), each detector setting runs once
on every frame (results cached by frame content under ``--cache``; time is the wall ms of one
``detect`` call with OpenCV on one thread, all settings in this one process):

* ``hog``: :class:`groupleader.detect.people.PeopleDetector` at ``hog.upscale`` 1.50 and 1.51;
* ``ssd``: :class:`groupleader.detect.ssd.SSDDetector` at ``detector.ssd_input`` 400x300, 404x303 and
  396x297 (1 % either way), and 300x300 (the training size);
* ``union``: :func:`groupleader.detect.detectors.union` of the two at each SSD size (HOG 1.50);
* ``auto``: :func:`groupleader.detect.detectors.choose` per video.

Detector recall / precision: one-to-one IoU >= 0.5 matching of the raw boxes against every
ground-truth frame in range. Role accuracy: ``groupleader analyze`` with ``roles.mode=ours``
(leader tracker off: it runs after the role logic) scored by ``groupleader.evaluation`` (Table 2);
the detector is swapped for a lookup of the cached boxes, everything else runs as in analyze.

Usage::

    XDG_CACHE_HOME=/tmp/ssd/cache PYTHONPATH=. nice python benchmarks/detectors.py --cache /tmp/ssd/bench
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from groupleader.core.boxes import associate
from groupleader.core.params import to_dict
from groupleader.core.types import Detections
from groupleader.detect import detectors
from groupleader.detect.params import DetectorParams
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.manifest import read_manifest
from groupleader.io.sources import open_source

#: label -> (kind, overrides); raw settings run a detector, the others combine cached ones.
RAW = {"hog": ("hog", {"hog.upscale": 1.50}), "hog 1.51": ("hog", {"hog.upscale": 1.51}),
       "ssd": ("ssd", {"detector.ssd_input": (400, 300)}), "ssd 404x303": ("ssd", {"detector.ssd_input": (404, 303)}),
       "ssd 396x297": ("ssd", {"detector.ssd_input": (396, 297)}),
       "ssd 300x300": ("ssd", {"detector.ssd_input": (300, 300)})}
UNIONS = {"union": ("hog", "ssd"), "union 404x303": ("hog", "ssd 404x303")}


def image_key(image: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(image).tobytes()).hexdigest()


def _detector(kind: str, over: dict):
    from groupleader.pipeline.params import AnalyzeParams

    params = AnalyzeParams().with_overrides(over)
    if kind == "hog":
        from groupleader.detect.people import PeopleDetector

        return PeopleDetector(params=params.hog), params.hog
    from groupleader.detect.ssd import SSDDetector

    return SSDDetector(params=params.detector), params.detector


def raw_store(video, label: str, cache: Path) -> dict:
    """{"boxes": frame index -> (xywh, scores), "keys": image sha1 -> frame index, "ms": [...]}."""
    kind, over = RAW[label]
    det, stage = _detector(kind, over)
    tag = hashlib.sha1(json.dumps(to_dict(stage), sort_keys=True, default=str).encode()).hexdigest()[:10]
    path = cache / f"{video.name}-{kind}-{tag}.pkl"
    if path.is_file():
        return pickle.loads(path.read_bytes())
    store = {"boxes": {}, "keys": {}, "ms": []}
    source = open_source(video.source, start=video.start, end=video.end)
    for frame in source:
        began = time.perf_counter()
        found = det.detect(frame.image)
        store["ms"].append(1000 * (time.perf_counter() - began))
        store["boxes"][frame.index] = (found.xywh.copy(), found.scores.copy())
        store["keys"][image_key(frame.image)] = frame.index
    cache.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(store, protocol=4))
    return store


def union_store(hog: dict, ssd: dict, iou: float) -> dict:
    boxes = {}
    for index, (xywh, scores) in hog["boxes"].items():
        merged = detectors.union(Detections(xywh, scores), Detections(*ssd["boxes"][index]), iou)
        boxes[index] = (merged.xywh, merged.scores)
    return {"boxes": boxes, "keys": hog["keys"], "ms": list(np.add(hog["ms"], ssd["ms"]))}


class Lookup:
    """A detector answering from a store (frames it does not hold are an error, not a guess)."""

    def __init__(self, store: dict):
        self.store = store

    def detect(self, image: np.ndarray) -> Detections:
        xywh, scores = self.store["boxes"][self.store["keys"][image_key(image)]]
        return Detections(xywh.copy(), scores.copy())

    def detect_regions(self, image, regions) -> Detections:
        return self.detect(image)


def detection_scores(video, store: dict) -> tuple[float, float]:
    gt = read_ground_truth(video.gt, roles=video.roles)
    matched = n_gt = n_pred = 0
    for index in gt.frames:
        if index < video.start or (video.end is not None and index > video.end) or index not in store["boxes"]:
            continue
        truth = gt.xywh[gt.frame == index]
        pred = store["boxes"][index][0]
        matches, _, _ = associate(pred, truth, iou_threshold=0.5)
        matched, n_gt, n_pred = matched + len(matches), n_gt + len(truth), n_pred + len(pred)
    return matched / max(1, n_gt), matched / max(1, n_pred)


def role_accuracy(video, store: dict, over: dict, runs: Path) -> float:
    from groupleader.pipeline.runner import build_params, ensure_run, evaluate_video, overrides_for

    params = build_params({**overrides_for(video, roles_mode="ours"), "pipeline.track_leader": False, **over})
    tag = hashlib.sha1(json.dumps(to_dict(params), sort_keys=True, default=str).encode()).hexdigest()[:10]
    out = runs / f"{video.name}-{tag}"
    original = detectors.build
    detectors.build = lambda *a, **k: Lookup(store)
    try:
        ensure_run(video, out, params=params, progress=False, force=True)
    finally:
        detectors.build = original
    return evaluate_video(video, out).accuracy


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/ssd/bench"))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    manifest = read_manifest(args.manifest)
    p = DetectorParams()
    rows = []
    for video in manifest.videos:
        stores = {label: raw_store(video, label, args.cache) for label in RAW}
        for label, (a, b) in UNIONS.items():
            stores[label] = union_store(stores[a], stores[b], p.union_iou)
        chosen = detectors.choose(Lookup(stores["ssd"]), [f.image for f in _opening(video, p.auto_frames)], p)
        stores["auto"] = stores[chosen]
        for label, store in stores.items():
            kind, over = RAW.get(label, ("union" if label.startswith("union") else chosen, {}))
            if label.startswith("union"):
                over = {"detector.ssd_input": RAW[UNIONS[label][1]][1]["detector.ssd_input"]}
            recall, precision = detection_scores(video, store)
            acc = role_accuracy(video, store, {"detector.kind": kind, **over}, args.cache / "runs")
            rows.append({"sequence": video.name, "detector": label if label != "auto" else f"auto ({chosen})",
                         "recall": recall, "precision": precision, "ms": float(np.median(store["ms"])),
                         "accuracy": acc})
            print(f"{video.name:15s} {rows[-1]['detector']:14s} R {recall:.3f} P {precision:.3f} "
                  f"{rows[-1]['ms']:6.1f} ms  ours {acc:.1f}", file=sys.stderr, flush=True)
    print(render(rows, [v.name for v in manifest.videos]))
    print(f"({platform.machine()}, Python {platform.python_version()}, OpenCV {cv2.__version__}, one OpenCV thread)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


def _opening(video, n: int):
    import itertools

    return list(itertools.islice(iter(open_source(video.source, start=video.start, end=video.end)), n))


def render(rows: list[dict], sequences: list[str]) -> str:
    labels = list(dict.fromkeys(r["detector"].split(" (")[0] for r in rows))
    out = ["| detector | " + " | ".join(sequences) + " | mean ours | median ms/frame |", "|---" * (len(sequences) + 3) + "|"]
    for label in labels:
        sel = {r["sequence"]: r for r in rows if r["detector"].split(" (")[0] == label}
        cells = []
        for s in sequences:
            r = sel[s]
            pick = r["detector"][len(label):].strip(" ()")
            cells.append(f"{r['recall']:.3f} / {r['precision']:.3f} / {r['accuracy']:.1f}" + (f" ({pick})" if pick else ""))
        mean = np.mean([sel[s]["accuracy"] for s in sequences])
        ms = np.median([sel[s]["ms"] for s in sequences])
        out.append(f"| {label} | " + " | ".join(cells) + f" | {mean:.1f} | {ms:.0f} |")
    return "\n".join(out)


if __name__ == "__main__":
    raise SystemExit(main())
