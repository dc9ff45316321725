"""Leader tracker benchmark: our DSST (groupleader.track.dsst) against dlib's correlation_tracker.

For every ground-truth track of at least ``--min-length`` consecutive frames in the shared real
sequences, both trackers start on the track's first box and follow it to its end, side by side in
one run (each frame is decoded once). Metrics pool the tracked frames (all but the first) of a
sequence / of all sequences:

- success AUC: mean over 21 IoU thresholds 0, 0.05, .., 1 of the fraction of frames with IoU > t
  (the OTB success plot's area);
- precision@20: fraction of frames whose box centre is within 20 px of the ground truth;
- mean IoU;
- updates per second, timing only the ``update`` calls (dlib gets its RGB frame prepared outside
  the timer, ours the BGR frame as the pipeline delivers it).

Usage (from the repository root):

    PYTHONPATH=. python benchmarks/tracker.py [--shared ../shared] [--readme benchmarks/README.md]

With ``--readme`` the "## Leader tracker" section of that file is replaced by the results.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.types import Detections
from groupleader.detect.motion import MotionDetector, box_motion
from groupleader.io.sources import open_source
from groupleader.pipeline.params import AnalyzeParams
from groupleader.track.dsst import DSSTTracker
from groupleader.track.leader import TrackCheck
from groupleader.track.matching import Matcher
from groupleader.track.params import DSSTParams, LeaderCheckParams

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hog_cache import detections as hog_detections

SEQUENCES = {
    "pets09-s3mf1": "img",
    "pets09-s2l1": "img1",
    "tud-campus": "img1",
    "tud-stadtmitte": "TUD-Stadtmitte.mp4",
}
THRESHOLDS = np.linspace(0.0, 1.0, 21)


def frames(folder: Path, source: str):
    """Yield (1-based index, BGR image) of an image folder or a video file (the tool's own reader)."""
    for frame in open_source(folder / source):
        yield frame.index, frame.image


def gt_runs(gt_file: Path, n_frames: int, min_length: int) -> list[dict[int, np.ndarray]]:
    """Runs of consecutive frames per ground-truth id, of >= min_length frames: frame -> box."""
    rows = np.loadtxt(gt_file, delimiter=",", ndmin=2)
    by_id: dict[int, dict[int, np.ndarray]] = defaultdict(dict)
    for r in rows:
        f = int(r[0])
        if 1 <= f <= n_frames:
            by_id[int(r[1])][f] = r[2:6].astype(float)
    runs = []
    for tid in sorted(by_id):
        fr = sorted(by_id[tid])
        start = 0
        for k in range(1, len(fr) + 1):
            if k == len(fr) or fr[k] != fr[k - 1] + 1:
                if k - start >= min_length:
                    runs.append({f: by_id[tid][f] for f in fr[start:k]})
                start = k
    return runs


def iou(a, b) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    iw = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    ih = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = iw * ih
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def centre_error(a, b) -> float:
    return float(np.hypot(a[0] + a[2] / 2 - b[0] - b[2] / 2, a[1] + a[3] / 2 - b[1] - b[3] / 2))


def count_frames(folder: Path, source: str) -> int:
    path = folder / source
    if path.is_dir():
        return sum(1 for p in path.iterdir() if p.suffix.lower() in (".jpg", ".png"))
    cap = cv2.VideoCapture(str(path))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    return n


def evidence(folder: Path, source: str, cache: Path, run: Path | None = None):
    """What the pipeline knows on each frame, without ground truth: person boxes with track ids
    and the three-frame motion mask (packed bits; None on the last frame). The boxes are those a
    run folder's detections.csv gives (``run``: exactly what the pipeline hands the leader
    tracker, HOG boxes after matching and the activeness filter), else cached HOG boxes matched
    here. Returns ({frame: (xywh (N, 4), ids (N,))}, {frame: packed mask}, mask shape)."""
    people = {}
    if run is not None:
        from groupleader.evaluation.run import read_detections

        dets = read_detections(run)
        for f in np.unique(dets.frame):
            sel = dets.frame == f
            people[int(f)] = (dets.xywh[sel], dets.track_ids[sel])
    else:
        table, _ = hog_detections(folder, source, cache)
        matcher = Matcher()
        for f in sorted(table):
            xywh, scores = table[f]
            matched = matcher.update(Detections(xywh, scores), f)
            people[f] = (matched.xywh, matched.track_ids)
    motion = MotionDetector()
    masks, shape, previous = {}, None, None
    for index, img in frames(folder, source):
        motion.update(img)
        if previous is not None and motion.last_mask is not None:
            masks[previous] = np.packbits(motion.last_mask > 0)
            shape = motion.last_mask.shape
        previous = index
    return people, masks, shape


def run_sequence(folder: Path, source: str, *, min_length: int, params: DSSTParams, use_dlib: bool,
                 check: LeaderCheckParams = LeaderCheckParams(), cache: Path = Path("/tmp/lead/hog"),
                 run: Path | None = None):
    import dlib

    runs = gt_runs(folder / "gt" / "gt.txt", count_frames(folder, source), min_length)
    people, masks, shape = evidence(folder, source, cache, run)
    person_tracker = run is not None and evidence_from_person_tracker(run)
    starts = defaultdict(list)
    for k, run in enumerate(runs):
        starts[min(run)].append(k)
    active: dict[int, tuple] = {}
    out = {"ours": defaultdict(list), "dlib": defaultdict(list)}
    for index, img in frames(folder, source):
        boxes, ids = people.get(index, (np.zeros((0, 4)), np.zeros(0, int)))
        mask = np.unpackbits(masks[index])[: shape[0] * shape[1]].reshape(shape) if index in masks else None
        rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB) if use_dlib else None
        for k in list(active):
            run, ours, theirs, checker, leader_id = active[k]
            if index not in run:
                del active[k]
                continue
            gt = run[index]
            t0 = time.perf_counter()
            box, confidence = ours.update(img)
            out["ours"]["time"].append(time.perf_counter() - t0)
            out["ours"]["psr"].append(confidence)
            out["ours"]["iou"].append(iou(box, gt))
            share = None if mask is None else float(box_motion(mask, np.array([box]))[0])
            # Appearance of the tracked box and of every person box well away from it (the only
            # ones the check may ask about), kept with the rest so thresholds can be replayed.
            looks = {tuple(map(float, box)): ours.similarity(img, box), "likeness": ours.likeness(img, box)}
            for b in boxes:
                if iou(b, box) < 0.1:
                    looks[tuple(map(float, b))] = ours.similarity(img, b)
            out["ours"]["evidence"].append((k, box, confidence, boxes, ids, leader_id, share, looks))
            out["ours"]["flag"].append(checker.update(box, confidence, boxes=boxes, track_ids=ids,
                                                      leader_id=leader_id, motion=share,
                                                      appearance=lambda b, looks=looks: looks[tuple(map(float, b))],
                                                      likeness=lambda b, looks=looks: looks["likeness"],
                                                      frame_shape=img.shape[:2]))
            out["ours"]["err"].append(centre_error(box, gt))
            if theirs is not None:
                t0 = time.perf_counter()
                theirs.update(rgb)
                out["dlib"]["time"].append(time.perf_counter() - t0)
                p = theirs.get_position()
                dbox = (p.left(), p.top(), p.width(), p.height())
                out["dlib"]["iou"].append(iou(dbox, gt))
                out["dlib"]["err"].append(centre_error(dbox, gt))
        for k in starts.get(index, []):
            x, y, w, h = runs[k][index]
            ours = DSSTTracker(params=params)
            ours.init(img, (x, y, w, h))
            theirs = None
            if use_dlib:
                theirs = dlib.correlation_tracker()
                theirs.start_track(rgb, dlib.drectangle(x, y, x + w, y + h))
            # The person track the pipeline would know the target by: the matched HOG box that
            # overlaps the starting box best (IoU >= 0.5), if any.
            leader_id = None
            if len(boxes):
                overlap = [iou(b, (x, y, w, h)) for b in boxes]
                if max(overlap) >= 0.5:
                    leader_id = int(ids[int(np.argmax(overlap))])
            checker = TrackCheck(params=check, psr_threshold=params.psr_threshold, person_tracker=person_tracker)
            active[k] = (runs[k], ours, theirs, checker, leader_id)
    out["ours"]["person_tracker"] = person_tracker
    out["ours"]["shape"] = img.shape[:2]
    return len(runs), out


