"""Leader box size and position: our DSST against dlib's correlation_tracker, on a real leader clip
and on synthetic scenes with a known answer.

Real (``--video``, default tud-campus): both trackers run free from the first box leader.csv
reports (a leader_goals.py run folder, ``--run``), to the end of the clip, and are scored against
the labelled leader's box (the first leader listed on a frame). Printed:

- the spread over small perturbations of that first box (centre +-1 px in x and y, size x0.98 /
  1 / 1.02, the same perturbed box for both trackers): mean, sd, median, range, how often ours
  >= dlib, and each tracker's mean box height over the first box's;
- where the difference is lost on the unperturbed start: ours' centres with dlib's sizes, and
  dlib's centres with ours';
- what the ground truth allows: its boxes against a straight-line, constant-size fit of
  themselves (its own jitter), and that fit's centres with the first box's shape (the best a
  tracker that keeps the first box's shape can score on a steady walk).

Synthetic (``--synthetic``): a person-shaped (150 x 50) smooth random texture growing or
shrinking by a known rate a frame (height error, %), a walking figure (groupleader.synth) at a
constant height (height excursion, %), and one-frame translations of that figure on a flat
background (the estimated shift, px).

    PYTHONPATH=. python benchmarks/leader_goals.py --roles ours --real-only --only tud-campus --cache C --runs R
    PYTHONPATH=. python benchmarks/leader_scale.py --run R/ours/tud-campus [--set FIELD=VALUE]
    PYTHONPATH=. python benchmarks/leader_scale.py --synthetic [--set FIELD=VALUE]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.types import LEADER
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.manifest import read_manifest
from groupleader.evaluation.run import read_leader
from groupleader.io.sources import open_source
from groupleader.pipeline.params import AnalyzeParams
from groupleader.synth.figure import FigureStyle, Pose, draw_labels, paste, patch_box
from groupleader.track.dsst import DSSTTracker
from groupleader.track.params import DSSTParams

sys.path.insert(0, str(Path(__file__).resolve().parent))
from leader_goals import ROOT, _iou


def iou(a, b) -> float:
    return float(_iou(np.asarray(a, float), np.asarray(b, float)[None])[0])


def centre(box) -> np.ndarray:
    return np.array([box[0] + box[2] / 2.0, box[1] + box[3] / 2.0])


def boxed(c, size) -> tuple:
    return (c[0] - size[0] / 2.0, c[1] - size[1] / 2.0, size[0], size[1])


def run_both(images: list, box, params: DSSTParams) -> tuple[list, list]:
    """Boxes of ours and of dlib on every image, both started on ``box`` in the first."""
    import dlib

    ours = DSSTTracker(params=params)
    ours.init(images[0], box)
    theirs = dlib.correlation_tracker()
    x, y, w, h = box
    theirs.start_track(cv2.cvtColor(images[0], cv2.COLOR_BGR2RGB), dlib.drectangle(x, y, x + w, y + h))
    a, b = [tuple(box)], [tuple(box)]
    for img in images[1:]:
        a.append(ours.update(img)[0])
        theirs.update(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
        p = theirs.get_position()
        b.append((p.left(), p.top(), p.width(), p.height()))
    return a, b


def real(run: Path, video: str, params: DSSTParams) -> None:
    spec = next(v for v in read_manifest(ROOT / "datasets" / "real.toml").videos if v.name == video)
    gt = read_ground_truth(spec.gt, roles=spec.roles)
    track = read_leader(run)
    has = ~np.isnan(track.xywh[:, 0]) & ~track.lost
    first = int(track.frame[has].min())
    box0 = tuple(float(v) for v in track.xywh[list(track.frame).index(first)])
    lead = gt.roles == LEADER
    frames, pick = np.unique(gt.frame[lead], return_index=True)
    last = spec.end if spec.end is not None else int(frames.max())
    truth = {int(f): gt.xywh[lead][i] for f, i in zip(frames, pick) if first <= f <= last}
    images = {f.index: f.image for f in open_source(spec.source, start=first, end=max(truth))}
    seq = [images[f] for f in range(first, max(truth) + 1)]
    scored = [f - first for f in sorted(truth)]
    gts = [truth[f] for f in sorted(truth)]
    print(f"{video}: first box {tuple(round(v, 2) for v in box0)} on frame {first}; {len(gts)} scored frames")

    rows = []
    for dx, dy, s in itertools.product((-1, 0, 1), (-1, 0, 1), (0.98, 1.0, 1.02)):
        b = boxed(centre(box0) + (dx, dy), (box0[2] * s, box0[3] * s))
        a, d = run_both(seq, b, params)
        rows.append([np.mean([iou(a[k], g) for k, g in zip(scored, gts)]),
                     np.mean([iou(d[k], g) for k, g in zip(scored, gts)]),
                     np.mean([a[k][3] for k in scored]) / box0[3], np.mean([d[k][3] for k in scored]) / box0[3]])
    r = np.array(rows)
    print("\n27 starts (centre +-1 px, size x0.98 / 1 / 1.02)\n")
    print("| tracker | mean IoU mean | sd | median | min | max | mean height / first box's |")
    print("|---|---|---|---|---|---|---|")
    for name, j in (("ours", 0), ("dlib", 1)):
        v = r[:, j]
        print(f"| {name} | {v.mean():.3f} | {v.std():.3f} | {np.median(v):.3f} | {v.min():.3f} | {v.max():.3f} "
              f"| {r[:, 2 + j].mean():.3f} |")
    print(f"\nours >= dlib on {(r[:, 0] >= r[:, 1]).sum()} of {len(r)} starts")

    a, d = run_both(seq, box0, params)
    parts = [[iou(a[k], g), iou(boxed(centre(a[k]), d[k][2:]), g), iou(boxed(centre(d[k]), a[k][2:]), g),
              iou(d[k], g)] for k, g in zip(scored, gts)]
    m = np.mean(parts, axis=0)
    logged = {int(f): b for f, b in zip(track.frame, track.xywh)}
    own = np.mean([iou(logged[f], truth[f]) if f in logged else 0.0 for f in sorted(truth)])
    print(f"\nleader.csv's own boxes (the pipeline's tracker, started on the unrounded box): {own:.3f}")
    print(f"unperturbed start: ours {m[0]:.3f}; ours' centres with dlib's sizes {m[1]:.3f}; "
          f"dlib's centres with ours' sizes {m[2]:.3f}; dlib {m[3]:.3f}")

    g = np.array(gts, float)
    f = np.array(scored, float)
    cx, cy = g[:, 0] + g[:, 2] / 2, g[:, 1] + g[:, 3] / 2
    px, py = np.polyfit(f, cx, 1), np.polyfit(f, cy, 1)
    fit = np.stack([np.polyval(px, f), np.polyval(py, f)], axis=1)
    own = np.mean([iou(boxed(c, g[:, 2:].mean(axis=0)), b) for c, b in zip(fit, g)])
    print(f"ground truth: mean size {g[:, 2].mean():.1f} x {g[:, 3].mean():.1f} (first box {box0[2]:.1f} x "
          f"{box0[3]:.1f}); height sd {g[:, 3].std():.1f} px; centre sd about the fit x {np.std(cx - fit[:, 0]):.1f} "
          f"y {np.std(cy - fit[:, 1]):.1f} px; against its own fit {own:.3f}")
    for s in (g[:, 3].mean() / box0[3], 1.0, 1.05):
        v = np.mean([iou(boxed(c, (box0[2] * s, box0[3] * s)), b) for c, b in zip(fit, g)])
        print(f"  the fit with the first box's shape x {s:.3f}: {v:.3f}")


def _texture(seed: int, size) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur((rng.random((*size, 3)) * 255).astype(np.uint8), (0, 0), 2.0)


def _scaled_scene(tex, scale, size=(400, 400)) -> np.ndarray:
    """The texture scaled about the frame centre (sub-pixel exact) on flat grey."""
    h0, w0 = tex.shape[:2]
    cx, cy = size[1] / 2, size[0] / 2
    m = np.float32([[scale, 0, cx - scale * w0 / 2], [0, scale, cy - scale * h0 / 2]])
    m[:, 2] += 0.5 * scale - 0.5  # pixel centres: texture pixel u covers [u, u + 1)
    warped = cv2.warpAffine(tex, m, (size[1], size[0]), flags=cv2.INTER_LINEAR)
    inside = cv2.warpAffine(np.full((h0, w0), 255, np.uint8), m, (size[1], size[0]), flags=cv2.INTER_NEAREST)
    img = np.full((*size, 3), 100, np.uint8)
    img[inside > 0] = warped[inside > 0]
    return img


STYLE = FigureStyle(height=140, build=1.0, skin=(120, 150, 200), hair=(30, 30, 40), shirt=(40, 90, 160),
                    trousers=(60, 50, 45), shoes=(20, 20, 20))


def _walker(background, x, phase, swing):
    labels, x0, y0 = draw_labels(STYLE, Pose(x=x, y=230, phase=phase, swing=swing))
    img = background.copy()
    paste(img, np.zeros(img.shape[:2], int), labels, x0, y0, STYLE.palette(), 1)
    return img, patch_box(labels, x0, y0, width=img.shape[1], height=img.shape[0])


def synthetic(params: DSSTParams) -> None:
    tex = _texture(2, (150, 50))
    print("| scale change a frame | ours: height error, mean over 30 frames | last | dlib: mean | last |")
    print("|---|---|---|---|---|")
    for rate in (1 / 1.01, 1 / 1.005, 1 / 1.0025, 1.0025, 1.005, 1.01):
        images = [_scaled_scene(tex, rate**t) for t in range(31)]
        box0 = (175.0, 125.0, 50.0, 150.0)
        a, d = run_both(images, box0, params)
        ea = [100 * math.log(b[3] / 150 / rate**t) for t, b in enumerate(a)][1:]
        ed = [100 * math.log(b[3] / 150 / rate**t) for t, b in enumerate(d)][1:]
        print(f"| {100 * math.log(rate):+.2f} % | {np.mean(ea):+.1f} % | {ea[-1]:+.1f} % | {np.mean(ed):+.1f} % "
              f"| {ed[-1]:+.1f} % |")

    rng = np.random.default_rng(0)
    background = cv2.GaussianBlur((rng.random((300, 400, 3)) * 255).astype(np.uint8), (0, 0), 4.0)
    frames = [_walker(background, 100 + 5.0 * t, 2 * math.pi * 5.0 * t / 70.0, 1.0) for t in range(30)]
    a, d = run_both([f[0] for f in frames], frames[0][1], params)
    widths = [f[1][2] for f in frames]
    h0 = frames[0][1][3]
    worst = [100 * max(abs(math.log(b[3] / h0)) for b in boxes) for boxes in (a, d)]
    print(f"\nwalker, 140 px, 5 px a frame, tight width {min(widths)}-{max(widths)} px: largest height excursion "
          f"over 30 frames ours {worst[0]:.1f} %, dlib {worst[1]:.1f} %")

    flat = np.full((300, 400, 3), 90, np.uint8)
    img0, b0 = _walker(flat, 100.0, 0.0, 0.0)
    cell = None
    print("\n| one-frame shift (px) | ours' estimate | dlib's estimate |")
    print("|---|---|---|")
    for shift in (1, 2, 3, 4, 6, 8, 12):
        img1, b1 = _walker(flat, 100.0 + shift, 0.0, 0.0)
        a, d = run_both([img0, img1], b0, params)
        print(f"| {shift} | {centre(a[1])[0] - centre(b0)[0]:.2f} | {centre(d[1])[0] - centre(b0)[0]:.2f} |")
        if cell is None:
            t = DSSTTracker(params=params)
            t.init(img0, b0)
            cell = params.cell_size * t._chip_scale[0]
    print(f"\n(box {b0[2]} x {b0[3]} px: one translation cell = {cell:.1f} image px)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", help="a leader_goals.py run folder (leader.csv) of the video")
    ap.add_argument("--video", default="tud-campus")
    ap.add_argument("--synthetic", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a DSSTParams field")
    args = ap.parse_args(argv)
    overrides = dict(f"dsst.{kv}".split("=", 1) for kv in args.set)
    params = AnalyzeParams().with_overrides(overrides).dsst
    if args.run:
        real(Path(args.run), args.video, params)
    if args.synthetic:
        synthetic(params)
    return 0


if __name__ == "__main__":
    sys.exit(main())
