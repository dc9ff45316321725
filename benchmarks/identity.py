"""Person-tracker benchmark: the paper's matcher, ours (groupleader.track.tracking), bytetracker, norfair.

Every tracker gets the same HOG detections (the pipeline's people detector with default
parameters, computed once per sequence and cached under ``--cache``), frame by frame, on the
four real sequences of ``datasets/real.toml``. Scores are py-motmetrics' CLEAR MOT and identity
metrics (MOTA, IDF1, ID switches, fragmentations) at IoU 0.5 against every labelled frame of
``gt/gt.txt`` (up to the manifest's ``end``); "overall" pools the four sequences, "held out"
the two that no parameter was tuned on. With ``--upscales`` every tracker is also scored on
the detections at each ``hog.upscale`` of the trust sweep (1.48-1.52), since a 1 % resize
changes HOG's boxes. bytetracker and norfair expect 0-1 confidences: they get the HOG margin / 5
(margins run 0.1-4.7 here), and their thresholds were tuned on the same two sequences as ours
(``TUNED``). Speed: updates per second of each tracker, timing only the update calls (ours
includes its appearance histograms), on the real sequences and on a synthetic 10-people scene,
per wall second and per CPU second (on a shared machine the wall clock mostly measures the
other processes).

Usage (from the repository root):

    PYTHONPATH=. python benchmarks/identity.py [--cache /tmp/identity] [--stability-cache DIR]
        [--upscales 1.48 1.49 1.5 1.51 1.52] [--readme benchmarks/README.md]

With ``--readme`` the "## Person tracker" section of that file is replaced by the results.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import platform
import re
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from groupleader.core.params import to_dict
from groupleader.core.types import Detections
from groupleader.detect.params import HOGParams
from groupleader.io.sources import open_source
from groupleader.track.params import MatchingParams, TrackingParams

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "datasets" / "real.toml"
#: Sequences the tracker's parameters were tuned on; the other two were not looked at while tuning.
TUNED_ON = ("pets09-s3mf1", "tud-campus")


def sequences(manifest: Path = MANIFEST) -> list[dict]:
    """name, source, gt (paths resolved), end of each manifest video."""
    data = tomllib.loads(manifest.read_text())
    out = []
    for v in data["video"]:
        out.append({"name": v["name"], "source": (manifest.parent / v["source"]).resolve(),
                    "gt": (manifest.parent / v["gt"]).resolve(), "end": v.get("end")})
    return out


def _stability_cache(seq: dict, hog: HOGParams, folder: Path | None) -> dict:
    """benchmarks/stability.py's pickle of HOG results for ``seq`` at ``hog``, or {}."""
    if folder is None:
        return {}
    import pickle

    key = hashlib.sha1(json.dumps(to_dict(hog), sort_keys=True).encode()).hexdigest()[:10]
    path = Path(folder) / f"{seq['name']}-{key}.pkl"
    if not path.is_file():
        return {}
    with path.open("rb") as fh:
        return pickle.load(fh)


def cached_detections(seq: dict, cache: Path, hog: HOGParams = HOGParams(), *,
                      stability_cache: Path | None = None) -> dict[int, Detections]:
    """HOG detections of every frame of ``seq`` (frame -> Detections), computed once and cached
    (taken from ``stability_cache``, benchmarks/stability.py's HOG cache folder, when it has them)."""
    key = hashlib.sha1(json.dumps([seq["name"], seq["end"], to_dict(hog)], sort_keys=True).encode()).hexdigest()[:12]
    path = cache / f"dets_{seq['name']}_{key}.npz"
    if not path.exists():
        from groupleader.detect.people import PeopleDetector

        detector = PeopleDetector(params=hog)
        # benchmarks/stability.py's cache of the same detector (frame SHA-1 -> boxes), if any.
        stored = _stability_cache(seq, hog, stability_cache)
        rows = []
        for frame in open_source(seq["source"], end=seq["end"]):
            key = hashlib.sha1(np.ascontiguousarray(frame.image).tobytes()).hexdigest() + f"-{frame.image.shape}"
            found = Detections(*stored[key]) if key in stored else detector.detect(frame.image)
            for box, score in zip(found.xywh, found.scores):
                rows.append((frame.index, *box, score))
            if not len(found):
                rows.append((frame.index, np.nan, np.nan, np.nan, np.nan, np.nan))  # frame marker
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(path, rows=np.array(rows, dtype=float).reshape(-1, 6))
    rows = np.load(path)["rows"]
    out: dict[int, Detections] = {}
    for f in np.unique(rows[:, 0]).astype(int):
        r = rows[(rows[:, 0] == f) & ~np.isnan(rows[:, 1])]
        out[int(f)] = Detections(r[:, 1:5], r[:, 5])
    return out



