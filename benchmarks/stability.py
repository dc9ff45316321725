"""Role accuracy under small perturbations: does a figure survive a 1 % resize?

For every role logic (paper, exponential, ours) and every real sequence of a manifest, the
pipeline is run at each ``hog.upscale`` of a sweep (default 1.48-1.52 in 0.01 steps), once with
HOG on every frame and once with ``--fast`` (HOG every 6th frame, interpolation between), and
scored with the project's own evaluation (``groupleader.evaluation``: Table 2's accuracy per
sequence, its *general average* = mean of the sequences' accuracies, and its *actual average* =
pooled over all boxes). The summary gives, per role logic and sequence, mean, min, max and
spread (max - min) over the sweep.

HOG dominates the cost and does not depend on the role logic, so the detector is replaced (the
documented hook: ``groupleader.pipeline.video.PeopleDetector`` is swapped for
:class:`CachedPeopleDetector` while the benchmark runs) by one that looks each frame up by the
SHA-1 of its pixels in a cache per (sequence, HOG parameters) under ``--cache``. ``--fast``
calls the detector on a subset of the frames of the every-frame run, so it reuses the same
cache. Everything else (motion, matching, activeness filter, role logic) runs as in
``groupleader analyze``; the leader tracker is switched off (``pipeline.track_leader=false``:
it runs after the role logic and cannot change a role) unless ``--leader``.
``tests/test_stability_cache.py`` checks that a cached run writes the same detections.csv as an
uncached one.

Usage::

    PYTHONPATH=. nice python benchmarks/stability.py                       # everything
    PYTHONPATH=. python benchmarks/stability.py --modes ours --sequences tud-stadtmitte \
        --upscales 1.49 1.51 --speeds all --set matching.iou_threshold=0.3
    PYTHONPATH=. python benchmarks/stability.py --json /tmp/stable/after.json --readme benchmarks/README.md
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from groupleader.core.params import to_dict
from groupleader.core.types import Detections
from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector
from groupleader.pipeline.params import FAST

MODES = ("paper", "exponential", "ours")
UPSCALES = (1.48, 1.49, 1.50, 1.51, 1.52)
SPEEDS = ("all", "fast")
DEFAULT_CACHE = Path("/tmp/stable")
SECTION = "## Role stability under small perturbations"


# --- the cached detector --------------------------------------------------------------------


def hog_key(hog: HOGParams) -> str:
    """Short hash of the HOG parameters (the detector's output depends on nothing else). The
    denoise fields are left out: the blur they set is in each frame's key
    (:class:`CachedPeopleDetector`), so frames left unblurred share the caches made before them."""
    named = {k: v for k, v in to_dict(hog).items() if k not in ("denoise", "denoise_target")}
    return hashlib.sha1(json.dumps(named, sort_keys=True).encode()).hexdigest()[:10]


def image_key(image: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(image).tobytes()).hexdigest() + f"-{image.shape}"


class CachedPeopleDetector(PeopleDetector):
    """:class:`PeopleDetector` whose :meth:`detect` results are memoised by frame content.

    ``store``: the class-level dict ``image key -> (xywh (N, 4), scores (N,))`` shared by every
    instance; :func:`detector_cache` loads and saves it. ``detect_crops`` (``pipeline.detect_regions
    = people``) is memoised too, by frame content, crops and levels (its plan depends only on
    earlier detections, so a rerun asks for the same crops); ``detect_regions`` (the motion box)
    and calibration are not cached and run the real detector.
    """

    store: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    hits = 0
    misses = 0

    def detect(self, image: np.ndarray) -> Detections:
        key = image_key(image)
        # ``hog.auto_upscale`` / ``auto_levels``: the opening frames are detected with the
        # parameters as given to calibrate, then again with the resize or levels chosen; both are
        # kept (keys of uncalibrated detectors are unchanged).
        if self.upscale != self.params.upscale:
            key += f"@{self.upscale!r}"
        if self.min_level != self.params.min_level:
            key += f"@level{self.min_level}"
        if self.denoise_sigma > 0:  # ``hog.denoise``: HOG reads the frame blurred by this sigma
            key += f"@blur{self.denoise_sigma!r}"
        got = CachedPeopleDetector.store.get(key)
        if got is None:
            CachedPeopleDetector.misses += 1
            dets = super().detect(image)
            CachedPeopleDetector.store[key] = (dets.xywh.copy(), dets.scores.copy())
            return dets
        CachedPeopleDetector.hits += 1
        return Detections(got[0].copy(), got[1].copy())

    def detect_crops(self, image: np.ndarray, crops, levels=None) -> Detections:
        key = f"{image_key(image)}@crops{[tuple(c) for c in crops]!r}@levels{levels!r}@{self.upscale!r}@{self.min_level}"
        if self.denoise_sigma > 0:  # as in :meth:`detect`
            key += f"@blur{self.denoise_sigma!r}"
        got = CachedPeopleDetector.store.get(key)
        if got is None:
            CachedPeopleDetector.misses += 1
            dets = super().detect_crops(image, crops, levels)
            CachedPeopleDetector.store[key] = (dets.xywh.copy(), dets.scores.copy())
            return dets
        CachedPeopleDetector.hits += 1
        return Detections(got[0].copy(), got[1].copy())


@contextmanager
def detector_cache(path: Path | None):
    """Swap the pipeline's people detector for the cached one, backed by ``path`` (a pickle;
    None: in memory only). Saved atomically on exit when new frames were detected."""
    import groupleader.pipeline.video as pipeline

    store: dict = {}
    if path is not None and path.is_file():
        with path.open("rb") as fh:
            store = pickle.load(fh)
    CachedPeopleDetector.store, CachedPeopleDetector.hits, CachedPeopleDetector.misses = store, 0, 0
    original = pipeline.PeopleDetector
    pipeline.PeopleDetector = CachedPeopleDetector
    try:
        yield CachedPeopleDetector
    finally:
        pipeline.PeopleDetector = original
        if path is not None and CachedPeopleDetector.misses:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            with tmp.open("wb") as fh:
                pickle.dump(CachedPeopleDetector.store, fh, protocol=4)
            tmp.replace(path)


# --- one sweep point ------------------------------------------------------------------------


def setting_overrides(*, upscale: float, speed: str, extra: dict, leader: bool) -> dict:
    out = dict(FAST) if speed == "fast" else {}
    out["hog.upscale"] = upscale
    if not leader:
        out["pipeline.track_leader"] = False
    out.update(extra)
    return out


def run_job(job: dict) -> list[dict]:
    """Every (mode, speed) of one (sequence, upscale): analyze into run folders, then score.

    Returns one record per run: mode, speed, upscale, sequence, accuracy and Table 2 counts."""
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.pipeline.runner import build_params, ensure_run, evaluate_video, overrides_for

    manifest = read_manifest(job["manifest"])
    video = next(v for v in manifest.videos if v.name == job["sequence"])
    records = []
    cache_path = None
    first = True
    for speed in job["speeds"]:
        for mode in job["modes"]:
            over = {**overrides_for(video, roles_mode=mode),
                    **setting_overrides(upscale=job["upscale"], speed=speed, extra=job["extra"], leader=job["leader"])}
            params = build_params(over)
            if first:
                cache_path = (None if job["no_cache"] else
                              Path(job["cache"]) / "hog" / f"{video.name}-{hog_key(params.hog)}.pkl")
                first = False
            tag = hashlib.sha1(json.dumps(to_dict(params), sort_keys=True, default=str).encode()).hexdigest()[:10]
            out_dir = Path(job["runs"]) / f"{video.name}-{mode}-{speed}-{job['upscale']:.3f}-{tag}"
            began = time.perf_counter()
            with detector_cache(cache_path) as det:
                # Always re-run: the run folder's params do not change when the role code does.
                _, reused = ensure_run(video, out_dir, params=params, progress=False, force=True)
                hits, misses = det.hits, det.misses
            ev = evaluate_video(video, out_dir)
            records.append({"sequence": video.name, "mode": mode, "speed": speed, "upscale": job["upscale"],
                            "accuracy": ev.accuracy, "counts": ev.counts,
                            "recall": ev.detection["matched"] / max(1, ev.detection["gt_boxes"]),
                            "run": str(out_dir), "reused": reused, "seconds": time.perf_counter() - began,
                            "hog_hits": hits, "hog_misses": misses})
    return records


# --- tables ---------------------------------------------------------------------------------


def general(records: list[dict]) -> float:
    """Table 2's general average: mean of the sequences' accuracies (NaN ones left out)."""
    accs = [r["accuracy"] for r in records if not np.isnan(r["accuracy"])]
    return float(np.mean(accs)) if accs else float("nan")


def actual(records: list[dict]) -> float:
    """Table 2's actual average: (leader correct + member correct) / detection boxes, pooled."""
    boxes = sum(r["counts"]["detection_boxes"] for r in records)
    right = sum(r["counts"]["leader_correct"] + r["counts"]["member_correct"] for r in records)
    return 100.0 * right / boxes if boxes else float("nan")


