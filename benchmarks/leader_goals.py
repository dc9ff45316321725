"""Leader track integrity goals on whole pipeline runs: overlap against dlib, boxes left on nobody.

For every video of the real manifest (datasets/real.toml) and of the synthetic scenes
(datasets/synthetic), for each role logic given, the pipeline is run (HOG detections cached by
benchmarks/hog_cache.py, so only the stateful stages run again) or an existing run folder is read
(``--no-run``), and scored against the ground truth:

- **Overlap protocol.** Frames scored: every labelled frame with a ground-truth leader (the
  roles file's leader; the first listed if several) from the first frame on which leader.csv
  reports a box, to the video's end (its manifest ``end``). ``mean IoU (lost = 0)`` scores the
  frames without a reported box (``lost`` / ``none``, or the old ``lost`` flag) as 0;
  ``mean IoU (reported)`` leaves them out, with ``reported`` the share of scored frames that
  have a box. dlib's ``correlation_tracker`` is started from the same first leader box on the
  same frame and run to the end, never lost: its mean IoU over the same frames is the reference
  (goal: ours (lost = 0) >= dlib on every sequence).
- **Boxes left on nobody.** A reported leader box (not lost) "rests where no person is" on a
  frame when its IoU with every labelled person box of that frame (MOT rows flagged not
  considered included: they are people) is below 0.1 (the failure threshold of
  benchmarks/tracker.py). The longest run of consecutive such frames is reported
  (goal: at most 25).

    PYTHONPATH=. python benchmarks/leader_goals.py --roles paper --roles ours --runs /tmp/lead/goals/after
    PYTHONPATH=. python benchmarks/leader_goals.py --roles paper --runs /tmp/lead/before --no-run --real-only
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.leader import leader_scores
from groupleader.evaluation.manifest import read_manifest
from groupleader.evaluation.run import LeaderTrack, read_leader
from groupleader.io.sources import open_source
from groupleader.pipeline.runner import run_params

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hog_cache import detections as hog_detections
from hog_cache import image_hash

ROOT = Path(__file__).resolve().parents[1]
SYNTHETIC = ("transitory", "stationary-soft", "stationary-hard", "all-move", "cameraman", "false-positive")
#: Consecutive frames a box may rest on nobody before it must be marked lost (the goal).
REST_LIMIT = 25


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(4,) box against (N, 4) boxes -> (N,) IoU."""
    iw = np.clip(np.minimum(a[0] + a[2], b[:, 0] + b[:, 2]) - np.maximum(a[0], b[:, 0]), 0, None)
    ih = np.clip(np.minimum(a[1] + a[3], b[:, 1] + b[:, 3]) - np.maximum(a[1], b[:, 1]), 0, None)
    inter = iw * ih
    union = a[2] * a[3] + b[:, 2] * b[:, 3] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)


class _Videos:
    """(name, source path, gt path, roles path or None, start, end) of the videos scored."""

    @staticmethod
    def real():
        manifest = read_manifest(ROOT / "datasets" / "real.toml")
        return [(v.name, Path(v.source), Path(v.gt), v.roles, v.start, v.end, v) for v in manifest.videos]

    @staticmethod
    def synthetic():
        base = ROOT / "datasets" / "synthetic"
        return [(name, base / name / "video.mp4", base / name / "gt.csv", None, 1, None, None) for name in SYNTHETIC]


def cached_detector_factory(tables: dict):
    from groupleader.core.types import Detections
    from groupleader.detect.people import PeopleDetector

    class Cached(PeopleDetector):
        def detect(self, image):
            hit = tables.get(image_hash(image))
            if hit is None:
                return super().detect(image)
            return Detections(hit[0].copy(), hit[1].copy())

    return Cached


def run_all(videos, modes, runs: Path, cache: Path, overrides: dict | None = None) -> None:
    import groupleader.pipeline.video as pipeline
    from groupleader.pipeline.params import AnalyzeParams

    tables = {}
    for _name, source, *_ in videos:
        folder, leaf = source.parent, source.name
        table, hashes = hog_detections(folder, leaf, cache)
        for h, f in hashes.items():
            tables[h] = table[f]
    pipeline.PeopleDetector = cached_detector_factory(tables)
    for mode in modes:
        for name, source, _gt, _roles, start, end, spec in videos:
            params = (run_params(spec, roles_mode=mode) if spec is not None
                      else AnalyzeParams().with_overrides({"roles.mode": mode}))
            params = params.with_overrides(overrides or {})
            out = runs / mode / name
            pipeline.analyze(source, out_dir=out, params=params, progress=False, start=start, end=end)
            print(f"ran {mode} {name} -> {out}", flush=True)


def dlib_track(source: Path, first_frame: int, box: np.ndarray, start: int, end: int | None) -> LeaderTrack:
    """dlib's correlation_tracker from ``box`` on ``first_frame`` to the end: a LeaderTrack."""
    import dlib

    tracker, rows = None, []
    for frame in open_source(source, start=max(start, first_frame), end=end):
        rgb = cv2.cvtColor(frame.image, cv2.COLOR_BGR2RGB)
        if tracker is None:
            x, y, w, h = (float(v) for v in box)
            tracker = dlib.correlation_tracker()
            tracker.start_track(rgb, dlib.drectangle(x, y, x + w, y + h))
            rows.append((frame.index, x, y, w, h))
            continue
        tracker.update(rgb)
        p = tracker.get_position()
        rows.append((frame.index, p.left(), p.top(), p.width(), p.height()))
    arr = np.array(rows, float).reshape(-1, 5)
    n = len(arr)
    return LeaderTrack(Path("dlib"), arr[:, 0].astype(int), arr[:, 1:], np.zeros(n, bool), np.full((n, 2), np.nan),
                       np.full(n, "tracker", dtype=object), np.zeros(0, int), np.zeros(0, int))