def read_gt(seq: dict) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """frame -> (ids (K,), xywh (K, 4)) of gt.txt, frames <= end, MOT16 "ignore" rows dropped."""
    rows = np.loadtxt(seq["gt"], delimiter=",", ndmin=2)
    if rows.shape[1] > 6:
        rows = rows[rows[:, 6] != 0]
    if seq["end"] is not None:
        rows = rows[rows[:, 0] <= seq["end"]]
    return {int(f): (rows[rows[:, 0] == f, 1].astype(int), rows[rows[:, 0] == f, 2:6])
            for f in np.unique(rows[:, 0])}


def seq_fps(seq: dict) -> float:
    return float(open_source(seq["source"], end=seq["end"]).fps)


# --- the trackers, one adapter each: reset(fps), step(frame, dets, image) -> (ids, xywh) ------


class Ours:
    name = "ours (groupleader.track.tracking)"
    needs_image = True

    def __init__(self, params: TrackingParams = TrackingParams()):
        self.params = params

    def reset(self, fps: float) -> None:
        from groupleader.track.tracking import PersonTracker

        self.tracker = PersonTracker(params=self.params)

    def step(self, frame: int, dets: Detections, image):
        out = self.tracker.update(dets, frame, image=image)
        return out.track_ids, out.xywh


class Paper:
    name = "paper matcher (groupleader.track.matching)"
    needs_image = False

    def __init__(self, params: MatchingParams = MatchingParams()):
        self.params = params

    def reset(self, fps: float) -> None:
        from groupleader.track.matching import Matcher

        self.tracker = Matcher(params=self.params)

    def step(self, frame: int, dets: Detections, image):
        out = self.tracker.update(dets, frame)
        return out.track_ids, out.xywh


def score_scale() -> float:
    """HOG SVM margins -> the 0-1 confidences bytetracker and norfair expect: margin / this,
    clipped (HOG margins on these sequences range 0.1-4.7, median 2.5)."""
    return 5.0


class _NumpyTensor(np.ndarray):
    """bytetracker 0.3.2 calls ``.numpy()`` on its input (a torch tensor in its README)."""

    def numpy(self):
        return np.asarray(self)


def _import_bytetracker():
    """bytetracker imports torch only for ``isinstance(x, torch.Tensor)`` checks; without torch
    installed a stand-in module is enough (numpy inputs take the ``np.copy`` branch)."""
    try:
        import torch  # noqa: F401
    except ImportError:
        import types

        stub = types.ModuleType("torch")
        stub.Tensor = type("Tensor", (), {})
        sys.modules["torch"] = stub
    from bytetracker import BYTETracker
    from bytetracker.basetrack import BaseTrack

    return BYTETracker, BaseTrack


class ByteTrackPyPI:
    name = "bytetracker 0.3.2 (PyPI)"
    needs_image = False

    def __init__(self, track_thresh: float = 0.45, track_buffer: int = 25, match_thresh: float = 0.8):
        self.kw = dict(track_thresh=track_thresh, track_buffer=track_buffer, match_thresh=match_thresh)

    def reset(self, fps: float) -> None:
        BYTETracker, BaseTrack = _import_bytetracker()
        BaseTrack._count = 0  # a class-level id counter: restart it so ids do not depend on run order
        self.tracker = BYTETracker(frame_rate=fps, **self.kw)

    def step(self, frame: int, dets: Detections, image):
        xyxy = np.column_stack([dets.xywh[:, :2], dets.xywh[:, :2] + dets.xywh[:, 2:]])
        conf = np.clip(dets.scores / score_scale(), 0.0, 1.0)
        arr = np.column_stack([xyxy, conf, np.zeros(len(dets))]).reshape(-1, 6).view(_NumpyTensor)
        out = self.tracker.update(arr, None)
        if len(out) == 0:
            return np.zeros(0, int), np.zeros((0, 4))
        out = np.asarray(out, dtype=float)
        return out[:, 4].astype(int), np.column_stack([out[:, :2], out[:, 2:4] - out[:, :2]])


