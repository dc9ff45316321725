"""Parameters of the evaluation (paper 6.3 and beyond); names as in ``params.json``.
"""

from __future__ import annotations

from dataclasses import dataclass

from groupleader.core.params import _ranges, check_ranges

_ranges("eval", "iou_threshold:(0..1] sampling_rate:>=1 mot_iou_thresholds:(0..1] success_steps:>=2")


@dataclass(frozen=True)
class EvalParams:
    """Evaluation against hand-labelled ground truth (paper 6.3, Table 2; beyond it, CLEAR MOT
    and IDF1 as in Volkhardt, Weinrich and Gross 2013, "People Tracking on a Mobile Companion
    Robot", and the OTB success plot for the leader tracker)."""

    def __post_init__(self) -> None:
        check_ranges(self)

    #: A predicted box and a ground-truth box are the same person when their IoU reaches this
    #: (PASCAL VOC / MOTChallenge 0.5; the paper compares boxes by eye in Fig. 8).
    iou_threshold: float = 0.5
    #: Keep every N-th ground-truth frame, counted among the labelled frames: the k-th labelled
    #: frame (k = 1, 2, ...) is kept when (k - 1) % N == 0. Paper 6.3: "a sample is taken every x
    #: frames" (x = 10, or 5 for Video 6).
    sampling_rate: int = 1
    #: IoU thresholds of the person-track MOT metrics: 0.5 (MOTChallenge) and 0.25 (Volkhardt et al. 2013).
    mot_iou_thresholds: tuple[float, ...] = (0.5, 0.25)
    #: Overlap thresholds of the leader tracker's success curve (OTB, Wu et al. 2013: 0..1, 21 steps).
    success_steps: int = 21
