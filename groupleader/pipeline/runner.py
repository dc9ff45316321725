"""Evaluate whole datasets: run (or reuse) ``analyze`` for each manifest video, then score it.

A run is reused when ``out_dir/detections.csv`` exists, ``out_dir/params.json`` does not say
``"partial": true`` and its ``"params"`` entry equals the parameters that would be used now, so
changing a manifest override or ``--roles`` re-runs exactly the videos it affects.

By default the runs go to ``runs/<manifest name>-<role logic>-<parameter hash>/<video name>``
(:func:`default_runs_dir`), so runs of different role logics or parameters never share a folder;
with ``--no-run`` a run made with other parameters than those asked for is refused.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from groupleader.core.errors import InputError
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.manifest import Manifest, VideoSpec
from groupleader.evaluation.metrics import VideoEvaluation, evaluate_run
from groupleader.evaluation.params import EvalParams
from groupleader.io.provenance import read_params


def overrides_for(video: VideoSpec, *, roles_mode: str | None = None,
                  preset: dict[str, Any] | None = None) -> dict[str, Any]:
    """Analyze overrides of a video: a ``preset`` (``--fast``), its ``params``, then ``state`` (as
    ``roles.state``), then the command line's ``roles_mode`` (as ``roles.mode``); later ones win."""
    out = {**(preset or {}), **video.params}
    if video.state is not None:
        out["roles.state"] = video.state
    if roles_mode is not None:
        out["roles.mode"] = roles_mode
    return out


def build_params(overrides: dict[str, Any]):
    """``AnalyzeParams`` with overrides (imported lazily: the pipeline is optional here)."""
    from groupleader.pipeline.params import AnalyzeParams

    return AnalyzeParams().with_overrides(overrides)


def load_analyze() -> Callable[..., Path]:
    from groupleader.pipeline.video import analyze

    return analyze


def _as_json(value: Any) -> Any:
    return json.loads(json.dumps(value))


def can_reuse(out_dir: Path, params) -> bool:
    """True when ``out_dir`` holds detections made with exactly ``params``."""
    from groupleader.core.params import to_dict
    from groupleader.io.provenance import check_run

    if not (out_dir / "detections.csv").is_file():
        return False
    meta = read_params(out_dir)
    if meta is None or meta.get("partial"):  # an interrupted run is never reused
        return False
    try:
        check_run(out_dir, meta)  # tables intact, no unfinished re-run beside it
    except InputError:
        return False
    return meta.get("params") == _as_json(to_dict(params))


def run_params(video: VideoSpec, *, roles_mode: str | None = None, where: Path | None = None,
               preset: dict[str, Any] | None = None):
    """The AnalyzeParams a manifest video is analysed with; a bad override is an InputError."""
    try:
        return build_params(overrides_for(video, roles_mode=roles_mode, preset=preset))
    except (KeyError, ValueError, TypeError) as exc:
        raise InputError(where or video.source, f"video {video.name!r}: {str(exc).strip(chr(34))}") from None


def ensure_run(video: VideoSpec, out_dir: Path, *, params, progress: bool = True, force: bool = False
               ) -> tuple[Path, bool]:
    """Run analyze on ``video`` into ``out_dir`` unless a run with ``params`` is there:
    (out_dir, reused)."""
    if not force and can_reuse(out_dir, params):
        return out_dir, True
    out_dir.mkdir(parents=True, exist_ok=True)
    load_analyze()(video.source, out_dir=out_dir, params=params, render_video=False, progress=progress,
                   start=video.start, end=video.end)
    return out_dir, False


def default_runs_dir(manifest: Manifest, params: dict[str, Any] | None = None) -> Path:
    """``runs/<manifest name>-<role logic>-<hash>``: ``params`` maps each video name to its
    AnalyzeParams; the hash covers all of them, the role logic is theirs ("mixed" when they differ)."""
    if not params:
        return Path("runs") / manifest.name
    from groupleader.io.provenance import combined_hash, params_hash

    modes = sorted({p.roles.mode for p in params.values()})
    mode = modes[0] if len(modes) == 1 else "mixed"
    return Path("runs") / f"{manifest.name}-{mode}-{combined_hash({k: params_hash(v) for k, v in params.items()})}"