class Norfair:
    name = "norfair 2.3.0 (PyPI)"
    needs_image = False

    def __init__(self, distance_threshold: float = 0.7, hit_counter_max: int = 15,
                 initialization_delay: int | None = None):
        self.kw = dict(distance_threshold=distance_threshold, hit_counter_max=hit_counter_max,
                       initialization_delay=initialization_delay)

    def reset(self, fps: float) -> None:
        from norfair import Tracker

        self.tracker = Tracker(distance_function="iou", **self.kw)
        self._types = __import__("norfair").Detection

    def step(self, frame: int, dets: Detections, image):
        conf = np.clip(dets.scores / score_scale(), 0.0, 1.0)
        found = [self._types(np.array([[x, y], [x + w, y + h]]), scores=np.array([c, c]))
                 for (x, y, w, h), c in zip(dets.xywh, conf)]
        objs = self.tracker.update(detections=found)
        ids = np.array([o.id for o in objs], dtype=int)
        boxes = np.array([[o.estimate[0, 0], o.estimate[0, 1], o.estimate[1, 0] - o.estimate[0, 0],
                           o.estimate[1, 1] - o.estimate[0, 1]] for o in objs], dtype=float).reshape(-1, 4)
        return ids, boxes


# --- running and scoring ---------------------------------------------------------------------


class Data:
    """One sequence: cached detections, ground truth, fps, and (lazily) its frames."""

    def __init__(self, seq: dict, cache: Path, hog: HOGParams = HOGParams(), stability_cache: Path | None = None):
        self.seq = seq
        self.name = seq["name"]
        self.dets = cached_detections(seq, cache, hog, stability_cache=stability_cache)
        self.gt = read_gt(seq)
        self.fps = seq_fps(seq)
        self.frames = sorted(self.dets)

    def images(self):
        for frame in open_source(self.seq["source"], end=self.seq["end"]):
            yield frame.index, frame.image


def run_tracker(tracker, data: Data) -> tuple[dict[int, tuple[np.ndarray, np.ndarray]], float, int]:
    """frame -> (ids, xywh) of ``tracker`` on ``data``; wall seconds spent in its step calls;
    calls. CPU seconds of the step calls are added up in ``run_tracker.cpu``."""
    tracker.reset(data.fps)
    out, spent, cpu = {}, 0.0, 0.0
    images = data.images() if tracker.needs_image else ((f, None) for f in data.frames)
    for frame, image in images:
        dets = data.dets.get(frame, Detections.empty())
        began, began_cpu = time.perf_counter(), time.process_time()
        ids, boxes = tracker.step(frame, dets, image)
        spent += time.perf_counter() - began
        cpu += time.process_time() - began_cpu
        out[frame] = (np.asarray(ids, int), np.asarray(boxes, float).reshape(-1, 4))
    run_tracker.cpu = getattr(run_tracker, "cpu", 0.0) + cpu
    return out, spent, len(data.frames)


def accumulate(data: Data, result: dict[int, tuple[np.ndarray, np.ndarray]]):
    """py-motmetrics accumulator of one sequence at IoU 0.5."""
    import motmetrics as mm

    acc = mm.MOTAccumulator(auto_id=False)
    for frame in sorted(set(data.gt) | set(result)):
        gt_ids, gt_boxes = data.gt.get(frame, (np.zeros(0, int), np.zeros((0, 4))))
        ids, boxes = result.get(frame, (np.zeros(0, int), np.zeros((0, 4))))
        # motmetrics' own box IoU (its iou_matrix calls np.asfarray, gone in numpy 2), NaN = no pair
        iou = (mm.distances.boxiou(gt_boxes[:, None], boxes[None, :]) if len(gt_boxes) and len(boxes)
               else np.zeros((len(gt_boxes), len(boxes))))
        dist = np.where(iou >= 0.5, 1.0 - iou, np.nan)
        acc.update(gt_ids.tolist(), ids.tolist(), dist, frameid=frame)
    return acc


METRICS = ["mota", "idf1", "num_switches", "num_fragmentations", "num_false_positives", "num_misses"]


def score(accs: list, names: list[str]):
    """DataFrame of METRICS, one row per sequence plus OVERALL (py-motmetrics' own totals)."""
    import motmetrics as mm

    mh = mm.metrics.create()
    return mh.compute_many(accs, metrics=METRICS, names=names, generate_overall=True)


