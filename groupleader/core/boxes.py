"""Box geometry shared by the detectors, the trackers and the evaluation: IoU and centre distances
between two sets of ``x, y, w, h`` boxes (``(N, 4)`` and ``(M, 4)`` arrays, pixels), and the
one-to-one IoU pairing (Hungarian) that evaluation and box propagation both use."""

from __future__ import annotations

import numpy as np


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, 4), (N, 4) xywh -> (M, N) intersection over union."""
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2[:, None], bx2[None]) - np.maximum(a[:, 0][:, None], b[:, 0][None]), 0, None)
    ih = np.clip(np.minimum(ay2[:, None], by2[None]) - np.maximum(a[:, 1][:, None], b[:, 1][None]), 0, None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def leftovers(pairs: np.ndarray, n_a: int, n_b: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (sorted) of the ``n_a`` rows and ``n_b`` columns that no row of ``pairs`` (K, 2)
    ``[a index, b index]`` uses: the unmatched of either side."""
    return np.setdiff1d(np.arange(n_a), pairs[:, 0]), np.setdiff1d(np.arange(n_b), pairs[:, 1])


def center_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, 4), (N, 4) xywh -> (M, N) Euclidean distances between box centres."""
    ca = a[:, :2] + a[:, 2:] / 2.0
    cb = b[:, :2] + b[:, 2:] / 2.0
    return np.linalg.norm(ca[:, None, :] - cb[None, :, :], axis=2)


def associate_iou(iou: np.ndarray, *, iou_threshold: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`associate` on a given (N, M) IoU matrix (one its caller has already edited)."""
    matches = assign(iou, iou_threshold=iou_threshold)
    matches = matches[np.argsort(matches[:, 0], kind="stable")]
    return (matches, *leftovers(matches, *iou.shape))


def associate(pred_xywh: np.ndarray, gt_xywh: np.ndarray, *, iou_threshold: float = 0.5
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Match predicted boxes (N, 4) to ground-truth boxes (M, 4) one-to-one.

    Returns ``(matches, unmatched_pred, unmatched_gt)``: matches (K, 2) int rows
    ``[pred_index, gt_index]`` sorted by pred_index, and the indices (sorted) left over on
    either side. An unmatched prediction is a false positive; an unmatched GT box a miss.
    """
    pred_xywh = np.asarray(pred_xywh, dtype=float).reshape(-1, 4)
    gt_xywh = np.asarray(gt_xywh, dtype=float).reshape(-1, 4)
    return associate_iou(iou_matrix(pred_xywh, gt_xywh), iou_threshold=iou_threshold)


def assign(iou: np.ndarray, *, iou_threshold: float = 0.5) -> np.ndarray:
    """Rows/columns of the optimal pairs of an (N, M) IoU matrix with IoU >= threshold: (K, 2)."""
    if iou.size == 0:
        return np.zeros((0, 2), dtype=int)
    allowed = iou >= iou_threshold
    if not allowed.any():
        return np.zeros((0, 2), dtype=int)
    from scipy.optimize import linear_sum_assignment  # loaded only when a pairing is made

    rows, cols = linear_sum_assignment(np.where(allowed, 1.0 - iou, _FORBIDDEN))
    keep = allowed[rows, cols]
    return np.stack([rows[keep], cols[keep]], axis=1).astype(int)


#: Cost of a forbidden pair; above the total cost of any allowed assignment (each <= 1).
_FORBIDDEN = 1e6


def map_xywh(xywh: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(N, 4) ``x, y, w, h`` boxes through a similarity or affine map ``m`` ((2, 3) or (3, 3)):
    the box of the two mapped corners (a camera's roll is small enough that the box of those two
    stands for the box of all four)."""
    xywh = np.asarray(xywh, dtype=float).reshape(-1, 4)
    a, b = xywh[:, :2], xywh[:, :2] + xywh[:, 2:]
    a2, b2 = a @ m[:2, :2].T + m[:2, 2], b @ m[:2, :2].T + m[:2, 2]
    return np.hstack([a2, b2 - a2])
