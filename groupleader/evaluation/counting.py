"""The paper's Table 2 counting (6.3) and the finer counts it folds together.

Every predicted box on a sample frame lands in exactly one cell:

* a false positive (no GT box matched) has the right answer ``non-member`` (6.3: "the
  algorithm should categorize them as non-members until the filter is able to eliminate them");
* Leader columns when the predicted or the true role is ``leader``: *correct* when both are;
* otherwise Member columns: *correct* when predicted equals true, non-member included (the
  cameraman called non-member is Member correct, Fig. 8).

Accuracy = (Leader correct + Member correct) / Detection boxes. GT people the detector missed
are in no cell: the paper's accuracy does not see them (:func:`confusion` does).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from groupleader.core.types import FINAL_ROLES, LEADER, NON_MEMBER

CELLS = ("leader_correct", "leader_incorrect", "member_correct", "member_incorrect")
#: Row/column label of the confusion matrix for "no box on that side".
NONE = "none"


def cell_of(pred_role: np.ndarray, true_role: np.ndarray) -> np.ndarray:
    """Table 2 cell index (0..3, :data:`CELLS`) of each predicted box; ``true_role`` is ``""``
    for a false positive. (K,) -> (K,) int."""
    pred_role = np.asarray(pred_role, dtype=object)
    truth = np.where(np.asarray(true_role, dtype=object) == "", NON_MEMBER, true_role)
    leader_side = (pred_role == LEADER) | (truth == LEADER)
    correct = pred_role == truth
    return np.where(leader_side, np.where(correct, 0, 1), np.where(correct, 2, 3)).astype(int)


def paper_counts(pred_role: np.ndarray, true_role: np.ndarray) -> dict[str, int]:
    """Table 2 cells of predicted boxes (one entry per box; ``""`` true role = false positive),
    plus ``detection_boxes``."""
    pred_role = np.asarray(pred_role, dtype=object)
    cells = np.bincount(cell_of(pred_role, true_role), minlength=4) if len(pred_role) else np.zeros(4, int)
    out = {name: int(n) for name, n in zip(CELLS, cells)}
    out["detection_boxes"] = int(len(pred_role))
    return out


def accuracy(counts: dict[str, int]) -> float:
    """Paper 6.3 accuracy in percent; NaN with no detection boxes."""
    boxes = counts["detection_boxes"]
    return 100.0 * (counts["leader_correct"] + counts["member_correct"]) / boxes if boxes else float("nan")


def confusion(pred_role: np.ndarray, true_role: np.ndarray) -> pd.DataFrame:
    """True (rows) x predicted (columns) role counts, with a ``none`` row for false positives
    and a ``none`` column for missed GT people; ``""`` marks the missing side. (4, 4) int."""
    labels = [*FINAL_ROLES, NONE]
    pred = np.where(np.asarray(pred_role, dtype=object) == "", NONE, pred_role)
    true = np.where(np.asarray(true_role, dtype=object) == "", NONE, true_role)
    index = {name: i for i, name in enumerate(labels)}
    table = np.zeros((4, 4), dtype=int)
    if len(pred):
        np.add.at(table, (np.array([index[t] for t in true]), np.array([index[p] for p in pred])), 1)
    df = pd.DataFrame(table, index=pd.Index(labels, name="true"), columns=pd.Index(labels, name="predicted"))
    return df


def role_scores(conf: pd.DataFrame) -> pd.DataFrame:
    """Per-role precision, recall, F1 from a :func:`confusion` table, counting detection errors:
    a false positive predicted as role r lowers r's precision, a missed person of role r lowers
    r's recall. Columns precision, recall, f1 (fractions, NaN when undefined), support (GT boxes)."""
    rows = {}
    for role in FINAL_ROLES:
        tp = conf.loc[role, role]
        predicted = conf[role].sum()
        actual = conf.loc[role].sum()
        p = tp / predicted if predicted else np.nan
        r = tp / actual if actual else np.nan
        f1 = 2 * tp / (predicted + actual) if predicted + actual else np.nan
        rows[role] = {"precision": p, "recall": r, "f1": f1, "support": int(actual)}
    return pd.DataFrame.from_dict(rows, orient="index")