def evaluate(tracker, data: list[Data]):
    """(metrics per sequence + OVERALL + HELD-OUT (the sequences not tuned on), updates/s)."""
    accs, spent, calls = [], 0.0, 0
    for d in data:
        result, s, c = run_tracker(tracker, d)
        accs.append(accumulate(d, result))
        spent += s
        calls += c
    df = score(accs, [d.name for d in data])
    held = [a for a, d in zip(accs, data) if d.name not in TUNED_ON]
    if held:
        df.loc["HELD-OUT"] = score(held, [d.name for d in data if d.name not in TUNED_ON]).loc["OVERALL"]
    return df, calls / max(spent, 1e-9)


#: Kinds of ID switch (:func:`switch_kinds`), in the order the tables show them.
SWITCH_KINDS = ("new id after a gap", "id of another person", "back to its own earlier id (a double)")


def switch_kinds(data: Data, result: dict[int, tuple[np.ndarray, np.ndarray]]) -> list[dict]:
    """Every ID switch of ``result`` on ``data``: frame, ground-truth id, frames since that
    person was last matched (gap), and its kind: the id it switched to was never on a labelled
    person before (the person came back as someone new), was last on another labelled person
    (an id taken over: a crossing, or a merged box after an occlusion), or was this person's
    own earlier id (two tracks on one person, taking the boxes in turn)."""
    events = accumulate(data, result).mot_events
    frames = events.index.get_level_values(0)
    out = []
    for (frame, _), row in events[events.Type == "SWITCH"].iterrows():
        before = events[(events.OId == row.OId) & (frames < frame) & events.HId.notna()]
        gap = int(frame - before.index.get_level_values(0)[-1])
        held = events[(events.HId == row.HId) & (frames < frame) & events.OId.notna()]
        kind = (SWITCH_KINDS[0] if held.empty else SWITCH_KINDS[2] if held.OId.iloc[-1] == row.OId
                else SWITCH_KINDS[1])
        out.append({"frame": int(frame), "gt": int(row.OId), "gap": gap, "kind": kind})
    return out


def switches_table(tracker, upscales: list[float], cache: Path, stability_cache: Path | None) -> str:
    """Markdown: ``tracker``'s ID switches by kind, per sequence, summed over ``upscales``."""
    counts: dict[str, dict[str, int]] = {}
    for up in upscales:
        hog = HOGParams() if up == HOGParams().upscale else dataclasses.replace(HOGParams(), upscale=up)
        for seq in sequences():
            d = Data(seq, cache, hog, stability_cache=stability_cache)
            row = counts.setdefault(d.name, dict.fromkeys(SWITCH_KINDS, 0))
            for s in switch_kinds(d, run_tracker(tracker, d)[0]):
                row[s["kind"]] += 1
    ups = ", ".join(f"{u:g}" for u in upscales)
    lines = [f"**{tracker.name}: ID switches by kind, summed over hog.upscale {ups}**", "",
             "| sequence | " + " | ".join(SWITCH_KINDS) + " | all |", "|---" * (len(SWITCH_KINDS) + 2) + "|"]
    for name, row in list(counts.items()) + [("all", {k: sum(r[k] for r in counts.values()) for k in SWITCH_KINDS})]:
        lines.append(f"| {name} | " + " | ".join(str(row[k]) for k in SWITCH_KINDS) + f" | {sum(row.values())} |")
    return "\n".join(lines) + "\n"