def evidence_from_person_tracker(run: Path) -> bool:
    """Did the run folder's track ids come from the Kalman person tracker (its params.json)?"""
    import json

    from groupleader.track.tracking import tracker_kind

    params = AnalyzeParams.from_dict(json.loads((run / "params.json").read_text())["params"])
    return tracker_kind(params.matching, params.roles.mode) == "kalman"


def metrics(res) -> dict[str, float]:
    ious = np.asarray(res["iou"])
    errs = np.asarray(res["err"])
    if len(ious) == 0:
        return {"auc": float("nan"), "p20": float("nan"), "miou": float("nan"), "ups": float("nan"), "n": 0}
    return {
        "auc": float(np.mean([(ious > t).mean() for t in THRESHOLDS])),
        "p20": float((errs <= 20).mean()),
        "miou": float(ious.mean()),
        "ups": len(res["time"]) / max(sum(res["time"]), 1e-12),
        "n": len(ious),
    }


#: The failure detector before the integrity checks: PSR below DSSTParams' old default, 5.
BEFORE_PSR = 5.0
#: Sequences the integrity thresholds (LeaderCheckParams) were tuned on; the others are unseen.
TUNED_ON = ("pets09-s3mf1", "tud-stadtmitte")


def replay(res, check: LeaderCheckParams, psr_threshold: float, frame_shape=None) -> list:
    """The check's per-frame verdicts again from the kept evidence, with other thresholds.
    frame_shape: the frames' (H, W) when the dump does not keep it (dumps made before it did)."""
    checkers, flags = {}, []
    person_tracker = res.get("person_tracker", False)
    frame_shape = res.get("shape", frame_shape)
    for k, box, confidence, boxes, ids, leader_id, share, looks in res["evidence"]:
        checker = checkers.setdefault(k, TrackCheck(params=check, psr_threshold=psr_threshold,
                                                    person_tracker=person_tracker))
        flags.append(checker.update(box, confidence, boxes=boxes, track_ids=ids, leader_id=leader_id, motion=share,
                                    appearance=lambda b, looks=looks: looks[tuple(map(float, b))],
                                    likeness=(lambda b, looks=looks: looks["likeness"]) if "likeness" in looks else None,
                                    frame_shape=frame_shape))
    return flags