def people_boxes(gt_path: Path, gt) -> dict[int, list]:
    """Every labelled person box by frame. MOT gt.txt rows flagged "not considered" (its 7th
    column 0: people the benchmark does not score, e.g. far in the background) are people too,
    so they are read from the file itself, not from the scored ground truth."""
    by_frame: dict[int, list] = {}
    if gt_path.name == "gt.txt":
        rows = np.loadtxt(gt_path, delimiter=",", ndmin=2)
        for r in rows:
            by_frame.setdefault(int(r[0]), []).append(r[2:6].astype(float))
    else:
        for f, box in zip(gt.frame, gt.xywh):
            by_frame.setdefault(int(f), []).append(box)
    return by_frame


def longest_rest(track: LeaderTrack, by_frame: dict[int, list]) -> tuple[int, int]:
    """(longest run of consecutive frames whose reported box overlaps no labelled person
    (IoU < 0.1), the frame it starts on); frames without a box break a run."""
    best, best_start, run, run_start, last = 0, 0, 0, 0, None
    for f, box, lost in zip(track.frame, track.xywh, track.lost):
        f = int(f)
        if f not in by_frame:  # an unlabelled frame (or one with nobody labelled): no evidence
            continue
        people = np.array(by_frame[f], float).reshape(-1, 4)
        nobody = (not lost) and float(_iou(box, people).max()) < 0.1
        if nobody and run and f == last + 1:
            run += 1
        elif nobody:
            run, run_start = 1, f
        else:
            run = 0
        if run > best:
            best, best_start = run, run_start
        last = f
    return best, best_start


def score(videos, modes, runs: Path, *, with_dlib: bool) -> list[dict]:
    out = []
    for mode in modes:
        for name, source, gt_path, roles, start, end, _spec in videos:
            gt = read_ground_truth(gt_path, roles=roles)
            if end is not None:
                gt = gt.on_frames(gt.frames[gt.frames <= end])
            track = read_leader(runs / mode / name)
            row = {"mode": mode, "video": name}
            ours = leader_scores(gt, track)
            row.update(frames=ours["leader_frames"], ours=ours["mean_iou"], reported=ours.get("reported", np.nan),
                       ours_reported=ours.get("mean_iou_reported", np.nan))
            people = people_boxes(Path(gt_path), gt)
            if end is not None:
                people = {f: b for f, b in people.items() if f <= end}
            rest, rest_start = longest_rest(track, people) if track is not None and len(track.frame) else (0, 0)
            row.update(rest=rest, rest_start=rest_start)
            row["dlib"] = np.nan
            if with_dlib and track is not None and len(track.frame) and ours["leader_frames"]:
                first = int(track.frame.min())
                box = track.xywh[int(np.argmin(track.frame))]
                theirs = dlib_track(source, first, box, start, end)
                row["dlib"] = leader_scores(gt, theirs)["mean_iou"]
            out.append(row)
            print(row, flush=True)
    return out


def markdown(rows: list[dict]) -> str:
    lines = ["| roles | video | scored frames | mean IoU (lost = 0) | reported | mean IoU (reported) | dlib mean IoU "
             "| ours >= dlib | longest rest on nobody (frames, from) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = "" if not np.isfinite(r["dlib"]) else ("yes" if r["ours"] >= r["dlib"] - 1e-9 else "**no**")
        rest = f"{r['rest']} (f{r['rest_start']})" + (" **> 25**" if r["rest"] > REST_LIMIT else "")
        lines.append(f"| {r['mode']} | {r['video']} | {r['frames']} | {r['ours']:.3f} | {r['reported'] * 100:.1f} % | "
                     f"{r['ours_reported']:.3f} | {r['dlib']:.3f} | {ok} | {rest} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--roles", action="append", default=[], help="role logic (repeatable) [default: paper]")
    ap.add_argument("--runs", required=True, help="runs root: <runs>/<roles>/<video>")
    ap.add_argument("--no-run", action="store_true", help="only score existing run folders")
    ap.add_argument("--real-only", action="store_true")
    ap.add_argument("--synthetic-only", action="store_true")
    ap.add_argument("--no-dlib", action="store_true")
    ap.add_argument("--only", action="append", default=[], help="this video only (repeatable)")
    ap.add_argument("--cache", default="/tmp/lead/hog")
    ap.add_argument("--out", help="also write the markdown table here")
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE", help="analyze override")
    args = ap.parse_args(argv)
    modes = args.roles or ["paper"]
    videos = [] if args.synthetic_only else _Videos.real()
    if not args.real_only:
        videos += _Videos.synthetic()
    if args.only:
        videos = [v for v in videos if v[0] in args.only]
    runs = Path(args.runs)
    if not args.no_run:
        run_all(videos, modes, runs, Path(args.cache), dict(item.split("=", 1) for item in args.set))
    rows = score(videos, modes, runs, with_dlib=not args.no_dlib)
    text = markdown(rows)
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    resting = [r for r in rows if r["rest"] > REST_LIMIT]
    for r in resting:  # the check: a box on nobody for longer than the limit, not marked lost
        print(f"FAIL: {r['mode']} {r['video']}: leader box on nobody for {r['rest']} frames from frame "
              f"{r['rest_start']} without being marked lost (limit {REST_LIMIT})", file=sys.stderr)
    return 1 if resting else 0


if __name__ == "__main__":
    sys.exit(main())