def synthetic_speed(tracker, *, people: int = 10, frames: int = 500, seed: int = 0) -> tuple[float, float]:
    """Updates per wall second and per CPU second (``time.process_time``: on a shared machine
    the time the process actually ran) of ``tracker`` on 10 people walking across a 640x480
    frame (each detected with probability 0.9, boxes jittered by 2 px), with the frame for
    appearance."""
    rng = np.random.default_rng(seed)
    start = rng.uniform([20, 100], [560, 300], size=(people, 2))
    vel = rng.uniform(-2, 2, size=(people, 2))
    colours = rng.integers(0, 255, size=(people, 3))
    image = np.full((480, 640, 3), 100, np.uint8)
    tracker.reset(25.0)
    spent = spent_cpu = 0.0
    for f in range(1, frames + 1):
        pos = start + vel * f
        pos[:, 0] %= 600
        pos[:, 1] = np.clip(pos[:, 1], 0, 350)
        seen = rng.random(people) < 0.9
        boxes = np.column_stack([pos, np.full(people, 40.0), np.full(people, 110.0)])[seen]
        boxes[:, :2] += rng.normal(0, 2, size=(len(boxes), 2))
        frame_image = image.copy() if tracker.needs_image else None
        if frame_image is not None:
            for (x, y, w, h), c in zip(boxes.astype(int), colours[seen]):
                frame_image[max(y, 0):y + h, max(x, 0):x + w] = c
        dets = Detections(boxes, rng.uniform(0.5, 3.0, len(boxes)))
        began, cpu = time.perf_counter(), time.process_time()
        tracker.step(f, dets, frame_image)
        spent += time.perf_counter() - began
        spent_cpu += time.process_time() - cpu
    return frames / spent, frames / spent_cpu


def table(rows: list[tuple[str, object, float]], sequences_: list[str], recorded: list[str] = ()) -> str:
    """Markdown: one block per sequence and overall; each tracker a row (``recorded``: trackers
    shown with their RECORDED figures)."""
    lines = []
    for name in sequences_ + ["HELD-OUT", "OVERALL"]:
        tuned = " (tuned on)" if name in TUNED_ON else ""
        label = {"OVERALL": "overall (4 sequences)",
                 "HELD-OUT": "held out (the 2 sequences not tuned on)"}.get(name, name + tuned)
        lines += [f"**{label}**", "", "| tracker | MOTA | IDF1 | ID switches | fragmentations | FP | misses |",
                  "|---|---|---|---|---|---|---|"]
        for tname, df, _ in rows:
            r = df.loc[name]
            lines.append(f"| {tname} | {100 * r['mota']:.1f} | {100 * r['idf1']:.1f} | {int(r['num_switches'])} | "
                         f"{int(r['num_fragmentations'])} | {int(r['num_false_positives'])} | {int(r['num_misses'])} |")
        for tname in recorded:
            mota, idf1, sw, frag, fp, miss = RECORDED[tname][name]
            lines.append(f"| {tname}, recorded | {mota:.1f} | {idf1:.1f} | {sw} | {frag} | {fp} | {miss} |")
        lines.append("")
    return "\n".join(lines)


def installed(tracker) -> bool:
    """bytetracker and norfair are benchmark-only extras: absent, they are not run."""
    module = {ByteTrackPyPI: "bytetracker", Norfair: "norfair"}.get(type(tracker))
    if module is None:
        return True
    import importlib.util

    return importlib.util.find_spec(module) is not None


def all_trackers(tuned: dict | None = None) -> list:
    tuned = tuned or {}
    trackers = [Paper(), Ours(tuned.get("ours", TrackingParams())),
                ByteTrackPyPI(**tuned.get("bytetracker", {})), Norfair(**tuned.get("norfair", {}))]
    return [t for t in trackers if installed(t)]


#: Figures of the trackers not installed here, as last measured by this benchmark on the same
#: default HOG detections (``RECORDED_BOXES`` boxes): per sequence MOTA, IDF1, ID switches,
#: fragmentations, FP, misses; then the sweep's IDF1 overall, IDF1 held out, MOTA overall (mean,
#: min, max, in %) and ID switches overall (mean, min, max).
RECORDED_BOXES = 2987
RECORDED = {
    ByteTrackPyPI.name: {
        "pets09-s3mf1": (76.0, 86.6, 1, 21, 14, 134), "tud-campus": (25.3, 38.8, 0, 16, 7, 261),
        "tud-stadtmitte": (57.1, 60.8, 6, 32, 45, 445), "pets09-s2l1": (68.5, 66.1, 12, 69, 79, 445),
        "HELD-OUT": (63.9, 64.0, 18, 101, 124, 890), "OVERALL": (62.2, 66.1, 19, 138, 145, 1285),
        "sweep": ((64.6, 61.7, 66.3), (62.5, 59.1, 64.6), (60.8, 58.3, 62.5), (21, 13, 28)),
    },
    Norfair.name: {
        "pets09-s3mf1": (77.4, 87.8, 0, 10, 24, 116), "tud-campus": (39.3, 55.3, 4, 8, 21, 193),
        "tud-stadtmitte": (57.6, 65.2, 9, 18, 61, 420), "pets09-s2l1": (69.1, 59.6, 15, 29, 165, 345),
        "HELD-OUT": (64.5, 61.7, 24, 47, 226, 765), "OVERALL": (64.2, 65.6, 28, 65, 271, 1074),
        "sweep": ((61.5, 58.8, 65.6), (58.3, 54.6, 61.7), (62.9, 61.1, 64.2), (32, 27, 35)),
    },
}