def _sticky(tracks, flagged) -> np.ndarray:
    """Once flagged, flagged for the rest of its track (the pipeline's lost, never re-acquired)."""
    out, seen = flagged.copy(), set()
    for i, (k, f) in enumerate(zip(tracks, flagged)):
        if f:
            seen.add(k)
        out[i] = k in seen
    return out


def detector_scores(res, psr_threshold: float, flags=None) -> dict[str, dict[str, float]]:
    """Failure detection on the free-running DSST: failures are frames with IoU < 0.1 to the
    ground truth; recall = flagged failures / failures, false alarms = flagged other frames /
    other frames. ``psr``: PSR < 5 alone (the detector before); ``check``: the integrity check
    (TrackCheck, with PSR < ``psr_threshold``); ``... sticky``: a flag lasts to the track's end."""
    ious = np.asarray(res["iou"])
    if len(ious) == 0:
        return {}
    fail = ious < 0.1
    tracks = [e[0] for e in res["evidence"]]
    flags = res["flag"] if flags is None else flags
    verdicts = {"psr": np.asarray(res["psr"]) < BEFORE_PSR,
                "check": np.array([f is not None for f in flags])}
    verdicts["psr sticky"] = _sticky(tracks, verdicts["psr"])
    verdicts["check sticky"] = _sticky(tracks, verdicts["check"])
    out = {}
    for name, v in verdicts.items():
        out[name] = {"recall": float(v[fail].mean()) if fail.any() else float("nan"),
                     "false_alarm": float(v[~fail].mean()) if (~fail).any() else float("nan"),
                     "failures": int(fail.sum()), "frames": int(len(fail))}
    reasons = defaultdict(int)
    for f in flags:
        if f is not None:
            reasons[f] += 1
    out["reasons"] = dict(sorted(reasons.items()))
    return out


