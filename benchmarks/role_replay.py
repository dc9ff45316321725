"""Rerun only the role logic of the perturbation suite's runs, with other ``roles.*`` values.

The role logic runs after the person tracker (``groupleader.pipeline.video``) and no stage
before it reads a ``roles.*`` value other than ``roles.mode``, so for ``ours`` the boxes and track
ids it is fed do not depend on its own parameters. ``record`` runs the suite's ``ours`` runs
(``benchmarks/robustness.py``'s copies and HOG caches) once and keeps, per frame, what the
activeness filter and the role logic were given (the matched boxes, the motion box, the camera
map) and what the writers were given besides; ``replay`` feeds those to a fresh activeness filter
and role logic built with ``--set`` values, writes the run folder with the ordinary writer and
scores it with the ordinary evaluation. With the recorded parameters the replayed
``detections.csv`` is byte-identical to the recorded run's (``--check``), so a replayed table is
the table the suite would print, in a fraction of its time (no decoding, motion, HOG or tracker).

Usage::

    PYTHONPATH=. nice python benchmarks/role_replay.py record --cache /tmp/me/cache --rec /tmp/me/rec
    PYTHONPATH=. python benchmarks/role_replay.py replay --rec /tmp/me/rec --check
    PYTHONPATH=. python benchmarks/role_replay.py replay --rec /tmp/me/rec --set roles.ours_swap=0.3 --json x.json
    # the second report split (robustness.py --split fresh; its HOG cache), replayed in seconds after:
    PYTHONPATH=. nice python benchmarks/role_replay.py record --cache /tmp/me/fresh --rec /tmp/me/frec \
        --copies original resize-0.75x resize-1.25x blur-1.5 contrast-0.7 bright+25 crop-right-top-10 mirror-1.1x drop-5th
"""

from __future__ import annotations

import argparse
import copy as copylib
import dataclasses
import json
import pickle
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import robustness

SPLIT_REPORT = ("mp4v", "jpeg30", "resize-0.9x", "resize-1.1x", "gamma-0.7", "gamma-1.4", "crop-left-10",
                "fps-0.7x", "fps-1.4x", "mirror-0.9x")
SPLIT_TUNING = ("original", "mirror", "half-rate", "noise-4")
#: The second report split (robustness.py --split fresh): record it with ``record --copies original
#: resize-0.75x ...`` (every name of robustness.FRESH_COPIES); its means print as ``fresh-*``.
SPLIT_FRESH = tuple(c.name for c in robustness.FRESH_COPIES)


class _Recorder:
    """Patches the pipeline module so one ``analyze`` call leaves its role-logic inputs here."""

    def __init__(self):
        self.frames: list[dict] = []  # per frame given to the activeness filter, in order
        self.results: dict[int, dict] = {}  # frame index -> what the writer got besides detections
        self.order: list[int] = []  # frames in the order the writer got them

    def install(self):
        from groupleader.pipeline import video

        rec = self
        real_filter, real_make, real_run = video.ActivenessFilter, video.make_role_logic, video.run
        real_mapped = video._mapped
        last = [None, None]  # the last boxes _mapped made and the map it used

        def mapped(dets, m):
            out = real_mapped(dets, m)
            last[:] = [out, m]
            return out

        class Filter(real_filter):
            def keep(self, detections):
                rec.frames.append({"dets": copylib.deepcopy(detections)})
                return super().keep(detections)

        def make(params):
            logic = real_make(params)
            update = logic.update

            def recorded(index, dets, box):
                # From a moving camera the logic is given the boxes in the first frame's
                # coordinates (video._mapped): keep the map, the replay maps them the same way.
                m = last[1] if last[0] is dets else None
                rec.frames[-1].update(index=int(index), box=box, map=None if m is None else np.array(m))
                return update(index, dets, box)

            logic.update = recorded
            return logic

        def run(frames, params, **kw):
            for result in real_run(frames, params, **kw):
                i = result.frame.index
                rec.order.append(i)
                # A frame analysed reduced (pipeline.max_side): the writer got its boxes in input
                # pixels, the role logic in analysed ones; keep the factor to scale them alike.
                rec.results[i] = {"time_ns": result.frame.time_ns, "motion": result.motion,
                                  "camera": result.camera, "history": result.history,
                                  "scale": getattr(result.frame, "scale", None)}
                yield result

        video.ActivenessFilter, video.make_role_logic, video.run, video._mapped = Filter, make, run, mapped
        return lambda: setattr(video, "ActivenessFilter", real_filter) or setattr(
            video, "make_role_logic", real_make) or setattr(video, "run", real_run) or setattr(
            video, "_mapped", real_mapped)


