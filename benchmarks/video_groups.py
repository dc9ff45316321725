"""Groups on video against groups on trajectories, scored on labels made by others.

For each OpenTraj sequence with group labels (BIWI ETH, BIWI Hotel, UCY Zara01 under
``/work/shared/datasets/opentraj-groups``), the first ``--frames`` video frames are rendered
with ``groupleader synth --trajectories`` (the renderer's figures along the real paths over the
real reference frame), then

* **video**: ``groupleader analyze VIDEO --roles ours --fast`` (and without ``--fast`` when
  ``--every-frame``), scored with ``evaluate RUN --gt gt.csv`` (detection recall / precision at
  IoU 0.5, IDF1) and ``--groups groups.txt`` (pairwise, groups at 2/3, G-MITRE F1; the people
  of the span are those gt.csv shows on the frames analysed);
* **trajectories**: ``groupleader analyze-tracks`` on the same span of ``obsmat.txt`` (the
  source frames the video shows) ``--roles ours --pedestrians --homography H.txt``, scored with
  ``evaluate RUN --groups groups.txt`` (people: the file's ids in the span).

Every step is skipped when its output folder is already complete, so a second call only scores.
The render's CPU seconds per frame are reported (the machine is shared: CPU time, not wall time,
says what the renderer costs).

Usage::

    PYTHONPATH=. nice python benchmarks/video_groups.py --work /tmp/g32/bench --frames 1500
    PYTHONPATH=. python benchmarks/video_groups.py --work /tmp/g32/bench --only ucy_zara01 --every-frame
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
from pathlib import Path

DATA = Path("/work/shared/datasets/opentraj-groups")
#: The obsmat frame each reference.png was taken at, found by matching the people visible in it
#: to the projected trajectories (Zara01: frame 11, mean distance 12 px); for ETH and Hotel no
#: annotated frame matches (best mean distance ~50 px), so their background people stay.
REFERENCE_FRAME = {"ucy_zara01": 11}
SEQUENCES = ("ucy_zara01", "biwi_hotel", "biwi_eth")


def run(args: list[str]) -> float:
    """Run the CLI; returns the child's CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "groupleader", *args], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def span_file(src: Path, last_frame: float, out: Path) -> Path:
    """The rows of ``src`` (obsmat) on source frames <= ``last_frame``."""
    rows = [ln for ln in src.read_text().splitlines() if ln.strip() and float(ln.split()[0]) <= last_frame + 1e-6]
    out.write_text("\n".join(rows) + "\n")
    return out


def group_row(run_dir: Path, groups: Path, gt: Path | None) -> dict:
    """The Groups table row of ``evaluate RUN [--gt GT] --groups GROUPS``."""
    from groupleader.evaluation.groups import map_tracks_to_gt, read_run_groups, read_true_groups, score_groups
    from groupleader.evaluation.gt import read_ground_truth

    id_map = present = None
    if gt is not None:
        truth_gt = read_ground_truth(gt)
        id_map = map_tracks_to_gt(run_dir, truth_gt)
        present = (truth_gt.frame, truth_gt.ids)
    score = score_groups(read_run_groups(run_dir), read_true_groups(groups), id_map=id_map, present=present)
    row = score.row()
    row["people"] = score.people
    return row


def video_row(run_dir: Path, gt: Path) -> dict:
    """Detection recall / precision and IDF1 from ``evaluate RUN --gt GT --format json``."""
    out = subprocess.run([sys.executable, "-m", "groupleader", "evaluate", str(run_dir), "--gt", str(gt),
                          "--format", "json", "-q"], check=True, capture_output=True, text=True).stdout
    doc = json.loads(out)
    (video,) = doc["videos"].values()
    det, mot = video["detection"], video["mot"].get("0.5", {})
    return {"det": det, "mot": mot}


def to_mot(table: Path, out: Path, *, id_col: str) -> Path:
    """A CSV with ``frame, <id_col>, x, y, w, h`` (gt.csv, detections.csv) as MOTChallenge
    tracker output (rows with an id >= 0 only)."""
    import csv

    lines = []
    with open(table, newline="") as fh:
        for r in csv.DictReader(fh):
            if r.get(id_col) not in (None, "") and int(float(r[id_col])) >= 0:
                lines.append(f"{r['frame']},{int(float(r[id_col]))},{r['x']},{r['y']},{r['w']},{r['h']},1,-1,-1,-1")
    out.write_text("\n".join(lines) + "\n")
    return out


def tracks_row(mot: Path, run_dir: Path, groups: Path, gt: Path) -> dict:
    """analyze-tracks --roles ours --pedestrians on MOT boxes, its groups scored against ``gt``."""
    if not (run_dir / "groups.csv").is_file():
        run(["analyze-tracks", str(mot), "--roles", "ours", "--pedestrians", "--out", str(run_dir), "--overwrite", "-q"])
    return group_row(run_dir, groups, gt)