def recorded_missing() -> list[str]:
    """Names of the trackers with recorded figures that are not installed here."""
    return [t.name for t in (ByteTrackPyPI(), Norfair()) if not installed(t)]


#: Competitors' settings, tuned on TUNED_ON like ours (``--tune``); defaults are their READMEs'.
TUNED = {
    # track_thresh 0.1-0.45 x match_thresh 0.8-0.99 x track_buffer 25/60 tried: all boxes "high".
    "bytetracker": {"track_thresh": 0.1, "track_buffer": 25, "match_thresh": 0.95},
    # distance_threshold 0.7-0.99 x hit_counter_max 4-30 x initialization_delay 1/2/default tried.
    "norfair": {"distance_threshold": 0.9, "hit_counter_max": 4, "initialization_delay": 2},
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=Path("/tmp/identity"))
    ap.add_argument("--stability-cache", type=Path, default=None,
                    help="benchmarks/stability.py's HOG cache folder (its --cache/hog), reused when it has a sequence")
    ap.add_argument("--upscales", nargs="*", type=float, default=[1.48, 1.49, 1.50, 1.51, 1.52],
                    help="also score every tracker on the detections at each hog.upscale (the trust sweep)")
    ap.add_argument("--detections-only", action="store_true", help="only fill the detection cache")
    ap.add_argument("--readme", type=Path, help="replace this file's '## Person tracker' section")
    ap.add_argument("--set", action="append", default=[], metavar="tracking.FIELD=VALUE",
                    help="override one of our tracker's parameters (repeatable)")
    ap.add_argument("--switches", action="store_true",
                    help="only print our tracker's ID switches by kind over --upscales, and each one at the default")
    args = ap.parse_args(argv)
    from groupleader.pipeline.params import AnalyzeParams

    if any(not kv.startswith("tracking.") for kv in args.set):
        ap.error("--set takes tracking.FIELD=VALUE only")
    ours = AnalyzeParams().with_overrides(dict(kv.split("=", 1) for kv in args.set)).tracking
    tuned = {**TUNED, "ours": ours}
    if args.switches:
        tracker = Ours(ours)
        print(switches_table(tracker, args.upscales or [HOGParams().upscale], args.cache, args.stability_cache))
        for seq in sequences():
            d = Data(seq, args.cache, stability_cache=args.stability_cache)
            for s in switch_kinds(d, run_tracker(tracker, d)[0]):
                print(f"{d.name} frame {s['frame']}: person {s['gt']}, unmatched {s['gap']} frames: {s['kind']}")
        return 0
    data = []
    for seq in sequences():
        data.append(Data(seq, args.cache, stability_cache=args.stability_cache))
        n = sum(len(d) for d in data[-1].dets.values())
        print(f"{seq['name']}: {len(data[-1].dets)} frames, {n} boxes, {data[-1].fps:g} fps", flush=True)
    if args.detections_only:
        return 0
    rows, cpu_ups = [], []
    for tracker in all_trackers(tuned):
        run_tracker.cpu = 0.0
        df, ups = evaluate(tracker, data)
        rows.append((tracker.name, df, ups))
        cpu_ups.append(sum(len(d.frames) for d in data) / max(run_tracker.cpu, 1e-9))
        print(tracker.name, f"{ups:.0f} updates/s", flush=True)
    text = (f"Detections: HOG at the default parameters (hog.upscale {HOGParams().upscale}), "
            f"{sum(len(v) for d in data for v in d.dets.values())} boxes on {sum(len(d.dets) for d in data)} frames.\n\n")
    boxes = sum(len(v) for d in data for v in d.dets.values())
    # Recorded figures hold only for the detections they were measured on.
    recorded = recorded_missing() if boxes == RECORDED_BOXES else []
    if recorded:
        text += (f"Not installed here, so shown as last recorded on these same {boxes} detections: "
                 f"{', '.join(recorded)}.\n\n")
    text += table(rows, [d.name for d in data], recorded)
    if args.upscales:
        sweep: dict[str, list] = {r[0]: [] for r in rows}
        for up in args.upscales:
            hog = HOGParams() if up == HOGParams().upscale else dataclasses.replace(HOGParams(), upscale=up)
            sub = [Data(seq, args.cache, hog, stability_cache=args.stability_cache) for seq in sequences()]
            for tracker in all_trackers(tuned):
                df, _ = evaluate(tracker, sub)
                sweep[tracker.name].append(df)
            print(f"upscale {up} done", flush=True)
        text += "\n" + sweep_table(sweep, args.upscales, recorded) + "\n"
    paper_ups = rows[0][2]
    speed = ["| tracker | real sequences: updates/s (wall) | x paper | per CPU second | x paper | "
             "10 people, synthetic: updates/s (wall) | x paper | per CPU second | x paper |",
             "|---|---|---|---|---|---|---|---|---|"]
    synth = [synthetic_speed(t) for t in all_trackers(tuned)]
    for (tname, _, ups), cu, (wall, cpu) in zip(rows, cpu_ups, synth):
        speed.append(f"| {tname} | {ups:,.0f} | {ups / paper_ups:.2f} | {cu:,.0f} | {cu / cpu_ups[0]:.2f} | "
                     f"{wall:,.0f} | {wall / synth[0][0]:.2f} | {cpu:,.0f} | {cpu / synth[0][1]:.2f} |")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    text += "\n" + "\n".join(speed) + f"\n\nLoad average when measured: {load:.1f} on {os.cpu_count()} CPUs.\n"
    print(text)
    if args.readme is not None:
        _write_readme(args.readme, text)
    return 0


