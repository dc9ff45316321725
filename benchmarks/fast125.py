"""``analyze --fast`` frames per second on TUD-Stadtmitte, variants against a baseline as ratios
measured in one run: the variants run interleaved, round after round, so a change in the
machine's load hits all of them alike; each row reports the best and the median round.

Each run is ``analyze`` end to end (decode thread, HOG threads, writing the tables), rendering
off, into a temporary folder, in a fresh Python process of the variant's code tree (``name@TREE``:
another checkout, e.g. the commit before a change, so before and after are timed in one run;
the import time is not counted). The first variant is the baseline. With ``--stages``, one more
single-threaded pass per variant times every stage where it runs (HOG in the calling thread,
OpenCV on one thread) in CPU time of that thread, as ``benchmarks/stages.py`` does in wall time
(work a stage hands to threads of its own, as ``hog.auto_levels``' level detector does, is not
in it). Each run also reports its CPU time over all threads and on the main thread.

    git archive BASE | tar -x -C /tmp/base
    PYTHONPATH=. python benchmarks/fast125.py --rounds 5 \\
        --variant "before@/tmp/base:" --variant "fast:" --variant "cv1:pipeline.opencv_threads=1"

``--loop 5`` reads the video five times over as one source (frame numbers and times running on),
as the 125 frames/s goal is stated; each run first decodes that source alone in the same process
(the decode column). The regions row, on a quiet machine::

    PYTHONPATH=. python benchmarks/fast125.py --loop 5 --rounds 3 --variant "fast:" \\
        --variant "regions:pipeline.detect_regions=people"
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from benchmarks.resolution import VIDEO
from benchmarks.speed import ROOT, machine, parse_variant

#: Run in the variant's tree: prints frames/s of analyze end to end, or (stages) ms/frame per stage.
CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
import cv2
from groupleader.pipeline.params import FAST, AnalyzeParams
sets, end, stages, video, loop = json.loads(sys.argv[1])
params = AnalyzeParams().with_overrides({**FAST, **sets})
from groupleader.io.sources import open_source
source = open_source(video, end=end)
if loop > 1:  # the video read ``loop`` times over as one source, frame numbers and times running on
    import dataclasses
    from groupleader.core.types import Frame
    one = source
    step = int(round(1e9 / one.fps))
    class Looped(type(one)):
        def __iter__(self):
            n = 0
            for _ in range(loop):
                last = 0
                for f in iter(one):
                    yield Frame(n + f.index, f.time_ns + n * step, f.image)
                    last = f.index
                n += last
    source = Looped(**{f.name: getattr(one, f.name) for f in dataclasses.fields(one)})
    source.total_frames = None if one.frames_to_read is None else loop * one.frames_to_read
    source.end = None
if stages:
    from groupleader.pipeline.video import run
    cv2.setNumThreads(1)
    params = params.with_overrides({"pipeline.hog_threads": 0, "pipeline.decode_ahead": 0})
    totals = {}
    time.perf_counter = time.thread_time  # stage clocks count this thread's CPU, not others' jobs
    n = sum(1 for _ in run(iter(source), params, stage_times=totals))
    print(json.dumps({k: 1000 * v / n for k, v in totals.items()}))
else:
    from groupleader.pipeline.video import analyze
    # decode alone first, in the same process (the speed of reading the source is the ceiling)
    began, cpu = time.perf_counter(), time.process_time()
    frames = sum(1 for _ in iter(source))
    decode = {"decode_fps": frames / (time.perf_counter() - began), "decode_cpu_ms": 1000 * (time.process_time() - cpu) / frames}
    with tempfile.TemporaryDirectory() as tmp:
        began, cpu, main = time.perf_counter(), time.process_time(), time.thread_time()
        analyze(source, out_dir=Path(tmp), params=params, render_video=False, progress=False)
        seconds = time.perf_counter() - began
        cpu, main = time.process_time() - cpu, time.thread_time() - main
        meta = json.loads((Path(tmp) / "params.json").read_text())
        n = meta["frames_processed"]
        print(json.dumps({"fps": n / seconds, "cpu_ms": 1000 * cpu / n, "main_ms": 1000 * main / n, **decode,
                          "scans": meta.get("resolved", {}).get("detection_scans")}))
"""


