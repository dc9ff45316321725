"""Moving-camera scenes: still / pan / walk, ``ours`` and ``paper``, with and without motion
compensation: Table 2 accuracy, motion-box IoU against the scene's truth, the leader's heading
error, and the camera estimate's error against the renderer's true camera motion.

    python benchmarks/camera_scenes.py [--seeds 101 102] [--fast] [--jobs 2] [--work /tmp/camera_scenes]

Motion-box truth: on frame k, the union of the ground-truth boxes (image coordinates) of the
people whose figure changes between frames k-1 and k+1 (the frames three-frame differencing
compares): walking on k or k+1, or their arm moving (gesture or wave). Frames where nobody moves
have no true box. IoU is averaged over the frames with a true box (a missing box scores 0);
"false boxes" counts the frames with a box but no true one.

Seeds 101 and 102 were never used while choosing any parameter (the compensation's settings were
chosen on stationary-soft seed 101 pan only for the estimator's corner count and inlier distance,
by its camera error, not by accuracy).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from groupleader.synth.render import build_scene

SCENARIOS = ("transitory", "stationary-soft", "cameraman")
CAMERAS = ("still", "pan", "walk")


def _run(cmd: list[str]) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def motion_truth(scene_dir: Path, scenario: str, seed: int, camera: str) -> dict[int, tuple[int, int, int, int]]:
    """frame -> (x0, y0, x1, y1) union of the boxes of the people who move on frames k-1..k+1."""
    scene = build_scene(scenario, seed=seed, camera=camera)
    gt = pd.read_csv(scene_dir / "gt.csv")
    gt = gt[gt["id"].notna()]
    n = scene.frames
    out = {}
    for k in range(2, n):
        ids = []
        for actor, tr in zip(scene.script.actors, scene.tracks):
            i = k - 1
            walks = np.any(tr.velocity[i] != 0) or np.any(tr.velocity[i + 1] != 0)
            arm = any(tr.gesture[j] != tr.gesture[j - 1] or tr.wave[j] != tr.wave[j - 1] for j in (i, i + 1))
            if walks or arm:
                ids.append(actor.id)
        rows = gt[(gt["frame"] == k) & gt["id"].isin(ids)]
        if len(rows):
            out[k] = (int(rows.x.min()), int(rows.y.min()), int((rows.x + rows.w).max()), int((rows.y + rows.h).max()))
    return out


def _iou(a, b) -> float:
    ix = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def motion_scores(run: Path, truth: dict) -> tuple[float, int]:
    m = pd.read_csv(run / "motion.csv")
    pred = {int(r.frame): (r.x, r.y, r.x + r.w, r.y + r.h) for r in m.itertuples() if not np.isnan(r.x)}
    ious = [_iou(pred[k], t) if k in pred else 0.0 for k, t in truth.items()]
    false = sum(1 for k in pred if k not in truth)
    return float(np.mean(ious)) if ious else float("nan"), false


def heading_vector_error(run: Path, scene_dir: Path) -> float:
    """Mean |estimated - true| leader heading (px/frame) over the frames where the leader walks
    and a heading is reported: unlike the angle, it sees a camera's turn along the walk."""
    lead = pd.read_csv(run / "leader.csv")
    gt = pd.read_csv(scene_dir / "gt.csv")
    gt = gt[(gt["role"] == "leader") & (np.hypot(gt.heading_dx.fillna(0), gt.heading_dy.fillna(0)) > 0)]
    m = gt.merge(lead, on="frame", suffixes=("_gt", ""))
    m = m[m.heading_dx.notna()]
    if not len(m):
        return float("nan")
    return float(np.mean(np.hypot(m.heading_dx - m.heading_dx_gt, m.heading_dy - m.heading_dy_gt)))


def camera_error(run: Path, scene_dir: Path) -> tuple[float, float]:
    """Mean and 95th percentile of the corner displacement error (px) of the estimated
    frame-to-frame motion against the true one, over the frames estimated."""
    est_path, true_path = run / "camera.csv", scene_dir / "camera.csv"
    if not est_path.is_file() or not true_path.is_file():
        return float("nan"), float("nan")
    return corner_errors(pd.read_csv(est_path), pd.read_csv(true_path))


def true_steps(true: pd.DataFrame) -> dict[int, np.ndarray]:
    s, tx, ty = true.s.values, true.tx.values, true.ty.values
    out = {}
    for i in range(1, len(true)):
        r = s[i] / s[i - 1]
        out[int(true.frame.values[i])] = np.array([[r, 0, tx[i] - r * tx[i - 1]], [0, r, ty[i] - r * ty[i - 1]]])
    return out