def record_job(job: dict) -> list[dict]:
    """robustness.run_job for ``ours`` with the recorder on; one pickle per (copy, sequence, speed)."""
    out = []
    for speed in job["speeds"]:
        for copy_name in job["copies"]:
            rec = _Recorder()
            undo = rec.install()
            try:
                recs = robustness.run_job({**job, "speeds": [speed], "copies": [copy_name], "modes": ["ours"]})
            finally:
                undo()
            r = recs[0]
            run_dir = Path(r["run"])
            meta = json.loads((run_dir / "params.json").read_text())
            path = Path(job["rec"]) / copy_name / f"{r['sequence']}-{speed}.pkl"
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("wb") as fh:
                pickle.dump({"record": r, "frames": rec.frames, "results": rec.results, "order": rec.order,
                             "meta": {k: meta[k] for k in ("source", "params", "total_frames") if k in meta},
                             "manifest": job["manifests"][copy_name]}, fh, protocol=pickle.HIGHEST_PROTOCOL)
            out.append(r)
    return out


def replay_one(path: Path, sets: dict[str, str], out_dir: Path, check: bool) -> dict:
    """Replay one recording with ``sets`` on top of its recorded parameters; score it."""
    from groupleader.core.params import to_dict
    from groupleader.core.types import Frame, FrameResult
    from groupleader.evaluation.manifest import read_manifest
    from groupleader.io.outputs import RunWriter
    from groupleader.pipeline.runner import evaluate_video
    from groupleader.pipeline.video import _mapped, make_role_logic
    from groupleader.roles.common import ActivenessFilter

    with path.open("rb") as fh:
        data = pickle.load(fh)
    r = data["record"]
    base = _params_from_dict(data["meta"]["params"])
    params = base.with_overrides(sets) if sets else base
    activeness = ActivenessFilter(params=params.roles)
    roles = make_role_logic(params.roles)
    decided: dict[int, object] = {}
    maps: dict[int, np.ndarray] = {}  # frame -> its map into the first frame's coordinates (moving camera)

    def finish(released):
        for index, dets in released:
            m = maps.pop(index, None)
            if m is not None:  # back to the frame's own pixels, as the pipeline does
                dets = _mapped(dets, np.linalg.inv(m))
            activeness.observe(dets, index)
            decided[index] = dets

    for fr in data["frames"]:
        dets = copylib.deepcopy(fr["dets"])
        dets = dets[activeness.keep(dets)]
        m = fr.get("map")  # recordings made before the map was kept: a still camera
        if m is not None:
            maps[fr["index"]] = m
            dets = _mapped(dets, m)
        finish(roles.update(fr["index"], dets, fr["box"]))
    finish(roles.flush())
    meta = dict(data["meta"], params=to_dict(params))
    writer = RunWriter(out_dir, meta=meta)
    blank = np.zeros((1, 1, 3), np.uint8)
    for i in data["order"]:
        res = data["results"][i]
        dets = decided[i]
        if res.get("scale") is not None:  # analysed reduced: boxes back in input pixels
            sx, sy = res["scale"]
            dets = dataclasses.replace(dets, xywh=dets.xywh * np.array([sx, sy, sx, sy]))
        writer.write(FrameResult(Frame(i, res["time_ns"], blank), res["motion"], dets, res["history"], None,
                                 camera=res["camera"]))
    writer.close(extra={"annotated_frames": None, "resolved": {}})
    video = next(v for v in read_manifest(data["manifest"]).videos if v.name == r["sequence"])
    ev = evaluate_video(video, out_dir)
    same = None
    if check:
        same = (out_dir / "detections.csv").read_bytes() == (Path(r["run"]) / "detections.csv").read_bytes()
    return {"sequence": r["sequence"], "copy": r["copy"], "mode": "ours", "speed": r["speed"],
            "accuracy": ev.accuracy, "counts": ev.counts, "recorded": r["accuracy"], "identical": same}


def _params_from_dict(d: dict):
    """The recorded AnalyzeParams; a ``roles`` field since removed is dropped (it had its default)."""
    import dataclasses

    from groupleader.pipeline.params import AnalyzeParams
    from groupleader.roles.params import RoleParams

    known = {f.name for f in dataclasses.fields(RoleParams)}
    flat = {f"{stage}.{k}": v for stage, fields in d.items() for k, v in fields.items()
            if stage != "roles" or k in known}
    return AnalyzeParams().with_overrides(flat)


def _replay_job(args) -> dict:
    path, sets, check, keep = args
    path = Path(path)
    if keep:
        out = Path(keep) / path.parent.name / path.stem
        if out.exists():
            shutil.rmtree(out)
        r = replay_one(path, sets, out, check)
        r["run"] = str(out)
        return r
    with tempfile.TemporaryDirectory(prefix="replay-") as tmp:
        return replay_one(path, sets, Path(tmp) / "run", check)


