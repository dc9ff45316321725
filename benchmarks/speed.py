"""What each speed option buys in frames per second and costs in accuracy.

Every variant analyses every video of a manifest (rendering off, no progress bar) and is scored
like ``groupleader evaluate --manifest``; the first variant is the baseline every other row is
compared with, measured in the same run. Accuracy is Table 2's "Actual average" (pooled over all
detection boxes), recall is "Matched" / "GT boxes" of the "detection" table.

All labelled frames are scored (``--sampling-rate 1``, the default here): with the manifest's
sampling rates (5 and 10) and ``detect_every`` 5 or 10 the sample frames would be exactly the
frames HOG ran on, and the propagated frames would never be scored.

    PYTHONPATH=. python benchmarks/speed.py --runs /tmp/speed \\
        --variant every-frame: --variant k5:pipeline.detect_every=5 [--readme benchmarks/README.md]

Role accuracy reacts to any change in the boxes, even one that is not a change in quality: a
0.7 % different frame resize (``hog.upscale`` 1.49 instead of 1.5) moves the paper logic's
accuracy by 9 points. ``--jitter hog.upscale=1.49,1.5,1.51`` runs every variant once per value
and reports the mean and the range (min-max) over them, so a variant's change can be read
against the baseline's own spread.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def parse_variant(text: str) -> tuple[str, dict[str, str]]:
    """``name:stage.field=value,stage.field=value`` -> (name, overrides)."""
    name, _, rest = text.partition(":")
    overrides = dict(pair.split("=", 1) for pair in rest.split(",") if pair.strip())
    return name, overrides


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import cv2

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{os.cpu_count()} CPUs, {cpu}; Python {platform.python_version()}, OpenCV {cv2.__version__}; "
            f"load average at start {load:.1f}")


def run_variant(manifest, name: str, overrides: dict[str, str], runs: Path, *, sampling_rate: int, reuse: bool):
    from groupleader.pipeline.runner import build_params, can_reuse, evaluate_video, overrides_for
    from groupleader.pipeline.video import analyze

    evals, frames, seconds = [], 0, 0.0
    timing_file = runs / name / "timing.json"
    timing = json.loads(timing_file.read_text()) if timing_file.is_file() else {}
    for video in manifest.videos:
        params = build_params({**overrides_for(video), **overrides})
        out = runs / name / video.name
        if not (reuse and can_reuse(out, params) and video.name in timing):
            began = time.perf_counter()
            analyze(video.source, out_dir=out, params=params, render_video=False, progress=False,
                    start=video.start, end=video.end)
            done = json.loads((out / "params.json").read_text())["frames_processed"]
            timing[video.name] = {"frames": done, "seconds": time.perf_counter() - began}
            timing_file.write_text(json.dumps(timing, indent=2, sort_keys=True) + "\n")
        frames += timing[video.name]["frames"]
        seconds += timing[video.name]["seconds"]
        evals.append(evaluate_video(video, out, sampling_rate=sampling_rate))
    return evals, frames, seconds


def summary(evals) -> dict[str, float]:
    boxes = sum(ev.counts["detection_boxes"] for ev in evals)
    correct = sum(ev.counts["leader_correct"] + ev.counts["member_correct"] for ev in evals)
    gt = sum(ev.detection["gt_boxes"] for ev in evals)
    matched = sum(ev.detection["matched"] for ev in evals)
    general = [ev.accuracy for ev in evals if ev.counts["detection_boxes"]]
    return {"accuracy": 100.0 * correct / boxes if boxes else float("nan"),
            "general": sum(general) / len(general) if general else float("nan"),
            "recall": 100.0 * matched / gt if gt else float("nan")}


def parse_jitter(text: str | None) -> tuple[str | None, list[str | None]]:
    """``stage.field=v1,v2`` -> (key, [v1, v2]); None -> (None, [None]), one plain run."""
    if not text:
        return None, [None]
    key, _, values = text.partition("=")
    return key, [v.strip() for v in values.split(",") if v.strip()]


def pooled(parts: list[dict[str, float]]) -> dict[str, float]:
    """Mean of each summary figure over jitter runs, with ``<name>_min``/``<name>_max``."""
    out: dict[str, float] = {}
    for key in parts[0]:
        values = [p[key] for p in parts]
        out[key] = sum(values) / len(values)
        if len(values) > 1:
            out[f"{key}_min"], out[f"{key}_max"] = min(values), max(values)
    return out


def _span(s: dict[str, float], key: str) -> str:
    return f" ({s[key + '_min']:.1f}-{s[key + '_max']:.1f})" if key + "_min" in s else ""


def main() -> None:
    from groupleader.evaluation.manifest import read_manifest

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--runs", type=Path, required=True, help="Run folders: RUNS/<variant>/<video>.")
    ap.add_argument("--variant", action="append", required=True,
                    help="name:stage.field=value,... (repeat; the first is the baseline)")
    ap.add_argument("--sampling-rate", type=int, default=1)
    ap.add_argument("--reuse", action="store_true", help="Reuse runs (and their timing) made with the same params.")
    ap.add_argument("--readme", type=Path, help="Also print the Markdown section for benchmarks/README.md.")
    ap.add_argument("--jitter", help="stage.field=v1,v2,...: run each variant once per value; report the mean "
                                     "and the min-max range over them")
    args = ap.parse_args()
    manifest = read_manifest(args.manifest)
    videos = [v for v in manifest.videos if Path(v.source).exists()]
    if not videos:
        raise SystemExit(f"no video of {args.manifest} is present (shared datasets missing?)")
    manifest = dataclasses.replace(manifest, videos=tuple(videos))
    header = machine()
    rows = []
    jitter_key, jitter_values = parse_jitter(args.jitter)
    for text in args.variant:
        name, overrides = parse_variant(text)
        parts, frames, seconds = [], 0, 0.0
        for value in jitter_values:
            extra = {} if jitter_key is None else {jitter_key: value}
            folder = args.runs if jitter_key is None else args.runs / f"{jitter_key}={value}"
            evals, f, sec = run_variant(manifest, name, {**overrides, **extra}, folder,
                                        sampling_rate=args.sampling_rate, reuse=args.reuse)
            parts.append(summary(evals))
            frames, seconds = frames + f, seconds + sec
        s = pooled(parts)
        rows.append((name, overrides, frames / seconds, s))
        print(f"{name}: {frames} frames in {seconds:.1f} s = {frames / seconds:.1f} frames/s; "
              f"accuracy {s['accuracy']:.1f} % (general {s['general']:.1f} %), recall {s['recall']:.1f} %",
              flush=True)
    base = rows[0]
    lines = ["| variant | overrides | frames/s | x baseline | role accuracy (%) | Δ | general avg (%) | "
             "detection recall (%) | Δ |", "|---|---|---|---|---|---|---|---|---|"]
    for name, overrides, fps, s in rows:
        ov = ", ".join(f"`{k}={v}`" for k, v in overrides.items()) or "(defaults)"
        lines.append(f"| {name} | {ov} | {fps:.1f} | {fps / base[2]:.2f} | {s['accuracy']:.1f}{_span(s, 'accuracy')} | "
                     f"{s['accuracy'] - base[3]['accuracy']:+.1f} | {s['general']:.1f} | "
                     f"{s['recall']:.1f}{_span(s, 'recall')} | {s['recall'] - base[3]['recall']:+.1f} |")
    print()
    print(f"Machine: {header}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
