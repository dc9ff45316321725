"""Evaluate one run against its ground truth: Table 2's row (paper 6.3) and what it hides.

Frames: Table 2 and the role scores use the *sample frames* (the labelled frames thinned by the
sampling rate, :func:`~groupleader.evaluation.gt.sample_frames`); MOT and leader-tracker
metrics use every labelled frame, since identity switches and tracker drift happen between
samples.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from groupleader.core.errors import InputError
from groupleader.core.types import LEADER
from groupleader.evaluation.counting import accuracy, confusion, paper_counts, role_scores
from groupleader.evaluation.groups import GroupScore, groups_from_roles, map_tracks_to_gt, read_run_groups, score_groups
from groupleader.evaluation.gt import NO_ROLES_FILE, GroundTruth, sample_frames
from groupleader.evaluation.leader import leader_scores
from groupleader.evaluation.matching import pair_video
from groupleader.evaluation.mot import clear_mot
from groupleader.evaluation.params import EvalParams
from groupleader.evaluation.run import (
    LeaderTrack,
    Predictions,
    is_mot_result,
    read_detections,
    read_leader,
    read_mot_result,
    with_group_roles,
)
from groupleader.io.provenance import RunProvenance, check_requested, check_run, external_provenance, read_params


@dataclass(frozen=True)
class VideoEvaluation:
    """Everything measured on one video.

    counts: Table 2 cells plus ``detection_boxes``. total_frames: from params.json
    ``total_frames``, the caller, or else the last frame seen (``total_frames_known`` False).
    sampling_rate: the effective "Sampling frame rate" = the labelled frames' median spacing x
    the thinning rate. detection: gt_boxes, matched, missed, false_positives, leader_frames
    (sample frames with a GT leader), leader_found (of those, frames where a predicted leader
    box is matched to the GT leader) and leader_found_share. confusion: (4, 4) true x predicted
    with ``none``. roles: per-role precision/recall/F1. mot: IoU threshold -> :func:`clear_mot`.
    leader: :func:`leader_scores`. thinning: the sampling rate asked for (every N-th labelled
    frame kept). provenance: the run's role logic, parameter hash and whether it was checked.
    """

    name: str
    total_frames: int
    total_frames_known: bool
    sampling_rate: int
    sample_frames: int
    counts: dict[str, int]
    detection: dict[str, float]
    confusion: pd.DataFrame
    roles: pd.DataFrame
    mot: dict[float, dict[str, float]]
    leader: dict[str, float]
    warnings: tuple[str, ...] = field(default=())
    thinning: int = 1
    provenance: RunProvenance | None = None
    #: Why no role can be scored (a run or ground truth without roles), or None: the role
    #: tables (Table 2, roles, confusion, compare) refuse such an evaluation and say this.
    roles_missing: str | None = None
    #: The multi-group reading (a roles file with a ``group`` column): the roles scored are each
    #: person's role inside their own group, and ``groups`` scores who shares a group.
    multigroup: bool = False
    groups: GroupScore | None = None

    @property
    def accuracy(self) -> float:
        return accuracy(self.counts)


#: Share of labelled people no box matched above which evaluate warns: on the four labelled real
#: sequences the detector misses at most 58 % (recall 0.42, README "What to expect"), while ground
#: truth of another video, frame size or numbering leaves nearly everyone unmatched.
MOSTLY_MISSED = 0.8


def _mostly_missed(detection: dict, gt_path: Path, iou: float) -> str | None:
    """A warning when nearly every labelled person matched no box, though the run has boxes."""
    total, missed = detection["gt_boxes"], detection["missed"]
    boxes = detection["matched"] + detection["false_positives"]
    if total < 10 or boxes == 0 or missed <= MOSTLY_MISSED * total:
        return None
    return (f"{gt_path}: {missed} of {total} labelled people ({100 * missed / total:.0f} %) matched no box at "
            f"IoU {iou:g}, so Accuracy (%) speaks for few of them; if these labels are of another video, "
            "frame size or frame numbering, the scores mean nothing")


def _spacing(frames: np.ndarray) -> int:
    return int(np.median(np.diff(frames))) if len(frames) > 1 else 1


def _unique_track_ids(ids: np.ndarray) -> np.ndarray:
    """Boxes never matched to a track (id -1) each become their own one-frame track."""
    ids = ids.copy()
    loose = ids < 0
    ids[loose] = ids.max(initial=0) + 1 + np.arange(int(loose.sum()))
    return ids


def evaluate(pred: Predictions, gt: GroundTruth, *, params: EvalParams = EvalParams(), name: str = "",
             leader_track: LeaderTrack | None = None, total_frames: int | None = None) -> VideoEvaluation:
    """Score predictions against ground truth (see the module docstring for the frames used)."""
    roles_missing = None
    if not pred.roles_known:
        roles_missing = f"{pred.path} carries no roles (ids and boxes only); the role tables need a run with roles"
    elif not gt.roles_known:
        roles_missing = f"{gt.path}: {NO_ROLES_FILE}"
    frames = sample_frames(gt.frames, params.sampling_rate)
    pairing = pair_video(pred.frame, pred.xywh, pred.roles, gt.frame, gt.xywh, gt.roles, frames,
                         iou_threshold=params.iou_threshold)
    boxes = pairing.pred >= 0
    counts = paper_counts(pairing.pred_role[boxes], pairing.true_role[boxes])
    conf = confusion(pairing.pred_role, pairing.true_role)
    on_sample = np.isin(gt.frame, frames)
    leader_frames = np.unique(gt.frame[on_sample & (gt.roles == LEADER)])
    found = np.unique(pairing.frame[(pairing.pred_role == LEADER) & (pairing.true_role == LEADER)])
    detection = {
        "gt_boxes": int(on_sample.sum()),
        "matched": int(((pairing.pred >= 0) & (pairing.gt >= 0)).sum()),
        "missed": int((pairing.pred < 0).sum()),
        "false_positives": int((pairing.gt < 0).sum()),
        "leader_frames": int(len(leader_frames)),
        "leader_found": int(len(found)),
        "leader_found_share": len(found) / len(leader_frames) if len(leader_frames) else float("nan"),
    }
    if roles_missing:  # no leader to look for
        detection |= {"leader_frames": 0, "leader_found": 0, "leader_found_share": float("nan")}
    warnings = list(gt.warnings)
    if (note := _mostly_missed(detection, gt.path, params.iou_threshold)) is not None:
        warnings.append(note)
    mot: dict[float, dict[str, float]] = {}
    if gt.has_ids or len(gt) == 0:
        pred_ids = _unique_track_ids(pred.track_ids)
        for thr in params.mot_iou_thresholds:
            mot[thr] = clear_mot(gt.frame, gt.ids, gt.xywh, pred.frame, pred_ids, pred.xywh, gt.frames,
                                 iou_threshold=thr)
    else:
        warnings.append(f"{gt.path}: ground truth has no person ids; MOT metrics skipped")
    last = max(int(gt.frames.max(initial=0)), int(pred.frame.max(initial=0)))
    return VideoEvaluation(
        name=name,
        total_frames=int(total_frames) if total_frames is not None else last,
        total_frames_known=total_frames is not None,
        sampling_rate=_spacing(gt.frames) * params.sampling_rate,
        sample_frames=int(len(frames)),
        counts=counts,
        detection=detection,
        confusion=conf,
        roles=role_scores(conf),
        mot=mot,
        leader=leader_scores(gt, leader_track, success_steps=params.success_steps),
        warnings=tuple(warnings),
        thinning=params.sampling_rate,
        roles_missing=roles_missing,
    )


def _check_frames_in_run(gt: GroundTruth, meta: dict, run_dir: Path,
                         allow_partial: bool = False) -> tuple[GroundTruth, str | None]:
    """Labelled frames the run never analysed would all count as missed people: refuse them.

    A run covers ``source.start`` .. ``start + frames_processed - 1`` (params.json); ground truth
    past the end of the video, or outside ``--start/--end``, is an input error, not a score. A
    partial run scored with ``allow_partial`` stopped early, so the labelled frames after it are
    left out (returned with a warning saying so) rather than making --allow-partial useless there.
    """
    done = meta.get("frames_processed")
    if not isinstance(done, int) or isinstance(done, bool) or not len(gt.frames):
        return gt, None
    start = int((meta.get("source") or {}).get("start") or 1)
    last = start + done - 1
    after = gt.frames[gt.frames > last]
    stopped = meta.get("partial") is True or meta.get("error") is not None
    if allow_partial and stopped and len(after) and not (gt.frames < start).any() and done > 0:
        warning = (f"{run_dir}: the run is partial and ends at frame {last}; labelled frames "
                   f"{int(after.min())}..{int(after.max())} ({len(after)} of {len(gt.frames)}) are not scored")
        return gt.on_frames(gt.frames[gt.frames <= last]), warning
    outside = gt.frames[(gt.frames < start) | (gt.frames > last)]
    if len(outside):
        partial = " (the run is partial)" if meta.get("partial") else ""
        raise InputError(gt.path, f"labels frames {int(outside.min())}..{int(outside.max())} outside the run's "
                                  f"frames {start}..{last} in {run_dir}{partial}; cut the ground truth or "
                                  f"analyse those frames")
    return gt, None


def evaluate_run(run_dir: str | Path, gt: GroundTruth, *, params: EvalParams = EvalParams(), name: str | None = None,
                 total_frames: int | None = None, allow_partial: bool = False, expect_mode: str | None = None,
                 expect_params=None) -> VideoEvaluation:
    """:func:`evaluate` a run folder. Total frames: params.json's ``total_frames`` (what analyze
    decoded), else ``total_frames``, else the last frame seen.

    Refuses (InputError) a run that is unfinished, partial or whose tables do not match the hashes
    in its params.json, unless ``allow_partial``; and one made with another role logic than
    ``expect_mode`` or other parameters than ``expect_params`` (see :mod:`groupleader.io.provenance`).
    """
    run_dir = Path(run_dir)
    if is_mot_result(run_dir):  # another tracker's output, scored as given
        if expect_mode is not None or expect_params is not None:
            raise InputError(run_dir, "is a MOTChallenge result of another tool, not a run of ours: "
                                      "no role logic or parameters to check")
        ev = evaluate(read_mot_result(run_dir), gt, params=params, name=name or run_dir.stem,
                      total_frames=total_frames)
        return dataclasses.replace(ev, provenance=external_provenance())
    if not run_dir.is_dir() and not (run_dir.is_file() and run_dir.suffix.lower() == ".csv"):
        raise InputError(run_dir, "not a run folder (expected the folder 'groupleader analyze' wrote, another "
                                  "tool's detections.csv, or a MOTChallenge result file)")
    folder = run_dir if run_dir.is_dir() else run_dir.parent  # a table given for its run
    raw = read_params(folder)
    provenance = check_run(folder, raw, allow_partial=allow_partial)
    check_requested(run_dir, raw, mode=expect_mode, params=expect_params)
    meta = raw or {}
    if isinstance(meta.get("total_frames"), int) and not isinstance(meta["total_frames"], bool):
        total_frames = meta["total_frames"]
    gt, cut = _check_frames_in_run(gt, meta, run_dir, allow_partial=allow_partial)
    # another tool's lone table has no leader track beside it that is known to belong to it
    leader = read_leader(folder) if run_dir.is_dir() or not provenance.external else None
    pred = read_detections(run_dir)
    groups = None
    if gt.groups is not None and pred.roles_known:
        pred = with_group_roles(pred, folder)
        groups = _group_score(folder, gt, name=name or folder.name, iou=params.iou_threshold)
    ev = evaluate(pred, gt, params=params, name=name or folder.name, leader_track=leader, total_frames=total_frames)
    warnings = ev.warnings + ((f"{run_dir}: scored unchecked: {provenance.problem}",) if provenance.problem else ())
    warnings += (cut,) if cut else ()
    return dataclasses.replace(ev, provenance=provenance, warnings=warnings, multigroup=groups is not None,
                               groups=groups)


def _group_score(run_dir: Path, gt: GroundTruth, *, name: str, iou: float) -> GroupScore:
    """Who shares a group, the run's groups.csv against the roles file's group column: tracks are
    mapped to the GT ids they matched, and the people are those the ground truth shows on the
    frames scored (an undetected one is a predicted singleton)."""
    return score_groups(read_run_groups(run_dir), groups_from_roles(gt), name=name,
                        id_map=map_tracks_to_gt(run_dir, gt, iou=iou), present=(gt.frame, gt.ids))