def mirror_agreement(records: list[dict], cache: Path) -> dict[str, float]:
    """Per sequence (every frame): share of matched boxes whose roles agree between the original
    and the mirror copy (benchmarks/mirror_agreement.py's measure)."""
    from benchmarks.mirror_agreement import agreement

    runs = {(r["copy"], r["sequence"]): Path(r["run"]) for r in records if r["speed"] == "all"}
    out = {}
    for (c, s), run in sorted(runs.items()):
        if c != "original" or ("mirror", s) not in runs:
            continue
        width = json.loads((cache / "copies" / "mirror" / s / "done.json").read_text())["size"][0]
        matched, agree, _ = agreement(run, runs[("mirror", s)], width, 0.5)
        out[s] = round(100.0 * agree / max(1, matched), 1)
    return out


def summary(records: list[dict]) -> dict:
    """Mean general average over the copies of each split, per speed."""
    out = {}
    for speed in ("all", "fast"):
        for split, copies in (("report", SPLIT_REPORT), ("tuning", SPLIT_TUNING), ("fresh", SPLIT_FRESH)):
            gens = []
            for c in copies:
                vals = [r["accuracy"] for r in records if r["speed"] == speed and r["copy"] == c]
                if vals:
                    gens.append(float(np.mean(vals)))
            out[f"{split}-{speed}"] = round(float(np.mean(gens)), 2) if gens else None
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    rec.add_argument("--copies", nargs="+", default=[c.name for c in robustness.COPIES])
    rec.add_argument("--speeds", nargs="+", default=["fast", "all"])
    rec.add_argument("--cache", type=Path, required=True)
    rec.add_argument("--rec", type=Path, required=True)
    rec.add_argument("--jobs", type=int, default=1)
    rep = sub.add_parser("replay")
    rep.add_argument("--rec", type=Path, required=True)
    rep.add_argument("--set", action="append", default=[], metavar="roles.FIELD=VALUE")
    rep.add_argument("--speeds", nargs="+", default=["all", "fast"])
    rep.add_argument("--copies", nargs="+", default=None)
    rep.add_argument("--sequences", nargs="+", default=None)
    rep.add_argument("--check", action="store_true", help="compare detections.csv with the recorded run")
    rep.add_argument("--jobs", type=int, default=1)
    rep.add_argument("--json", type=Path)
    rep.add_argument("--tables", action="store_true")
    rep.add_argument("--keep", type=Path, help="write the replayed run folders here (else temporary)")
    rep.add_argument("--agreement", type=Path, metavar="CACHE",
                     help="also the mirror agreement per sequence (needs --keep; CACHE: the suite's --cache)")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        from benchmarks.stability import checked_arguments, map_jobs

        args.set, args.sequences = [], None
        extra, manifest, sequences = checked_arguments(args)
        made = [{"manifest": str(args.manifest), "sequence": s, "copy": c, "cache": str(args.cache)}
                for c in args.copies if c != "original" for s in sequences]
        facts = [robustness.make_copy(j) for j in made]
        manifests = {"original": str(args.manifest)}
        for c in args.copies:
            if c != "original":
                manifests[c] = str(robustness.write_manifest(args.cache, robustness.BY_NAME[c],
                                                             [f for f in facts if f["copy"] == c], args.manifest))
        jobs = robustness.family_jobs(sequences, args.copies, manifests=manifests, modes=["ours"], speeds=args.speeds,
                                         extra=extra, cache=str(args.cache), rec=str(args.rec))
        # fast first within a family: the every-frame run reuses its HOG cache (robustness.py)
        records = [r for recs in map_jobs(record_job, jobs, args.jobs) for r in recs]
        (args.rec / "records.json").write_text(json.dumps(records, indent=1, default=float))
        print(json.dumps(summary(records)))
        return 0
    from benchmarks.stability import map_jobs, parse_set

    sets = parse_set(args.set)
    paths = sorted(p for p in args.rec.glob("*/*.pkl")
                   if p.stem.rsplit("-", 1)[1] in args.speeds and (args.copies is None or p.parent.name in args.copies)
                   and (args.sequences is None or p.stem.rsplit("-", 1)[0] in args.sequences))
    began = time.process_time()
    records = list(map_jobs(_replay_job, [(str(p), sets, args.check, args.keep) for p in paths], args.jobs))
    if args.json:
        args.json.write_text(json.dumps(records, indent=1, default=float))
    if args.check:
        bad = [f"{r['copy']}/{r['sequence']}/{r['speed']}" for r in records if not r["identical"]]
        print(f"identical detections.csv: {len(records) - len(bad)}/{len(records)} {bad[:8]}")
    if args.tables:
        seqs = list(dict.fromkeys(r["sequence"] for r in records))
        print(robustness.render(records, [c.name for c in robustness.COPIES], seqs, ["ours"],
                                [s for s in ("all", "fast") if s in args.speeds]))
    extra = {"agreement": mirror_agreement(records, args.agreement)} if args.agreement and args.keep else {}
    print(json.dumps({"set": sets, **summary(records), **extra, "cpu_s": round(time.process_time() - began, 1)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
