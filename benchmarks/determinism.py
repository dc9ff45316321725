"""Do outputs depend on thread count, thread timing or machine load? Bit-for-bit comparisons.

1. ``hog``: ``cv2.HOGDescriptor.detectMultiScale`` (the project's settings, both grouping modes)
   on synthetic and real frames with OpenCV on 1, 2 and 8 threads, called serially or from 2
   and 4 Python threads at once on one descriptor: the boxes and weights, sorted, compared with
   the 1-thread serial call; also whether the raw (unsorted) order changed.
2. ``analyze``: the whole pipeline on the first 30 frames of PETS 2009 S2L1 and TUD-Campus in
   several parameter sets, with OpenCV / HOG threads 1/0 (the reference), 2/2, 8/2 and 8/4; the
   SHA-1 of every table is compared with the reference.

3. ``pairing``: ``detectMultiScale`` and the level-by-level pyramid (``groupleader.detect.pyramid``, what
   ``PeopleDetector`` uses) on the batch test's synthetic frames, ``--rounds`` times on 1, 2 and
   8 threads: calls whose (box, weight) pairs differ from a 1-thread ``detectMultiScale``.
   OpenCV appends a level's boxes and its weights under two separate locks, so on several
   threads a box can be given another window's weight.

4. ``cost``: what scoring level by level costs: ``PeopleDetector.detect`` on the first 8 frames
   of TUD-Stadtmitte at the default settings, with its level detector and sent through
   ``detectMultiScale`` instead, interleaved for ``--rounds`` rounds (ms a frame, best and median).

``--busy N`` keeps N helper processes spinning on the CPU during the runs (contention).

    python benchmarks/determinism.py hog --busy 2
    python benchmarks/determinism.py analyze --busy 2
    python benchmarks/determinism.py pairing --busy 1 --rounds 40
    python benchmarks/determinism.py cost --rounds 4
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing as mp
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT.parent / "shared" / "datasets"
REAL = {"pets09-s2l1": DATA / "pets09-s2l1" / "img1", "tud-campus": DATA / "tud-campus" / "img1"}


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def frames() -> list[np.ndarray]:
    from groupleader.synth.render import iter_scenario_frames

    out = [image for _, image, _ in iter_scenario_frames("transitory", frames=15)]
    for folder in REAL.values():
        out += [cv2.imread(str(folder / f"{k:06d}.jpg")) for k in (1, 30, 60)]
    return out


def hog_experiment() -> None:
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    images = frames()

    def one(image, scale, width, meanshift):
        f = min(1.5, width / image.shape[1]) if width else 1.5
        image = cv2.resize(image, (int(round(image.shape[1] * f)), int(round(image.shape[0] * f))),
                           interpolation=cv2.INTER_LINEAR)
        rects, weights = hog.detectMultiScale(image, hitThreshold=0.0, winStride=(8, 8), padding=(16, 16),
                                              scale=scale, groupThreshold=2, useMeanshiftGrouping=meanshift)
        rects, weights = np.asarray(rects).reshape(-1, 4), np.asarray(weights, float).reshape(-1)
        order = np.lexsort((weights, rects[:, 3], rects[:, 2], rects[:, 1], rects[:, 0]))
        return rects[order].tobytes() + weights[order].tobytes(), rects.tobytes() + weights.tobytes()

    for scale, width, meanshift in [(1.1, None, False), (1.2, 480, False), (1.1, None, True)]:
        ref = None
        for threads in (1, 2, 8):
            for concurrent in (0, 2, 4):
                cv2.setNumThreads(threads)
                began = time.perf_counter()
                if concurrent:
                    with ThreadPoolExecutor(concurrent) as pool:
                        got = list(pool.map(lambda im: one(im, scale, width, meanshift), images))  # noqa: B023  (mapped within this iteration)
                else:
                    got = [one(im, scale, width, meanshift) for im in images]
                ref = ref or got
                sets = sum(a[0] != b[0] for a, b in zip(got, ref))
                order = sum(a[1] != b[1] for a, b in zip(got, ref))
                print(f"scale {scale} width {width} meanshift {meanshift} threads {threads} "
                      f"concurrent {concurrent}: {sets}/{len(images)} frames with other boxes or weights, "
                      f"{order} in another raw order ({time.perf_counter() - began:.1f} s)", flush=True)


def pairing_experiment(rounds: int) -> None:
    from groupleader.detect.pyramid import LevelDetector
    from groupleader.synth.render import iter_scenario_frames

    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    images = [cv2.resize(image, None, fx=1.5, fy=1.5, interpolation=cv2.INTER_LINEAR)
              for _, image, _ in list(iter_scenario_frames("transitory", frames=40))[::8]]
    args = dict(hit_threshold=0.0, win_stride=(8, 8), padding=(16, 16), scale=1.1, group_threshold=2)

    def pairs(found) -> list:
        return sorted(zip(map(tuple, np.asarray(found[0]).reshape(-1, 4).tolist()),
                          np.asarray(found[1], float).reshape(-1).tolist()))

    def opencv(image):
        return hog.detectMultiScale(image, hitThreshold=0.0, winStride=(8, 8), padding=(16, 16), scale=1.1,
                                    groupThreshold=2)

    cv2.setNumThreads(1)
    ref = [pairs(opencv(image)) for image in images]
    for threads in (1, 2, 8):
        cv2.setNumThreads(threads)
        levels = LevelDetector(hog, **args, threads=threads)
        for name, detect in (("detectMultiScale", opencv), ("level by level", levels.detect)):
            began = time.perf_counter()
            bad = sum(pairs(detect(image)) != r for _ in range(rounds) for image, r in zip(images, ref))
            print(f"{name}, {threads} threads: {bad} of {rounds * len(images)} calls with other (box, weight) "
                  f"pairs ({time.perf_counter() - began:.0f} s)", flush=True)


CONFIGS = {
    "default": {},
    "lk-every-3": {"pipeline.detect_every": 3},
    "fast": {"pipeline.detect_every": 6, "pipeline.propagate": "interpolate", "heading.max_height": 128},
    "auto-levels-motion": {"hog.auto_levels": True, "hog.auto_upscale": True, "pipeline.detect_regions": "motion"},
    "ours-every-2": {"roles.mode": "ours", "pipeline.detect_every": 2},
}
SETTINGS = [(1, 0), (2, 2), (8, 2), (8, 4)]  # (OpenCV threads, pipeline.hog_threads); first = reference


def cost_experiment(rounds: int) -> None:
    from groupleader.detect.people import PeopleDetector
    from groupleader.io.sources import open_source

    video = DATA / "tud-stadtmitte" / "TUD-Stadtmitte.mp4"
    images = [f.image for f in open_source(video, end=8)]
    levels = PeopleDetector()
    opencv = PeopleDetector()
    opencv._levels = None  # the detectMultiScale path (what mean-shift grouping still takes)
    for d in (levels, opencv):
        d.detect(images[0])  # warm-up
    times: dict[str, list[float]] = {"level by level": [], "detectMultiScale": []}
    for _ in range(rounds):
        for name, d in (("level by level", levels), ("detectMultiScale", opencv)):
            began = time.perf_counter()
            for image in images:
                d.detect(image)
            times[name].append(1000 * (time.perf_counter() - began) / len(images))
    for name, v in times.items():
        print(f"{name}: best {min(v):.0f}, median {statistics.median(v):.0f} ms a frame")
    print(f"ratio (best): {min(times['level by level']) / min(times['detectMultiScale']):.2f}; "
          f"load average {os.getloadavg()[0]:.1f}")


def analyze_experiment(end: int) -> None:
    from groupleader.pipeline.params import AnalyzeParams
    from groupleader.pipeline.video import analyze

    digests: dict[tuple, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for cv_threads, hog_threads in SETTINGS:
            cv2.setNumThreads(cv_threads)
            for cname, over in CONFIGS.items():
                for sname, source in REAL.items():
                    params = AnalyzeParams().with_overrides({**over, "pipeline.hog_threads": hog_threads,
                                                             "pipeline.decode_ahead": 4 if hog_threads else 0})
                    out = Path(tmp) / f"{cv_threads}-{hog_threads}-{cname}-{sname}"
                    analyze(source, out_dir=out, params=params, progress=False, start=1, end=end)
                    digests[(cv_threads, hog_threads, cname, sname)] = {
                        p.name: hashlib.sha1(p.read_bytes()).hexdigest()[:12] for p in sorted(out.glob("*.csv"))}
    ref = {k[2:]: v for k, v in digests.items() if k[:2] == SETTINGS[0]}
    for key, tables in digests.items():
        same = tables == ref[key[2:]]
        print(f"opencv {key[0]} hog {key[1]} {key[2]} {key[3]}: {'identical' if same else 'DIFFERENT'} "
              f"{json.dumps(tables)}", flush=True)
    print(f"{sum(v == ref[k[2:]] for k, v in digests.items())} of {len(digests)} runs identical to the reference")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["hog", "analyze", "pairing", "cost"])
    ap.add_argument("--rounds", type=int, default=40, help="pairing: passes over the frames")
    ap.add_argument("--busy", type=int, default=0, help="helper processes spinning during the runs")
    ap.add_argument("--end", type=int, default=30, help="analyze: last frame of each sequence")
    args = ap.parse_args()
    stop = mp.Event()
    helpers = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(args.busy)]
    for h in helpers:
        h.start()
    try:
        if args.what == "hog":
            hog_experiment()
        elif args.what == "pairing":
            pairing_experiment(args.rounds)
        elif args.what == "cost":
            cost_experiment(args.rounds)
        else:
            analyze_experiment(args.end)
    finally:
        stop.set()
        for h in helpers:
            h.join()


if __name__ == "__main__":
    main()