def measure(tree: Path, sets: dict, end: int | None, stages: bool, loop: int = 1):
    """One run in a fresh process of ``tree``: frames/s, or with ``stages`` {stage: ms/frame}."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps([sets, end, stages, str(VIDEO), loop])], cwd=tree,
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    from groupleader.pipeline.params import AnalyzeParams

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", action="append", required=True,
                    help="name:stage.field=value,... on top of --fast (the first is the baseline)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, help="only the first N frames")
    ap.add_argument("--stages", action="store_true", help="also time each stage on one thread")
    ap.add_argument("--loop", type=int, default=1, help="read the video this many times over as one source")
    args = ap.parse_args()
    variants, trees = [], {}
    for text in args.variant:
        name, sets = parse_variant(text)
        name, _, tree = name.partition("@")
        variants.append((name, sets))
        trees[name] = Path(tree or ROOT).resolve()
        AnalyzeParams().with_overrides(sets)  # a typo fails here, not after the first rounds
    params = dict(variants)
    base_name = variants[0][0]
    loops = f" looped {args.loop} times" if args.loop > 1 else ""
    print(f"Machine: {machine()}; TUD-Stadtmitte{loops}, {args.rounds} rounds interleaved; load average at start "
          f"{os.getloadavg()[0]:.1f}", flush=True)
    fps: dict[str, list[float]] = {name: [] for name in params}
    cpu: dict[str, list[dict]] = {name: [] for name in params}
    for r in range(args.rounds):
        for name, sets in params.items():
            got = measure(trees[name], sets, args.frames, False, args.loop)
            fps[name].append(got["fps"])
            cpu[name].append(got)
        print(f"round {r + 1}: " + ", ".join(f"{n} {v[-1]:.1f}" for n, v in fps.items())
              + f" (decode {cpu[base_name][-1]['decode_fps']:.0f}; load {os.getloadavg()[0]:.1f})", flush=True)
    load = os.getloadavg()[0]
    stages = ({name: measure(trees[name], sets, args.frames, True, args.loop) for name, sets in params.items()}
              if args.stages else {})
    base = variants[0][0]
    print(f"load average at end {load:.1f}")
    # CPU time does not grow when other jobs take the cores, so it also says what an idle
    # 2-core machine would do: the main thread's share bounds it, and so does all the work over 2.
    print("| variant | overrides on top of --fast | frames/s best | x baseline | frames/s median | x baseline "
          "| CPU ms/frame, all threads | main thread | idle 2-core bound, frames/s | x baseline "
          "| decode alone, frames/s (median) | keyframes full / regions, HOG work share |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")

    def scans(counts):
        if not counts:
            return "all full"
        return f"{counts['full_scans']} / {counts['region_scans']}, {counts['work_share']:.2f}"

    def bound(name):
        total = statistics.median(c["cpu_ms"] for c in cpu[name])
        main_ms = statistics.median(c["main_ms"] for c in cpu[name])
        return total, main_ms, 1000.0 / max(main_ms, total / 2.0)

    for name, sets in variants:
        best, med = max(fps[name]), statistics.median(fps[name])
        over = ", ".join(f"`{k}={v}`" for k, v in sets.items()) or "(none)"
        if trees[name] != ROOT.resolve():
            over += f" (code: {trees[name]})"
        total, main_ms, fps2 = bound(name)
        print(f"| {name} | {over} | {best:.1f} | {best / max(fps[base]):.2f} | {med:.1f} | "
              f"{med / statistics.median(fps[base]):.2f} | {total:.1f} | {main_ms:.1f} | {fps2:.0f} | "
              f"{fps2 / bound(base)[2]:.2f} | {statistics.median(c['decode_fps'] for c in cpu[name]):.0f} | "
              f"{scans(cpu[name][-1].get('scans'))} |")
    if stages:
        names = list(dict.fromkeys(s for v in stages.values() for s in v))
        print()
        print("| stage, one thread (ms/frame) | " + " | ".join(stages) + " |")
        print("|---|" + "---|" * len(stages))
        for s in names:
            print(f"| {s} | " + " | ".join(f"{v.get(s, 0.0):.2f}" for v in stages.values()) + " |")
        print("| sum | " + " | ".join(f"{sum(v.values()):.2f}" for v in stages.values()) + " |")


if __name__ == "__main__":
    main()