def one(name: str, work: Path, frames: int, every_frame: bool, seed: int = 0, sets: tuple[str, ...] = ()) -> dict:
    src = DATA / name
    out = work / name
    out.mkdir(parents=True, exist_ok=True)
    video = out / "synth"
    result: dict = {"name": name, "frames": frames}
    if not (video / "scene.json").is_file():
        extra = ["--reference-frame", str(REFERENCE_FRAME[name])] if name in REFERENCE_FRAME else []
        cpu = run(["synth", "--trajectories", str(src / "obsmat.txt"), "--background", str(src / "reference.png"),
                   "--homography", str(src / "H.txt"), "--groups", str(src / "groups.txt"), "--frames", str(frames),
                   "--seed", str(seed), "--out", str(video), *extra])
        result["synth_cpu_s_per_frame"] = cpu / frames
    scene = json.loads((video / "scene.json").read_text())
    s = scene["source"]
    last = s["source_first_frame"] + (frames - 1) * s["source_fps"] / scene["fps"]
    result["source_frames"] = [s["source_first_frame"], math.floor(last + 1e-6)]
    span = span_file(src / "obsmat.txt", last, out / "obsmat_span.txt")
    traj = out / "traj"
    if not (traj / "params.json").is_file() or not (traj / "groups.csv").is_file():
        run(["analyze-tracks", str(span), "--homography", str(src / "H.txt"), "--roles", "ours", "--pedestrians",
             "--out", str(traj), "--overwrite", "-q"])
    result["traj"] = group_row(traj, src / "groups.txt", None)
    # the same trajectory-level logic on the rendered video's exact boxes (gt.csv as tracker output)
    gt_mot = to_mot(video / "gt.csv", out / "gt_mot.txt", id_col="id")
    result["gt_boxes"] = tracks_row(gt_mot, out / "gt_tracks", src / "groups.txt", video / "gt.csv")
    variants = [("fast", ["--fast"])] + ([("every", [])] if every_frame else [])
    # --set STAGE.FIELD=V: a variant of the video runs, in folders named after it
    tag = "".join("_" + v.replace("=", "-").replace(".", "-") for v in sets)
    setargs = [a for v in sets for a in ("--set", v)]
    variants = [(label + tag, flags + setargs) for label, flags in variants]
    for label, flags in variants:
        rd = out / f"video_{label}"
        if not (rd / "groups.csv").is_file():
            cpu = run(["analyze", str(video / "video.mp4"), "--roles", "ours", *flags, "--no-video", "-q",
                       "--out", str(rd), "--overwrite"])
            result[f"analyze_{label}_cpu_s"] = cpu
        result[label] = video_row(rd, video / "gt.csv") | {"groups": group_row(rd, src / "groups.txt", video / "gt.csv")}
        # the video's own tracks through the trajectory-level logic: detection and tracking kept,
        # the online role logic replaced by the whole-file pair decision of analyze-tracks
        mot = to_mot(rd / "detections.csv", out / f"tracks_{label}.txt", id_col="track_id")
        result[f"{label}_tracks"] = tracks_row(mot, out / f"tracks_{label}", src / "groups.txt", video / "gt.csv")
    # finished video runs of earlier calls (other --set variants) join the table without re-running
    for rd in sorted(out.glob("video_*")):
        label = rd.name[len("video_"):]
        if label not in result and (rd / "groups.csv").is_file() and (rd / "params.json").is_file():
            result[label] = video_row(rd, video / "gt.csv") | {"groups": group_row(rd, src / "groups.txt", video / "gt.csv")}
            mot = to_mot(rd / "detections.csv", out / f"tracks_{label}.txt", id_col="track_id")
            result[f"{label}_tracks"] = tracks_row(mot, out / f"tracks_{label}", src / "groups.txt", video / "gt.csv")
    return result


def markdown(results: list[dict]) -> str:
    """One table: per file, the trajectory-level row, the exact-boxes row and each video row."""
    head = ("| file | input | det R | det P | IDF1 | pairwise F1 | groups@2/3 F1 | G-MITRE F1 | groups true/found |\n"
            "|---|---|---|---|---|---|---|---|---|")
    out = [head]

    def f(v):
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.2f}"

    for r in results:
        rows = [("trajectories (analyze-tracks)", r["traj"], None), ("exact video boxes (analyze-tracks)", r["gt_boxes"], None)]
        for key in sorted(k for k in r if k.startswith(("fast", "every")) and not k.endswith("_tracks")):
            rows.append((f"video `{key}`", r[key]["groups"], r[key]))
            if key + "_tracks" in r:
                rows.append((f"video `{key}` tracks (analyze-tracks)", r[key + "_tracks"], r[key]))
        for label, g, v in rows:
            det = v["det"] if v else None
            rec = det["matched"] / det["gt_boxes"] if det else None
            prec = det["matched"] / max(1, det["matched"] + det["false_positives"]) if det else None
            idf1 = v["mot"].get("idf1") if v else None
            out.append(f"| {r['name']} | {label} | {f(rec)} | {f(prec)} | {f(idf1)} | {f(g['Pairwise F1'])} | "
                       f"{f(g['Groups@2/3 F1'])} | {f(g['G-MITRE F1'])} | {g['True groups']}/{g['Found groups']} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--frames", type=int, default=1500)
    ap.add_argument("--only", nargs="*", default=list(SEQUENCES))
    ap.add_argument("--every-frame", action="store_true")
    ap.add_argument("--seed", type=int, default=0, help="synth seed (looks of the figures)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="STAGE.FIELD=V",
                    help="a parameter of the video runs (repeatable)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    results = []
    for name in a.only:
        r = one(name, a.work, a.frames, a.every_frame, a.seed, tuple(a.sets))
        results.append(r)
        print(json.dumps(r, default=float), flush=True)
    print(markdown(results))
    if a.json:
        a.json.write_text(json.dumps(results, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
