"""One-to-one matching of predicted to ground-truth boxes by IoU (paper 6.3, Fig. 8).

The paper pairs its detections with the labelled people by eye; we pair them by the Hungarian
method on IoU, in the style of abewley/sort ``associate_detections_to_trackers``. Pairs below the
threshold are forbidden, not merely discouraged: the assignment first maximises the number of
pairs reaching the threshold, then their total IoU (py-motmetrics does the same with NaN
distances), so a slightly better overlap can never cost a match.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groupleader.core.boxes import assign, iou_matrix


def frame_slices(frame: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start/stop indices of each of ``frames`` in the sorted ``frame`` column: (F,), (F,)."""
    return np.searchsorted(frame, frames, side="left"), np.searchsorted(frame, frames, side="right")


@dataclass(frozen=True)
class Pairing:
    """Every predicted box on the evaluated frames and every GT box left unmatched, one row each.

    frame: (K,). pred: (K,) row in the predictions, -1 for a missed GT box. gt: (K,) row in the
    ground truth, -1 for a false positive. iou: (K,), 0 where unpaired. pred_role / true_role:
    (K,) final role names, ``""`` on the missing side.
    """

    frame: np.ndarray
    pred: np.ndarray
    gt: np.ndarray
    iou: np.ndarray
    pred_role: np.ndarray
    true_role: np.ndarray


def pair_video(pred_frame: np.ndarray, pred_xywh: np.ndarray, pred_roles: np.ndarray,
               gt_frame: np.ndarray, gt_xywh: np.ndarray, gt_roles: np.ndarray,
               frames: np.ndarray, *, iou_threshold: float = 0.5) -> Pairing:
    """:func:`associate` on each of ``frames`` (both inputs sorted by frame)."""
    ps, pe = frame_slices(pred_frame, frames)
    gs, ge = frame_slices(gt_frame, frames)
    out_frame, out_pred, out_gt, out_iou = [], [], [], []
    for f, a, b, c, d in zip(np.asarray(frames).tolist(), ps.tolist(), pe.tolist(), gs.tolist(), ge.tolist()):
        n, m = b - a, d - c
        if n == 0 and m == 0:
            continue
        iou = iou_matrix(pred_xywh[a:b], gt_xywh[c:d])
        pairs = assign(iou, iou_threshold=iou_threshold)
        gt_of = np.full(n, -1)
        gt_of[pairs[:, 0]] = pairs[:, 1]
        missed = np.setdiff1d(np.arange(m), pairs[:, 1])
        out_frame.append(np.full(n + len(missed), f))
        out_pred.append(np.concatenate([np.arange(a, b), np.full(len(missed), -1)]))
        out_gt.append(np.concatenate([np.where(gt_of >= 0, gt_of + c, -1), missed + c]))
        out_iou.append(np.concatenate([np.where(gt_of >= 0, iou[np.arange(n), np.maximum(gt_of, 0)] if m else 0.0, 0.0),
                                       np.zeros(len(missed))]))
    if not out_frame:
        empty = np.zeros(0, dtype=int)
        return Pairing(empty, empty, empty, np.zeros(0), np.zeros(0, dtype=object), np.zeros(0, dtype=object))
    frame = np.concatenate(out_frame)
    pred = np.concatenate(out_pred).astype(int)
    gt = np.concatenate(out_gt).astype(int)
    pred_role = np.where(pred >= 0, np.asarray(pred_roles, dtype=object)[np.maximum(pred, 0)] if len(pred_roles) else "", "")
    true_role = np.where(gt >= 0, np.asarray(gt_roles, dtype=object)[np.maximum(gt, 0)] if len(gt_roles) else "", "")
    return Pairing(frame, pred, gt, np.concatenate(out_iou), pred_role.astype(object), true_role.astype(object))
