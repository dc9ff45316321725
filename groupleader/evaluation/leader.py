"""Leader-tracker scores (paper 5): box overlap with the GT leader (OTB success plot, Wu et al.
2013) and heading error against labelled headings (paper 5.2's arrow).

Frames scored: the labelled frames with a GT leader from the first frame ``leader.csv`` has a
box onward (before that the tracker has not been started: that is role detection's failure,
scored in Table 2). A frame with no leader.csv box (``lost`` or ``none``), or one an older run
marks ``lost``, has overlap 0: the tracker itself reported it does not know where the leader is
(``mean_iou``). ``mean_iou_reported`` is the other protocol: the mean over the frames that report a
box only, with ``reported`` the share of scored frames that do.
"""

from __future__ import annotations

import numpy as np

from groupleader.core.types import LEADER
from groupleader.evaluation.gt import GroundTruth
from groupleader.evaluation.run import LeaderTrack


def _pairwise_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of row i of ``a`` with row i of ``b``, both (N, 4) x, y, w, h: (N,)."""
    iw = np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2]) - np.maximum(a[:, 0], b[:, 0])
    ih = np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3]) - np.maximum(a[:, 1], b[:, 1])
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def leader_scores(gt: GroundTruth, track: LeaderTrack | None, *, success_steps: int = 21) -> dict[str, float]:
    """Mean IoU, success rate at 0.5 and success AUC (mean of the success curve at
    ``success_steps`` thresholds in [0, 1]), and heading error in degrees (mean, median)."""
    nan = float("nan")
    out = {"leader_frames": 0, "mean_iou": nan, "success_50": nan, "success_auc": nan, "reported": nan,
           "mean_iou_reported": nan,
           "heading_frames": 0, "heading_error_mean": nan, "heading_error_median": nan}
    if track is None or len(track.frame) == 0:
        return out
    is_leader = gt.roles == LEADER
    frame = gt.frame[is_leader]
    frame, first = np.unique(frame, return_index=True)  # one GT leader per frame: the first listed
    gbox = gt.xywh[is_leader][first]
    gheading = gt.heading[is_leader][first]
    keep = frame >= track.frame.min()
    frame, gbox, gheading = frame[keep], gbox[keep], gheading[keep]
    if len(frame) == 0:
        return out
    _, tfirst = np.unique(track.frame, return_index=True)
    tframe = track.frame[tfirst]
    pos = np.clip(np.searchsorted(tframe, frame), 0, len(tframe) - 1)
    present = tframe[pos] == frame
    rows = tfirst[pos]
    reported = present & ~track.lost[rows]
    iou = np.where(reported, _pairwise_iou(track.xywh[rows], gbox), 0.0)
    thresholds = np.linspace(0.0, 1.0, success_steps)
    curve = (iou[None, :] > thresholds[:, None]).mean(axis=1)
    out.update(leader_frames=int(len(frame)), mean_iou=float(iou.mean()), success_50=float((iou > 0.5).mean()),
               success_auc=float(curve.mean()), reported=float(reported.mean()),
               mean_iou_reported=float(iou[reported].mean()) if reported.any() else nan)
    th = track.heading[rows]
    usable = present & np.all(np.isfinite(gheading), axis=1) & np.all(np.isfinite(th), axis=1)
    gn, tn = np.linalg.norm(gheading, axis=1), np.linalg.norm(th, axis=1)
    usable &= (gn > 0) & (tn > 0)
    if usable.any():
        cos = np.sum(gheading[usable] * th[usable], axis=1) / (gn[usable] * tn[usable])
        err = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out.update(heading_frames=int(usable.sum()), heading_error_mean=float(err.mean()),
                   heading_error_median=float(np.median(err)))
    return out