def sweep_table(sweep: dict[str, list], upscales: list[float], recorded: list[str] = ()) -> str:
    """Markdown: each tracker's overall and held-out IDF1, MOTA and ID switches over the
    hog.upscale sweep as mean / min / max."""
    ups = ", ".join(f"{u:g}" for u in upscales)
    lines = [f"**Over hog.upscale {ups}** (each tracker on the detections of each; mean / min / max)", "",
             "| tracker | IDF1 overall | IDF1 held out | MOTA overall | ID switches overall |", "|---|---|---|---|---|"]

    def mmm(values, pct=True):
        v = np.array(values, float) * (100 if pct else 1)
        fmt = "{:.1f}" if pct else "{:.0f}"
        return " / ".join(fmt.format(x) for x in (v.mean(), v.min(), v.max()))

    for name, dfs in sweep.items():
        lines.append(f"| {name} | {mmm([d.loc['OVERALL', 'idf1'] for d in dfs])} | "
                     f"{mmm([d.loc['HELD-OUT', 'idf1'] for d in dfs])} | {mmm([d.loc['OVERALL', 'mota'] for d in dfs])} | "
                     f"{mmm([d.loc['OVERALL', 'num_switches'] for d in dfs], pct=False)} |")
    for name in recorded:
        cells = [" / ".join(f"{x:.1f}" for x in v) for v in RECORDED[name]["sweep"][:3]]
        cells.append(" / ".join(f"{x:.0f}" for x in RECORDED[name]["sweep"][3]))
        lines.append(f"| {name}, recorded | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_readme(path: Path, body: str) -> None:
    import cv2

    machine = f"{os.cpu_count()} CPUs (nproc), {platform.processor() or platform.machine()}; Python {platform.python_version()}, OpenCV {cv2.__version__}"
    section = ("## Person tracker\n\n" + (__doc__.split("\n\n")[1].replace("\n", " ")) + "\n\n"
               "Command: `PYTHONPATH=. nice python benchmarks/identity.py --stability-cache /tmp/stable/hog "
               "--cache /tmp/identity/cache --readme benchmarks/README.md` (the stability cache only saves HOG time)  \n"
               f"Machine: {machine}  \nTuned on: {', '.join(TUNED_ON)}; no parameter value was chosen on the other "
               "two (they were read to find where identities switch, so hog.upscale 1.51 and 1.52 are the "
               "points no choice looked at).\n\n" + body)
    text = path.read_text()
    pattern = re.compile(r"## Person tracker\n.*?(?=\n## |\Z)", re.S)
    text = pattern.sub(lambda m: section, text) if pattern.search(text) else text.rstrip() + "\n\n" + section
    path.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
