"""``groupleader batch`` speed-up with 1 and 2 workers, and that both give the same bytes.

Runs the manifest (default ``datasets/real.toml``, optionally with extra analyze overrides for
every video) into fresh temporary folders with ``--workers 1`` and then ``--workers N``, in the
same run, and reports the wall times, the speed-up and whether every table is byte-identical.
The ideal speed-up is bounded by the longest video: with videos of 107, 71, 179 and 300 frames
two workers can at best reach total / max(longest, total / 2).

    PYTHONPATH=. python benchmarks/batch.py [--workers 2] [--set stage.field=value ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLES = ("detections.csv", "motion.csv", "leader.csv", "params.json")


def main() -> None:
    from benchmarks.speed import machine
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.pipeline.batch import run_batch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    overrides = dict(s.split("=", 1) for s in args.sets)
    m = read_manifest(args.manifest)
    videos = tuple(dataclasses.replace(v, params={**v.params, **overrides}) for v in m.videos
                   if Path(v.source).exists())
    m = dataclasses.replace(m, videos=videos)
    print(f"Machine: {machine()}\nparams: {overrides or 'defaults'}; videos: {', '.join(v.name for v in videos)}")
    times, contents = {}, {}
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        for workers in (1, args.workers):
            out = Path(tmp) / f"w{workers}"
            began = time.perf_counter()
            run_batch(m, out_dir=out, workers=workers)
            times[workers] = time.perf_counter() - began
            contents[workers] = {f"{v.name}/{t}": (out / v.name / t).read_bytes() for v in videos for t in TABLES}
            print(f"workers={workers}: {times[workers]:.1f} s", flush=True)
    same = contents[1] == contents[args.workers]
    print("| workers | wall time (s) | speed-up vs 1 worker | tables byte-identical to 1 worker |")
    print("|---|---|---|---|")
    for workers in (1, args.workers):
        print(f"| {workers} | {times[workers]:.1f} | {times[1] / times[workers]:.2f} | "
              f"{'yes' if workers == 1 or same else 'NO'} |")


if __name__ == "__main__":
    main()