def manifest_params(manifest: Manifest, *, roles_mode: str | None = None,
                    preset: dict[str, Any] | None = None) -> dict[str, Any]:
    """Video name -> the AnalyzeParams it is analysed with (manifest order)."""
    return {v.name: run_params(v, roles_mode=roles_mode, where=manifest.path, preset=preset)
            for v in manifest.videos}


def evaluate_video(video: VideoSpec, run_dir: Path, *, params: EvalParams = EvalParams(),
                   sampling_rate: int | None = None, allow_partial: bool = False,
                   expect_params=None) -> VideoEvaluation:
    """Score one manifest video's run folder (sampling rate: the argument, else the manifest's);
    ``expect_params``: refuse a run made with other AnalyzeParams."""
    gt = read_ground_truth(video.gt, roles=video.roles)
    in_range = (gt.frames >= video.start) & (True if video.end is None else gt.frames <= video.end)
    if not in_range.all():
        gt = gt.on_frames(gt.frames[in_range])
    rate = sampling_rate if sampling_rate is not None else video.sampling_rate
    return evaluate_run(run_dir, gt, params=dataclasses.replace(params, sampling_rate=rate), name=video.name,
                        total_frames=video.total_frames, allow_partial=allow_partial, expect_params=expect_params)


def evaluate_manifest(manifest: Manifest, *, runs_dir: Path | None = None, params: EvalParams = EvalParams(),
                      roles_mode: str | None = None, sampling_rate: int | None = None, progress: bool = True,
                      run: bool = True, log: Callable[[str], None] | None = None,
                      preset: dict[str, Any] | None = None, allow_partial: bool = False,
                      check_params: bool = True) -> list[VideoEvaluation]:
    """Run or reuse analyze for every video (``run=False``: only read existing runs) and score
    them; runs go to ``runs_dir/<video name>`` (default :func:`default_runs_dir`). A run made
    with other parameters than the manifest, ``roles_mode`` and ``preset`` give is refused
    unless ``check_params`` is False (``compare`` reads whatever variants it is given)."""
    wanted = manifest_params(manifest, roles_mode=roles_mode, preset=preset) if (run or check_params) else {}
    runs_dir = Path(runs_dir) if runs_dir is not None else default_runs_dir(manifest, wanted)
    out = []
    for video in manifest.videos:
        run_dir = runs_dir / video.name
        if run:
            _, reused = ensure_run(video, run_dir, params=wanted[video.name], progress=progress)
            if log:
                log(f"{video.name}: {'reused' if reused else 'analyzed'} {run_dir}")
        elif not (run_dir / "detections.csv").is_file():
            raise InputError(run_dir, f"no run of video {video.name!r} (detections.csv missing)")
        out.append(evaluate_video(video, run_dir, params=params, sampling_rate=sampling_rate,
                                  allow_partial=allow_partial, expect_params=wanted.get(video.name)))
    return out


def evaluate_variants(manifest: Manifest, runs_roots: Sequence[Path], *, params: EvalParams = EvalParams(),
                      sampling_rate: int | None = None, labels: Sequence[str] | None = None,
                      allow_partial: bool = False) -> dict[str, list[VideoEvaluation]]:
    """Score existing runs ``root/<video name>`` of each root (for ``compare``), keyed by label."""
    labels = list(labels) if labels else unique_labels(runs_roots)
    return {label: evaluate_manifest(manifest, runs_dir=root, params=params, sampling_rate=sampling_rate, run=False,
                                     allow_partial=allow_partial, check_params=False)
            for label, root in zip(labels, runs_roots)}


def unique_labels(paths: Sequence[Path]) -> list[str]:
    """Short distinct labels for run folders: their names, or more of their path when those clash."""
    paths = [Path(p).resolve() for p in paths]
    for depth in range(1, 1 + max(len(p.parts) for p in paths)):
        labels = ["/".join(p.parts[-depth:]) for p in paths]
        if len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]
