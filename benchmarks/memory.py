"""Peak memory of analyze on a video and on a version ten times longer.

Frames are streamed, so the peak must not grow with the video's length. Builds, in a temporary
folder, the sequence re-encoded once and concatenated ``--times`` times (mp4v, the codec of the
shared TUD-Stadtmitte copy), then measures in a fresh subprocess each: decoding alone (the
baseline, same imports) and analyze (rendering off), as the peak resident set size
(``resource.getrusage(...).ru_maxrss``) of that process.

    PYTHONPATH=. python benchmarks/memory.py [--video PATH] [--times 10] [--set stage.field=value ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_VIDEO = ROOT.parent / "shared" / "datasets" / "tud-stadtmitte" / "TUD-Stadtmitte.mp4"

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.video import analyze
from groupleader.io.sources import open_source
mode, video, out, overrides = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
began = time.perf_counter()
if mode == "decode":
    frames = sum(1 for _ in open_source(video))
else:
    analyze(video, out_dir=Path(out), params=AnalyzeParams().with_overrides(overrides), progress=False)
    frames = json.loads((Path(out) / "params.json").read_text())["frames_processed"]
print(json.dumps({"frames": frames, "seconds": time.perf_counter() - began,
                  "maxrss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def concatenate(video: Path, out: Path, times: int) -> int:
    """``video`` decoded and written ``times`` times in a row into ``out`` (mp4v); returns frames."""
    cap = cv2.VideoCapture(str(video))
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    ok, first = cap.read()
    cap.release()
    if not ok:
        raise SystemExit(f"{video}: does not decode")
    h, w = first.shape[:2]
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    n = 0
    for _ in range(times):
        cap = cv2.VideoCapture(str(video))
        while True:
            ok, image = cap.read()
            if not ok:
                break
            writer.write(image)
            n += 1
        cap.release()
    writer.release()
    return n


def measure(mode: str, video: Path, out: Path, overrides: dict) -> dict:
    env_path = str(ROOT)
    done = subprocess.run([sys.executable, "-c", CHILD, mode, str(video), str(out), json.dumps(overrides)],
                          capture_output=True, text=True, env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"},
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    from benchmarks.speed import machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--video", type=Path, default=DEFAULT_VIDEO)
    ap.add_argument("--times", type=int, default=10)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    overrides = dict(s.split("=", 1) for s in args.sets)
    print(f"Machine: {machine()}\nparams: {overrides or 'defaults'}")
    rows = []
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        tmp = Path(tmp)
        for times in (1, args.times):
            video = tmp / f"x{times}.mp4"
            n = concatenate(args.video, video, times)
            base = measure("decode", video, tmp / "none", overrides)
            run = measure("analyze", video, tmp / f"run{times}", overrides)
            rows.append((times, n, base, run))
            print(f"x{times}: {n} frames; decode {base['maxrss_mib']:.0f} MiB, analyze {run['maxrss_mib']:.0f} MiB "
                  f"({run['frames'] / run['seconds']:.1f} frames/s)", flush=True)
    print("| video | frames | decode-only peak RSS (MiB) | analyze peak RSS (MiB) | analyze / decode | "
          "analyze vs x1 |")
    print("|---|---|---|---|---|---|")
    first = rows[0][3]["maxrss_mib"]
    for times, n, base, run in rows:
        print(f"| x{times} | {n} | {base['maxrss_mib']:.0f} | {run['maxrss_mib']:.0f} | "
              f"{run['maxrss_mib'] / base['maxrss_mib']:.2f} | {run['maxrss_mib'] / first:.3f} |")


if __name__ == "__main__":
    main()
