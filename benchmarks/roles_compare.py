"""Role logics side by side: paper (Table 1), exponential (6.6) and ours.

HOG dominates the time of ``analyze``, and the role logics only see its output, so this harness
runs the detector once per video and caches, per frame, what the pipeline hands the matcher and
the role logic: the HOG boxes and scores, each box's changed-pixel share (``box_motion``) and the
motion box (4.1). Replaying a cache runs matching, the activeness filter and a role logic exactly
as ``groupleader.pipeline.video.run`` does with its default schedule (HOG on every frame), so a replay
gives the same roles as ``groupleader analyze --roles MODE`` with the cached detector settings.

Usage (tables are printed; ``--readme`` also rewrites the section "Role logics compared")::

    PYTHONPATH=. python benchmarks/roles_compare.py --seeds 10 11 12 --real --readme benchmarks/README.md
    PYTHONPATH=. python benchmarks/roles_compare.py --seeds 0 1 2          # the tuning seeds

Caches go to ``--cache`` (default /tmp/groupleader-roles-cache), keyed by the video and a hash of
the HOG and motion parameters, so a change of detector defaults makes new caches.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from groupleader.core.params import to_dict
from groupleader.detect.params import HOGParams, MotionParams
from groupleader.evaluation.manifest import VideoSpec, read_manifest
from groupleader.roles.params import RoleParams
from groupleader.track.params import MatchingParams

SCENARIOS = ("transitory", "stationary-soft", "stationary-hard", "all-move", "cameraman", "false-positive")
MODES = ("paper", "exponential", "ours")
SECTION = "## Role logics compared"
DEFAULT_CACHE = Path("/tmp/groupleader-roles-cache")


# --- detector cache -----------------------------------------------------------------------


def _key(hog: HOGParams, motion: MotionParams) -> str:
    text = json.dumps({"hog": to_dict(hog), "motion": to_dict(motion)}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def detect_video(source: Path, *, hog: HOGParams = HOGParams(), motion: MotionParams = MotionParams(),
                 start: int = 1, end: int | None = None) -> dict[str, np.ndarray]:
    """Per-frame detector output of ``source`` as the pipeline computes it (HOG on every frame).

    Returns arrays: ``frames`` (F,), ``counts`` (F,) boxes per frame, ``xywh`` (B, 4), ``scores``
    (B,), ``motion`` (B,) changed-pixel share of each box, ``motion_box`` (F, 4) (-1 row = none).
    """
    from groupleader.detect.motion import MotionDetector, box_motion
    from groupleader.detect.people import PeopleDetector
    from groupleader.io.sources import open_source

    md, people = MotionDetector(params=motion), PeopleDetector(params=hog)
    frames, counts, boxes, scores, shares, mboxes = [], [], [], [], [], []

    def settle(frame, box, mask) -> None:
        dets = people.detect(frame.image)
        frames.append(frame.index)
        counts.append(len(dets))
        boxes.append(dets.xywh)
        scores.append(dets.scores)
        shares.append(box_motion(mask, dets.xywh))
        mboxes.append(box.as_xywh() if box is not None else np.full(4, -1.0))

    previous = None
    for frame in open_source(source, start=start, end=end):
        box = md.update(frame.image)  # the box of the previous frame (4.1 needs the next one)
        if previous is not None:
            settle(previous, box, md.last_mask)
        previous = frame
    if previous is not None:
        settle(previous, None, None)
    return {"frames": np.array(frames, int), "counts": np.array(counts, int),
            "xywh": np.concatenate(boxes).reshape(-1, 4) if boxes else np.zeros((0, 4)),
            "scores": np.concatenate(scores) if scores else np.zeros(0),
            "motion": np.concatenate(shares) if shares else np.zeros(0),
            "motion_box": np.array(mboxes, float).reshape(-1, 4)}


def cached(name: str, source: Path, cache: Path, *, start: int = 1, end: int | None = None,
           hog: HOGParams = HOGParams(), motion: MotionParams = MotionParams()) -> dict[str, np.ndarray]:
    """:func:`detect_video`, read from / written to ``cache/<name>-<params hash>.npz``."""
    path = cache / f"{name}-{_key(hog, motion)}.npz"
    if path.is_file():
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    out = detect_video(source, hog=hog, motion=motion, start=start, end=end)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **out)
    tmp.replace(path)
    return out


# --- replay -------------------------------------------------------------------------------


def cached_frames(det: dict[str, np.ndarray]):
    """(frame index, HOG Detections with their motion shares, motion box or None) of a cache, in order."""
    from groupleader.core.types import Detections, MotionBox

    offsets = np.concatenate([[0], np.cumsum(det["counts"])])
    for k, index in enumerate(det["frames"].tolist()):
        a, b = offsets[k], offsets[k + 1]
        mb = det["motion_box"][k]
        yield (index, Detections(det["xywh"][a:b], det["scores"][a:b], motion=det["motion"][a:b]),
               None if mb[0] < 0 else MotionBox(*(int(v) for v in mb)))


def replay(det: dict[str, np.ndarray], roles: RoleParams, *, matching: MatchingParams = MatchingParams()):
    """Person tracking, activeness filter and role logic over a cache, as ``pipeline.run`` does.

    Returns :class:`groupleader.evaluation.run.Predictions` (frame-sorted)."""
    from groupleader.core.types import Detections
    from groupleader.evaluation.run import Predictions, scored_role
    from groupleader.pipeline.video import make_role_logic
    from groupleader.roles.common import ActivenessFilter
    from groupleader.track.params import TrackingParams
    from groupleader.track.tracking import make_tracker

    # The person tracker analyze picks for this role logic (matching.kind); the cache holds no
    # frames, so the Kalman tracker runs without its appearance re-identification here.
    matcher = make_tracker(matching=matching, tracking=TrackingParams(), role_mode=roles.mode)
    activeness, logic = ActivenessFilter(params=roles), make_role_logic(roles)
    rows: list[tuple[int, Detections]] = []

    def finish(released) -> None:
        for index, dets in released:
            activeness.observe(dets, index)
            rows.append((index, dets))

    for index, dets, box in cached_frames(det):
        matched = matcher.update(dets, index)
        matched = matched[activeness.keep(matched)]
        finish(logic.update(index, matched, box))
    finish(logic.flush())
    frame = np.array([i for i, d in rows for _ in range(len(d))], int)
    order = np.argsort(frame, kind="stable")
    raw = np.array([r for _, d in rows for r in d.roles], dtype=object)[order]
    return Predictions(Path("replay"), frame[order],
                       np.array([t for _, d in rows for t in d.track_ids], int)[order],
                       np.concatenate([d.xywh for _, d in rows]).reshape(-1, 4)[order] if rows else np.zeros((0, 4)),
                       np.array([scored_role(r) for r in raw], dtype=object), raw)


# --- videos -------------------------------------------------------------------------------


# A video to score: the manifest's own entry type (synthetic scenes get one built here).
Video = VideoSpec


def synthetic_videos(seeds, cache: Path, scenarios=SCENARIOS) -> list[Video]:
    """Render every scenario at every seed (once) into ``cache/scenes``."""
    from groupleader.synth.render import render_scenario

    out = []
    for seed in seeds:
        for name in scenarios:
            scene = cache / "scenes" / f"{name}-s{seed}"
            if not (scene / "gt.csv").is_file():
                render_scenario(name, scene, seed=seed)
            out.append(Video(f"{name} s{seed}", scene / "video.mp4", scene / "gt.csv", sampling_rate=10))
    return out


def real_videos(manifest: Path = ROOT / "datasets" / "real.toml") -> list[Video]:
    m = read_manifest(manifest)
    return [v for v in m.videos if v.source.exists()]


def _cache_one(args) -> str:
    video, cache = args
    cached(video.name.replace(" ", "_"), video.source, cache, start=video.start, end=video.end)
    return video.name


def warm(videos: list[Video], cache: Path, jobs: int) -> None:
    """Fill the detector cache, ``jobs`` videos at a time."""
    todo = [(v, cache) for v in videos]
    if jobs <= 1:
        for t in todo:
            print("cached", _cache_one(t), file=sys.stderr, flush=True)
        return
    with ProcessPoolExecutor(jobs) as pool:
        for name in pool.map(_cache_one, todo):
            print("cached", name, file=sys.stderr, flush=True)


def evaluate_video(video: Video, cache: Path, roles: RoleParams):
    """Replay ``video`` with ``roles`` (the video's state applied) and score it (Table 2 row)."""
    from groupleader.evaluation.gt import read_ground_truth
    from groupleader.evaluation.metrics import evaluate
    from groupleader.evaluation.params import EvalParams

    det = cached(video.name.replace(" ", "_"), video.source, cache, start=video.start, end=video.end)
    if video.state is not None:
        roles = dataclasses.replace(roles, state=video.state)
    gt = read_ground_truth(video.gt, roles=video.roles)
    keep = (gt.frames >= video.start) & (True if video.end is None else gt.frames <= video.end)
    if not keep.all():
        gt = gt.on_frames(gt.frames[keep])
    ev = evaluate(replay(det, roles), gt, params=EvalParams(sampling_rate=video.sampling_rate), name=video.name)
    # No run folder: the tables still say what produced them (the defaults of every stage but the
    # role logic's, which is ``roles``), so a mode is never scored as "unknown".
    from groupleader.io.provenance import RunProvenance, params_hash
    from groupleader.pipeline.params import AnalyzeParams

    stated = RunProvenance(mode=roles.mode, params_hash=params_hash(dataclasses.replace(AnalyzeParams(), roles=roles)),
                           checked=True)
    return dataclasses.replace(ev, provenance=stated)


def compare(videos: list[Video], cache: Path, *, roles: RoleParams = RoleParams(), modes=MODES):
    """{mode: [VideoEvaluation per video]} and the side-by-side Table (``compare_table``)."""
    from groupleader.evaluation.report import compare_table

    variants = {m: [evaluate_video(v, cache, dataclasses.replace(roles, mode=m)) for v in videos] for m in modes}
    return variants, compare_table(variants)


def _replace_section(readme: Path, body: str) -> None:
    text = readme.read_text() if readme.is_file() else "# Benchmarks\n"
    start = text.find(SECTION)
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + body
    else:
        nxt = text.find("\n## ", start + len(SECTION))
        text = text[:start] + body + (text[nxt + 1:] if nxt >= 0 else "")
    readme.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=[10, 11, 12], help="synthetic seeds (default: untuned 10-12)")
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--real", action="store_true", help="also the hand-labelled real sequences (datasets/real.toml)")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    ap.add_argument("--jobs", type=int, default=2, help="processes filling the detector cache")
    ap.add_argument("--readme", type=Path, help=f"rewrite the section '{SECTION[3:]}' of this file")
    args = ap.parse_args(argv)

    from groupleader.evaluation.formats import render_markdown, render_text

    began = time.time()
    synth = synthetic_videos(args.seeds, args.cache, args.scenarios)
    real = real_videos() if args.real else []
    warm(synth + real, args.cache, args.jobs)
    blocks = []
    for title, videos in (("Synthetic scenes, seeds " + " ".join(map(str, args.seeds)), synth), ("Real sequences", real)):
        if not videos:
            continue
        _, table = compare(videos, args.cache)
        print(f"\n{title}\n" + render_text(table))
        blocks.append(f"**{title}**\n\n" + render_markdown(table))
    if args.readme is not None:
        cmd = "PYTHONPATH=. python benchmarks/roles_compare.py " + " ".join(argv if argv is not None else sys.argv[1:])
        ours = {f.name: getattr(RoleParams(), f.name) for f in dataclasses.fields(RoleParams) if f.name.startswith("ours_")}
        body = (f"{SECTION}\n\nPaper Table 1 logic (`--roles paper`), exponential-motion voting (6.6, "
                "`--roles exponential`) and our logic (`--roles ours`, `groupleader/roles/ours.py`) on the same "
                "cached HOG detections, scored as Table 2 (sampling every 10th frame on the synthetic scenes, the "
                "manifest's rate on the real ones). Defaults of `ours_*` were tuned on synthetic seed 0 (HOG boxes), "
                "seeds 0-2 (ground-truth boxes as detections) and the real sequences; seeds 10-12 were not looked "
                "at while tuning. Ours holds 50 frames (`ours_latency`) and labels them in hindsight.\n\n"
                f"Command: `{cmd.strip()}`  \nMachine: {platform.processor() or platform.machine()}, Python "
                f"{platform.python_version()}; {time.time() - began:.0f} s on a warm cache (HOG fills it at "
                "~1-3 frames/s per process).  \n"
                f"Defaults: `{ours}`\n\n" + "\n\n".join(blocks) + "\n")
        _replace_section(args.readme, body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
