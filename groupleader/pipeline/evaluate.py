"""What ``groupleader evaluate`` and ``groupleader compare`` do; the click commands only parse.

Outputs are written to a temporary name in the target folder and renamed, so a reader (or a
LaTeX build) never sees half a table.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from groupleader.core.errors import InputError
from groupleader.evaluation.formats import render
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.manifest import read_manifest
from groupleader.evaluation.metrics import VideoEvaluation, evaluate_run
from groupleader.evaluation.params import EvalParams
from groupleader.evaluation.report import (
    all_tables,
    compare_table,
    confusion_table,
    detection_table,
    leader_table,
    mot_table,
    roles_table,
    table2,
)
from groupleader.pipeline.runner import evaluate_manifest, evaluate_variants, unique_labels

#: The one default sampling rate of evaluate, compare, batch and demo (a manifest's own
#: ``sampling_rate`` wins): every labelled frame, as EvalParams says.
DEFAULT_SAMPLING_RATE = EvalParams().sampling_rate

_BUILDERS = {"table2": table2, "detection": detection_table, "roles": roles_table, "mot": mot_table,
             "leader": leader_table, "confusion": confusion_table}


def write_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())  # renamed only once it is on disk (a full disk fails here, not later)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a table is for sharing
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _refuse_overwriting_inputs(outputs: dict[str, Path | None], *inputs: Path | None) -> None:
    """InputError before anything is written when --out or --figure is one of the inputs (the
    ground truth, a roles file, a manifest, a run folder's tables), also through links or ``..``."""
    from groupleader.io.runfolder import check_outputs

    files: list[Path] = []
    for item in inputs:
        if item is None:
            continue
        item = Path(item)
        if item.is_dir():
            files += [p for p in item.iterdir() if p.is_file()] + [item / "gt" / "gt.txt"]
        else:
            files.append(item)
    check_outputs(files, [(what, Path(p)) for what, p in outputs.items() if p is not None])


def _video_name(gt_path: Path, run_dir: Path | None = None) -> str:
    """A row name: the MOT sequence folder for ``seq/gt/gt.txt``, else the GT file's stem."""
    gt_path = Path(gt_path)
    if gt_path.name == "gt.txt" and gt_path.parent.name == "gt":
        return gt_path.parent.parent.name
    if gt_path.name == "gt.txt" or gt_path.is_dir():
        return (gt_path if gt_path.is_dir() else gt_path.parent).name
    return gt_path.stem


def select_tables(evals: Sequence[VideoEvaluation], which: str | None, fmt: str):
    """The tables to show: ``which`` (a key of TABLES or ``all``); default all, Table 2 for CSV
    (all for evaluations without roles, whose role tables are left out)."""
    roles = not any(ev.roles_missing for ev in evals)
    which = which or ("table2" if fmt == "csv" and roles else "all")
    return all_tables(evals) if which == "all" else [_BUILDERS[which](evals)]


def evaluate_command(*, run_dir: Path | None, gt: Path | None, roles: Path | None, manifest: Path | None,
                     runs_dir: Path | None, roles_mode: str | None, no_run: bool, iou: float,
                     sampling_rate: int | None, total_frames: int | None, name: str | None, fmt: str,
                     which: str | None, decimals: int, figure: Path | None, out: Path | None, progress: bool,
                     log: Callable[[str], None] | None = None, preset: dict | None = None,
                     allow_partial: bool = False, latex_label: str | None = None,
                     latex_env: str = "table*", groups: Path | None = None, group_window: int | None = None) -> str:
    """Evaluate one run (``run_dir`` + ``gt``) or a manifest; returns the rendered text (also
    written to ``out`` when given). A run made with another role logic than ``roles_mode`` (or,
    with a manifest, other parameters than it gives) is refused, as is an unfinished, partial or
    altered one unless ``allow_partial``. ``groups``: also score the run's groups.csv against
    these group labels (alone, without ``gt``: only the group table; with ``gt``, the run's track
    ids are mapped to the GT ids their boxes matched)."""
    _refuse_overwriting_inputs({"--output": out, "--figure": figure}, run_dir, gt, roles, manifest)
    params = EvalParams(iou_threshold=iou)
    if groups is not None:
        if manifest is not None:
            raise InputError(groups, "--groups scores one RUN_DIR, not a --manifest")
        if run_dir is None:
            raise InputError(groups, "--groups needs RUN_DIR")
        if gt is None:
            # Only groups.csv is scored, but from a whole run of the logic asked for, as elsewhere.
            from groupleader.io.provenance import check_requested, check_run, read_params

            if not Path(run_dir).is_dir():
                raise InputError(run_dir, "no such run folder (expected the folder 'groupleader analyze' or "
                                          "'analyze-tracks' wrote)")
            meta = read_params(run_dir)
            check_run(run_dir, meta, allow_partial=allow_partial)
            check_requested(run_dir, meta, mode=roles_mode, params=None)
            text = _group_text(run_dir, groups, None, None, iou, group_window, name, fmt, decimals)
            if out is not None:
                write_atomic(out, text)
            return text
    if manifest is not None:
        if run_dir is not None or gt is not None:
            raise InputError(manifest, "give either --manifest or RUN_DIR with --gt, not both")
        m = read_manifest(manifest)
        evals = evaluate_manifest(m, runs_dir=runs_dir, params=params, roles_mode=roles_mode,
                                  sampling_rate=sampling_rate, progress=progress, run=not no_run, log=log,
                                  preset=preset, allow_partial=allow_partial)
    else:
        if run_dir is None or gt is None:
            raise InputError(run_dir or ".", "evaluate needs RUN_DIR and --gt GT (or --manifest FILE)")
        truth = read_ground_truth(gt, roles=roles)
        rate = sampling_rate or DEFAULT_SAMPLING_RATE
        ev = evaluate_run(run_dir, truth, params=dataclasses.replace(params, sampling_rate=rate),
                          name=name or _video_name(Path(gt)), total_frames=total_frames, allow_partial=allow_partial,
                          expect_mode=roles_mode)
        evals = [ev]
    if log:
        for ev in evals:
            for warning in ev.warnings:
                log(f"warning: {warning}")
    text = render(select_tables(evals, which, fmt), fmt, decimals=decimals, evals=evals, latex_label=latex_label,
                  latex_env=latex_env)
    if groups is not None:
        text += "\n" + _group_text(run_dir, groups, gt, roles, iou, group_window, name, fmt, decimals)
    if figure is not None:
        from groupleader.evaluation.figure import write_figure

        write_figure(figure, {"": evals})
    if out is not None:
        write_atomic(out, text)
    return text


def _group_text(run_dir: Path, groups: Path, gt: Path | None, roles: Path | None, iou: float,
                window: int | None, name: str | None, fmt: str, decimals: int) -> str:
    """The group table of one run against ``groups`` (a file, or ``roles`` to use the roles GT)."""
    from groupleader.evaluation.groups import (
        groups_from_roles,
        map_tracks_to_gt,
        read_run_groups,
        read_true_groups,
        score_groups,
        stated_note,
    )

    id_map = None
    if gt is not None:
        truth_gt = read_ground_truth(gt, roles=roles)
        id_map = map_tracks_to_gt(run_dir, truth_gt, iou=iou)
    if str(groups) == "roles":
        if gt is None:
            raise InputError(groups, "--groups roles needs --gt with --roles-file (the one labelled group)")
        truth = groups_from_roles(truth_gt)
    else:
        truth = read_true_groups(groups)
    # video runs: the people of a span are those the ground truth shows on its frames there
    present = None if gt is None else (truth_gt.frame, truth_gt.ids)
    score = score_groups(read_run_groups(run_dir), truth, name=name or Path(run_dir).name, window=window,
                         id_map=id_map, present=present)
    notes = [f"group labels: {note}" for note in truth.notes]
    if (note := stated_note(score)) is not None:
        notes.append(note)
    if window:
        notes.append(f"scored per window of {window} frames, counts pooled over {score.spans} windows")
    from groupleader.evaluation.report import group_table
    from groupleader.io.provenance import describe_run, read_params

    table = group_table([score], notes=notes)
    meta = read_params(run_dir)
    table.provenance = (f"Scored: {describe_run(meta)}." if meta is not None else
                        "Scored: external (tables written by another tool, no params.json: scored as given, role "
                        "logic and parameters unknown).")
    return render([table], fmt, decimals=decimals)


def _sources_differ(run_dirs: Sequence[Path]) -> list[str]:
    """Variants of one video scored against one ground truth should have analysed one source."""
    from groupleader.evaluation.run import is_mot_result
    from groupleader.io.provenance import read_params

    seen: dict[str, Path] = {}
    for r in run_dirs:
        if is_mot_result(r):  # another tool's result file names no source
            continue
        source = (read_params(r) or {}).get("source")
        where = source.get("resolved") or source.get("path") if isinstance(source, dict) else source
        if isinstance(where, str):
            seen.setdefault(where, Path(r))
    if len(seen) < 2:
        return []
    shown = "; ".join(f"{run} analysed {src}" for src, run in list(seen.items())[:3])
    return [f"the run folders analysed {len(seen)} different sources ({shown}), scored against one ground truth"]


def compare_command(*, run_dirs: Sequence[Path], gt: Path | None, roles: Path | None, manifest: Path | None,
                    runs_roots: Sequence[Path], labels: Sequence[str], iou: float, sampling_rate: int | None,
                    total_frames: int | None, name: str | None, fmt: str, decimals: int, figure: Path | None,
                    out: Path | None, which: str = "compare", allow_partial: bool = False,
                    latex_label: str | None = None, latex_env: str = "table*",
                    log: Callable[[str], None] | None = None) -> str:
    """Table 2's cells of several variants side by side (Tables 2 and 3 of the paper); with
    ``which`` another table of ``evaluate`` (or ``all``), once per variant, titled by the variant.
    ``log`` gets the warnings evaluate prints (ground truth nearly nobody matched, run folders
    that analysed different sources)."""
    _refuse_overwriting_inputs({"--output": out, "--figure": figure}, *run_dirs, gt, roles, manifest)
    params = EvalParams(iou_threshold=iou)
    if manifest is not None:
        if run_dirs or gt is not None:
            raise InputError(manifest, "give either --manifest with --runs, or RUN_DIRs with --gt")
        if len(runs_roots) < 1:
            raise InputError(manifest, "compare --manifest needs --runs for each variant")
        if labels and len(labels) != len(runs_roots):
            raise InputError(manifest, f"{len(labels)} --label for {len(runs_roots)} --runs")
        variants = evaluate_variants(read_manifest(manifest), [Path(r) for r in runs_roots], params=params,
                                     sampling_rate=sampling_rate, labels=labels or None, allow_partial=allow_partial)
    else:
        if gt is None or not run_dirs:
            raise InputError(".", "compare needs RUN_DIRs and --gt GT (or --manifest with --runs)")
        if labels and len(labels) != len(run_dirs):
            raise InputError(gt, f"{len(labels)} --label for {len(run_dirs)} run folders")
        truth = read_ground_truth(gt, roles=roles)
        row = name or _video_name(Path(gt))
        eparams = dataclasses.replace(params, sampling_rate=sampling_rate or DEFAULT_SAMPLING_RATE)
        names = list(labels) if labels else unique_labels([Path(r) for r in run_dirs])
        variants = {label: [evaluate_run(r, truth, params=eparams, name=row, total_frames=total_frames,
                                         allow_partial=allow_partial)]
                    for label, r in zip(names, run_dirs)}
        if log:
            for warning in _sources_differ(run_dirs):
                log(f"warning: {warning}")
    if log:
        for label, evals in variants.items():
            for ev in evals:
                for warning in ev.warnings:
                    log(f"warning: {label}: {warning}")
    if which != "compare":
        tables = [dataclasses.replace(t, key=f"{t.key}:{label}", title=f"{label}: {t.title}")
                  for label, evals in variants.items() for t in select_tables(evals, which, fmt)]
        # no per-video JSON: the variants share video names
        text = render(tables, fmt, decimals=decimals, latex_label=latex_label, latex_env=latex_env)
    elif fmt == "json":
        from groupleader.evaluation.formats import render_json, table_records

        table = compare_table(variants)
        import json

        doc = {"tables": {"compare": {"title": table.title, "rows": table_records(table), "notes": table.notes,
                                      "provenance": table.provenance, "row_provenance": table.rowinfo}},
               "variants": {k: json.loads(render_json([table2(v)], v))["videos"] for k, v in variants.items()}}
        text = json.dumps(doc, indent=2) + "\n"
    else:
        text = render([compare_table(variants)], fmt, decimals=decimals, latex_label=latex_label, latex_env=latex_env)
    if figure is not None:
        from groupleader.evaluation.figure import write_figure

        write_figure(figure, variants)
    if out is not None:
        write_atomic(out, text)
    return text