def step_error(a: np.ndarray, b: np.ndarray, w: int = 640, h: int = 480) -> float:
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], float)
    return float(np.max(np.hypot(*(corners @ a.T - corners @ b.T).T)))


def corner_errors(est: pd.DataFrame, true: pd.DataFrame) -> tuple[float, float]:
    truth = true_steps(true)
    errs = []
    for r in est.itertuples():
        c, s = np.cos(np.radians(r.rotation_deg)), np.sin(np.radians(r.rotation_deg))
        a = np.array([[r.scale * c, -r.scale * s, r.tx], [r.scale * s, r.scale * c, r.ty]])
        if int(r.frame) in truth:
            errs.append(step_error(a, truth[int(r.frame)]))
    if not errs:
        return float("nan"), float("nan")
    return float(np.mean(errs)), float(np.percentile(errs, 95))


def one(work: Path, scenario: str, seed: int, camera: str, roles: str, compensate: str, fast: bool) -> dict:
    scene_dir = work / "scenes" / f"{scenario}-{seed}-{camera}"
    run = work / "runs" / f"{scenario}-{seed}-{camera}-{roles}-{compensate}{'-fast' if fast else ''}"
    if not (run / "params.json").is_file():
        cmd = ["groupleader", "analyze", str(scene_dir / "video.mp4"), "--roles", roles, "--no-video", "-q",
               "--out", str(run), "--overwrite", "--set", f"motion.compensate={compensate}"]
        if fast:
            cmd.append("--fast")
        _run(["nice", *cmd])
    ev = json.loads(_run(["groupleader", "evaluate", str(run), "--gt", str(scene_dir / "gt.csv"), "--format", "json"]))
    t2 = ev["tables"]["table2"]["rows"][0]
    # no leader table when no frame had a leader box to score
    lead = ev["tables"].get("leader", {"rows": [{}]})["rows"][0]
    iou, false = motion_scores(run, motion_truth(scene_dir, scenario, seed, camera))
    cam_mean, cam_95 = camera_error(run, scene_dir)
    return {"scenario": scenario, "seed": seed, "camera": camera, "roles": roles, "compensate": compensate,
            "accuracy": t2["Accuracy (%)"], "motion_iou": iou, "false_boxes": false,
            "heading_err": lead.get("Heading error mean (deg)"), "heading_frames": lead.get("Heading frames"),
            "heading_vec_err": heading_vector_error(run, scene_dir),
            "leader_iou": lead.get("Mean IoU"), "cam_err_mean": cam_mean, "cam_err_p95": cam_95}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[101, 102])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--fast", action="store_true", help="analyze --fast (HOG every 6th frame)")
    ap.add_argument("--roles", nargs="+", choices=("ours", "paper"), default=["ours", "paper"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-other-way", action="store_true",
                    help="skip the moving scenes with the compensation the other way (ours off, paper on)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/camera_scenes"))
    ap.add_argument("--out", type=Path, help="CSV of every run's figures")
    args = ap.parse_args()
    jobs = []
    for scenario in args.scenarios:
        for seed in args.seeds:
            for camera in CAMERAS:
                d = args.work / "scenes" / f"{scenario}-{seed}-{camera}"
                if not (d / "gt.csv").is_file():
                    _run(["groupleader", "synth", scenario, "--seed", str(seed), "--camera", camera, "--out", str(d)])
                for roles in args.roles:
                    if args.no_other_way and roles == "paper" and camera != "still":
                        jobs.append((scenario, seed, camera, roles, "on"))
                        continue
                    jobs.append((scenario, seed, camera, roles, "auto"))
                    if camera != "still" and not args.no_other_way:
                        # the same moving scene without compensation (paper's auto is already off)
                        jobs.append((scenario, seed, camera, roles, "off" if roles == "ours" else "on"))
    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda j: one(args.work, *j, args.fast), jobs))
    df = pd.DataFrame(rows)
    if args.out:
        df.to_csv(args.out, index=False)
    pd.set_option("display.width", 200)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    summary = df.groupby(["roles", "camera", "compensate"]).agg(
        accuracy=("accuracy", "mean"), motion_iou=("motion_iou", "mean"), false_boxes=("false_boxes", "mean"),
        heading_err=("heading_err", "mean"), heading_vec_err=("heading_vec_err", "mean"),
        cam_err_mean=("cam_err_mean", "mean"))
    print()
    print(summary.to_string(float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