def detector_table(name: str, d: dict) -> str:
    if not d:
        return ""
    tuned = " (tuned on)" if name in TUNED_ON else (" (not tuned on)" if name in SEQUENCES else "")
    lines = [f"Failure detector, **{name}**{tuned}: {d['psr']['failures']} failure frames (IoU < 0.1) of "
             f"{d['psr']['frames']}; flags by reason: {d['reasons']}", "",
             "| detector | recall | false alarms (share of on-target frames) |", "|---|---|---|"]
    for key, label in (("psr", "PSR < 5 (before)"), ("check", "integrity check (after)"),
                       ("psr sticky", "PSR < 5, sticky to track end"), ("check sticky", "check, sticky to track end")):
        lines.append(f"| {label} | {d[key]['recall']:.3f} | {d[key]['false_alarm'] * 100:.2f} % |")
    return "\n".join(lines) + "\n"


def table(name: str, n_tracks: int, m: dict[str, dict]) -> str:
    o, d = m["ours"], m.get("dlib")
    lines = [f"**{name}** ({n_tracks} tracks, {o['n']} tracked frames)", "",
             "| tracker | success AUC | precision@20px | mean IoU | updates/s |", "|---|---|---|---|---|"]
    lines.append(f"| ours (groupleader.track.dsst) | {o['auc']:.3f} | {o['p20']:.3f} | {o['miou']:.3f} | {o['ups']:.0f} |")
    if d and d["n"]:
        lines.append(f"| dlib correlation_tracker | {d['auc']:.3f} | {d['p20']:.3f} | {d['miou']:.3f} | {d['ups']:.0f} |")
        lines.append(f"| ours / dlib | {o['auc'] / d['auc']:.2f} | {o['p20'] / d['p20']:.2f} | "
                     f"{o['miou'] / d['miou']:.2f} | {o['ups'] / d['ups']:.2f} |")
    return "\n".join(lines) + "\n"


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} CPUs (nproc), {model}; Python {platform.python_version()}, OpenCV {cv2.__version__}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[1].parent / "shared"))
    ap.add_argument("--min-length", type=int, default=50)
    ap.add_argument("--no-dlib", action="store_true", help="ours only (quick tuning)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="override a DSSTParams field, e.g. --set cell_size=2")
    ap.add_argument("--check", action="append", default=[], metavar="FIELD=VALUE",
                    help="override a LeaderCheckParams field, e.g. --check still_frames=10")
    ap.add_argument("--cache", default="/tmp/lead/hog", help="HOG detections cache (benchmarks/hog_cache.py)")
    ap.add_argument("--evidence", help="runs root whose <sequence>/detections.csv gives the person boxes "
                                       "(default: cached HOG boxes, matched here)")
    ap.add_argument("--only", action="append", default=[], help="this sequence only (repeatable)")
    ap.add_argument("--dump", help="keep each sequence's per-frame evidence in this pickle")
    ap.add_argument("--replay", help="only the failure-detector tables, from a --dump pickle")
    ap.add_argument("--readme", help="replace the '## Leader tracker' section of this markdown file")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, value = item.split("=", 1)
        overrides[key] = type(getattr(DSSTParams(), key))(float(value) if "." in value else int(value))
    params = DSSTParams(**overrides)
    check_overrides = {}
    for item in args.check:
        key, value = item.split("=", 1)
        check_overrides[f"leader.{key}"] = value
    check = AnalyzeParams().with_overrides(check_overrides).leader  # the CLI's coercion ("none": off)
    if args.replay:
        import pickle

        dumped = pickle.loads(Path(args.replay).read_bytes())
        pooled = defaultdict(list)
        for name, res in dumped.items():
            first = next(frames(Path(args.shared) / "datasets" / name, SEQUENCES[name]), None)
            flags = replay(res, check, params.psr_threshold, None if first is None else first[1].shape[:2])
            print(detector_table(name, detector_scores(res, params.psr_threshold, flags)))
            for key in ("iou", "psr"):
                pooled[key].extend(res[key])
            pooled["evidence"].extend(((name, e[0]), *e[1:]) for e in res["evidence"])  # tracks per sequence
            pooled["flag"].extend(flags)
        print(detector_table("overall", detector_scores(pooled, params.psr_threshold)))
        return 0
    datasets = Path(args.shared) / "datasets"
    if not datasets.is_dir():
        print(f"no datasets at {datasets}", file=sys.stderr)
        return 2
    pooled = {"ours": defaultdict(list), "dlib": defaultdict(list)}
    parts, detect_parts, total_tracks, dumped = [], [], 0, {}
    for name, source in SEQUENCES.items():
        folder = datasets / name
        if not folder.is_dir() or (args.only and name not in args.only):
            continue
        n_tracks, res = run_sequence(folder, source, min_length=args.min_length, params=params,
                                     use_dlib=not args.no_dlib, check=check, cache=Path(args.cache),
                                     run=Path(args.evidence) / name if args.evidence else None)
        total_tracks += n_tracks
        for who in res:
            for key, vals in res[who].items():
                if key == "person_tracker":
                    continue
                if key == "evidence":  # track numbers restart in every sequence
                    vals = [((name, e[0]), *e[1:]) for e in vals]
                pooled[who][key].extend(vals)
        dumped[name] = {key: res["ours"][key] for key in ("iou", "psr", "evidence", "flag", "person_tracker", "shape")}
        parts.append(table(name, n_tracks, {w: metrics(r) for w, r in res.items()}))
        detect_parts.append(detector_table(name, detector_scores(res["ours"], params.psr_threshold)))
        print(parts[-1], detect_parts[-1], sep="\n", flush=True)
    parts.append(table("overall", total_tracks, {w: metrics(r) for w, r in pooled.items()}))
    detect_parts.append(detector_table("overall", detector_scores(pooled["ours"], params.psr_threshold)))
    print(parts[-1], detect_parts[-1], sep="\n")
    if args.dump:
        import pickle

        Path(args.dump).write_bytes(pickle.dumps(dumped))
    if args.readme:
        cmd = "PYTHONPATH=. python benchmarks/tracker.py" + "".join(f" --set {s}" for s in args.set)
        section = ("## Leader tracker\n\n"
                   "DSST (paper 5.1) against dlib's `correlation_tracker`, both started on the first box of "
                   f"every ground-truth track of >= {args.min_length} consecutive frames and run to its end; "
                   "metrics pool the tracked frames. Success AUC: mean over IoU thresholds 0..1 (21) of "
                   "the fraction of frames above; precision: centre error <= 20 px; updates/s times only "
                   "the update calls.\n\n"
                   f"Command: `{cmd} --readme benchmarks/README.md`  \n"
                   f"Machine: {machine()}  \nParams: `{params}`\n\n" + "\n".join(parts))
        path = Path(args.readme)
        text = path.read_text() if path.exists() else "# Benchmarks\n"
        pattern = re.compile(r"^## Leader tracker\n.*?(?=^## |\Z)", re.S | re.M)
        if pattern.search(text):
            text = pattern.sub(lambda _: section + "\n", text)
        else:
            text = text.rstrip("\n") + "\n\n" + section
        path.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
