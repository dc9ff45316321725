"""Per-stage processing time of analyze, in the manner of Table VII of
Volkhardt, Weinrich and Gross 2013, "People Tracking on a Mobile Companion Robot".

For every shared sequence: decoding alone (the baseline, measured first in the same run), then
one pass of the pipeline with every stage timed where it runs (``run(..., stage_times=...)``,
single-threaded so the stage times add up to the wall time), the leader tracker split into DSST
and Farnebäck heading, plus writing the tables and rendering annotated.mp4. Then analyze end to
end (rendering off) with the every-frame-HOG settings and with the defaults, as frames per second
and as a ratio against decoding.

    PYTHONPATH=. python benchmarks/stages.py [--frames N] [--set stage.field=value ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "datasets"
SEQUENCES = {
    "pets09-s3mf1": "pets09-s3mf1/img",
    "tud-campus": "tud-campus/img1",
    "tud-stadtmitte": "tud-stadtmitte/TUD-Stadtmitte.mp4",
    "pets09-s2l1": "pets09-s2l1/img1",
}
STAGES = ("decode", "motion", "hog", "propagate", "matching", "roles", "tracker", "flow", "writing", "rendering")
#: The paper's schedule: HOG on every frame, one thread.
EVERY_FRAME = {"pipeline.detect_every": 1, "pipeline.hog_threads": 0, "pipeline.decode_ahead": 0,
               "pipeline.detect_regions": "frame"}


def decode_only(path: Path, end: int | None) -> tuple[int, float]:
    from groupleader.io.sources import open_source

    began, n = time.perf_counter(), 0
    for _ in open_source(path, end=end):
        n += 1
    return n, time.perf_counter() - began


def timed_stages(path: Path, params, end: int | None) -> tuple[int, dict[str, float]]:
    """Seconds per stage over one pass; ``tracker`` is the leader tracker minus its heading."""
    import groupleader.track.heading as heading_module
    from groupleader.io.outputs import RunWriter
    from groupleader.io.sources import open_source
    from groupleader.pipeline.video import run
    from groupleader.render.annotate import VideoRenderer

    totals: dict[str, float] = {}
    original = heading_module.HeadingEstimator.update

    def timed_update(self, *args, **kwargs):
        began = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            totals["flow"] = totals.get("flow", 0.0) + time.perf_counter() - began

    heading_module.HeadingEstimator.update = timed_update
    n = 0
    try:
        src = open_source(path, end=end)
        with tempfile.TemporaryDirectory() as tmp:
            writer = RunWriter(Path(tmp), meta={})
            renderer = VideoRenderer(Path(tmp) / "annotated.mp4", src.fps)
            for result in run(iter(src), params, stage_times=totals):
                t0 = time.perf_counter()
                writer.write(result)
                t1 = time.perf_counter()
                renderer.write(result)
                t2 = time.perf_counter()
                totals["writing"] = totals.get("writing", 0.0) + t1 - t0
                totals["rendering"] = totals.get("rendering", 0.0) + t2 - t1
                n += 1
            t0 = time.perf_counter()
            writer.close()
            totals["writing"] += time.perf_counter() - t0
            renderer.close()
    finally:
        heading_module.HeadingEstimator.update = original
    totals["tracker"] = totals.pop("leader", 0.0) - totals.get("flow", 0.0)
    return n, totals


def end_to_end(path: Path, params, end: int | None) -> tuple[int, float]:
    import json

    from groupleader.pipeline.video import analyze

    with tempfile.TemporaryDirectory() as tmp:
        began = time.perf_counter()
        analyze(path, out_dir=Path(tmp), params=params, render_video=False, progress=False, end=end)
        seconds = time.perf_counter() - began
        return json.loads((Path(tmp) / "params.json").read_text())["frames_processed"], seconds


def main() -> None:
    from benchmarks.speed import machine
    from groupleader.pipeline.params import AnalyzeParams

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, help="Only the first N frames of each sequence.")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="stage.field=value for 'defaults'.")
    ap.add_argument("--sequence", action="append", help="Only these sequences (names of SEQUENCES).")
    ap.add_argument("--stages-of-set", action="store_true",
                    help="Time the stages with the --set parameters (on one thread) instead of every-frame HOG.")
    args = ap.parse_args()
    overrides = dict(s.split("=", 1) for s in args.sets)
    every = AnalyzeParams().with_overrides(EVERY_FRAME)
    default = AnalyzeParams().with_overrides(overrides)
    names = args.sequence or list(SEQUENCES)
    present = {n: SHARED / SEQUENCES[n] for n in names if (SHARED / SEQUENCES[n]).exists()}
    if not present:
        raise SystemExit(f"no shared sequence found under {SHARED}")
    print(f"Machine: {machine()}")
    print(f"defaults: {overrides or 'AnalyzeParams()'}; every-frame: {EVERY_FRAME}")
    per: dict[str, dict[str, float]] = {}
    e2e: dict[str, tuple[float, float, float]] = {}
    for name, path in present.items():
        n, seconds = decode_only(path, args.frames)
        decode_ms = 1000 * seconds / n
        staged = default.with_overrides({k: v for k, v in EVERY_FRAME.items() if k != "pipeline.detect_every"
                                         and k != "pipeline.detect_regions"}) if args.stages_of_set else every
        n, totals = timed_stages(path, staged, args.frames)
        per[name] = {"decode-only": decode_ms, **{s: 1000 * totals.get(s, 0.0) / n for s in STAGES}}
        fn, fs = end_to_end(path, every, args.frames)
        dn, ds = end_to_end(path, default, args.frames)
        e2e[name] = (1000 / decode_ms, fn / fs, dn / ds)
        print(f"{name}: {n} frames done", flush=True)
    cols = list(per)
    label = "stage (--set, one thread)" if args.stages_of_set else "stage (every-frame HOG)"
    lines = [f"| {label} | " + " | ".join(f"{c} ms/frame | × decode" for c in cols) + " |",
             "|---|" + "---|---|" * len(cols)]
    for stage in ("decode-only", *STAGES):
        cells = []
        for c in cols:
            ms, base = per[c][stage], per[c]["decode-only"]
            cells.append(f"{ms:.2f} | {ms / base:.2f}")
        lines.append(f"| {stage} | " + " | ".join(cells) + " |")
    total = {c: sum(per[c][s] for s in STAGES) for c in cols}
    lines.append("| sum of stages | " + " | ".join(f"{total[c]:.2f} | {total[c] / per[c]['decode-only']:.2f}"
                                                  for c in cols) + " |")
    print("\n".join(lines))
    print()
    print("| analyze, rendering off | " + " | ".join(f"{c} frames/s | × decode" for c in cols) + " |")
    print("|---|" + "---|---|" * len(cols))
    for label, k in (("decode only", 0), ("every-frame HOG", 1), ("with --set", 2)):
        print(f"| {label} | " + " | ".join(f"{e2e[c][k]:.1f} | {e2e[c][k] / e2e[c][0]:.3f}" for c in cols) + " |")
    print("| --set / every-frame | " + " | ".join(f"{e2e[c][2] / e2e[c][1]:.2f} | " for c in cols) + " |")


if __name__ == "__main__":
    main()