def sweep_rows(records: list[dict], sequences: list[str]) -> list[tuple]:
    """One row per (mode, speed, upscale): per-sequence accuracy, general and actual average."""
    rows = []
    keys = sorted({(r["mode"], r["speed"], r["upscale"]) for r in records},
                  key=lambda k: (MODES.index(k[0]) if k[0] in MODES else 9, SPEEDS.index(k[1]), k[2]))
    for mode, speed, up in keys:
        rs = [r for r in records if (r["mode"], r["speed"], r["upscale"]) == (mode, speed, up)]
        by = {r["sequence"]: r for r in rs}
        rows.append((mode, speed, up, [by[s]["accuracy"] if s in by else float("nan") for s in sequences],
                     general(rs), actual(rs), float(np.mean([r["recall"] for r in rs])) * 100))
    return rows


def _f(x: float) -> str:
    return "-" if x is None or np.isnan(x) else f"{x:.1f}"


def render(records: list[dict], sequences: list[str]) -> str:
    rows = sweep_rows(records, sequences)
    out = ["### Every sweep point (accuracy %, Table 2)", "",
           "| roles | speed | upscale | " + " | ".join(sequences) + " | general | actual | det. recall |",
           "|---" * (6 + len(sequences)) + "|"]
    for mode, speed, up, accs, g, a, rec in rows:
        out.append(f"| {mode} | {speed} | {up:.2f} | " + " | ".join(_f(x) for x in accs)
                   + f" | {_f(g)} | {_f(a)} | {_f(rec)} |")
    out += ["", "### Over the sweep: mean / min / max / spread (points)", ""]
    cols = sequences + ["general", "actual"]
    out.append("| roles | sweep | " + " | ".join(cols) + " |")
    out.append("|---" * (2 + len(cols)) + "|")
    for mode in [m for m in MODES if any(r[0] == m for r in rows)]:
        for label, speeds in (("all frames", ("all",)), ("fast", ("fast",)), ("both", SPEEDS)):
            sel = [r for r in rows if r[0] == mode and r[1] in speeds]
            if not sel or (label == "both" and len({r[1] for r in sel}) < 2):
                continue
            cells = []
            for i in range(len(cols)):
                vals = np.array([(r[3][i] if i < len(sequences) else (r[4] if i == len(sequences) else r[5]))
                                 for r in sel], float)
                vals = vals[~np.isnan(vals)]
                if len(vals) == 0:
                    cells.append("-")
                    continue
                cells.append(f"{vals.mean():.1f} / {vals.min():.1f} / {vals.max():.1f} / {np.ptp(vals):.1f}")
            out.append(f"| {mode} | {label} ({len(sel)}) | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def map_jobs(fn, jobs: list, workers: int):
    """``fn`` over ``jobs``, results in job order: in a pool of ``workers`` processes when more than
    one, else in this process (where a profiler or a debugger sees the work)."""
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            yield from pool.map(fn, jobs)
    else:
        for job in jobs:
            yield fn(job)


def parse_set(items: list[str]) -> dict:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise SystemExit(f"error: --set wants STAGE.FIELD=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def checked_arguments(args):
    """``--set`` parsed and checked, the manifest, and the ``--sequences`` it holds (all by default);
    a bad value stops with one line (shared by this script and robustness.py)."""
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.pipeline.params import AnalyzeParams

    extra = parse_set(args.set)
    try:
        AnalyzeParams().with_overrides(extra)
    except (KeyError, ValueError, TypeError) as exc:
        raise SystemExit(f"error: --set: {str(exc).strip(chr(34))}") from None
    manifest = read_manifest(args.manifest)
    names = [v.name for v in manifest.videos]
    sequences = args.sequences or names
    unknown = sorted(set(sequences) - set(names))
    if unknown:
        raise SystemExit(f"error: unknown sequences {unknown}; the manifest has {names}")
    return extra, manifest, sequences


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    ap.add_argument("--sequences", nargs="+", default=None, help="manifest video names (default: all)")
    ap.add_argument("--upscales", nargs="+", type=float, default=list(UPSCALES))
    ap.add_argument("--speeds", nargs="+", default=list(SPEEDS), choices=SPEEDS,
                    help="all = HOG on every frame; fast = analyze --fast")
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE",
                    help="analyze parameter applied to every run (repeatable)")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="HOG caches and run folders")
    ap.add_argument("--runs", type=Path, default=None, help="run folders (default: CACHE/runs)")
    ap.add_argument("--no-cache", action="store_true", help="run the real detector (nothing stored)")
    ap.add_argument("--leader", action="store_true", help="keep the leader tracker on (slower)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write every record here")
    ap.add_argument("--readme", type=Path, help="replace this file's section '" + SECTION[3:] + "'")
    ap.add_argument("--label", default="", help="a heading line for the readme section")
    args = ap.parse_args(argv)


    extra, manifest, sequences = checked_arguments(args)
    jobs = [{"manifest": str(args.manifest), "sequence": s, "upscale": u, "modes": args.modes,
             "speeds": args.speeds, "extra": extra, "leader": args.leader, "cache": str(args.cache),
             "runs": str(args.runs or args.cache / "runs"), "no_cache": args.no_cache} for u in args.upscales for s in sequences]
    began = time.perf_counter()
    records: list[dict] = []
    for job, recs in zip(jobs, map_jobs(run_job, jobs, args.jobs)):
        records += recs
        if args.jobs <= 1:
            print(f"  {job['sequence']} @ {job['upscale']:.2f}: "
                  + ", ".join(f"{r['mode']}/{r['speed']} {r['accuracy']:.1f}" for r in recs),
                  file=sys.stderr, flush=True)
    text = render(records, sequences)
    head = (f"Command: `PYTHONPATH=. python benchmarks/stability.py {' '.join(argv if argv is not None else sys.argv[1:])}`"
            f" ({platform.machine()}, {platform.python_version()}, {time.perf_counter() - began:.0f} s wall"
            + (f"; --set {' '.join(args.set)}" if args.set else "") + ")\n")
    print(head)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(records, indent=1, default=float))
    if args.readme:
        _write_readme(args.readme, (args.label + "\n\n" if args.label else "") + head + "\n" + text)
    return 0


def _write_readme(path: Path, body: str) -> None:
    text = path.read_text(encoding="utf-8") if path.is_file() else ""
    block = SECTION + "\n\n" + body
    if SECTION in text:
        start = text.index(SECTION)
        nxt = text.find("\n## ", start + len(SECTION))
        text = text[:start] + block + ("" if nxt < 0 else text[nxt:])
    else:
        text = text.rstrip("\n") + "\n\n" + block
    path.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
